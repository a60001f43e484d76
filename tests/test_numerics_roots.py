"""Closed-form roots of two-orifice node balances, and reproducible warm starts (issue 3).

The node balance ``c0 + a1 phi(s1 z + b1) + a2 phi(s2 z + b2) = 0`` (``phi`` the signed square
root) is solved in closed form; here against scipy's bracketing solver on random monotone
cases, including the valve-null case where the two conductances are equal and the quadratic
degenerates, and a closed land (one law off).
"""

import math
import random

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq
from test_numerics_nonlinear import BRIDGE, bridge_graph

import lgraph
from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt
from lgraph.numerics import compile, simulate
from lgraph.numerics.roots import two_root, two_root_form


def phi(y):
    return math.copysign(math.sqrt(abs(y)), y)


def residual(c0, a1, s1, b1, a2, s2, b2):
    return lambda z: c0 + a1 * phi(s1 * z + b1) + a2 * phi(s2 * z + b2)


def random_case(rng):
    s1 = rng.choice([1.0, -1.0, 2.5, -0.4])
    s2 = rng.choice([1.0, -1.0, 3.0])
    a1 = rng.uniform(0.1, 2.0) * 10 ** rng.uniform(-9, 0) * rng.choice([1.0, -1.0])
    rel = rng.choice([0.0, 1e-12, 1e-6, 0.1, 1.0, -0.5])  # 0: equal conductances (valve null)
    a2 = abs(a1) * (1 + rel) * math.copysign(1.0, a1 * s1) * math.copysign(1.0, s2)
    b1, b2 = rng.uniform(-1e7, 1e7), rng.uniform(-1e7, 1e7)
    c0 = rng.uniform(-1.0, 1.0) * abs(a1) * 3000.0
    return c0, a1, s1, b1, a2, s2, b2


def test_two_root_matches_bracketing_on_random_monotone_balances():
    rng = random.Random(7)
    checked = 0
    for _ in range(3000):
        case = random_case(rng)
        r = residual(*case)
        if r(-1e9) * r(1e9) > 0:
            continue
        exact = brentq(r, -1e9, 1e9, xtol=1e-12, rtol=1e-15, maxiter=500)
        warm = rng.uniform(-1e7, 1e7)  # sign pattern of the warm start: right or wrong
        z = two_root(*case, warm)
        c0, a1, s1, b1, a2, s2, b2 = case
        scale = abs(c0) + abs(a1 * phi(s1 * z + b1)) + abs(a2 * phi(s2 * z + b2))
        assert abs(r(z)) <= 1e-9 * scale, case
        # the root itself, relative to the pressure drops involved
        assert abs(z - exact) <= 1e-6 * (abs(b1) + abs(b2) + abs(exact)), case
        checked += 1
    assert checked > 2000


def test_two_root_equal_orifices_in_series_and_a_closed_land():
    # 4 -> z -> 0 through equal orifices: z = 2
    assert two_root(0.0, 1.0, -1.0, 4.0, -1.0, 1.0, 0.0, -5.0) == pytest.approx(2.0, rel=1e-14)
    # unequal: g1 sqrt(4 - z) = g2 sqrt(z) with g1 = 2 g2 -> z = 16/5
    assert two_root(0.0, 2.0, -1.0, 4.0, -1.0, 1.0, 0.0, 1.0) == pytest.approx(3.2, rel=1e-14)
    # second law off (a closed land): q = g phi(z - p) -> z = p + (q/g)^2
    assert two_root(-3.0, 1.5, 1.0, -10.0, 0.0, 1.0, 0.0, 0.0) == pytest.approx(14.0)
    # both off, or laws that oppose each other: no closed form, the warm start is kept
    assert two_root(1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 7.0) == 7.0
    assert two_root(1.0, 1.0, 1.0, 0.0, -1.0, 1.0, 3.0, 7.0) == 7.0
    assert two_root(math.nan, 1.0, 1.0, 0.0, 1.0, 1.0, 3.0, 7.0) == 7.0


def _rebuilt(form, z):
    c0, a1, s1, b1, a2, s2, b2 = form
    return c0 + a1 * signed_sqrt(s1 * z + b1) + a2 * signed_sqrt(s2 * z + b2)


def test_two_root_form_recognises_node_balances():
    z, q, p, g, c = sp.symbols("z q p g c")
    rng = np.random.default_rng(5)
    cases = [
        q - g * signed_sqrt(z) - 2 * signed_sqrt(p - z),
        # a distributed coefficient is collected again
        sp.expand(q - (g + c) * signed_sqrt(z - p)) - signed_sqrt(z),
        # arguments with a symbolic slope (an exact law written as sqrt(dp/C_R))
        q - signed_sqrt(z / c) - g * signed_sqrt((p - z) / c),
    ]
    for r in cases:
        form = two_root_form(r, z)
        assert form is not None, r
        assert all(z not in e.free_symbols for e in form)
        diff = sp.lambdify((z, q, p, g, c), r - _rebuilt(form, z), modules=[
            {"signed_sqrt": phi}, "math"])
        for _ in range(20):
            args = rng.uniform(0.5, 3.0, 5) * rng.choice([-1.0, 1.0], 5)
            args[4] = abs(args[4])
            assert abs(diff(*args)) < 1e-12, r
    # regularised laws have the same form
    assert two_root_form(q - g * reg_signed_sqrt(z, 1000) - reg_signed_sqrt(p - z, 1000),
                         z) is not None
    # three laws at the node, z outside a root, or a nonlinear argument: not this form
    assert two_root_form(q - signed_sqrt(z) - signed_sqrt(z - p) - signed_sqrt(z + p), z) is None
    assert two_root_form(q - signed_sqrt(z) - signed_sqrt(z - p) - c * z, z) is None
    assert two_root_form(q - signed_sqrt(z**2) - signed_sqrt(z - p), z) is None


def test_bridge_nodes_start_from_the_closed_form():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    for blk in eqs.algebraic:
        assert two_root_form(blk.residuals[0], blk.unknowns[0]) is not None
    m = compile(eqs, BRIDGE, backend="python")
    assert m.source.count("_two_root(") == 3 * 2  # rhs, jac and zsolve, two blocks each
    # at random states the solved node pressures satisfy their balances exactly
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = [rng.uniform(-5e-5, 5e-5), rng.uniform(-5e-5, 5e-5), rng.uniform(0, 7e6),
             rng.uniform(0, 7e6)]
        u = {"i_v": float(rng.uniform(-1, 1))}
        vals = m.evaluate(0.0, x, u)
        q_in = vals["Q_O1"] + vals["Q_O2"]
        assert q_in == pytest.approx(x[0], rel=1e-9, abs=1e-18)


def test_runs_are_reproducible_whatever_ran_before():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    m = compile(eqs, BRIDGE, backend="python")
    x0 = {"Q_L1": 2e-5, "Q_L2": 2e-5, "P_CA": 3.5e6, "P_CB": 3.5e6}

    def run():
        return simulate(m, 0.02, x0=x0, inputs={"i_v": lambda t: math.sin(300 * t)},
                        t_eval=101)

    first = run()
    simulate(m, 0.01, x0={"P_CA": 1e6, "P_CB": 6e6}, inputs={"i_v": -1.0})  # other history
    again = run()
    for name in ("P_CA", "P_CB", "Q_L1", "Q_O1"):
        assert np.array_equal(first[name], again[name]), name
    assert first.solver.n_steps == again.solver.n_steps


def test_three_orifice_node_keeps_newton():
    g = lgraph.LinearGraph("three")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("L", "hydraulic", ("s", "v"), "L")
    for k, node in enumerate(("a", "b", "c")):
        g.add_D(f"O{k}", "hydraulic", ("v", node), admittance="G*signed_sqrt(across)")
        g.add_A(f"C{k}", "hydraulic", (node, "ground"), "C")
        g.add_D(f"R{k}", "hydraulic", (node, "ground"), "R")
    p = {"P_s": 1e6, "L": 1e6, "G": 1e-8, "C": 1e-12, "R": 1e11}
    eqs = g.formulate(parameters=p)
    assert len(eqs.algebraic) == 1
    assert two_root_form(eqs.algebraic[0].residuals[0], eqs.algebraic[0].unknowns[0]) is None
    m = compile(eqs, p, backend="python")
    assert "_two_root(" not in m.source
    res = simulate(m, 0.01, x0={"Q_L": 1e-6}, t_eval=11)
    q = res.element("O0").through + res.element("O1").through + res.element("O2").through
    assert np.allclose(q, res["Q_L"], rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("closed", ["O1", "O2"])
def test_a_law_with_zero_slope_is_a_constant(closed):
    # exact laws with a conductance inside the root, one of them closed (G2 = 0): the block is
    # two-root in form, but at run time only one law depends on the node pressure
    g = lgraph.LinearGraph("closed land")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("L", "hydraulic", ("s", "v"), "L")
    g.add_D("O1", "hydraulic", ("v", "a"), admittance="signed_sqrt(G1*across)")
    g.add_D("O2", "hydraulic", ("v", "b"), admittance="signed_sqrt(G2*across)")
    for node in ("a", "b"):
        g.add_A(f"C{node}", "hydraulic", (node, "ground"), "C")
        g.add_D(f"R{node}", "hydraulic", (node, "ground"), "R")
    p = {"P_s": 1e6, "L": 1e6, "G1": 1e-16, "G2": 1e-16, "C": 1e-12, "R": 1e11}
    p["G" + closed[1]] = 0.0
    open_ = "O2" if closed == "O1" else "O1"
    eqs = g.formulate(parameters=p)
    blk = eqs.algebraic[0]
    assert two_root_form(blk.residuals[0], blk.unknowns[0]) is not None
    m = compile(eqs, p, regularize=False, backend="python")
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, pa, pb = rng.uniform(-1e-5, 1e-5), rng.uniform(0, 5e6), rng.uniform(0, 5e6)
        vals = m.evaluate(0.0, [q, pa, pb])  # the rhs (exact laws: the Jacobian is 0/0 here)
        drop = vals[f"P_{open_}"]
        assert math.copysign(math.sqrt(1e-16 * abs(drop)), drop) == pytest.approx(q, rel=1e-12)
        assert vals[f"Q_{closed}"] == 0.0
    assert m.fallback_calls == 0
