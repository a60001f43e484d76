"""The prebuilt servo against the paper's physics written by hand here (not from the code):
state equations at random points, rest pressures from the bridge statics, the hydraulic mode
from the chamber stiffness, and the derived valve gains against the printed Eq. (21)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from scipy.optimize import brentq

import lgraph
from lgraph.numerics.modes import modes
from lgraph.systems.servo import ServoParameters, symbolic_equations
from lgraph.systems.servo.system import SERVO, SERVO_CONSTRAINED

P = ServoParameters()
LEAK = 3e-13  # a cross-port leakage, so that its terms are tested too


def g_pa(i, p=P):
    """Eq. (17), exact, with the saturation at +-i_N: main path for i > 0."""
    s = min(max(i, -p.i_N), p.i_N)
    return p.G_0 + p.K_m * max(s, 0.0) - p.K_l * max(-s, 0.0)


def g_pb(i, p=P):
    return g_pa(-i, p)


def ssqrt(x):
    return math.copysign(math.sqrt(abs(x)), x)


def hand_rhs(x, i, p=P, leak=LEAK):
    """Eqs. (6)-(14) from the paper's physics, lands R1 = P->A, R2 = P->B, R3 = B->T,
    R4 = A->T, P_p and P_T from the node balances Q_L1 = Q_R1 + Q_R2, Q_L2 = Q_R3 + Q_R4."""
    p_cl1, q_l1, q_l2, p_cl2, p1, p2, v_p, f_ks, v_l, x_p = x
    ga, gb = g_pa(i, p), g_pb(i, p)
    pp = brentq(lambda y: ga * ssqrt(y - p1) + gb * ssqrt(y - p2) - q_l1, -1e10, 1e10,
                xtol=1e-9, rtol=1e-15)
    pt = brentq(lambda y: ga * ssqrt(p2 - y) + gb * ssqrt(p1 - y) - q_l2, -1e10, 1e10,
                xtol=1e-9, rtol=1e-15)
    q1, q2, q3, q4 = ga * ssqrt(pp - p1), gb * ssqrt(pp - p2), ga * ssqrt(p2 - pt), \
        gb * ssqrt(p1 - pt)
    c1 = (p.V_01 + p.A_1 * x_p) / p.beta
    c2 = (p.V_02 + p.A_2 * (p.stroke - x_p)) / p.beta
    ql = leak * (p1 - p2)
    f_c = p.F_c * math.tanh(v_p / p.v_s)
    return np.array([
        ((p.P_s - p_cl1) / p.R_L1 - q_l1) / p.C_L1,
        (p_cl1 - pp) / p.I_L1,
        (pt - p_cl2) / p.I_L2,
        (q_l2 - p_cl2 / p.R_L2) / p.C_L2,
        (q1 - q4 - p.A_1 * v_p - ql) / c1,
        (q2 - q3 + p.A_2 * v_p + ql) / c2,
        (p.A_1 * p1 - p.A_2 * p2 - p.B_p * v_p - p.B_s * (v_p - v_l) - f_ks - f_c - p.F_gp)
        / p.M_p,
        p.K_s * (v_p - v_l),
        (f_ks + p.B_s * (v_p - v_l) - p.F_gL) / p.M_L,
        v_p,
    ])


@pytest.fixture(scope="module")
def servo_model():
    values = {**SERVO.values(), "G_in": LEAK}
    return lgraph.compile(symbolic_equations(), values, regularize=False, backend="python")


def test_names_are_the_papers():
    eqs = symbolic_equations()
    assert [s.name for s in eqs.states] == ["P_CL1", "Q_L1", "Q_L2", "P_CL2", "P_1", "P_2",
                                             "v_p", "F_Ks", "v_L", "x_p"]
    assert [z.name for z in eqs.algebraic_symbols] == ["P_R1", "P_R3"]
    assert len(eqs.algebraic) == 2  # two scalar node blocks
    outputs = {o.symbol.name for o in eqs.outputs}
    assert {"Q_R1", "Q_R2", "Q_R3", "Q_R4", "P_R2", "P_R4"} <= outputs


def test_rhs_equals_the_hand_derivation_at_random_points(servo_model):
    rng = random.Random(7)
    order = list(servo_model.states)
    assert order == ["P_CL1", "Q_L1", "Q_L2", "P_CL2", "P_1", "P_2", "v_p", "F_Ks", "v_L",
                     "x_p"]
    for _ in range(40):
        x = [rng.uniform(0.9, 1.0) * P.P_s, rng.uniform(-1, 1) * P.Q_N,
             rng.uniform(-1, 1) * P.Q_N, rng.uniform(0, 0.05) * P.P_s,
             rng.uniform(0.05, 0.95) * P.P_s, rng.uniform(0.05, 0.95) * P.P_s,
             rng.uniform(-0.2, 0.2), rng.uniform(-5e3, 5e3), rng.uniform(-0.2, 0.2),
             rng.uniform(0.01, 0.19)]
        i = rng.uniform(-1.2, 1.2) * P.i_N
        got = servo_model.rhs(0.0, x, {"P_s": P.P_s, "i_sv": i})
        want = hand_rhs(x, i)
        for k, (a, b) in enumerate(zip(got, want, strict=True)):
            assert a == pytest.approx(b, rel=1e-9, abs=1e-9 * _scale(k, x)), order[k]


def _scale(k, x):
    """Size of the terms of derivative k (for the absolute part of the tolerance)."""
    return [P.P_s / P.R_L1 / P.C_L1, P.P_s / P.I_L1, P.P_s / P.I_L2, P.P_s / P.R_L2 / P.C_L2,
            P.Q_N / P.C_1(), P.Q_N / P.C_2(), P.A_1 * P.P_s / P.M_p, P.K_s, 1e4 / P.M_L,
            1.0][k]


def _bias_closed_form(p: ServoParameters):
    """Ideal supply, blocked ports at rest: Q_R1 = Q_R4 and Q_R2 = Q_R3 give
    P_1 = P_s G_PA^2/(G_PA^2 + G_PB^2) and P_2 = P_s - P_1; the force balance
    A_1 P_1 - A_2 P_2 = (M_p + M_L) g sin(theta) then fixes P_1, and the piecewise-linear
    conductances give the current."""
    load = (p.M_p + p.M_L) * p.g * math.sin(p.theta)
    p1 = (load + p.A_2 * p.P_s) / (p.A_1 + p.A_2)
    q = math.sqrt(p1 / (p.P_s - p1))  # G_PA/G_PB
    if q < 1:  # negative current: G_PA = G_0 + K_l i, G_PB = G_0 - K_m i
        i = p.G_0 * (q - 1) / (p.K_l + q * p.K_m)
    else:
        i = p.G_0 * (q - 1) / (p.K_m + q * p.K_l)
    return p1, p.P_s - p1, i


@pytest.mark.parametrize("changes", [{}, {"M_L": 500.0, "theta_deg": 90.0},
                                     {"theta_deg": 0.0}, {"P_s": 14e6, "M_L": 50.0}])
def test_rest_pressures_and_bias_current_are_the_bridge_statics(changes):
    p = P.with_values(changes)
    p1, p2, i = _bias_closed_form(p)
    for ideal, rel in ((1.0, 1e-9), (0.0, 1e-4)):  # the lines drop the leakage flow a little
        settings = {**changes, "ideal_supply": ideal}
        model = lgraph.compile(SERVO.derive(settings), SERVO.values(settings),
                               backend="python")
        nom = SERVO.nominal_point(settings)
        op = lgraph.trim(model, nom.inputs, fix=dict(nom.fix), solve_for=list(nom.solve_for),
                         guess=dict(nom.guess))
        assert op.x["P_1"] == pytest.approx(p1, rel=rel)
        assert op.x["P_2"] == pytest.approx(p2, rel=rel)
        assert op.u["i_sv"] == pytest.approx(i, rel=10 * rel)
        assert op.x["F_Ks"] == pytest.approx(p.F_gL, rel=1e-9, abs=1e-6)


def test_hydraulic_mode_matches_the_chamber_stiffness():
    model = lgraph.compile(SERVO.derive(), SERVO.values(), backend="python")
    nom = SERVO.nominal_point()
    op = lgraph.trim(model, nom.inputs, fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    lin = lgraph.linearize(model, op)
    k_h = P.beta * (P.A_1**2 / (P.V_01 + P.A_1 * P.x_0)
                    + P.A_2**2 / (P.V_02 + P.A_2 * (P.stroke - P.x_0)))
    f_h = math.sqrt(k_h / (P.M_p + P.M_L)) / (2 * math.pi)
    pairs = [m for m in modes(lin.A, lin.states) if m.oscillatory and m.frequency_hz < 500]
    assert len(pairs) == 1
    assert pairs[0].frequency_hz == pytest.approx(f_h, rel=0.03)
    assert {s for s, _ in pairs[0].dominant} & {"P_1", "P_2"}


def test_constrained_variant_drops_the_load_equation():
    eqs = SERVO_CONSTRAINED.derive()
    names = [s.name for s in eqs.states]
    assert "v_L" not in names and "F_Ks" in names and eqs.order == 9
    model = lgraph.compile(eqs, SERVO_CONSTRAINED.values(), backend="python")
    nom = SERVO_CONSTRAINED.nominal_point()
    op = lgraph.trim(model, nom.inputs, fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    # the wall takes the sensor force: A_1 P_1 - A_2 P_2 = F_wall + M_p g sin(theta)
    force = P.A_1 * op.x["P_1"] - P.A_2 * op.x["P_2"]
    assert force == pytest.approx(2000.0 + P.F_gp, rel=1e-9)


def test_ideal_supply_is_the_controllers_view():
    eqs = symbolic_equations(ideal_supply=True)
    assert [s.name for s in eqs.states] == ["P_1", "P_2", "v_p", "F_Ks", "v_L", "x_p"]
    assert not eqs.algebraic


def test_derived_gains_equal_the_printed_eq_21_at_random_points():
    """Eq. (21) written here from the paper; K_m and K_l exchanged for i < 0 (text below
    Eq. 17)."""
    import sympy as sp

    from lgraph.systems.servo.report import derived_gains

    gains = derived_gains()
    rng = random.Random(3)
    values = {sp.Symbol(k): v for k, v in SERVO.values().items()}
    for tag, (km, kl) in (("i_sv > 0", (P.K_m, P.K_l)), ("i_sv < 0", (P.K_l, P.K_m))):
        for _ in range(10):
            p1, p2 = rng.uniform(0.05, 0.95) * P.P_s, rng.uniform(0.05, 0.95) * P.P_s
            x = rng.uniform(0.01, 0.19)
            a1c1, a2c2 = P.A_1 / P.C_1(x), P.A_2 / P.C_2(x)
            k_sv = km * (a1c1 * math.sqrt(P.P_s - p1) + a2c2 * math.sqrt(p2)) + \
                kl * (a1c1 * math.sqrt(p1) + a2c2 * math.sqrt(P.P_s - p2))
            k_svo = P.G_0 * (a1c1 * (math.sqrt(P.P_s - p1) - math.sqrt(p1))
                             + a2c2 * (math.sqrt(p2) - math.sqrt(P.P_s - p2)))
            point = {**values, sp.Symbol("P_1"): p1, sp.Symbol("P_2"): p2,
                     sp.Symbol("x_p"): x, sp.Symbol("P_s"): P.P_s}
            assert float(gains[tag]["K_sv"].xreplace(point)) == pytest.approx(k_sv, rel=1e-9)
            assert float(gains[tag]["K_svo"].xreplace(point)) == pytest.approx(k_svo,
                                                                               rel=1e-9)
