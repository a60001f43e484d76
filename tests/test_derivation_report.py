"""The derivation report shows the equations the formulation solved, and they are right.

The record (``eqs.derivation.equations``) is checked against the state equations by sympy: every
recorded law ``lhs = rhs`` must hold when the formulation's own solution is put in (state
derivatives from the right-hand sides, element variables from the outputs, derivatives of
algebraic variables as total time derivatives of their outputs, algebraic unknowns solved from
their residuals), at random points. The report must render exactly those laws, name the
component each element came from, and write displacement states in the model's variables.
"""

from __future__ import annotations

import random

import pytest
import strategies
import sympy as sp
from hypothesis import HealthCheck, given, settings
from scipy.optimize import brentq

import lgraph
from lgraph.components.hydraulic import Cylinder, PressureSource
from lgraph.components.mechanical import ForceSource, Spring
from lgraph.equations.derivation import latex
from lgraph.equations.state_equations import t
from lgraph.io import netlist

EL = "electrical"


def _expand(expr, defs):
    for _ in range(len(defs) + 1):
        new = expr.xreplace(defs)
        if new == expr:
            return expr
        expr = new
    return expr


def _solution(eqs):
    """Element variable -> expression in states, inputs and algebraic unknowns; and the
    derivative substitution for every recorded ``Derivative(s, t)``."""
    defs = {d.symbol: d.expr for d in eqs.definitions}
    sub = {o.symbol: _expand(o.expr, defs) for o in eqs.outputs}
    sub.update({k: _expand(v, defs) for k, v in defs.items()})
    xdot = {s.symbol: _expand(f, defs) for s, f in zip(eqs.states, eqs.rhs, strict=True)}
    udot = dict(eqs.input_derivatives)

    def total_derivative(expr):
        out = sp.diff(expr, t)
        for s in expr.free_symbols:
            if s in xdot:
                out += sp.diff(expr, s) * xdot[s]
            elif s in udot:
                out += sp.diff(expr, s) * udot[s]
        return out

    derivs = {}
    for q in eqs.derivation.equations:
        for d in (q.lhs.atoms(sp.Derivative) | q.rhs.atoms(sp.Derivative)):
            s = d.expr
            derivs[d] = xdot[s] if s in xdot else total_derivative(sub[s])
    return sub, derivs


def _point(eqs, seed):
    rnd = random.Random(seed)
    syms = {*eqs.state_symbols, *eqs.inputs, *eqs.parameters, *eqs.input_derivatives.values(),
            t}
    env = {s: sp.Float(rnd.uniform(0.2, 1.0)) for s in syms}
    defs = {d.symbol: d.expr for d in eqs.definitions}
    for block in eqs.algebraic:  # the servo's bridge: one monotone unknown per block
        (z,), (res,) = block.unknowns, block.residuals
        f = _expand(res, defs).xreplace(env)

        def g(v, f=f, z=z):
            return float(f.xreplace({z: sp.Float(v)}).evalf())

        env[z] = sp.Float(brentq(g, -1e3, 1e3, xtol=1e-14, rtol=1e-13))
    return env


def assert_laws_hold(eqs, seeds=(1, 2)):
    """Every recorded law holds at the formulation's solution (random points)."""
    sub, derivs = _solution(eqs)
    laws = eqs.derivation.equations
    assert laws, "the derivation records no equation"
    for seed in seeds:
        env = _point(eqs, seed)
        for q in laws:
            residual = (q.lhs - q.rhs).xreplace(derivs).xreplace(sub).xreplace(env)
            value = complex(residual.evalf())
            scale = 1.0 + abs(complex(q.rhs.xreplace(derivs).xreplace(sub).xreplace(env)
                                      .evalf()))
            assert abs(value) <= 1e-9 * scale, (q, value)


def assert_report_renders_the_record(eqs):
    report = eqs.report()
    for q in eqs.derivation.equations:
        assert f"${latex(q.lhs)} = {latex(q.rhs)}$" in report, q
    assert "ground@" not in report and "ground@" not in eqs.report(fmt="latex")


def rlc_with_dependent_capacitor():
    g = lgraph.LinearGraph("rlc")
    g.add_across_source("Vs", EL, ("a", "ground"), "V_s")
    g.add_D("R", EL, ("a", "b"), "R")
    g.add_T("L", EL, ("b", "c"), "L")
    g.add_A("C", EL, ("c", "ground"), "C")
    g.add_A("C2", EL, ("c", "ground"), "C2")
    g.add_A("Cs", EL, ("a", "ground"), "C_s")  # across the source: d/dt of its input
    return g.formulate()


def cylinder_on_a_mass():
    g = lgraph.LinearGraph("cyl")
    PressureSource("P1", ("a", "ground"), p="p_1").add_to(g)
    PressureSource("P2", ("b", "ground"), p=0.0).add_to(g)
    Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, A_1="A_1", A_2="A_2", L="L_s",
             V_01="V_01", V_02="V_02", beta="beta", M_p="M_p", B_p="B_p", x="x_p").add_to(g)
    Spring("K", ("r", "ground"), K="K_L").add_to(g)
    ForceSource("F", ("ground", "r"), F="F_L").add_to(g)
    return g.formulate()


def servo():
    from lgraph.systems.servo.plant import symbolic_equations

    return symbolic_equations("servo")


def test_dependent_storage_laws_hold_and_render():
    eqs = rlc_with_dependent_capacitor()
    roles = {q.role for q in eqs.derivation.equations}
    assert {"dependent A-type", "across source", "A-type branch", "T-type link"} <= roles
    assert_laws_hold(eqs)
    assert_report_renders_the_record(eqs)


def test_displacement_reads_in_model_variables():
    eqs = cylinder_on_a_mass()
    law = next(q for q in eqs.derivation.equations if q.role == "displacement")
    assert law.lhs == sp.Derivative(sp.Symbol("x_p"), t)
    # the rod's velocity is the mass branch's across variable; the frame's zero velocity is gone
    assert law.rhs == sp.Symbol("v_cyl_M")
    assert sp.simplify(law.rhs - eqs.derivative("x_p")) == 0
    assert r"$\dot{x}_{p} = v_{cyl M}$" in eqs.report()
    assert_laws_hold(eqs)
    assert_report_renders_the_record(eqs)


def test_report_names_the_component_of_each_element():
    eqs = cylinder_on_a_mass()
    d, report = eqs.derivation, eqs.report()
    assert d.source("cyl_C1") == "hydraulic.Chamber in hydraulic.Cylinder 'cyl'"
    assert d.source("cyl_Bp") == "translational.Damper in hydraulic.Cylinder 'cyl'"
    assert d.source("K") == "translational.Spring 'K'"
    for q in d.equations:
        if d.source(q.element):
            line = next(x for x in report.splitlines() if x.startswith(f"- {q.element} ("))
            assert f"from {d.source(q.element)}" in line


def test_servo_record_holds_and_renders_renamed():
    eqs = servo()  # renamed to the paper's names, with kept intermediates and torn blocks
    names = {s.name for q in eqs.derivation.equations for s in q.rhs.free_symbols}
    assert {"P_1", "v_p", "Q_R1"} <= names and not names & {"P_cyl_C1", "v_cyl_M"}
    xp = next(q for q in eqs.derivation.equations if q.element == "x_p")
    assert xp.rhs == sp.Symbol("v_p")
    assert_laws_hold(eqs, seeds=(3,))
    assert_report_renders_the_record(eqs)
    # a kept secondary variable shows its cutset, not "Q_R1 = Q_R1"
    assert r"$Q_{R1} = Q_{R1}$" not in eqs.report()


def test_laws_are_the_formulation_equations_not_the_element_statements():
    """An orifice given in both forms contributes only the form its placement asks for."""
    g = lgraph.LinearGraph("two forms")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("R", "hydraulic", ("s", "p"), law="k*through*Abs(through)")
    g.add_A("C", "hydraulic", ("p", "ground"), "C")
    eqs = g.formulate()
    laws = [q for q in eqs.derivation.equations if q.element == "R"]
    assert len(laws) == 1 and laws[0].role == "D-type link"
    assert laws[0].lhs == sp.Symbol("Q_R")  # the admittance (exact inverse) as a link
    assert_laws_hold(eqs)


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck),
          derandomize=True)  # the same 25 networks on every run
@given(strategies.networks(max_domains=2, max_edges=9))
def test_random_networks_record_laws_that_hold(mapping):
    eqs = netlist.parse(mapping).graph.formulate()
    assert_laws_hold(eqs, seeds=(5,))
    assert_report_renders_the_record(eqs)


def test_a_unity_gain_loop_of_transformers_is_refused():
    # found by the random-network test above with a random seed
    g = lgraph.LinearGraph("transformer loop")
    g.add_T("L1", "hydraulic", ("ground", "h1"), 0.2)
    g.add_A("C1", "translational", ("m2", "m1"), 0.2)
    g.add_A("C2", "translational", ("m1", "m2"), 0.2)
    for name in ("TF1", "TF2"):
        g.add_transformer(name, ("hydraulic", "translational"),
                          (("ground", "h1"), ("ground", "m1")), 0.2)
    with pytest.raises(lgraph.FormulationError, match="TF1"):
        g.formulate()


def gyrators_around_a_dependent_inertance():
    """Found by the random-network test: L1 is forced into the tree, and both ports of GY2 are
    in its cutset, so its law needs d/dt of GY2's flows, and those need dP_L1/dt."""
    el = [("C1", "A", "hydraulic", ["ground", "h1"]),
          ("C2", "A", "translational", ["m1", "ground"]),
          ("C3", "A", "translational", ["ground", "m1"]),
          ("C4", "A", "translational", ["m1", "ground"]),
          ("C5", "A", "translational", ["m2", "ground"]),
          ("L1", "T", "hydraulic", ["h2", "ground"]),
          ("C6", "A", "hydraulic", ["h3", "h2"]),
          ("GY1", "gyrator", ["hydraulic", "translational"], [["h1", "ground"], ["ground", "m2"]]),
          ("GY2", "gyrator", ["hydraulic", "hydraulic"], [["ground", "h2"], ["h1", "h3"]])]
    return {"name": "random network", "parameters": {f"k_{n}": 0.2 for n, *_ in el},
            "element": [{"name": n, "kind": k, "domain": d, "nodes": nodes, "value": f"k_{n}"}
                        for n, k, d, nodes in el]}


def test_a_derivative_of_dependent_storage_is_recorded_where_it_cancels():
    """d/dt of GY2's laws hold only with dP_L1/dt in them (it cancels in L1's cutset, so the
    state equations never need it): the record keeps it, and the spectrum is the oracle's."""
    import numpy as np
    import oracle_tableau as oracle

    mapping = gyrators_around_a_dependent_inertance()
    nl = netlist.parse(mapping)
    eqs = nl.graph.formulate()
    laws = {q.role: q for q in eqs.derivation.equations if q.element == "GY2"}
    dpl = sp.Derivative(sp.Symbol("P_L1"), t)
    assert laws["d/dt of gyrator law 1"].rhs.has(dpl)
    assert laws["d/dt of gyrator law 2"].rhs.has(dpl)
    assert not any(f.has(sp.Symbol("P_L1")) for f in eqs.rhs)
    assert_laws_hold(eqs, seeds=(5, 6))
    assert_report_renders_the_record(eqs)
    n = len(eqs.states)
    a = np.asarray(eqs.to_matrices(nl.parameters).A, dtype=float).reshape(n, n)
    assert not oracle.match_spectra(np.linalg.eigvals(a), oracle.finite_eigenvalues(mapping))


def test_a_derivative_of_dependent_storage_that_stays_is_refused():
    """With a tree that is not normal (an inductor in the tree beside a resistor), the
    inductor's law needs its own derivative: refused, where it used to be taken as zero."""
    from lgraph.formulation.tree import _build

    g = lgraph.LinearGraph("inductor in the tree")
    g.add_through_source("S", EL, ("ground", "a"), "u")
    g.add_T("L", EL, ("a", "ground"), "L")
    g.add_D("R", EL, ("a", "ground"), "R")
    tree = _build(g, {e.id: e for e in g.edges}, {"L"})
    with pytest.raises(lgraph.FormulationError, match=r"needs the time derivative of V_L.*'L'"):
        lgraph.formulation.formulate(g, tree)
