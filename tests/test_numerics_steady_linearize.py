"""Operating points and linearisation, numeric and symbolic (issue 3, item 4)."""

import math

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.numerics import (
    ConvergenceError,
    compile,
    linearize,
    simulate,
    steady_state,
)

DIV = {"P_s": 7e6, "G1": 2e-7, "G2": 1e-7, "C": 1e-12}


def divider():
    """Supply -> orifice G1 -> chamber C -> orifice G2 -> tank."""
    g = lgraph.LinearGraph("divider")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "a"), admittance="G1*sign(across)*sqrt(Abs(across))")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("O2", "hydraulic", ("a", "ground"), admittance="G2*sign(across)*sqrt(Abs(across))")
    return g


def test_steady_state_of_an_orifice_divider():
    m = compile(divider().formulate(parameters=DIV), DIV)
    op = steady_state(m)
    p = DIV["P_s"] * DIV["G1"] ** 2 / (DIV["G1"] ** 2 + DIV["G2"] ** 2)  # equal flows
    assert op.x["P_C"] == pytest.approx(p, rel=1e-10)
    assert op["Q_O1"] == pytest.approx(op["Q_O2"], rel=1e-10)
    assert op.undetermined == ()
    # simulate from the operating point: nothing moves
    res = simulate(m, 1e-3, x0="steady")
    assert np.allclose(res["P_C"], p, rtol=1e-9)


def test_linearize_divider_against_hand_derivative():
    m = compile(divider().formulate(parameters=DIV), DIV)
    op = steady_state(m)
    lin = linearize(m, op, outputs=["Q_O1", "P_C"])
    p = op.x["P_C"]
    dq1 = DIV["G1"] / (2 * math.sqrt(DIV["P_s"] - p))  # d Q_O1 / d(-P_C)
    dq2 = DIV["G2"] / (2 * math.sqrt(p))
    assert lin.A[0, 0] == pytest.approx(-(dq1 + dq2) / DIV["C"], rel=1e-9)
    assert lin.C[0, 0] == pytest.approx(-dq1, rel=1e-9)
    assert lin.C[1, 0] == 1.0
    assert lin.outputs == ("Q_O1", "P_C") and lin.states == ("P_C",)


def rlc_equations():
    g = lgraph.LinearGraph("RLC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_T("L", "electrical", ("b", "c"), "L")
    g.add_A("C", "electrical", ("c", "ground"), "C")
    return g.formulate()


def test_rlc_eigenvalues_symbolic_and_numeric_agree():
    R, L, C = 10.0, 1e-3, 1e-6
    eqs = rlc_equations()
    m = compile(eqs, {"R": R, "L": L, "C": C})
    lin = linearize(m, {"V_C": 0.0, "I_L": 0.0}, {"V_s": 0.0})
    a, w0 = R / (2 * L), 1 / math.sqrt(L * C)
    ev = lin.eigenvalues()
    assert np.allclose(sorted(ev.imag), [-math.sqrt(w0**2 - a**2), math.sqrt(w0**2 - a**2)])
    assert np.allclose(ev.real, -a)
    sym = linearize(eqs)
    assert sym.symbolic and sym.A.shape == (2, 2)
    num = np.array(sym.A.subs({"R": R, "L": L, "C": C}).tolist(), dtype=float)
    assert np.allclose(num, lin.A, rtol=1e-12)
    Bn = np.array(sym.B.subs({"R": R, "L": L, "C": C}).tolist(), dtype=float)
    assert np.allclose(Bn, lin.B)
    # the textbook matrices, through to_matrices of the core
    mats = eqs.to_matrices({"R": R, "L": L, "C": C})
    order = [mats.states.index(s) for s in lin.states]
    assert np.allclose(mats.A[np.ix_(order, order)], lin.A)


def test_symbolic_linearization_of_a_nonlinear_law_at_a_symbolic_point():
    eqs = divider().formulate()
    lin = linearize(eqs)
    P, Ps, G1, G2, C = sp.symbols("P_C P_s G1 G2 C")
    expected = -(G1 / (2 * sp.sqrt(Ps - P)) + G2 / (2 * sp.sqrt(P))) / C
    got = lin.A[0, 0]
    points = [{P: 2e6, Ps: 7e6, G1: 1.0, G2: 2.0, C: 3.0}, {P: 5.0, Ps: 9.0, G1: 2, G2: 1, C: 1}]
    for vals in points:
        assert float(got.subs(vals)) == pytest.approx(float(expected.subs(vals)), rel=1e-12)
    at = linearize(eqs, {"P_C": 2e6}, {"P_s": 7e6}, parameters={"G1": 1.0, "G2": 2.0, "C": 3.0})
    assert not at.A.free_symbols
    assert float(at.A[0, 0]) == pytest.approx(float(expected.subs(
        {P: 2e6, Ps: 7e6, G1: 1.0, G2: 2.0, C: 3.0})), rel=1e-12)


def test_to_control_keeps_names():
    control = pytest.importorskip("control")
    m = compile(rlc_equations(), {"R": 10.0, "L": 1e-3, "C": 1e-6})
    lin = linearize(m, [0.0, 0.0], {"V_s": 1.0}, outputs=["V_C", "I_L"])
    ss = lin.to_control()
    assert isinstance(ss, control.StateSpace)
    assert list(ss.state_labels) == list(lin.states)
    assert list(ss.input_labels) == ["V_s"]
    assert list(ss.output_labels) == ["V_C", "I_L"]
    assert control.dcgain(ss)[0] == pytest.approx(1.0)  # V_C follows V_s


def test_input_derivative_terms():
    g = lgraph.LinearGraph("dep")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_A("C1", "electrical", ("a", "ground"), "C1")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C2", "electrical", ("b", "ground"), "C2")
    m = compile(g.formulate(), {"C1": 1e-6, "R": 100.0, "C2": 1e-5})
    lin = linearize(m, [0.0], {"V_s": 0.0}, outputs=["I_C1", "V_C2"])
    assert lin.has_input_derivatives
    assert lin.F[0, 0] == pytest.approx(1e-6)  # I_C1 = C1 dV_s/dt
    pytest.importorskip("control")
    from lgraph.numerics import SimulationError

    with pytest.raises(SimulationError):
        lin.to_control()
    with pytest.raises(SimulationError):  # F != 0 cannot be absorbed
        lin.to_control(absorb_input_derivatives=True)
    ss = lin.select(["V_C2"]).to_control(absorb_input_derivatives=True)
    assert ss.nstates == 1


def test_free_position_is_held_and_reported():
    g = lgraph.LinearGraph("piston")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_D("B", "translational", ("v", "ground"), "1/B")
    g.add_displacement("x", "translational", ("v", "ground"))
    m = compile(g.formulate(), {"M": 1.0, "B": 3.0})
    op = steady_state(m, x_guess={"x": 0.25, "v_M": 1.0})
    assert op.x["x"] == 0.25 and abs(op.x["v_M"]) < 1e-12
    assert "x" in op.undetermined


def test_no_equilibrium_is_a_clear_error():
    g = lgraph.LinearGraph("push")
    g.add_through_source("F", "translational", ("ground", "v"), "F0")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_D("B", "translational", ("v", "ground"), "1/B")
    g.add_displacement("x", "translational", ("v", "ground"))
    m = compile(g.formulate(), {"M": 1.0, "B": 2.0})
    with pytest.raises(ConvergenceError) as err:
        steady_state(m, {"F0": 4.0})
    assert "dx/dt" in str(err.value) and "hold=()" in str(err.value)
