"""The paper's controllers on the prebuilt servo: the force law gives Eq. (29), the motion loop
Eq. (33), where the paper's assumptions hold; on the full plant the time constant is near
1/K_F."""

import math

import numpy as np
import pytest

from lgraph.systems.servo import ServoParameters
from lgraph.systems.servo.figures import FIG6A_CASES, STEP, crossing_time, held
from lgraph.systems.servo.loops import compiled, loop_values


def test_generated_force_law_gives_an_exact_exponential_error_on_the_ideal_supply_plant():
    """Pressure feedback (the generated law verbatim) on the plant without lines, the
    controller's model equal to the plant (no leakage G_in = 0 in both): e_F = F_d - F_p
    obeys e_F' = -K_F e_F (the command drives the valve current directly)."""
    _spec, model = compiled("constrained-pressure-ideal")
    p = ServoParameters()
    m = model.with_parameters(loop_values(p))
    x0 = held(p, STEP[0], lines=False)
    res = m.simulate(0.3, x0=x0, t_eval=3001, rtol=1e-10,
                     atol={"default": 1e-9, "P_1": 1e-3, "P_2": 1e-3, "F_Ks": 1e-6})
    F_p = p.A_1 * res["P_1"] - p.A_2 * res["P_2"]
    t, ts = res.t, STEP[2]
    before = F_p[t < ts][-1]
    assert abs(before - STEP[0]) < 1e-3  # settled on F_d = 2000 N before the step
    w = t > ts
    e = res["F_d.y"][w] - F_p[w]
    e0 = STEP[1] - before
    want = e0 * np.exp(-100.0 * (t[w] - ts))
    assert np.max(np.abs(e - want)) < 1e-4 * e0
    assert np.max(np.abs(res["mbfc.i"])) < p.i_N  # never saturated: the law is exact


def test_time_constant_on_the_full_plant_with_lines_is_within_20_percent_of_1_over_K_F():
    """Load-cell feedback (Eq. 27) on the full plant: lines, valve inlet below P_s, piston
    mass between cylinder and sensor. The 63 % time of the sensor force is within 20 % of
    1/K_F = 10 ms."""
    spec, model = compiled("constrained")
    p = ServoParameters()
    res = model.simulate(0.4, x0=held(p, STEP[0]), t_eval=4001)
    f0, f1, ts = STEP
    tau = crossing_time(res.t, res[spec.force], f0 + (1 - math.exp(-1)) * (f1 - f0), ts) - ts
    assert tau == pytest.approx(0.01, rel=0.2)
    assert abs(res[spec.force][-1] - f1) < 1.0  # steady state exact (force feedback)


def test_motion_loop_gives_the_second_order_error_of_Eq_33_where_the_assumptions_hold():
    """Eq. (33) assumes the force tracks exactly, the piston mass is negligible beside the load
    (M_L + M_p = M_L) and friction is viscous only. On the ideal-supply plant with a light
    piston (0.05 kg), no Coulomb friction, the controller knowing the load, and the sensor
    force starting at F_d(0): from e(0) = 0, e'(0) = -v_d(0) (the rod starts at rest) the
    position error is e(t) = -v_d(0) t exp(-10 t) (K_P = 100, K_V = 20, critical damping), to
    5 % of its peak (measured: 2.3 %, the force loop's finite bandwidth K_F = 100 1/s)."""
    _spec, model = compiled("model_based-ideal")
    p = ServoParameters(M_p=0.05, F_c=0.0)
    x_a, f = 0.005, 0.5
    m = model.with_parameters(loop_values(p, x_a=x_a, f_d=f))
    v0 = x_a * 2 * math.pi * f
    F_d0 = p.M_L * 20.0 * v0 + p.F_gL  # Eq. (32) at t = 0: M_L K_V v_d(0) + F_gL
    res = m.simulate(1.0, x0=held(p, F_d0, lines=False), t_eval=2001)
    e = res["x_p"] - res["x_d.y"]
    want = -v0 * res.t * np.exp(-10.0 * res.t)
    peak = v0 / (10 * math.e)
    assert np.max(np.abs(e - want)) < 0.05 * peak


def test_pd_asks_the_load_cell_for_the_load_weight_only_and_holds_it_without_offset():
    """The PD's desired force is a load-cell force: at rest the cell carries the load's weight
    along the axis (the piston's weight is carried by the chamber pressures), so its gravity
    term is ``M_L g sin(theta)`` of the nominal load, and the PD loop's rest on the nominal
    plant with ``x_d = x_0`` has the rod at ``x_0`` (with the piston's weight added it rests
    ``M_p g sin(theta) / k_p = 2.3 mm`` away)."""
    import lgraph

    p = ServoParameters()
    v = loop_values(p, x_a=0.0)
    assert v["F_g_nom"] == pytest.approx(p.F_gL, rel=1e-12)
    _spec, model = compiled("pd")
    m = model.with_parameters(v)
    op = lgraph.steady_state(m.model, m.input_signals, x_guess=held(p, p.F_gL), hold=())
    assert abs(op.x["x_p"] - p.x_0) < 1e-6
    assert op.x["F_Ks"] == pytest.approx(p.F_gL, abs=1e-3)


def test_pd_uses_the_nominal_load_whatever_the_plant_carries():
    """The PD does not know the load: in every Fig. 6a case its parameters, the acceleration
    estimate's ``M_L_c``, ``F_gL_c`` included, are the nominal load's (100 kg, 30 deg); the
    model-based controller's are the plant's."""
    from lgraph.systems.servo.figures import motion_values

    nominal = ServoParameters()
    keys = ("M_L_c", "F_gL_c", "B_p_c", "k_p", "k_d", "F_g_nom", "K_F", "p_s_c")
    want = {k: loop_values(nominal)[k] for k in keys}
    assert want["M_L_c"] == 100.0 and want["F_gL_c"] == pytest.approx(nominal.F_gL)
    for M_L, th in FIG6A_CASES:
        plant = ServoParameters(M_L=M_L, theta_deg=th)
        pd = motion_values("pd", plant, x_a=0.02, f_d=1.0)
        assert {k: pd[k] for k in keys} == pytest.approx(want), (M_L, th)
        assert pd["M_L"] == M_L  # the plant's own load is still the plant's
        mb = motion_values("model_based", plant, x_a=0.02, f_d=1.0)
        assert mb["M_L_c"] == M_L and mb["F_gL_c"] == pytest.approx(plant.F_gL)


def _step_tau(name):
    spec, model = compiled(name)
    p = ServoParameters()
    res = model.simulate(0.4, x0=held(p, STEP[0]), t_eval=4001)
    f0, f1, ts = STEP
    return crossing_time(res.t, res[spec.force], f0 + (1 - math.exp(-1)) * (f1 - f0), ts) - ts


def test_fig5a_loop_runs_eq_27_as_printed_and_the_full_law_beside_it():
    """The paper's Eq. (27) assumes the constrained rod does not move (v_p = 0) and has no
    ``A_p v_p / K_sv`` term; the rod moves by the sensor's deflection, so the law as derived
    keeps it. The Fig. 5a loop ("constrained") runs the printed law: no v_p in it, and on the
    nominal full plant the 63.2 % time of the 2 -> 4 kN step is 11.26 ms (measured on an
    independent model, issue 24) within 2 %; the derived law ("constrained-full") 10.03 ms."""
    from lgraph.systems.servo.force_control import servo_force_law

    assert _step_tau("constrained") == pytest.approx(0.01126, rel=0.02)
    printed = servo_force_law("mbfc", velocity_term=False)
    assert "mbfc.v_p" not in {s.name for s in printed.outputs["i"][0].free_symbols}
    assert "v_p" not in [p.name for p in printed.input_ports]
    full = servo_force_law("mbfc")
    assert "mbfc.v_p" in {s.name for s in full.outputs["i"][0].free_symbols}
    assert _step_tau("constrained-full") == pytest.approx(0.01003, rel=0.02)
