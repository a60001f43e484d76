"""Trimming (states prescribed, inputs solved for) and steady states where a law's slope
vanishes at the start; every answer checked against closed forms derived here."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

import lgraph
from lgraph.components.hydraulic import Cylinder, PressureSource, Servovalve
from lgraph.components.mechanical import ForceSensor, Gravity, Mass
from lgraph.expressions.functions import signed_sqrt
from lgraph.numerics import (
    ConvergenceError,
    InputError,
    compile,
    linearize,
    simulate,
    steady_state,
    trim,
)

A = lgraph.across


# ------------------------------------------------------------------ vanishing slopes
def drag(*, displacement: bool = False) -> lgraph.LinearGraph:
    """A mass pushed by two constant forces against quadratic drag ``F = c v|v|``."""
    g = lgraph.LinearGraph("drag")
    g.add_through_source("F1", "translational", ("ground", "v"), "F_1")
    g.add_through_source("F2", "translational", ("ground", "v"), "F_2")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_D("Dr", "translational", ("v", "ground"), admittance="c*across*Abs(across)")
    if displacement:
        g.add_displacement("x", "translational", ("v", "ground"))
    return g


@pytest.mark.parametrize("forces", [(5.0, 3.0), (-6.0, -12.5), (1e-3, 2e-3)])
def test_drag_equilibrium_from_rest(forces):
    """Started from rest, where the drag's slope 2 c |v| is zero: v = sign(F) sqrt(|F|/c)."""
    c = 2.0
    m = compile(drag().formulate(), {"M": 3.0, "c": c}, backend="python")
    op = steady_state(m, {"F_1": forces[0], "F_2": forces[1]})
    F = sum(forces)
    assert op.x["v_M"] == pytest.approx(math.copysign(math.sqrt(abs(F) / c), F), rel=1e-10)
    assert op.undetermined == ()


def test_drag_with_a_position_keeps_it_and_reports_it():
    m = compile(drag(displacement=True).formulate(), {"M": 3.0, "c": 2.0}, backend="python")
    with pytest.raises(ConvergenceError, match=r"dx/dt = 2"):
        steady_state(m, {"F_1": 5.0, "F_2": 3.0}, x_guess={"x": 0.3})  # it drifts at 2 m/s
    op = steady_state(m, {"F_1": 0.0, "F_2": 0.0}, x_guess={"x": 0.3})
    assert op.x == {"v_M": 0.0, "x": 0.3} and op.undetermined == ("x",)


POWER = {"G1": 2e-9, "G2": 1e-9, "C": 1e-12}


def power_law_series() -> lgraph.LinearGraph:
    """Supply -> O1 -> C1 -> O2 -> C2 -> O3 -> tank with ``Q = G sign(dp)|dp|**0.6``."""
    law = "{G}*sign(across)*Abs(across)**0.6"
    g = lgraph.LinearGraph("series")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "a"), admittance=law.format(G="G1"))
    g.add_A("C1", "hydraulic", ("a", "ground"), "C")
    g.add_D("O2", "hydraulic", ("a", "b"), admittance=law.format(G="G2"))
    g.add_A("C2", "hydraulic", ("b", "ground"), "C")
    g.add_D("O3", "hydraulic", ("b", "ground"), admittance=law.format(G="G1"))
    return g


def test_power_law_orifices_in_series_closed_form_and_settled_simulation():
    """Equal flows: dp_k = (q/G_k)**(1/0.6) and sum dp_k = P_s. Started at zero pressures,
    where two laws have infinite slopes."""
    ps = 7e6
    m = compile(power_law_series().formulate(), POWER, backend="python")
    op = steady_state(m, {"P_s": ps})
    g = [POWER["G1"], POWER["G2"], POWER["G1"]]
    q = (ps / sum(gk ** (-1 / 0.6) for gk in g)) ** 0.6
    dp = [(q / gk) ** (1 / 0.6) for gk in g]
    assert op.x["P_C1"] == pytest.approx(ps - dp[0], rel=1e-10)
    assert op.x["P_C2"] == pytest.approx(dp[2], rel=1e-10)
    assert op["Q_O2"] == pytest.approx(q, rel=1e-10)
    res = simulate(m, 20.0, inputs={"P_s": ps}, rtol=1e-10, atol=1e-3)
    assert res["P_C1"][-1] == pytest.approx(op.x["P_C1"], rel=1e-6)
    assert res["P_C2"][-1] == pytest.approx(op.x["P_C2"], rel=1e-6)


def inertance_network() -> lgraph.LinearGraph:
    """Supply -> line inertance -> orifice O1 -> chamber C -> orifice O2 -> tank. O1 is a tree
    branch carrying the line's flow, so its law is inverted, ``dp = (Q/G1)|Q/G1|``: zero slope
    at zero flow."""
    g = lgraph.LinearGraph("network")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("L", "hydraulic", ("s", "a"), "I")
    g.add_D("O1", "hydraulic", ("a", "b"), admittance="G1*sign(across)*sqrt(Abs(across))")
    g.add_A("C", "hydraulic", ("b", "ground"), "C")
    g.add_D("O2", "hydraulic", ("b", "ground"), admittance="G2*sign(across)*sqrt(Abs(across))")
    g.add_D("O3", "hydraulic", ("b", "ground"), admittance="G3*sign(across)*sqrt(Abs(across))")
    return g


@pytest.mark.parametrize("regularize", [True, False])
def test_orifice_network_started_at_zero_flow(regularize):
    """Q = sqrt(P_s / (1/G1^2 + 1/(G2+G3)^2)), P_C = (Q/(G2+G3))^2 from zero flow, both with
    the exact square roots and the regularised ones (drops far above the band)."""
    p = {"I": 1e8, "G1": 2e-8, "G2": 1e-8, "G3": 0.5e-8, "C": 1e-12}
    m = compile(inertance_network().formulate(), p, regularize=regularize, backend="python")
    ps = 7e6
    op = steady_state(m, {"P_s": ps})
    gp = p["G2"] + p["G3"]
    q = math.sqrt(ps / (1 / p["G1"] ** 2 + 1 / gp**2))
    assert op.x["Q_L"] == pytest.approx(q, rel=1e-9)
    assert op.x["P_C"] == pytest.approx((q / gp) ** 2, rel=1e-9)


def bridge(sq: str) -> lgraph.LinearGraph:
    """Four orifices (G1 on P->A and B->T, G2 on P->B and A->T) and two chambers."""
    g = lgraph.LinearGraph("bridge")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    for name, nodes, G in (("O1", ("s", "a"), "G1"), ("O2", ("s", "b"), "G2"),
                           ("O3", ("b", "ground"), "G1"), ("O4", ("a", "ground"), "G2")):
        g.add_D(name, "hydraulic", nodes, admittance=sq.format(G=G))
    g.add_A("CA", "hydraulic", ("a", "ground"), "C")
    g.add_A("CB", "hydraulic", ("b", "ground"), "C")
    return g


@pytest.mark.parametrize("regularize", [True, False])
def test_blocked_bridge_from_zero_pressures(regularize):
    """P_A = P_s G1^2/(G1^2 + G2^2), P_B = P_s - P_A; from zero pressures the exact laws have
    infinite slopes on the lands to tank."""
    sq = "{G}*sign(across)*sqrt(Abs(across))"
    m = compile(bridge(sq).formulate(), {"G1": 3e-9, "G2": 1e-9, "C": 1e-12},
                regularize=regularize, backend="python")
    op = steady_state(m, {"P_s": 7e6})
    pa = 7e6 * 9e-18 / (9e-18 + 1e-18)
    assert op.x["P_CA"] == pytest.approx(pa, rel=1e-10)
    assert op.x["P_CB"] == pytest.approx(7e6 - pa, rel=1e-10)


# ------------------------------------------------------------------ trimming simple circuits
def mass_damper(law: str | None = None) -> lgraph.LinearGraph:
    g = lgraph.LinearGraph("md")
    g.add_through_source("F", "translational", ("ground", "v"), "F_in")
    g.add_through_source("W", "translational", ("v", "ground"), "F_w")  # a headwind load
    g.add_A("M", "translational", ("v", "ground"), "M")
    if law:
        g.add_D("B", "translational", ("v", "ground"), admittance=law)
    else:
        g.add_D("B", "translational", ("v", "ground"), "1/B")
    return g


@pytest.mark.parametrize("v", [0.5, -2.0, 0.0])
def test_trim_mass_damper_force(v):
    """Hold v against the damper and the load: F = B v + F_w; with quadratic drag
    F = c v|v| + F_w (zero slope at v = 0 is no obstacle when v is fixed)."""
    m = compile(mass_damper().formulate(), {"M": 2.0, "B": 40.0}, backend="python")
    op = trim(m, {"F_w": 3.0}, fix={"v_M": v}, solve_for=["F_in"])
    assert op.u["F_in"] == pytest.approx(40.0 * v + 3.0, rel=1e-12, abs=1e-12)
    assert op.u["F_w"] == 3.0 and op.solved == ("F_in",) and op.fixed == ("v_M",)
    assert op.x["v_M"] == v and abs(op.residual["v_M"]) < 1e-9
    m = compile(mass_damper("c*across*Abs(across)").formulate(), {"M": 2.0, "c": 0.7},
                backend="python")
    op = trim(m, {"F_w": 3.0}, fix={"v_M": v}, solve_for=["F_in"])
    assert op.u["F_in"] == pytest.approx(0.7 * v * abs(v) + 3.0, rel=1e-12)


CH = {"G1": 2e-8, "G_l": 1e-11, "A_p": 2e-3, "M": 10.0, "V_0": 1e-4, "beta": 1e9}


def orifice_fed_chamber() -> lgraph.LinearGraph:
    """Supply P_s -> orifice G1 -> chamber (volume V_0 + A_p x) with a laminar leak G_l to
    tank -> piston of area A_p -> mass M pushed back by a load F_L."""
    g = lgraph.LinearGraph("chamber")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "a"), admittance=sp.Symbol("G1") * signed_sqrt(A))
    g.add_A("C", "hydraulic", ("a", "ground"), "(V_0 + A_p*x)/beta")
    g.add_D("leak", "hydraulic", ("a", "ground"), "1/G_l")
    g.add_gyrator("P", ("hydraulic", "translational"), (("a", "ground"), ("v", "ground")),
                  "A_p")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_through_source("FL", "translational", ("v", "ground"), "F_L")
    g.add_displacement("x", "translational", ("v", "ground"))
    return g


def test_trim_orifice_fed_chamber_supply_pressure():
    """At rest P = F_L/A_p (force balance) and the orifice passes the leak,
    G1 sqrt(P_s - P) = G_l P, so P_s = P + (G_l P/G1)^2, whatever the position."""
    m = compile(orifice_fed_chamber().formulate(), CH, backend="python")
    F_L = 4e3
    for x in (0.01, 0.2):
        op = trim(m, {"F_L": F_L}, fix={"v_M": 0.0, "x": x}, solve_for=["P_s"],
                  guess={"P_s": 1e6})
        p = F_L / CH["A_p"]
        assert op.x["P_C"] == pytest.approx(p, rel=1e-10)
        assert op.u["P_s"] == pytest.approx(p + (CH["G_l"] * p / CH["G1"]) ** 2, rel=1e-10)
        assert op.x["x"] == x and op.undetermined == ()
        # an equilibrium: simulating from it, nothing moves
        res = simulate(m, 0.2, x0=op, inputs=op.u, rtol=1e-10, atol=1e-12)
        assert np.max(np.abs(res["v_M"])) < 1e-9
        assert np.allclose(res["P_C"], p, rtol=1e-8)


def test_trim_rod_pressing_a_spring_leaves_the_position_free():
    """The piston pushes a spring to ground (a rod against a wall through a load cell): x and
    F_K both integrate v, so fixing the force leaves the position free; it stays at its guess
    and is reported. At rest A_p P = F_K + F_L and the orifice passes the leak."""
    g = orifice_fed_chamber()
    g.add_T("K", "translational", ("v", "ground"), "1/K")
    m = compile(g.formulate(), {**CH, "K": 1e7}, backend="python")
    op = trim(m, {"F_L": 1e3}, fix={"F_K": 3e3}, solve_for=["P_s"], guess={"x": 0.05})
    p = 4e3 / CH["A_p"]
    assert op.x["P_C"] == pytest.approx(p, rel=1e-10)
    assert op.u["P_s"] == pytest.approx(p + (CH["G_l"] * p / CH["G1"]) ** 2, rel=1e-10)
    assert op.x["x"] == 0.05 and op.undetermined == ("x",)


def test_trim_square_check_names_what_to_fix():
    m = compile(orifice_fed_chamber().formulate(), CH, backend="python")
    with pytest.raises(InputError, match=r"not square: 2 equations .* for 3 unknowns") as err:
        trim(m, {"F_L": 1.0}, fix={"v_M": 0.0}, solve_for=["P_s"])
    assert "fix 1 more state" in str(err.value) and "x" in str(err.value)
    # every state fixed, nothing solved: the derivatives are conditions, and they fail
    with pytest.raises(InputError, match=r"dP_C/dt = -3\.33333e\+07, dv_M/dt = 199\.9, whatever"):
        trim(m, {"F_L": 1.0, "P_s": 1e6}, fix={"v_M": 0.0, "x": 0.1, "P_C": 1e6},
             solve_for=[])
    with pytest.raises(InputError, match=r"fix 1 state fewer or solve for 1 more input"):
        trim(m, {"F_L": 1.0, "P_s": 1e6}, fix={"v_M": 0.0, "x": 0.1}, solve_for=[])
    # consistent fixed values turn an equation into a condition: square again
    op = trim(m, {"F_L": 4e3}, fix={"v_M": 0.0, "x": 0.1, "P_C": 2e6}, solve_for=["P_s"])
    assert op.u["P_s"] == pytest.approx(2e6 + (CH["G_l"] * 2e6 / CH["G1"]) ** 2, rel=1e-12)
    # a fixed position with a nonzero fixed velocity is no equilibrium
    with pytest.raises(InputError, match=r"dx/dt = 0\.5, whatever"):
        trim(m, {"F_L": 1.0}, fix={"v_M": 0.5, "x": 0.1}, solve_for=["P_s"])


def test_trim_bad_names_are_all_reported():
    m = compile(orifice_fed_chamber().formulate(), CH, backend="python")
    with pytest.raises(InputError) as err:
        trim(m, {"F_L": 1.0, "P_s": 2.0}, fix={"v": 0.0, "x": 0.1}, solve_for=["P_s", "Q"],
             guess={"x": 0.2, "P_q": 1.0})
    msg = str(err.value)
    for part in ("'v' is not a state (the states are P_C, v_M, x)",
                 "'Q' is not an input (the inputs are P_s, F_L)",
                 "solved for and given a value in inputs: P_s",
                 "guess x = 0.2 contradicts fix x = 0.1",
                 "guess 'P_q' is neither"):
        assert part in msg
    # an earlier point serves as a guess: its fixed states agree
    op = trim(m, {"F_L": 4e3}, fix={"v_M": 0.0, "x": 0.1}, solve_for=["P_s"],
              guess={"P_s": 2e6})
    again = trim(m, {"F_L": 4e3}, fix={"v_M": 0.0, "x": 0.1}, solve_for=["P_s"],
                 guess={**op.x, "P_s": op.u["P_s"]})
    assert again.u["P_s"] == pytest.approx(op.u["P_s"], rel=1e-13) and again.iterations <= 2
    with pytest.raises(InputError, match=r"give a sequence of input names"):
        trim(m, {"F_L": 1.0}, fix={"v_M": 0.0, "x": 0.1}, solve_for="P_s")


def test_no_trim_names_states_and_inputs():
    """A saturating orifice ``Q = G1 tanh(dp/1e5)`` passes at most G1 = 1e-6 m^3/s: the leak
    G_l P takes that at P = 1e5 Pa, so a chamber pressure of 0.5e5 Pa is held by
    P_s = P + 1e5 atanh(G_l P/G1) and 2e5 Pa by no supply pressure at all."""
    g = lgraph.LinearGraph("bounded")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "a"), admittance="G1*tanh(across/1e5)")  # saturating
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("leak", "hydraulic", ("a", "ground"), "1/G_l")
    m = compile(g.formulate(), {"G1": 1e-6, "G_l": 1e-11, "C": 1e-12}, backend="python")
    op = trim(m, fix={"P_C": 5e4}, solve_for=["P_s"], guess={"P_s": 6e4})
    assert op.u["P_s"] == pytest.approx(5e4 + 1e5 * math.atanh(1e-11 * 5e4 / 1e-6), rel=1e-9)
    with pytest.raises(ConvergenceError) as err:
        trim(m, fix={"P_C": 2e5}, solve_for=["P_s"], guess={"P_s": 2.5e5})
    assert "no value of P_s holds them" in str(err.value)
    msg = str(err.value)
    assert "P_C = 200000" in msg and "P_s" in msg and "dP_C/dt" in msg


# ------------------------------------------------------------------ the 10-state servo
SERVO = dict(
    P_s=7e6, R_h=2e9, C_h=1e-12, R_L1=1.731e7, I_L1=4.327e6, R_L2=7.089e6, I_L2=2.769e6,
    R_c=250.0, L_c=0.5, G_0=2.227e-9, K_m=4.176e-6, K_l=2.784e-8, V_01=3e-5, V_02=3e-5,
    A_1=1.9635e-3, A_2=1.0014e-3, beta=1e9, L_s=0.2, M_p=5.0, B_p=1000.0, F_c=50.0, v_s=1e-3,
    B_s=4.32e4, K_s=2e8, M_L=100.0, F_g=100 * 9.81 * 0.5,
)


def servo_graph() -> lgraph.LinearGraph:
    """The hand-wired servo of the benchmarks: coil (voltage u_sv, current I_Lc), supply hose
    and line, four-land bridge (Eq. 17 conductances), chambers with position-dependent
    capacitance, piston, force sensor, load with gravity, return line."""
    g = lgraph.LinearGraph("servo10")
    i = sp.Symbol("I_Lc")
    G0, Km, Kl = sp.symbols("G_0 K_m K_l")
    g_open = G0 + Km * sp.Max(i, 0) - Kl * sp.Max(-i, 0)
    g_close = G0 - Kl * sp.Max(i, 0) + Km * sp.Max(-i, 0)
    g.add_across_source("Us", "electrical", ("e", "ground"), "u_sv")
    g.add_D("Rc", "electrical", ("e", "f"), "R_c")
    g.add_T("Lc", "electrical", ("f", "ground"), "L_c")
    g.add_across_source("Ps", "hydraulic", ("sup", "ground"), "P_s")
    g.add_D("Rh", "hydraulic", ("sup", "h"), "R_h")
    g.add_A("Ch", "hydraulic", ("h", "ground"), "C_h")
    g.add_T("L1", "hydraulic", ("h", "m1"), "I_L1")
    g.add_D("R1", "hydraulic", ("m1", "v"), "R_L1")
    g.add_D("O1", "hydraulic", ("v", "a"), admittance=g_open * signed_sqrt(A))
    g.add_D("O2", "hydraulic", ("v", "b"), admittance=g_close * signed_sqrt(A))
    g.add_D("O3", "hydraulic", ("b", "r"), admittance=g_open * signed_sqrt(A))
    g.add_D("O4", "hydraulic", ("a", "r"), admittance=g_close * signed_sqrt(A))
    g.add_D("R2", "hydraulic", ("r", "m3"), "R_L2")
    g.add_T("L2", "hydraulic", ("m3", "ground"), "I_L2")
    g.add_A("CA", "hydraulic", ("a", "ground"), "(V_01 + A_1*x_p)/beta")
    g.add_A("CB", "hydraulic", ("b", "ground"), "(V_02 + A_2*(L_s - x_p))/beta")
    g.add_gyrator("PA", ("hydraulic", "translational"), (("a", "ground"), ("vp", "ground")), "A_1")
    g.add_gyrator("PB", ("hydraulic", "translational"), (("b", "ground"), ("ground", "vp")), "A_2")
    g.add_A("Mp", "translational", ("vp", "ground"), "M_p")
    g.add_D("Bp", "translational", ("vp", "ground"), "1/B_p")
    g.add_D("Fc", "translational", ("vp", "ground"), admittance="F_c*tanh(across/v_s)")
    g.add_D("Bs", "translational", ("vp", "vL"), "1/B_s")
    g.add_T("Ks", "translational", ("vp", "vL"), "1/K_s")
    g.add_A("ML", "translational", ("vL", "ground"), "M_L")
    g.add_through_source("Fg", "translational", ("vL", "ground"), "F_g")
    g.add_displacement("x_p", "translational", ("vp", "ground"))
    return g


@pytest.fixture(scope="module")
def servo():
    eqs = servo_graph().formulate()
    inputs = {u.name for u in eqs.inputs}
    params = {k: v for k, v in SERVO.items() if k not in inputs}  # P_s, F_g are inputs
    return compile(eqs, params, ignore_unknown=True, backend="python")


def servo_rest_closed_form(p: dict, F: float) -> dict:
    """The servo at rest, from statics alone (no code under test).

    Load: the sensor carries F. Piston: A_1 P_A - A_2 P_B = F. Chambers: no net flow, so
    g_o^2 (P_v - P_A) = g_c^2 (P_A - P_r) and g_c^2 (P_v - P_B) = g_o^2 (P_B - P_r), hence
    P_A + P_B = P_v + P_r. Lines: the bridge leakage Q flows through R_h, R_L1 (P_v = P_s -
    (R_h + R_L1) Q) and R_L2 (P_r = R_L2 Q). The current follows from g_o/g_c =
    sqrt((P_A - P_r)/(P_v - P_A)) with Eq. 17 for i < 0, and Q from the supply-side land flows.
    """
    A1, A2, G0, Km, Kl = p["A_1"], p["A_2"], p["G_0"], p["K_m"], p["K_l"]

    def at(q):
        pv = p["P_s"] - (p["R_h"] + p["R_L1"]) * q
        pr = p["R_L2"] * q
        pa = (F + A2 * (pv + pr)) / (A1 + A2)
        pb = pv + pr - pa
        r = math.sqrt((pa - pr) / (pv - pa))
        i = G0 * (r - 1) / (Kl + r * Km)
        assert i < 0  # the branch of Eq. 17 used above
        go, gc = G0 + Kl * i, G0 - Km * i
        leak = go * math.sqrt(pv - pa) + gc * math.sqrt(pv - pb)
        return dict(pv=pv, pr=pr, pa=pa, pb=pb, i=i, leak=leak)

    q = brentq(lambda q: q - at(q)["leak"], 0.0, 1e-3, xtol=1e-18, rtol=1e-15)
    return {**at(q), "q": q}


def test_trim_servo_at_mid_stroke_gives_the_bias_current(servo):
    p = SERVO
    op = trim(servo, {"P_s": p["P_s"], "F_g": p["F_g"]}, fix={"v_Mp": 0.0, "x_p": 0.1},
              solve_for=["u_sv"])
    cf = servo_rest_closed_form(p, p["F_g"])
    assert op.x["I_Lc"] == pytest.approx(cf["i"], rel=1e-7)
    assert op.u["u_sv"] == pytest.approx(p["R_c"] * cf["i"], rel=1e-7)
    assert op.x["P_CA"] == pytest.approx(cf["pa"], rel=1e-9)
    assert op.x["P_CB"] == pytest.approx(cf["pb"], rel=1e-9)
    assert op.x["Q_L1"] == pytest.approx(cf["q"], rel=1e-7)
    assert op.x["Q_L2"] == pytest.approx(cf["q"], rel=1e-7)
    assert op.x["P_Ch"] == pytest.approx(p["P_s"] - p["R_h"] * cf["q"], rel=1e-12)
    assert op.x["F_Ks"] == pytest.approx(p["F_g"], rel=1e-12)
    assert p["A_1"] * op.x["P_CA"] - p["A_2"] * op.x["P_CB"] == pytest.approx(p["F_g"],
                                                                              rel=1e-9)
    assert op.u["P_s"] == p["P_s"] and op.solved == ("u_sv",)
    assert op.undetermined == ()
    # fixing the position alone: x_p' = v_p is then an equation, and v_p = 0 comes out
    only_x = trim(servo, {"P_s": p["P_s"], "F_g": p["F_g"]}, fix={"x_p": 0.1},
                  solve_for=["u_sv"])
    assert only_x.u["u_sv"] == pytest.approx(op.u["u_sv"], rel=1e-9)
    assert abs(only_x.x["v_Mp"]) < 1e-15
    # the plain steady state at exactly that input converges and leaves x_p free
    st = steady_state(servo, op.u, x_guess={"x_p": 0.1})
    assert st.x["P_CA"] == pytest.approx(op.x["P_CA"], rel=1e-8)
    assert st.undetermined == ("x_p",)
    # linearisation at the trimmed point takes the solved input from it
    lin = linearize(servo, op, outputs=["P_CA"])
    assert lin.u0["u_sv"] == op.u["u_sv"]
    ev = lin.eigenvalues()
    assert np.sum(np.abs(ev) < 1e-6) == 1  # the position integrator
    assert np.all(ev.real[np.abs(ev) >= 1e-6] < 0)
    # and it is a rest point: simulating from it, the piston stays put
    res = simulate(servo, 0.05, x0=op, inputs=op.u, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(res["v_Mp"])) < 1e-9
    assert abs(res["x_p"][-1] - 0.1) < 1e-10


def test_trim_servo_two_inputs_and_other_loads(servo):
    """Fix the sensor force too and solve for the load: F_g = F_Ks; other loads move P_A by
    dF/(A_1 + A_2), as the closed form says."""
    p = SERVO
    op = trim(servo, {"P_s": p["P_s"]}, fix={"v_Mp": 0.0, "x_p": 0.05, "F_Ks": 1500.0},
              solve_for=["u_sv", "F_g"])
    assert op.u["F_g"] == pytest.approx(1500.0, rel=1e-12)
    cf = servo_rest_closed_form(p, 1500.0)
    assert op.x["P_CA"] == pytest.approx(cf["pa"], rel=1e-9)
    assert op.x["I_Lc"] == pytest.approx(cf["i"], rel=1e-7)


def test_trim_servo_from_a_far_guess_and_the_nested_fallback(servo, monkeypatch):
    """Newton on the whole system is the first try; the nested solve (free states settled for
    a given current, the current by Brent's method) must reach the same point alone."""
    p = SERVO
    args = dict(fix={"v_Mp": 0.0, "x_p": 0.1}, solve_for=["u_sv"])
    direct = trim(servo, {"P_s": p["P_s"], "F_g": p["F_g"]}, **args)
    trim_module = importlib.import_module("lgraph.numerics.trim")

    calls = []
    real = trim_module._newton

    def first_fails(sys, y, *a, **k):
        if not calls:
            calls.append(1)
            return y, False, 0
        return real(sys, y, *a, **k)

    monkeypatch.setattr(trim_module, "_newton", first_fails)
    op = trim(servo, {"P_s": p["P_s"], "F_g": p["F_g"]}, **args,
              guess={"u_sv": 0.5, "P_CA": 6e6, "P_CB": 1e6})
    assert op.method == "nested"
    assert op.u["u_sv"] == pytest.approx(direct.u["u_sv"], rel=1e-9)
    assert op.x["P_CA"] == pytest.approx(direct.x["P_CA"], rel=1e-10)


# ------------------------------------------------------------------ servo from components
LPM = 1e-3 / 60
PS = 70e5
THETA = math.pi / 6


def component_servo(switching: str):
    """Supply, G761-class servovalve (static), cylinder with friction, force sensor, load on
    an incline: built from components only."""
    g = lgraph.LinearGraph("servo")
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    sv = Servovalve.from_datasheet("SV", {"P": "p", "T": "ground", "A": "a", "B": "b"},
                                   Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=PS, i_N=0.04,
                                   switching=switching)
    sv.add_to(g)
    cyl = Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2,
                   V_01=3e-5, V_02=3e-5, beta=1e9, M_p=5.0, B_p=1000.0, F_c=50.0, x="x_p")
    cyl.add_to(g)
    ForceSensor("FS", ["r", "l"], K_s=2e8, B_s=4.32e4).add_to(g)
    Mass("ML", ["l"], M=100.0).add_to(g)
    Gravity("Fg", ["l"], m=100.0, theta=THETA).add_to(g)
    return g, sv, cyl


@pytest.mark.parametrize("switching", ["piecewise", "smooth"])
def test_trim_component_servo_at_its_nominal_point(switching):
    """Rod at mid-stroke, at rest: with an ideal supply P_A + P_B = P_s (matched lands),
    A_1 P_A - A_2 P_B = m g sin(theta), and the current makes G_PA/G_PB = sqrt(P_A/(P_s-P_A))
    (the valve's own conductance functions, solved here by Brent's method)."""
    g, sv, cyl = component_servo(switching)
    m = compile(g.formulate(), backend="python")
    L = float(cyl.L)
    op = trim(m, fix={"v_cyl_M": 0.0, "x_p": L / 2}, solve_for=["i_sv"])
    A1, A2 = float(cyl.head_area), float(cyl.annulus_area)
    F = 100.0 * 9.81 * math.sin(THETA)
    pa = (F + A2 * PS) / (A1 + A2)
    assert op.x["P_cyl_C1"] == pytest.approx(pa, rel=1e-9)
    assert op.x["P_cyl_C2"] == pytest.approx(PS - pa, rel=1e-9)
    i = sp.Symbol("i")
    ratio = sp.lambdify(i, sv.conductance_PA(i) / sv.conductance_PB(i))
    want = math.sqrt(pa / (PS - pa))
    i_bias = brentq(lambda v: ratio(v) - want, -0.04, 0.04, xtol=1e-16, rtol=1e-14)
    assert op.u["i_sv"] == pytest.approx(i_bias, rel=1e-7)
    assert abs(op.u["i_sv"]) < 0.01 * 0.04  # a holding current is near null
    # the same point from far starts (a saturated valve, the chambers at supply and tank)
    for guess in ({"i_sv": 1.0}, {"P_cyl_C1": PS, "P_cyl_C2": 0.0}):
        far = trim(m, fix={"v_cyl_M": 0.0, "x_p": L / 2}, solve_for=["i_sv"], guess=guess)
        assert far.u["i_sv"] == pytest.approx(op.u["i_sv"], rel=1e-9)
    lin = linearize(m, op)
    assert lin.u0["i_sv"] == op.u["i_sv"]
    st = steady_state(m, op.u, x_guess={"x_p": L / 2})  # at exactly the bias current
    assert st.x["P_cyl_C1"] == pytest.approx(pa, rel=1e-9) and st.undetermined == ("x_p",)
    res = simulate(m, 0.05, x0=op, inputs=op.u, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(res["v_cyl_M"])) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("switching", ["smooth", "piecewise"])
def test_trim_paper_servo_with_lines_at_its_nominal_point(switching):
    """The paper's servo from components (supply line R-C-I, return line I-C-R), states under
    the paper's names: at rest at mid-stroke the bridge leakage Q drops R Q in each line, so
    P_v = P_s - R Q and P_r = R Q; with P_1 + P_2 = P_v + P_r and A_1 P_1 - A_2 P_2 = m g
    sin(theta) the pressures, the current (G_PA/G_PB = sqrt((P_1 - P_r)/(P_v - P_1))) and Q
    (the supply-side land flows) follow, the line resistance from Poiseuille's law."""
    from paper_servo import PAPER_NAMES, components_of, servo_graph

    eqs = servo_graph(switching=switching).formulate().rename(PAPER_NAMES)
    m = compile(eqs, backend="python")
    op = trim(m, {"P_s": PS}, fix={"v_p": 0.0, "x_p": 0.1}, solve_for=["i_sv"])
    sv = next(c for c in components_of(switching=switching) if isinstance(c, Servovalve))
    i = sp.Symbol("i")
    g_pa, g_pb = (sp.lambdify(i, e) for e in (sv.conductance_PA(i), sv.conductance_PB(i)))
    R = 128 * 0.02784 * 2.0 / (math.pi * 0.016**4)
    A1, A2 = math.pi * 0.05**2 / 4, math.pi * (0.05**2 - 0.035**2) / 4
    F = 100.0 * 9.81 * math.sin(THETA)

    def at(q):
        pv, pr = PS - R * q, R * q
        pa = (F + A2 * (pv + pr)) / (A1 + A2)
        pb = pv + pr - pa
        want = math.sqrt((pa - pr) / (pv - pa))
        cur = brentq(lambda v: g_pa(v) / g_pb(v) - want, -0.04, 0.04, xtol=1e-16, rtol=1e-14)
        leak = g_pa(cur) * math.sqrt(pv - pa) + g_pb(cur) * math.sqrt(pv - pb)
        return pa, pb, cur, leak

    q = brentq(lambda q: q - at(q)[3], 0.0, 1e-3, xtol=1e-18, rtol=1e-15)
    pa, pb, cur, _ = at(q)
    assert op.x["P_1"] == pytest.approx(pa, rel=1e-9)
    assert op.x["P_2"] == pytest.approx(pb, rel=1e-9)
    assert op.u["i_sv"] == pytest.approx(cur, rel=1e-7)
    assert op.x["Q_L1"] == pytest.approx(q, rel=1e-7)
    assert op.x["P_CL1"] == pytest.approx(PS - R * q, rel=1e-12)
    assert op.x["F_Ks"] == pytest.approx(F, rel=1e-12)
    assert op.undetermined == ()
