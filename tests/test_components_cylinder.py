"""The double-acting single-rod cylinder: gyrator orientation (paper Eqs. 3-4, 8-9, 12),
force balance, chamber continuity, friction, end stops, and rest under a valve."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import lgraph
from lgraph.components.hydraulic import Cylinder, FlowSource, PressureSource, Servovalve
from lgraph.components.mechanical import Damper, ForceSource, Gravity, Mass, Spring, VelocitySource

LPM = 1e-3 / 60
PS = 70e5
A1 = math.pi * 0.05**2 / 4
A2 = math.pi * (0.05**2 - 0.035**2) / 4
CYL = {"D": 0.05, "d": 0.035, "L": 0.2, "V_01": 3e-5, "V_02": 3e-5, "beta": 1e9, "M_p": 5.0,
       "x": "x_p"}
S = sp.Symbol


def cylinder(**extra):
    return Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, **{**CYL, **extra})


NUMPY = [{"signed_sqrt": lambda x: np.sign(x) * np.sqrt(np.abs(x))}, "numpy"]


def lam(args, exprs):
    """Lambdify keeping ``signed_sqrt`` (exact derivative) with a numpy implementation."""
    return sp.lambdify(args, exprs, modules=NUMPY)


def test_areas_from_diameters():
    c = cylinder()
    assert float(c.head_area) == pytest.approx(1.9635e-3, rel=1e-4)
    assert float(c.annulus_area) == pytest.approx(1.0014e-3, rel=1e-4)
    assert float(c.area_ratio) == pytest.approx(1.961, rel=1e-3)


def test_force_balance_paper_eq12():
    """Chamber pressures held by sources: M_p v' = A1 P1 - A2 P2 - B_p v - F_c tanh(v/v_s)
    - F_K (paper Eq. 12 with a spring load)."""
    g = lgraph.LinearGraph()
    PressureSource("P1", ("a", "ground"), p="p_1").add_to(g)
    PressureSource("P2", ("b", "ground"), p="p_2").add_to(g)
    cylinder(B_p=1000.0, F_c=50.0).add_to(g)
    Spring("K", ("r", "ground"), K=1e6).add_to(g)
    eqs = g.formulate()
    v, FK = S("v_cyl_M"), S("F_K")
    want = (A1 * S("p_1") - A2 * S("p_2") - 1000.0 * v - 50.0 * sp.tanh(v / 1e-3) - FK) / 5.0
    assert float(sp.simplify(eqs.derivative("v_cyl_M") - want).subs(
        {S("p_1"): 3e6, S("p_2"): 1e6, v: 0.01, FK: 200.0})) == pytest.approx(0.0, abs=1e-6)
    # at rest the spring carries exactly A1 P1 - A2 P2
    rest = sp.solve(eqs.derivative("v_cyl_M").subs(v, 0), FK)[0]
    assert float(rest.subs({S("p_1"): 3e6, S("p_2"): 1e6})) == pytest.approx(A1 * 3e6 - A2 * 1e6)
    assert eqs.derivative("x_p") == v


def test_kinematics_paper_eqs_3_4():
    """A rod driven at v0 displaces Q = A1 v0 out of the head side into the piston and draws
    A2 v0 from the rod side: v_p = Q_A1/A1 = -Q_A2/A2."""
    g = lgraph.LinearGraph()
    PressureSource("P1", ("a", "ground"), p=0.0).add_to(g)
    PressureSource("P2", ("b", "ground"), p=0.0).add_to(g)
    cylinder().add_to(g)
    VelocitySource("V", ("r", "ground"), v="v_0").add_to(g)
    eqs = g.formulate()
    at = {S("v_0"): 0.3}
    assert float(eqs.output("Q_cyl_A1_1").subs(at)) == pytest.approx(A1 * 0.3)
    assert float(eqs.output("Q_cyl_A2_1").subs(at)) == pytest.approx(-A2 * 0.3)
    assert float(eqs.output("v_cyl_A1_2").subs(at)) == pytest.approx(0.3)
    assert float(eqs.output("v_cyl_A2_2").subs(at)) == pytest.approx(-0.3)


def test_chamber_continuity_paper_eqs_8_9():
    """Flow q into A, B held at tank: C1(x) P1' = q - A1 v with C1 = (V01 + A1 x)/beta."""
    g = lgraph.LinearGraph()
    FlowSource("Q", ("ground", "a"), q="q").add_to(g)
    PressureSource("T", ("b", "ground"), p=0.0).add_to(g)
    cylinder().add_to(g)
    eqs = g.formulate()
    x, v = S("x_p"), S("v_cyl_M")
    want = (S("q") - A1 * v) * 1e9 / (3e-5 + A1 * x)
    got = eqs.derivative("P_cyl_C1")
    vals = {S("q"): 1e-4, x: 0.07, v: 0.02}
    assert float(got.subs(vals)) == pytest.approx(float(want.subs(vals)))
    # rod side: flows out as the rod extends (no source at B here: pressure is held)
    g = lgraph.LinearGraph()
    FlowSource("Q", ("ground", "b"), q="q").add_to(g)
    PressureSource("T", ("a", "ground"), p=0.0).add_to(g)
    cylinder().add_to(g)
    got = g.formulate().derivative("P_cyl_C2")
    want = (S("q") + A2 * v) * 1e9 / (3e-5 + A2 * (0.2 - x))
    assert float(got.subs(vals)) == pytest.approx(float(want.subs(vals)))


def test_head_pressure_extends_rod_pressure_on_rod_side_retracts():
    g = lgraph.LinearGraph()
    PressureSource("P1", ("a", "ground"), p="p_1").add_to(g)
    PressureSource("P2", ("b", "ground"), p="p_2").add_to(g)
    cylinder().add_to(g)
    acc = g.formulate().derivative("v_cyl_M")
    assert float(acc.subs({S("p_1"): 1e6, S("p_2"): 0})) > 0
    assert float(acc.subs({S("p_1"): 0, S("p_2"): 1e6})) < 0


def test_end_stops_push_back_smoothly():
    g = lgraph.LinearGraph()
    PressureSource("P1", ("a", "ground"), p=0.0).add_to(g)
    PressureSource("P2", ("b", "ground"), p=0.0).add_to(g)
    cylinder(K_stop=1e8, B_stop=1e4).add_to(g)
    acc = g.formulate().derivative("v_cyl_M")
    x, v = S("x_p"), S("v_cyl_M")
    assert float(acc.subs({x: 0.1, v: 0})) == pytest.approx(0.0, abs=1e-9)
    assert float(acc.subs({x: -1e-3, v: 0})) == pytest.approx(1e8 * 1e-3 / 5.0, rel=1e-6)
    assert float(acc.subs({x: 0.2 + 1e-3, v: 0})) == pytest.approx(-1e8 * 1e-3 / 5.0, rel=1e-6)
    # damping acts only in contact
    assert float(acc.subs({x: -1e-3, v: -0.1})) > float(acc.subs({x: -1e-3, v: 0}))
    assert float(acc.subs({x: 0.1, v: -0.1})) == pytest.approx(0.0, abs=1e-6)


def servo_rig(load):
    """Servovalve (G761 class, static) fed at 70 bar straight into the cylinder."""
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    Servovalve.from_datasheet("SV", {"P": "p", "T": "ground", "A": "a", "B": "b"},
                              Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=PS,
                              i_N=0.04).add_to(g)
    cylinder(B_p=1000.0).add_to(g)
    load(g)
    return g.formulate()


def test_rest_under_valve_at_null_with_spring_load():
    """Valve at null (i = 0), rod on a spring, gravity on the rod: the piston moves until the
    spring balances the area-ratio force; it settles with P1 = P2 = P_s/2 (symmetric null
    bridge at zero flow) and F_K = (A1 - A2) P_s/2 - M_p g sin(theta)."""
    K, theta = 5e7, math.pi / 6
    eqs = servo_rig(lambda g: (Spring("K", ("r", "ground"), K=K).add_to(g),
                               Damper("BL", ("r", "ground"), B=5e4).add_to(g),
                               Gravity("Fg", ["r"], m=5.0, theta=theta).add_to(g)))
    xs = list(eqs.state_symbols)
    rhs = sp.Matrix([e.subs(S("i_sv"), 0) for e in eqs.rhs])
    f = lam([xs], list(rhs))
    jac = lam([xs], rhs.jacobian(xs).tolist())
    y0 = {"P_cyl_C1": PS / 2 * 0.9, "P_cyl_C2": PS / 2 * 1.1, "v_cyl_M": 0.0, "x_p": 0.1,
          "F_K": 0.0}
    sol = solve_ivp(lambda t, y: f(y), (0, 10.0), [y0[s.name] for s in xs], method="BDF",
                    jac=lambda t, y: jac(y), rtol=1e-9, atol=[1.0, 1.0, 1e-9, 1e-12, 1e-3])
    assert sol.success
    end = dict(zip([s.name for s in xs], sol.y[:, -1], strict=True))
    fg = 5.0 * 9.81 * math.sin(theta)
    assert end["v_cyl_M"] == pytest.approx(0.0, abs=1e-7)
    assert end["P_cyl_C1"] == pytest.approx(PS / 2, rel=1e-4)
    assert end["P_cyl_C2"] == pytest.approx(PS / 2, rel=1e-4)
    assert end["F_K"] == pytest.approx((A1 - A2) * PS / 2 - fg, rel=1e-4)
    # the rod moved out (extension), by the spring deflection
    assert end["x_p"] - 0.1 == pytest.approx(((A1 - A2) * PS / 2 - fg) / K, rel=1e-4)


def test_holding_a_load_pressures_set_by_area_ratio_and_load():
    """Holding a load F at rest (the valve near null, at the current that gives zero flow):
    matched lands give P1 + P2 = P_s, so A1 P1 - A2 P2 = F fixes
    P1 = (F + A2 P_s)/(A1 + A2), P2 = (A1 P_s - F)/(A1 + A2), whatever the valve gains."""
    M_L, theta = 100.0, math.pi / 6
    F = (M_L + 5.0) * 9.81 * math.sin(theta)
    # the load mass sits on the rod: one of the two masses is dependent; keep the piston's
    eqs = servo_rig(lambda g: (Mass("ML", ["r"], M=M_L).add_to(g),
                               Gravity("Fg", ["r"], m=M_L + 5.0, theta=theta).add_to(g),
                               g.prefer_in_tree("cyl_M")))
    xs = [s.name for s in eqs.state_symbols]
    order = [xs.index(n) for n in ("P_cyl_C1", "P_cyl_C2", "v_cyl_M")]
    z = sp.symbols("z0:3")  # P1/P_s, P2/P_s, i/(1e-4 A)
    sub = {S("P_cyl_C1"): PS * z[0], S("P_cyl_C2"): PS * z[1], S("i_sv"): 1e-4 * z[2],
           S("v_cyl_M"): 0.0, S("x_p"): 0.1}
    scale = [2.26e-13 / 1e-6, 1.30e-13 / 1e-6, 1e-3]  # chamber flows in ml/s, force in kN
    res = lam([z], [eqs.rhs[k].subs(sub) * c for k, c in zip(order, scale, strict=True)])
    sol, _, ok, msg = fsolve(lambda y: res(y), [0.5, 0.5, 0.0], full_output=True,
                                xtol=1e-13)
    assert ok == 1, msg
    p1, p2, i_hold = sol[0] * PS, sol[1] * PS, sol[2] * 1e-4
    assert p1 == pytest.approx((F + A2 * PS) / (A1 + A2), rel=1e-6)
    assert p2 == pytest.approx((A1 * PS - F) / (A1 + A2), rel=1e-6)
    assert A1 * p1 - A2 * p2 == pytest.approx(F, rel=1e-6)
    # "at null": the holding current is a tiny fraction of the rated current
    assert abs(i_hold) < 0.01 * 0.04
    # without load the pressures are P_s/(1 + alpha) and alpha P_s/(1 + alpha)
    alpha = A1 / A2
    assert (0.0 + A2 * PS) / (A1 + A2) == pytest.approx(PS / (1 + alpha))


def test_coulomb_friction_opposes_motion_and_is_a_link():
    g = lgraph.LinearGraph()
    PressureSource("P1", ("a", "ground"), p=0.0).add_to(g)
    PressureSource("P2", ("b", "ground"), p=0.0).add_to(g)
    cylinder(F_c=50.0).add_to(g)
    ForceSource("F", ("ground", "r"), F=0.0).add_to(g)
    assert "cyl_Fc" in g.normal_tree().links
    acc = g.formulate().derivative("v_cyl_M")
    assert float(acc.subs(S("v_cyl_M"), 0.1)) == pytest.approx(-50.0 / 5.0)
    assert float(acc.subs(S("v_cyl_M"), -0.1)) == pytest.approx(50.0 / 5.0)


def test_cross_port_leakage_and_bad_areas():
    g = cylinder(G_cp=1e-13).graph()
    leak = g.element("cyl_leak")  # an admittance Q = G_cp dP (so G_cp = 0 is allowed)
    assert float(leak.admittance.subs(leak.edge.across, 2e5)) == pytest.approx(1e-13 * 2e5)
    with pytest.raises(lgraph.ElementError, match=r"A_2 = 0\.003 must be smaller"):
        Cylinder("c", {"A": "a", "B": "b", "rod": "r"},
                 **{**{k: v for k, v in CYL.items() if k not in ("D", "d")}, "A_1": 2e-3,
                    "A_2": 3e-3})
    with pytest.raises(lgraph.ElementError, match="parameter 'L'"):
        cylinder(L=-0.2)
