"""Beyond the paper (issue 24): ``model_based_full``, the force law generated from the view with
measured port pressures, and the study that removes one effect at a time
(``lgraph.systems.servo.effects``)."""

import math

import numpy as np
import pytest
import sympy as sp

from lgraph.systems.servo.force_control import servo_force_law
from lgraph.systems.servo.full_control import SWITCHES, friction_slope, full_force_law
from lgraph.systems.servo.parameters import ServoParameters


@pytest.fixture(scope="module", autouse=True)
def _command_backend():
    """Numba when installed, as ``lgraph reproduce`` runs (see tests/test_reproduce.py)."""
    mp = pytest.MonkeyPatch()
    mp.delenv("LGRAPH_BACKEND", raising=False)
    yield
    mp.undo()


def _expr(block):
    return block.outputs["i"][0]


def _points(rng, n):
    p = ServoParameters()
    for _ in range(n):
        P_s = p.P_s * rng.uniform(0.95, 1.0)
        yield {"F_d": rng.uniform(-3e3, 3e3), "F_d_rate": rng.uniform(-1e4, 1e4),
               "P_1": rng.uniform(0.2, 0.8) * P_s, "P_2": rng.uniform(0.2, 0.8) * P_s,
               "P_s": P_s, "x_p": rng.uniform(0.05, 0.15), "v_p": rng.uniform(-0.05, 0.05),
               "F_s": rng.uniform(-3e3, 3e3), "K_F": 100.0, "M_L_c": 100.0,
               "F_gL_c": 490.5, "B_p_c": 1000.0,
               "P_p": P_s * rng.uniform(0.9, 1.0), "P_T": P_s * rng.uniform(0.0, 0.05)}


def _value(expr, point, switches):
    sub = {s: point.get(s.name.split(".")[-1], switches.get(s.name)) for s in expr.free_symbols}
    assert None not in sub.values(), sorted(s.name for s, v in sub.items() if v is None)
    return float(expr.xreplace(sub))


@pytest.mark.parametrize("free_motion", [False, True])
def test_full_law_with_its_switches_off_is_the_papers_generated_law(free_motion):
    """Generated from a different view (the valve's ports on sources P_p, P_T), the law with
    the port pressures replaced by P_s and 0 and the friction terms off is the paper's law,
    generated from the view P_p = P_s, P_T = 0, at random states (independent derivations of
    the same F_p')."""
    full = _expr(full_force_law("mbfc", free_motion=free_motion))
    paper = _expr(servo_force_law("mbfc", free_motion=free_motion, velocity_term=True))
    off = {**dict.fromkeys(SWITCHES, 0.0), "full_velocity": 1.0}
    rng = np.random.default_rng(24)
    for point in _points(rng, 40):
        assert _value(full, point, off) == pytest.approx(_value(paper, point, {}), rel=1e-9,
                                                          abs=1e-12)


def test_measured_port_pressures_change_the_command_as_the_valve_gain_says():
    """With the ports measured, a lower inlet pressure P_p (the supply line's drop) asks for
    more current on the P -> A side: the command scales like 1/sqrt(P_p - P_1) (the valve's
    square-root land, i_sv > 0, no force rate other than the K_sv term)."""
    law = _expr(full_force_law("mbfc"))
    on = dict.fromkeys(SWITCHES, 1.0) | {"full_velocity": 0.0}
    p = ServoParameters()
    base = {"F_d": 2100.0, "F_d_rate": 0.0, "P_1": 0.5 * p.P_s, "P_2": 0.5 * p.P_s,
            "P_s": p.P_s, "x_p": p.x_0, "v_p": 0.0, "F_s": 2000.0, "K_F": 100.0,
            "P_T": 0.0}
    i_hi = _value(law, base | {"P_p": p.P_s}, on)
    i_lo = _value(law, base | {"P_p": 0.9 * p.P_s}, on)
    assert i_hi > 0 and i_lo > i_hi
    # the ratio of the commands is the ratio of the (leakage-free) land flows' square roots,
    # to within the valve's null leakage
    expected = math.sqrt((p.P_s - base["P_1"]) / (0.9 * p.P_s - base["P_1"]))
    assert i_lo / i_hi == pytest.approx(expected, rel=0.02)


def test_friction_slope_is_the_derivative_of_the_graphs_friction_law():
    p = ServoParameters()
    slope = friction_slope(p)
    v = sp.Symbol("v_p")
    for x in (-3e-3, -1e-4, 0.0, 5e-4, 2e-3):
        h = 1e-8
        fd = p.F_c * (math.tanh((x + h) / p.v_s) - math.tanh((x - h) / p.v_s)) / (2 * h)
        assert float(slope.subs(v, x)) == pytest.approx(fd, rel=1e-6)


@pytest.mark.slow
def test_model_based_full_tracks_fig6b_within_the_issues_bounds_at_1_2_and_4_mm():
    """Issue 24's acceptance: amplitude ratio within 0.03 of 1 and phase within 3 deg at every
    frequency 1-10 Hz, at 2 mm and 1 mm, and at 4 mm up to 6 Hz (above, the valve current
    saturates at +-i_N); the paper's model_based stays short of it (below 0.93 at 3 Hz)."""
    from lgraph.systems.servo.figures import FIG6B_FREQUENCIES, tracking

    p = ServoParameters()
    for x_a in (0.002, 0.001, 0.004):
        r = tracking("model_based_full", p, x_a=x_a, frequencies=FIG6B_FREQUENCIES)
        for f, ratio, phase, sat in zip(FIG6B_FREQUENCIES, r["amplitude_ratio"],
                                        r["phase_deg"], r["saturated_fraction"], strict=True):
            if x_a == 0.004 and f >= 7.0:
                # the valve current saturates: the valve cannot pass the flow (see
                # docs/reproduction.md); the bound holds wherever it does not
                assert sat > 0.0 and ratio < 0.97, (x_a, f, ratio, sat)
                continue
            assert sat == 0.0, (x_a, f, sat)
            assert abs(ratio - 1) < 0.03 and abs(phase) < 3.0, (x_a, f, ratio, phase)
    mb = tracking("model_based", p, x_a=0.002, frequencies=(3.0,))
    assert mb["amplitude_ratio"][0] < 0.93


@pytest.mark.slow
def test_effects_put_the_deficit_on_coulomb_friction_and_the_lines():
    """The study behind docs/reproduction.md, at two frequencies: the Coulomb friction is the
    largest share of the model-based deficit at 3 Hz, the line inertance grows with
    frequency, the piston mass and the sensor damping change the ratio by less than 1 %;
    and in Fig. 5a the Coulomb friction is what leaves tau above 1/K_F."""
    from lgraph.systems.servo.effects import effects

    m = effects(frequencies=(3.0, 10.0))
    r = {k: v["amplitude_ratio"] for k, v in m["fig6b"].items()}
    nominal = r["nominal"]
    gain = {k: [a - b for a, b in zip(v, nominal, strict=True)] for k, v in r.items()}
    assert gain["no_coulomb"][0] > 0.05
    assert gain["no_coulomb"][0] > gain["no_line_inertance"][0] > 0
    assert gain["no_line_inertance"][1] > gain["no_line_inertance"][0]
    assert gain["ports_measured"][1] > 0.04
    for k in ("no_piston_mass", "no_sensor_damping"):
        assert max(abs(g) for g in gain[k]) < 0.01, k
    # every switch off but the velocity term: the paper's law, run through the other loop
    assert r["paper_law"] == pytest.approx(nominal, abs=2e-4)
    assert all(abs(x - 1) < 0.03 for x in r["full"])
    tau = {k: v["tau"] for k, v in m["fig5a"].items()}
    assert tau["nominal"] - 0.01 > 2e-5
    assert abs(tau["no_coulomb"] - 0.01) < 0.2 * (tau["nominal"] - 0.01)


def test_law_full_refuses_the_options_it_would_ignore():
    from lgraph.blocks import BlockError
    from lgraph.systems.servo.loops import constrained_force_loop

    with pytest.raises(BlockError) as err:
        constrained_force_loop(law="full", feedback="pressure", velocity_term=True)
    text = str(err.value)
    assert "feedback='pressure'" in text and "velocity_term=True" in text  # both, at once
    assert "full_velocity" in text
    with pytest.raises(BlockError, match=r"ideal_supply=True.*feedback='pressure'"):
        constrained_force_loop(law="full", feedback="pressure", ideal_supply=True)
