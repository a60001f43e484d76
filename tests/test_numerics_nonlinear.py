"""Nonlinear laws against independent hand-written integrations (issue 3).

- a tank filled through a square-law pipe and emptied through a square-root drain;
- a four-orifice bridge with two internal valve nodes (no capacitance: algebraic unknowns
  solved by lgraph's Newton) against a reference that solves the node equations with a
  bracketing root finder (scipy's brentq).
"""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import lgraph
from lgraph.expressions.functions import signed_sqrt
from lgraph.numerics import compile, simulate


def ssqrt(v):
    return math.copysign(math.sqrt(abs(v)), v)


def reg_ssqrt(v, d):
    """The documented regularisation, written out independently."""
    if abs(v) >= d:
        return ssqrt(v)
    s = v / d
    return math.sqrt(d) * (45 * s - 18 * s**3 + 5 * s**5) / 32


TANK = {"P_s": 2.0e5, "C_R": 1.0e9, "C_t": 1.0 / (1000 * 9.81), "G": 3.0e-5}


def tank_graph():
    g = lgraph.LinearGraph("tank")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("pipe", "hydraulic", ("s", "a"), law="C_R*through*Abs(through)")
    g.add_A("tank", "hydraulic", ("a", "ground"), "C_t")
    g.add_D("drain", "hydraulic", ("a", "ground"), admittance="G*sign(across)*sqrt(Abs(across))")
    return g


def tank_reference(p0, t_end, t_eval, law):
    Ps, CR, Ct, G = (TANK[k] for k in ("P_s", "C_R", "C_t", "G"))

    def f(t, y):
        p = y[0]
        q_in = math.copysign(math.sqrt(abs(Ps - p) / CR), Ps - p)
        return [(q_in - G * law(p)) / Ct]

    sol = solve_ivp(f, (0, t_end), [p0], t_eval=t_eval, method="DOP853", rtol=1e-12, atol=1e-9)
    return sol.y[0]


@pytest.mark.parametrize("regularize", [True, False])
def test_tank_fills_to_equilibrium(regularize):
    eqs = tank_graph().formulate(parameters=TANK)
    m = compile(eqs, TANK, regularize=regularize)
    res = simulate(m, 3e4, x0={"P_tank": 1e4}, t_eval=601, rtol=1e-10, atol=1e-8)
    ref = tank_reference(1e4, 3e4, res.t, ssqrt)  # P > transition: both laws agree
    assert np.max(np.abs(res["P_tank"] - ref)) < 1e-7 * TANK["P_s"]
    p_eq = TANK["P_s"] / (1 + TANK["C_R"] * TANK["G"] ** 2)
    assert res["P_tank"][-1] == pytest.approx(p_eq, rel=1e-3)
    # the pipe's flow obeys its square law, the drain its root law, from the result
    q = res.element("pipe").through
    assert np.allclose(TANK["C_R"] * q * np.abs(q), res.element("pipe").across, rtol=1e-9)
    assert np.allclose(res.element("drain").through,
                       TANK["G"] * np.sqrt(res["P_tank"]), rtol=1e-9)


def test_tank_drains_through_zero_with_regularisation():
    params = dict(TANK, P_s=0.0)
    eqs = tank_graph().formulate(parameters=params)
    m = compile(eqs, params)  # default: regularised, transition 1e3 Pa
    assert m.transition == 1e3
    res = simulate(m, 4000.0, x0={"P_tank": 5e3}, t_eval=801, rtol=1e-10, atol=1e-9)
    CR, Ct, G = TANK["C_R"], TANK["C_t"], TANK["G"]

    def f(t, y):
        p = y[0]
        # the core inverts the pipe law C_R q|q| = dp into q = signed_sqrt(dp/C_R); the
        # regularisation takes the constant 1/C_R out and applies to the pressure drop
        q_pipe = -reg_ssqrt(p, 1e3) / math.sqrt(CR)
        return [(q_pipe - G * reg_ssqrt(p, 1e3)) / Ct]

    ref = solve_ivp(f, (0, 4000.0), [5e3], t_eval=res.t, method="Radau", rtol=1e-12,
                    atol=1e-10).y[0]
    assert np.all(np.isfinite(res["P_tank"]))
    assert np.max(np.abs(res["P_tank"] - ref)) < 1e-6 * 5e3
    assert res["P_tank"][-1] < 1e-3 * 5e3  # empties smoothly, no NaN at the flow reversal


# ----------------------------------------------------------------------------- bridge
BRIDGE = {"P_s": 7e6, "L1": 4.3e6, "L2": 2.8e6, "C_A": 2.3e-13, "C_B": 1.3e-13,
          "G_0": 1.0e-8, "K": 1.0e-7, "R_AB": 5e11}


def bridge_graph():
    g = lgraph.LinearGraph("bridge")
    i = sp.Symbol("i_v")
    G0, K = sp.symbols("G_0 K")
    opening, closing = G0 + K * (1 + i), G0 + K * (1 - i)
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("L1", "hydraulic", ("s", "v"), "L1")
    g.add_D("O1", "hydraulic", ("v", "a"), admittance=opening * signed_sqrt(lgraph.across))
    g.add_D("O2", "hydraulic", ("v", "b"), admittance=closing * signed_sqrt(lgraph.across))
    g.add_D("O3", "hydraulic", ("b", "r"), admittance=opening * signed_sqrt(lgraph.across))
    g.add_D("O4", "hydraulic", ("a", "r"), admittance=closing * signed_sqrt(lgraph.across))
    g.add_T("L2", "hydraulic", ("r", "ground"), "L2")
    g.add_A("CA", "hydraulic", ("a", "ground"), "C_A")
    g.add_A("CB", "hydraulic", ("b", "ground"), "C_B")
    g.add_D("leak", "hydraulic", ("a", "b"), "R_AB")
    g.declare_inputs("i_v")
    return g


def bridge_reference(x0, t_eval, i_of_t, law):
    p = BRIDGE

    def nodes(y, t):
        q1, q2, pa, pb = y
        i = i_of_t(t)
        g_open, g_close = p["G_0"] + p["K"] * (1 + i), p["G_0"] + p["K"] * (1 - i)
        pv = brentq(lambda v: q1 - g_open * law(v - pa) - g_close * law(v - pb),
                    -1e10, 1e10, xtol=1e-12, rtol=1e-15, maxiter=500)
        pr = brentq(lambda r: g_close * law(pa - r) + g_open * law(pb - r) - q2,
                    -1e10, 1e10, xtol=1e-12, rtol=1e-15, maxiter=500)
        return pv, pr, g_open, g_close

    def f(t, y):
        _q1, _q2, pa, pb = y
        pv, pr, go, gc = nodes(y, t)
        leak = (pa - pb) / p["R_AB"]
        return [(p["P_s"] - pv) / p["L1"], pr / p["L2"],
                (go * law(pv - pa) - gc * law(pa - pr) - leak) / p["C_A"],
                (gc * law(pv - pb) - go * law(pb - pr) + leak) / p["C_B"]]

    sol = solve_ivp(f, (t_eval[0], t_eval[-1]), x0, t_eval=t_eval, method="DOP853",
                    rtol=1e-10, atol=[1e-14, 1e-14, 1e-4, 1e-4])
    assert sol.success
    pv = np.array([nodes(sol.y[:, k], tk)[0] for k, tk in enumerate(sol.t)])
    return sol.y, pv


@pytest.mark.parametrize("regularize", [False, True])
def test_bridge_with_internal_valve_nodes(regularize):
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    assert len(eqs.algebraic) == 2 and all(b.size == 1 for b in eqs.algebraic)
    m = compile(eqs, BRIDGE, regularize=regularize)

    def i_of_t(t):
        return 0.6 * math.sin(2 * math.pi * 40 * t)

    x0 = {"Q_L1": 2e-5, "Q_L2": 2e-5, "P_CA": 3.5e6, "P_CB": 3.5e6}
    res = simulate(m, 0.05, x0=x0, inputs={"i_v": i_of_t}, t_eval=501, rtol=1e-10,
                   atol={"default": 1e-14, "P_CA": 1e-4, "P_CB": 1e-4})
    law = (lambda v: reg_ssqrt(v, 1e3)) if regularize else ssqrt
    y, pv = bridge_reference([x0[k] for k in ("Q_L1", "Q_L2", "P_CA", "P_CB")], res.t, i_of_t,
                             law)
    for k, name in enumerate(("Q_L1", "Q_L2", "P_CA", "P_CB")):
        scale = np.max(np.abs(y[k]))
        assert np.max(np.abs(res[name] - y[k])) < 2e-6 * scale, name
    # the valve inlet node pressure (an algebraic unknown) against the bracketing solution
    p_in = res.element("O1").across + res["P_CA"]
    assert np.max(np.abs(p_in - pv)) < 2e-6 * BRIDGE["P_s"]
    # continuity at the inlet node, from element variables of the result
    assert np.allclose(res.element("L1").through,
                       res.element("O1").through + res.element("O2").through, rtol=1e-9)
    # an implicit method with the analytic Jacobian (dz/dx of both valve nodes) agrees too
    stiff = simulate(m, 0.05, x0=x0, inputs={"i_v": i_of_t}, t_eval=res.t, method="Radau",
                     rtol=1e-10, atol={"default": 1e-14, "P_CA": 1e-4, "P_CB": 1e-4})
    assert stiff.solver.n_jac > 0
    assert np.max(np.abs(stiff["P_CA"] - y[2])) < 2e-6 * np.max(np.abs(y[2]))
