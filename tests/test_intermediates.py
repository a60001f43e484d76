"""Named intermediates: the expanded equations equal the inlined ones, compiled code computes
each once, Jacobians see through them, the servo bridge still solves, and every view of the
equations (subs, rename, LaTeX, JSON, report) carries them."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import sympy as sp
from paper_servo import LPM, PS, components_of

import lgraph
from lgraph.components.hydraulic import Servovalve
from lgraph.expressions.functions import signed_sqrt

S = sp.Symbol


def servo(intermediates: str, switching: str = "smooth") -> lgraph.LinearGraph:
    g = lgraph.LinearGraph("servo")
    for c in components_of(switching=switching):
        if c.name == "SV":
            c = Servovalve.from_datasheet("SV", {"P": "p", "T": "t", "A": "a", "B": "b"},
                                          Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=PS,
                                          i_N=0.04, switching=switching,
                                          intermediates=intermediates)
        c.add_to(g)
    return g


@pytest.fixture(scope="module")
def pair():
    return servo("named").formulate(), servo("inline").formulate()


def _num(e, pt):
    e = e.xreplace(pt).replace(signed_sqrt, lambda x: sp.sign(x) * sp.sqrt(abs(x)))
    return float(e)


def _points(eqs, n=4, seed=3):
    rnd = np.random.default_rng(seed)
    ranges = {"P_L1_C1": (6.5e6, 7e6), "Q_L1_I1": (0, 2e-4), "Q_L2_I1": (0, 2e-4),
              "P_L2_C1": (1e4, 3e5), "P_cyl_C1": (2e6, 5e6), "P_cyl_C2": (2e6, 5e6),
              "v_cyl_M": (-0.05, 0.05), "F_Ks": (0, 2e3), "v_ML": (-0.05, 0.05),
              "x_p": (0.05, 0.15), "P_s": (6.9e6, 7e6), "i_sv": (-0.03, 0.03),
              "P_SV_R1": (1e5, 3e6), "P_SV_R3": (1e5, 3e6)}
    for _ in range(n):
        yield {S(k): sp.Float(rnd.uniform(*v)) for k, v in ranges.items()}


def test_servo_valve_keeps_conductances_and_land_flows(pair):
    named, inline = pair
    assert [d.name for d in named.definitions] == [
        "SV_G_PA", "SV_G_PB", "Q_SV_R2", "Q_SV_R1", "Q_SV_R4", "Q_SV_R3"]
    assert not inline.definitions
    assert named.definition("Q_SV_R1").expr == S("Q_L1_I1") - S("Q_SV_R2")
    assert named.definition("SV_G_PA").unit == "m^3/(s Pa^0.5)"
    # the chamber equation reads like the paper's Eq. (8): the land flows by name
    f = named.derivative("P_cyl_C1")
    assert {S("Q_SV_R2"), S("Q_SV_R4"), S("Q_L1_I1")} <= f.free_symbols
    assert not f.has(sp.tanh)
    assert sp.count_ops(f) < sp.count_ops(inline.derivative("P_cyl_C1")) / 10


def test_expanded_equals_inline_at_random_points(pair):
    named, inline = pair
    full = named.expand()
    assert not full.definitions and full.algebraic_symbols == inline.algebraic_symbols
    for pt in _points(named):
        for a, b in zip(full.rhs, inline.rhs, strict=True):
            assert _num(a, pt) == pytest.approx(_num(b, pt), rel=1e-12, abs=1e-300)
        for ba, bb in zip(full.algebraic, inline.algebraic, strict=True):
            for a, b in zip(ba.residuals, bb.residuals, strict=True):
                assert _num(a, pt) == pytest.approx(_num(b, pt), rel=1e-12)
        for oa, ob in zip(full.outputs, inline.outputs, strict=True):
            assert oa.symbol == ob.symbol
            assert _num(oa.expr, pt) == pytest.approx(_num(ob.expr, pt), rel=1e-12, abs=1e-12)


def _function(source: str, name: str) -> str:
    m = re.search(rf"^def {name}\(.*?(?=^def |\Z)", source, flags=re.S | re.M)
    assert m, name
    return m.group(0)


def test_generated_code_computes_each_intermediate_once(pair):
    """Each distinct tanh of the conductance functions is evaluated once in the right-hand
    side, however many laws use the conductance (four lands, two residuals, two chambers)."""
    named, inline = pair
    m_named = lgraph.compile(named, backend="python")
    m_inline = lgraph.compile(inline, backend="python")
    uses = sum(str(e).count("tanh(") for e in inline.rhs)
    uses += sum(str(r).count("tanh(") for b in inline.algebraic for r in b.residuals)
    calls = []
    for m in (m_named, m_inline):
        compiled = m._spec.numeric  # the expanded, regularised equations that are compiled
        distinct = {a for e in compiled.rhs for a in e.atoms(sp.tanh)}
        distinct |= {a for b in compiled.algebraic for r in b.residuals
                     for a in r.atoms(sp.tanh)}
        assert len(distinct) == 3
        body = _function(m._spec.scalar_source, "rhs")
        calls.append(body.count("tanh("))
        # one call per distinct tanh, but for one that sympy's cse finds in two spellings
        # (2500*(a*b) built evaluated and unevaluated): never one per use
        assert len(distinct) <= calls[-1] <= len(distinct) + 1 < uses / 10, body
    assert calls[0] == calls[1]
    # and the two models agree (value and Jacobian) at random states
    names = m_named.states
    for pt in _points(named, n=3, seed=9):
        x = [float(pt[S(n)]) for n in names]
        u = {"P_s": float(pt[S("P_s")]), "i_sv": float(pt[S("i_sv")])}
        np.testing.assert_allclose(m_named.rhs(0.0, x, u), m_inline.rhs(0.0, x, u),
                                   rtol=1e-10, atol=1e-9)
        ja, jb = np.asarray(m_named.jacobian(0.0, x, u)), np.asarray(m_inline.jacobian(0.0, x, u))
        np.testing.assert_allclose(ja, jb, rtol=1e-8, atol=1e-9 * np.abs(jb).max())


def test_jacobian_through_intermediates_matches_finite_differences(pair):
    named, _ = pair
    m = lgraph.compile(named, backend="python")
    pt = next(_points(named, n=1, seed=11))
    x = np.array([float(pt[S(n)]) for n in m.states])
    u = {"P_s": 7e6, "i_sv": 0.004}
    jac = np.asarray(m.jacobian(0.0, x, u))
    for j in range(len(x)):
        h = 1e-6 * max(abs(x[j]), 1e-6)
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        col = (np.asarray(m.rhs(0.0, up, u)) - np.asarray(m.rhs(0.0, dn, u))) / (2 * h)
        np.testing.assert_allclose(jac[:, j], col, rtol=1e-4, atol=1e-6 * np.abs(jac).max())


def test_servo_with_intermediates_simulates_like_inline(pair):
    named, inline = pair
    x0 = {"P_L1_C1": 7e6, "P_cyl_C1": 2.5e6, "P_cyl_C2": 4.5e6, "x_p": 0.1, "F_Ks": 490.5,
          "P_L2_C1": 1e4}
    runs = []
    for eqs in (named, inline):
        m = lgraph.compile(eqs, backend="python")
        runs.append(lgraph.simulate(m, (0.0, 0.02), x0=x0, inputs={"P_s": 7e6, "i_sv": 0.002},
                                    t_eval=11, rtol=1e-8, atol=1e-10))
    a, b = runs
    for name in ("P_cyl_C1", "v_cyl_M", "x_p", "Q_SV_R2", "Q_SV_R1", "P_SV_R1"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-5, atol=1e-9 * np.abs(b[name]).max()
                                   + 1e-12)
    # the bridge balances: inlet flow = R1 + R2 flows
    np.testing.assert_allclose(a["Q_L1_I1"], a["Q_SV_R1"] + a["Q_SV_R2"], rtol=1e-9, atol=1e-12)


def test_views_carry_the_intermediates(pair):
    named, _ = pair
    d = named.to_dict()
    assert [x["symbol"] for x in d["definitions"]][:2] == ["SV_G_PA", "SV_G_PB"]
    json.dumps(d)
    tex = named.latex()
    assert r"Q_{SV R2} &=" in tex and tex.index(r"Q_{SV R2} &=") < tex.index(r"\dot{")
    assert "Q_SV_R1 = Q_L1_I1 - Q_SV_R2" in str(named)
    assert r"Q_{SV R1} &= Q_{L1 I1} - Q_{SV R2}" in named.report()
    ren = named.rename({"SV_G_PA": "G_PA", "SV_G_PB": "G_PB", "Q_SV_R2": "Q_R2",
                        "Q_SV_R1": "Q_R1"})
    assert ren.definition("Q_R1").expr == S("Q_L1_I1") - S("Q_R2")
    assert ren.definition("Q_R2").expr.has(S("G_PB"))
    with pytest.raises(lgraph.NamingError, match="already a named intermediate"):
        named.rename({"P_cyl_C1": "Q_SV_R3"})
    # linear algebra sees through intermediates
    g = lgraph.LinearGraph("rc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    g.keep("I_R")
    eqs = g.formulate()
    assert eqs.rhs == (S("I_R") / S("C"),) and eqs.linear
    m = eqs.to_matrices({"R": 2.0, "C": 0.5})
    assert m.A[0, 0] == pytest.approx(-1.0) and m.B[0, 0] == pytest.approx(1.0)
    sub = eqs.subs({"R": 2.0})
    assert sub.definition("I_R").expr == (S("V_s") - S("V_C")) / 2.0


def test_symbolic_servo_subs_reaches_definitions():
    g = lgraph.LinearGraph("v")
    sv = Servovalve("SV", {"P": "p", "T": "ground", "A": "a", "B": "b"}, i_N="i_N",
                    G_0="G_0", K_m="K_m", K_l="K_l", switching="piecewise",
                    intermediates="named")
    sv.add_to(g)
    g.add_across_source("Ps", "hydraulic", ("p", "ground"), "P_s")
    g.add_A("CA", "hydraulic", ("a", "ground"), "C_A")
    g.add_A("CB", "hydraulic", ("b", "ground"), "C_B")
    eqs = g.formulate()
    assert S("K_m") in eqs.parameters and S("G_0") in eqs.parameters
    assert eqs.definition("SV_G_PA").expr == (
        S("G_0") + S("K_m") * sp.Max(0, sp.Min(S("i_N"), sp.Max(-S("i_N"), S("i_sv"))))
        - S("K_l") * sp.Max(0, -sp.Min(S("i_N"), sp.Max(-S("i_N"), S("i_sv")))))
    num = eqs.subs({"G_0": 2e-9, "K_m": 4e-6, "K_l": 3e-8, "i_N": 0.04})
    assert not num.definition("SV_G_PA").expr.free_symbols - {S("i_sv")}
    assert {p.name for p in num.parameters} == {"C_A", "C_B"}


def test_define_and_keep_in_a_graph():
    """A source value given through a definition: dependent storage differentiates it."""
    g = lgraph.LinearGraph("src")
    w = g.define("P_src", "P_0*sin(w*t)", unit="Pa", description="supply pressure")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), w)
    g.add_A("C1", "hydraulic", ("s", "ground"), "C")  # across the source: dependent
    g.add_D("R1", "hydraulic", ("s", "n"), "R")
    g.add_A("C2", "hydraulic", ("n", "ground"), "C_2")
    eqs = g.formulate()
    h = lgraph.LinearGraph("src")
    h.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_0*sin(w*t)")
    h.add_A("C1", "hydraulic", ("s", "ground"), "C")
    h.add_D("R1", "hydraulic", ("s", "n"), "R")
    h.add_A("C2", "hydraulic", ("n", "ground"), "C_2")
    ref = h.formulate()
    full = eqs.expand()
    assert sp.simplify(full.rhs[0] - ref.rhs[0]) == 0
    q_c1 = full.output("Q_C1")
    assert sp.simplify(q_c1 - ref.output("Q_C1")) == 0
    assert sp.simplify(q_c1 - S("C") * S("P_0") * S("w") * sp.cos(S("w") * S("t"))) == 0
    assert S("P_src") not in {p for p in eqs.parameters}


def test_bad_definitions_are_named():
    g = lgraph.LinearGraph("g")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "ground"), "R")
    with pytest.raises(lgraph.ElementError, match="already used"):
        g.define("R", "1")
    with pytest.raises(lgraph.ElementError, match="cannot read"):
        g.define("G", "1/(")
    g.define("G1", "2*G2")
    g.define("G2", "3")
    g.define("Pbad", "I_R*R")
    g.keep("I_nothing")
    with pytest.raises(lgraph.ValidationError) as exc:
        g.formulate()
    text = str(exc.value)
    assert "definition 'G1' uses G2 defined after it" in text
    assert "definition 'Pbad' uses element variables I_R" in text
    assert "keep('I_nothing'): no element variable" in text


def test_symbolic_linearization_sees_through_intermediates():
    """A tank drained by an orifice, its flow kept by name: the symbolic linearisation equals
    the one of the inlined equations, and the analytic slope -G/(2 C sqrt(P))."""
    def tank(keep):
        g = lgraph.LinearGraph("tank")
        g.add_through_source("Qin", "hydraulic", ("ground", "n"), "Q_in")
        g.add_A("C1", "hydraulic", ("n", "ground"), "C")
        g.add_D("O1", "hydraulic", ("n", "ground"), admittance="G*sqrt(across)")
        if keep:
            g.keep("Q_O1")
        return g.formulate()

    kept, plain = tank(True), tank(False)
    assert kept.rhs == ((S("Q_in") - S("Q_O1")) / S("C"),)
    a = lgraph.linearize(kept, {"P_C1": 4.0}, {"Q_in": 1.0}, parameters={"G": 0.5, "C": 2.0})
    b = lgraph.linearize(plain, {"P_C1": 4.0}, {"Q_in": 1.0}, parameters={"G": 0.5, "C": 2.0})
    assert float(a.A[0, 0]) == pytest.approx(float(b.A[0, 0]))
    assert float(a.A[0, 0]) == pytest.approx(-0.5 / (2 * 2.0 * 2.0))


def test_netlist_round_trip_keeps_definitions_kept_variables_preferences_and_names():
    from lgraph.io import netlist

    g = servo("named")
    g.prefer_in_tree("SV_R2", "SV_R4")
    g.name_variables({"SV_G_PA": "G_PA", "P_cyl_C1": "P_1"})
    text = g.to_netlist()
    assert 'prefer_tree = ["SV_R2", "SV_R4"]' in text and "[[definition]]" in text
    again = netlist.loads(text)
    a, b = again.formulate(), g.formulate()
    assert (a.states, a.rhs, a.algebraic, a.outputs) == (b.states, b.rhs, b.algebraic, b.outputs)
    assert [(d.name, d.unit, d.description) for d in a.definitions] == \
        [(d.name, d.unit, d.description) for d in b.definitions]
    for pt in _points(b.expand(), n=2):
        pt = {S("P_1") if k == S("P_cyl_C1") else k: v for k, v in pt.items()}
        pt.update({S("P_SV_R2"): sp.Float(2e6), S("P_SV_R4"): sp.Float(1e6)})
        for x, y in zip(a.expand().rhs, b.expand().rhs, strict=True):
            assert _num(x, pt) == pytest.approx(_num(y, pt), rel=1e-12, abs=1e-300)
    assert again.graph.tree_preferences == {"SV_R2": True, "SV_R4": True}
    assert again.graph.kept == g.kept
    bad = text.replace('prefer_tree = ["SV_R2", "SV_R4"]', 'prefer_tree = ["nope"]')
    with pytest.raises(lgraph.ValidationError, match="cannot prefer 'nope'"):
        netlist.loads(bad)
