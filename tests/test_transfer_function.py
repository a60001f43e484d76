"""Transfer functions ``G(s)`` of linear models (issue 25, "Symbolic inspection").

The series RLC is checked exactly against the hand result; the linear textbook graphs
(``tests/test_textbook.py``) against python-control's ``ss(A, B, C, D)(s)`` at random parameter
values and random complex frequencies; a numeric linearisation of a nonlinear model against
python-control too.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.equations.transfer import TransferFunctionError, transfer_function
from lgraph.errors import FormulationError

GND = "ground"
RNG = random.Random(2025)


def series_rlc():
    g = lgraph.LinearGraph("series RLC")
    g.add_across_source("Vs", "electrical", ("a", GND), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_T("L", "electrical", ("b", "c"), "L")
    g.add_A("C", "electrical", ("c", GND), "C")
    return g


def parallel_rlc():
    g = lgraph.LinearGraph("parallel RLC")
    g.add_through_source("Is", "electrical", (GND, "a"), "I_s")
    g.add_A("C", "electrical", ("a", GND), "C")
    g.add_D("R", "electrical", ("a", GND), "R")
    g.add_T("L", "electrical", ("a", GND), "L")
    return g


def transformer():
    g = lgraph.LinearGraph("transformer")
    g.add_across_source("Vs", "electrical", ("a", GND), "V_s")
    g.add_D("R1", "electrical", ("a", "b"), "R1")
    g.add_transformer("tr", "electrical", (("b", GND), ("c", GND)), "N")
    g.add_D("R2", "electrical", ("c", GND), "R2")
    g.add_A("C2", "electrical", ("c", GND), "C2")
    return g


def two_masses():
    g = lgraph.LinearGraph("two masses")
    g.add_through_source("Fs", "translational", (GND, "n1"), "F_s")
    g.add_A("M1", "translational", ("n1", GND), "M1")
    g.add_T("K1", "translational", ("n1", GND), "1/K1")
    g.add_T("K12", "translational", ("n1", "n2"), "1/K12")
    g.add_D("B12", "translational", ("n1", "n2"), "1/B12")
    g.add_A("M2", "translational", ("n2", GND), "M2")
    g.add_D("B2", "translational", ("n2", GND), "1/B2")
    return g


def hydraulic_t_section():
    g = lgraph.LinearGraph("T-section")
    g.add_across_source("Ps", "hydraulic", ("s", GND), "P_s")
    g.add_D("RL", "hydraulic", ("s", "m"), "R_L")
    g.add_A("CL", "hydraulic", ("m", GND), "C_L")
    g.add_T("IL", "hydraulic", ("m", "e"), "I_L")
    g.add_D("Ro", "hydraulic", ("e", GND), "R_o")
    return g


def piston():
    g = lgraph.LinearGraph("piston")
    g.add_across_source("Ps", "hydraulic", ("s", GND), "P_s")
    g.add_D("Rl", "hydraulic", ("s", "c"), "R_l")
    g.add_A("Cc", "hydraulic", ("c", GND), "C_c")
    g.add_gyrator("pist", ("hydraulic", "translational"), (("c", GND), ("m", GND)), "A_p")
    g.add_A("Mp", "translational", ("m", GND), "M_p")
    g.add_D("Bp", "translational", ("m", GND), "1/B_p")
    return g


def gear_between_inertias():
    g = lgraph.LinearGraph("geared load")
    g.add_through_source("Tm", "rotational", (GND, "n1"), "T_m")
    g.add_A("J1", "rotational", ("n1", GND), "J1")
    g.add_transformer("gear", "rotational", (("n1", GND), ("n2", GND)), "N")
    g.add_A("J2", "rotational", ("n2", GND), "J2")
    g.add_D("B2", "rotational", ("n2", GND), "1/B2")
    return g


def capacitive_divider():  # input derivative in the state equation (E)
    g = lgraph.LinearGraph("capacitive divider")
    g.add_across_source("Vs", "electrical", ("a", GND), "V_s")
    g.add_A("C1", "electrical", ("a", "b"), "C1")
    g.add_A("C2", "electrical", ("b", GND), "C2")
    g.add_D("R", "electrical", ("b", GND), "R")
    return g


def inductor_on_current_source():  # input derivative in an output (F)
    g = lgraph.LinearGraph("L on source")
    g.add_through_source("Is", "electrical", (GND, "a"), "I_s")
    g.add_T("L", "electrical", ("a", "b"), "L")
    g.add_D("R", "electrical", ("b", "c"), "R")
    g.add_A("C", "electrical", ("c", GND), "C")
    return g


LINEAR = [series_rlc, parallel_rlc, transformer, two_masses, hydraulic_t_section, piston,
          gear_between_inertias, capacitive_divider, inductor_on_current_source]


def quadratic_drag():
    g = lgraph.LinearGraph("drag")
    g.add_through_source("Fs", "translational", (GND, "m"), "F_s")
    g.add_A("M", "translational", ("m", GND), "M")
    g.add_D("Dq", "translational", ("m", GND), admittance="c*across*Abs(across)")
    return g


def test_series_rlc_is_the_textbook_result_exactly():
    R, L, C, s = sp.symbols("R L C s")
    tf = series_rlc().formulate().transfer_function("V_s", "V_C")
    assert tf.s == s and not tf.numeric
    assert sp.simplify(tf.expr - 1 / (L * C * s**2 + R * C * s + 1)) == 0
    # the current through the loop: I = C s V_C
    tf_i = series_rlc().formulate().transfer_function("V_s", "I_L")
    assert sp.simplify(tf_i.expr - C * s / (L * C * s**2 + R * C * s + 1)) == 0
    assert tf_i.zeros() == (0,)
    poles = tf.poles()
    assert len(poles) == 2
    for p in poles:
        assert sp.simplify(L * C * p**2 + R * C * p + 1) == 0
    assert "G_{V_{C},V_{s}}" in tf._repr_latex_() and tf._repr_latex_().startswith("$")


def _pairs(eqs, m):
    return [(u, y) for u in m.inputs for y in (*m.outputs, *m.states)]


def _control_value(control, m, j, k, s):
    """``C (sI - A)^-1 (B + E s) + D + F s`` by python-control, at ``s`` (``k``: row of C)."""
    a, b, c, d, e, f = (np.asarray(getattr(m, x), dtype=float) for x in "ABCDEF")
    if a.shape[0] == 0:
        return d[k, j] + f[k, j] * s
    sys_b = control.ss(a, b[:, [j]], c[[k], :], d[[k], [j]])
    sys_e = control.ss(a, e[:, [j]], c[[k], :], f[[k], [j]])
    return complex(np.squeeze(sys_b(s))) + s * complex(np.squeeze(sys_e(s)))


@pytest.mark.needs_extra("control")
@pytest.mark.parametrize("build", LINEAR, ids=lambda b: b.__name__)
def test_textbook_transfer_functions_match_python_control(build):
    import control

    eqs = build().formulate()
    values = {p.name: RNG.uniform(0.5, 2.0) for p in eqs.parameters}
    m = eqs.to_matrices(values)
    # the states as outputs too: C rows of the identity, no feedthrough
    eye = np.eye(len(m.states))
    full = SimpleNamespace(A=m.A, B=m.B, E=m.E,
                           C=np.vstack([m.C, eye]) if m.states else m.C,
                           D=np.vstack([m.D, np.zeros((len(m.states), len(m.inputs)))]),
                           F=np.vstack([m.F, np.zeros((len(m.states), len(m.inputs)))]))
    rows = [*m.outputs, *m.states]
    checked = 0
    for u, y in _pairs(eqs, m):
        tf = eqs.transfer_function(u, y)
        assert not (tf.numerator.free_symbols | tf.denominator.free_symbols) - (
            {tf.s} | set(eqs.parameters))
        g = sp.lambdify(tf.s, tf.expr.xreplace({sp.Symbol(k): v for k, v in values.items()}))
        numeric = transfer_function(m, u, y)  # the numeric matrices give the same G(s)
        assert numeric.numeric
        gn = sp.lambdify(numeric.s, numeric.expr)
        for _ in range(3):
            s = complex(RNG.uniform(-3, 3), RNG.uniform(-3, 3))
            want = _control_value(control, full, m.inputs.index(u), rows.index(y), s)
            assert np.isclose(complex(g(s)), want, rtol=1e-9, atol=1e-12), (u, y, tf)
            assert np.isclose(complex(gn(s)), want, rtol=1e-9, atol=1e-12), (u, y, numeric)
        checked += 1
    assert checked >= len(m.outputs)


@pytest.mark.needs_extra("control")
def test_ss2tf_denominator_and_poles_agree():
    import control

    eqs = two_masses().formulate()
    values = {p.name: RNG.uniform(0.5, 2.0) for p in eqs.parameters}
    m = eqs.to_matrices(values)
    k = m.states.index("v_M2")
    want = control.ss2tf(m.A, m.B, np.eye(len(m.states))[[k]], [[0.0]])
    tf = eqs.transfer_function("F_s", "v_M2", values=values)
    assert tf.numeric
    den = [float(c) for c in sp.Poly(tf.denominator, tf.s).all_coeffs()]
    num = [float(c) for c in sp.Poly(tf.numerator, tf.s).all_coeffs()]
    wden = np.asarray(want.den[0][0], dtype=float)
    wnum = np.trim_zeros(np.asarray(want.num[0][0], dtype=float), "f")
    assert np.allclose(den, wden / wden[0], rtol=1e-9)
    assert np.allclose(num, wnum / wden[0], rtol=1e-9, atol=1e-12)
    # a controllable and observable mass chain: the poles are the eigenvalues of A
    def key(z):
        return (round(z.real, 6), z.imag)

    assert np.allclose(sorted((complex(p) for p in tf.poles()), key=key),
                       sorted(np.linalg.eigvals(m.A), key=key), rtol=1e-9)


def test_unknown_names_are_refused_with_the_valid_names():
    eqs = series_rlc().formulate()
    with pytest.raises(TransferFunctionError, match="unknown input 'V_x'") as exc:
        eqs.transfer_function("V_x", "V_C")
    assert "valid inputs: V_s" in str(exc.value)
    with pytest.raises(TransferFunctionError, match="unknown output 'V_Q'") as exc:
        eqs.transfer_function("V_s", "V_Q")
    assert "valid outputs and states:" in str(exc.value)
    for name in ("V_R", "I_L", "V_C"):
        assert name in str(exc.value)
    m = eqs.to_matrices({"R": 1, "L": 1, "C": 1})
    with pytest.raises(TransferFunctionError, match="valid inputs: V_s"):
        transfer_function(m, "nope", "V_C")


def test_laplace_variable_must_not_be_a_parameter():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", GND), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "s")
    g.add_A("C", "electrical", ("b", GND), "C")
    eqs = g.formulate()
    with pytest.raises(TransferFunctionError, match="Laplace variable 's'"):
        eqs.transfer_function("V_s", "V_C")
    p = sp.Symbol("p")
    assert sp.simplify(eqs.transfer_function("V_s", "V_C", s="p").expr
                       - 1 / (sp.Symbol("s") * sp.Symbol("C") * p + 1)) == 0


def test_nonlinear_model_is_refused_and_its_linearisation_accepted():
    eqs = quadratic_drag().formulate()
    with pytest.raises(TransferFunctionError, match="linearise first") as exc:
        eqs.transfer_function("F_s", "v_M")
    assert isinstance(exc.value, FormulationError)
    assert "v_M" in str(exc.value)
    # the symbolic linearisation at v = v0 > 0: M dv' = -2 c v0 dv + dF
    from lgraph.numerics import linearize

    lin = linearize(eqs, {"v_M": 1.5}, {"F_s": 1.0}, parameters={"M": 2.0, "c": 0.5})
    tf = transfer_function(lin, "F_s", "v_M")
    s = tf.s
    assert tf.numeric
    assert sp.simplify(tf.expr - 1 / (2 * s + 1.5)) == 0 or np.isclose(
        complex(tf.expr.subs(s, 1 + 2j)), 1 / (2 * (1 + 2j) + 1.5), rtol=1e-12)
    assert np.isclose(complex(tf.poles()[0]), -0.75, rtol=1e-12)


def test_unsolvable_poles_fall_back_to_numbers():
    # companion form of s^5 - s + 1 (no roots in radicals)
    a = sp.Matrix([[0, 1, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1],
                   [-1, 1, 0, 0, 0]])
    model = SimpleNamespace(A=a, B=sp.Matrix([0, 0, 0, 0, 1]), C=sp.Matrix([[1, 0, 0, 0, 0]]),
                            D=sp.zeros(1, 1), states=tuple("abcde"), inputs=("u",),
                            outputs=("y",))
    tf = transfer_function(model, "u", "y")
    poles = np.array([complex(p) for p in tf.poles()])
    assert len(poles) == 5
    assert np.allclose(np.polyval([1, 0, 0, 0, -1, 1], poles), 0, atol=1e-12)
    # symbolic coefficients and no radicals: refused with the way out
    k = sp.Symbol("k")
    a_k = sp.Matrix(a)
    a_k[4, 0] = -k  # s^5 - s + k
    sym = SimpleNamespace(**{**vars(model), "A": a_k})
    with pytest.raises(TransferFunctionError, match="not solvable in radicals"):
        transfer_function(sym, "u", "y").poles()
    assert len(transfer_function(sym, "u", "y").subs({"k": 1}).poles()) == 5


# ---------------------------------------------------------------------------- command line
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml"


def _cli(capsys, *args):
    from lgraph.cli.main import main

    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_linearize_tf_json_is_the_linearisation_transfer_function(capsys):
    code, out, err = _cli(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--format",
                          "json", "--tf", "P_s:P_Ctank", "--tf", "P_s:Q_Iline")
    assert code == 0, err
    d = json.loads(out)
    a, b, c, dd = (np.array(d[k]) for k in "ABCD")
    assert [(t["input"], t["output"]) for t in d["transfer_functions"]] == [
        ("P_s", "P_Ctank"), ("P_s", "Q_Iline")]
    for t in d["transfer_functions"]:
        num, den = np.array(t["numerator"]), np.array(t["denominator"])
        assert den[0] == 1.0
        j = list(d["inputs"]).index(t["input"])  # one input: the only column of B
        row = d["outputs"].index(t["output"])
        for s in (0.3 + 40j, -2 + 100j, 5.0):
            want = (c[row] @ np.linalg.solve(s * np.eye(len(a)) - a, b[:, j]) + dd[row, j])
            assert np.isclose(np.polyval(num, s) / np.polyval(den, s), want, rtol=1e-9)
        poles = [complex(*p) for p in t["poles"]]
        assert np.allclose(sorted(poles, key=lambda z: z.imag),
                           sorted((complex(*e) for e in d["eigenvalues"]), key=lambda z: z.imag),
                           rtol=1e-9)
        assert np.allclose(np.polyval(num, [complex(*z) for z in t["zeros"]]), 0,
                           atol=1e-9 * np.abs(num).max())


def test_cli_linearize_tf_text_and_errors(capsys):
    code, out, err = _cli(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--tf",
                          "P_s:P_Ctank")
    assert code == 0, err
    assert "transfer function P_s -> P_Ctank" in out and "G(s) = (" in out
    assert "poles [1/s]: " in out and "zeros [1/s]: none" in out
    for spec, needle in (("P_s", "--tf expects IN:OUT"), ("P_s:nope", "unknown output 'nope'"),
                         ("Q:P_Ctank", "unknown input 'Q'")):
        code, out, err = _cli(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--tf", spec)
        assert code == 2 and needle in err and "Traceback" not in err, (spec, err)


def test_subs_reads_strings_with_the_safe_parser_and_refuses_code(tmp_path):
    R, L, C = sp.symbols("R L C")
    tf = series_rlc().formulate().transfer_function("V_s", "V_C")
    half = tf.subs({"R": "1/2", "L": 1, "C": "2*1"})
    assert sp.simplify(half.expr - tf.expr.subs({R: sp.Rational(1, 2), L: 1, C: 2})) == 0
    marker = tmp_path / "pwned"
    with pytest.raises(TransferFunctionError, match="parameter R"):
        tf.subs({"R": f"__import__('os').system('touch {marker}')"})
    assert not marker.exists()
