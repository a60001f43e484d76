"""Unit tests of the core: parser, normal tree rules, formulation details, report, JSON."""

import json

import pytest
import sympy as sp

import lgraph
from lgraph import ElementError, parse_value

H, TR, ROT, EL = "hydraulic", "translational", "rotational", "electrical"


def S(names):
    return sp.symbols(names)


# ------------------------------------------------------------------ parser
def test_parser_names_are_plain_symbols():
    e = parse_value("I*E + N*S + beta + gamma")
    i, e_, n, s, beta, gamma = sp.symbols("I E N S beta gamma")
    assert e == i * e_ + n * s + beta + gamma
    assert all(isinstance(s, sp.Symbol) for s in e.free_symbols)


def test_parser_functions_and_power():
    x = sp.Symbol("x")
    assert parse_value("x^2") == x**2
    assert parse_value("sign(x)*sqrt(Abs(x))") == sp.sign(x) * sp.sqrt(sp.Abs(x))
    assert parse_value("pi") == sp.pi
    assert parse_value(3) == 3 and parse_value(2.5) == sp.Float(2.5)


@pytest.mark.parametrize("bad", ["__import__('os')", "x +", "", "lambda: 1", "1/0", "3*I*j=2",
                                 True, None, float("nan"), 1j])
def test_parser_rejects(bad):
    with pytest.raises(ValueError):
        parse_value(bad)


# ------------------------------------------------------------ normal tree
def test_tree_priorities_across_A_D_T_and_through_sources_links():
    g = lgraph.LinearGraph()
    g.add_through_source("Is", EL, ("ground", "a"), "I_s")
    g.add_T("L", EL, ("a", "ground"), 1.0)
    g.add_D("R", EL, ("a", "ground"), 2.0)
    g.add_A("C", EL, ("a", "ground"), 3.0)
    tree = g.normal_tree()
    assert tree.branches == ("C",)
    assert set(tree.links) == {"Is", "L", "R"}
    g.add_across_source("Vs", EL, ("b", "ground"), "V_s")
    g.add_A("C2", EL, ("b", "ground"), 1.0)
    g.add_D("Rab", EL, ("a", "b"), 1.0)
    assert "Vs" in g.normal_tree().branches and "C2" in g.normal_tree().links


def test_tree_places_explicit_nonlinear_laws():
    # two D-types in series between a source and a capacitor: only one can be a branch; the
    # one known only as an impedance must be it (laws that lgraph cannot invert).
    g = lgraph.LinearGraph()
    g.add_across_source("Ps", H, ("s", "ground"), "P_s")
    g.add_D("Radm", H, ("s", "m"), admittance="k*tanh(across/p0)")
    g.add_D("Rimp", H, ("m", "n"), law="c*through**3 + d*through")
    g.add_A("C", H, ("n", "ground"), 1.0)
    tree = g.normal_tree()
    assert "Rimp" in tree.branches and "Radm" in tree.links
    eqs = g.formulate()
    assert [b.size for b in eqs.algebraic] == [1], "no node capacity: one implicit unknown"


def test_orifice_laws_are_inverted_exactly():
    # the same series pair with orifice laws: both forms are known (one given, one inverted);
    # the pair is still one scalar implicit block, whose root gives the hand-computed flow
    g = lgraph.LinearGraph()
    g.add_across_source("Ps", H, ("s", "ground"), "P_s")
    g.add_D("R1", H, ("s", "m"), law="c1*through*Abs(through)")
    g.add_D("R2", H, ("m", "n"), admittance="k2*sign(across)*sqrt(Abs(across))")
    g.add_A("C", H, ("n", "ground"), "C")
    eqs = g.formulate()
    assert [b.size for b in eqs.algebraic] == [1]
    assert g.element("R1").admittance is not None and g.element("R2").law is not None
    import numpy as np
    from scipy.optimize import brentq

    c1, k2, C, P_s, P = 2.0, 0.7, 3.0, 10.0, 4.0

    def pair(q):  # drop over R1 plus drop over R2 equals P_s - P
        return c1 * q * abs(q) + (q / k2) ** 2 * np.sign(q) - (P_s - P)

    q = brentq(pair, -10, 10, xtol=1e-14)
    (z,), (res,) = eqs.algebraic[0].unknowns, eqs.algebraic[0].residuals
    vals = dict(zip(sp.symbols("c1 k2 C P_s P_C"), (c1, k2, C, P_s, P), strict=True))
    g_res = sp.lambdify(z, res.xreplace(vals).rewrite(sp.Abs))
    zs = brentq(g_res, -(P_s - P) - 1, P_s - P + 1, xtol=1e-14)
    rhs = float(eqs.derivative("P_C").xreplace({**vals, z: zs}).rewrite(sp.Abs))
    assert abs(rhs - q / C) < 1e-9


def test_transformer_has_one_edge_in_tree_and_gyrator_zero_or_two():
    g = lgraph.LinearGraph()
    g.add_through_source("Tm", ROT, ("ground", "n1"), "T_m")
    g.add_A("J1", ROT, ("n1", "ground"), "J1")
    g.add_A("J2", ROT, ("n2", "ground"), "J2")
    g.add_transformer("G", ROT, (("n1", "ground"), ("n2", "ground")), "N")
    tree = g.normal_tree()
    assert sum(e in tree.branches for e in ("G.1", "G.2")) == 1
    h = lgraph.LinearGraph()
    h.add_across_source("Ps", H, ("s", "ground"), "P_s")
    h.add_D("R", H, ("s", "a"), "R")
    h.add_gyrator("pist", (H, TR), (("a", "ground"), ("x", "ground")), "A")
    h.add_A("M", TR, ("x", "ground"), "M")
    tree = h.normal_tree()
    assert sum(e in tree.branches for e in ("pist.1", "pist.2")) in (0, 2)
    eqs = h.formulate()
    # piston pushing a mass through an orifice-free line: M v' = A P, P = P_s - R Q, Q = A v
    P_s, R, A, M, v = S("P_s R A M v_M")
    assert sp.simplify(eqs.derivative("v_M") - A * (P_s - R * A * v) / M) == 0


def test_gyrator_both_in_tree_when_both_fit():
    # a DC-motor-like gyrator: each port is the only path of its node: both must be branches
    g = lgraph.LinearGraph()
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_T("L", EL, ("a", "b"), "L")
    g.add_gyrator("Gy", (EL, ROT), (("b", "ground"), ("w", "ground")), "k")
    g.add_T("K", ROT, ("w", "ground"), "c")
    tree = g.normal_tree()
    assert {"Gy.1", "Gy.2"} <= set(tree.branches)
    eqs = g.formulate()
    # V_b = I_Gy2... gyrator: T_2 = -k V_1, Omega_2 = I_1/k; the spring carries T_K = -T_2
    # L I' = V_s - V_b, with V_b = -T_2/k = T_K/k;   c T_K' = Omega_w = I_L / k
    I_L, T_K, V_s, L, c, k = S("I_L T_K V_s L c k")
    assert sp.simplify(eqs.derivative("I_L") - (V_s - T_K / k) / L) == 0
    assert sp.simplify(eqs.derivative("T_K") - I_L / (k * c)) == 0


# ------------------------------------------------------------ formulation
def test_displacement_state_and_position_dependent_capacitance():
    # a chamber whose capacitance grows with the piston position x (C = (V0 + A x)/beta)
    g = lgraph.LinearGraph()
    g.add_through_source("Qs", H, ("ground", "a"), "Q_s")
    g.add_A("Ch", H, ("a", "ground"), "(V0 + Ap*x)/beta")
    g.add_gyrator("pist", (H, TR), (("a", "ground"), ("v", "ground")), "Ap")
    g.add_A("M", TR, ("v", "ground"), "M")
    g.add_displacement("x", TR, ("v", "ground"))
    eqs = g.formulate()
    Q_s, V0, Ap, x, beta, M, P, v = S("Q_s V0 Ap x beta M P_Ch v_M")
    assert [s.variable for s in eqs.states] == ["across", "across", "displacement"]
    assert sp.simplify(eqs.derivative("P_Ch") - (Q_s - Ap * v) * beta / (V0 + Ap * x)) == 0
    assert sp.simplify(eqs.derivative("v_M") - Ap * P / M) == 0
    assert eqs.derivative("x") == v


def test_capacitance_of_own_across():
    g = lgraph.LinearGraph()
    g.add_through_source("Qs", H, ("ground", "a"), "Q_s")
    g.add_A("T", H, ("a", "ground"), "c0*(1 + across/p0)")
    g.add_D("R", H, ("a", "ground"), "R")
    P, Q_s, c0, p0, R = S("P_T Q_s c0 p0 R")
    eqs = g.formulate()
    assert sp.simplify(eqs.derivative("P_T") - (Q_s - P / R) / (c0 * (1 + P / p0))) == 0


def test_numbers_stay_exact_and_readable():
    g = lgraph.LinearGraph()
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), 4)
    g.add_A("C", EL, ("b", "ground"), 0.5)
    eqs = g.formulate()
    V, Vs = S("V_C V_s")
    assert sp.simplify(eqs.derivative("V_C") - (Vs - V) / 2) == 0
    assert eqs.parameters == ()
    m = eqs.to_matrices()
    assert m.A.tolist() == [[-0.5]] and m.B.tolist() == [[0.5]]


def test_outputs_cover_every_element_variable():
    g = lgraph.LinearGraph()
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), "R")
    g.add_A("C", EL, ("b", "ground"), "C")
    eqs = g.formulate()
    names = {o.symbol.name for o in eqs.outputs}
    assert names == {"V_Vs", "I_Vs", "V_R", "I_R", "V_C", "I_C"}
    V, Vs, R = S("V_C V_s R")
    assert sp.simplify(eqs.output("I_R") - (Vs - V) / R) == 0
    assert sp.simplify(eqs.output("I_Vs") + (Vs - V) / R) == 0  # the source delivers power
    assert eqs.element_variable("C", "across") == V


def test_to_matrices_refuses_nonlinear_with_names():
    g = lgraph.LinearGraph()
    g.add_through_source("Fs", TR, ("ground", "v"), "F")
    g.add_A("M", TR, ("v", "ground"), "M")
    g.add_D("drag", TR, ("v", "ground"), admittance="c*across*Abs(across)")
    eqs = g.formulate()
    assert not eqs.linear
    with pytest.raises(lgraph.FormulationError, match="v_M"):
        eqs.to_matrices()


def test_subs_and_unknown_parameter():
    g = lgraph.LinearGraph()
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), "R")
    g.add_A("C", EL, ("b", "ground"), "C")
    eqs = g.formulate().subs({"R": 2, "C": 0.25})
    assert eqs.parameters == ()
    assert sp.simplify(eqs.rhs[0] - 2 * (sp.Symbol("V_s") - sp.Symbol("V_C"))) == 0
    with pytest.raises(KeyError, match="Rx"):
        eqs.subs({"Rx": 1})


# ------------------------------------------------------------------ report
def test_report_shows_every_step():
    g = lgraph.LinearGraph("rlc")
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), "R")
    g.add_T("L", EL, ("b", "c"), "L")
    g.add_A("C", EL, ("c", "ground"), "C")
    g.add_A("C2", EL, ("c", "ground"), "C2")
    eqs = g.formulate()
    md = eqs.report()
    for section in ("Normal tree", "Primary and secondary", "Elemental equations",
                    "Compatibility", "Continuity", "States", "Elimination", "State equations"):
        assert section in md
    assert "dependent storage: C2" in md
    tex = eqs.report(fmt="latex")
    assert r"\begin{itemize}" in tex and r"\section*" in tex
    assert eqs._repr_latex_().startswith("$$")
    assert "dV_C/dt" in str(eqs)


def test_to_dict_is_json_and_parsable():
    g = lgraph.LinearGraph("rc")
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), "R")
    g.add_A("C", EL, ("b", "ground"), "C")
    d = json.loads(json.dumps(g.formulate().to_dict()))
    assert {"order", "states", "inputs", "parameters", "rhs", "algebraic", "linear",
            "matrices"} <= set(d)
    assert d["states"] == [{"symbol": "V_C", "element": "C", "variable": "across"}]
    assert set(d["matrices"]) == {"A", "B", "C", "D", "E"}
    rhs = sp.sympify(d["rhs"][0])
    V, Vs, R, C = S("V_C V_s R C")
    assert sp.simplify(rhs - (Vs - V) / (R * C)) == 0


def test_element_errors_list_every_problem_of_an_element():
    g = lgraph.LinearGraph()
    with pytest.raises(ElementError) as exc:
        g.add_element("9bad", "A", "plasma", ("a", "a"), -1)
    text = str(exc.value)
    assert "9bad" in text and "plasma" in text
    with pytest.raises(ElementError, match="positive"):
        g.add_A("C", H, ("a", "ground"), -1e-12)
    g.add_A("C", H, ("a", "ground"), 1e-12)
    with pytest.raises(ElementError, match="already used"):
        g.add_D("C", H, ("a", "ground"), 1.0)


def test_degenerate_values_give_a_named_error():
    # with N = 1 the transformer shorts C1 (the structure is regular for N != 1)
    g = lgraph.LinearGraph()
    g.add_A("C1", EL, ("e1", "ground"), 1.0)
    g.add_D("R1", EL, ("e3", "ground"), 1.0)
    g.add_transformer("TF1", EL, (("e3", "ground"), ("e3", "e1")), 1.0)
    with pytest.raises(lgraph.FormulationError, match="TF1"):
        g.formulate()
    h = lgraph.LinearGraph()
    h.add_A("C1", EL, ("e1", "ground"), 1.0)
    h.add_D("R1", EL, ("e3", "ground"), 1.0)
    h.add_transformer("TF1", EL, (("e3", "ground"), ("e3", "e1")), "N")
    N, V = sp.symbols("N V_C1")
    assert sp.simplify(h.formulate().rhs[0] + V / (N - 1) ** 2) == 0
