"""Library blocks (issue 5, item 3) in signal-only diagrams, against closed-form responses:
static blocks, filters, derivatives, integrator with limits, rate limiter, transfer functions,
Padé delay, and the PID's anti-windup laws."""

import math

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.blocks import (
    PD,
    PID,
    BlockError,
    Constant,
    DeadZone,
    Delay,
    Derivative,
    Diagram,
    FilteredDerivative,
    Gain,
    Integrator,
    LowPass,
    Product,
    Ramp,
    RateLimiter,
    Saturation,
    Sine,
    Step,
    Sum,
    TransferFunction,
    pade,
)


def chain(*blocks, source):
    """source -> blocks[0] -> blocks[1] ...; returns the built closed loop."""
    d = Diagram("chain")
    prev = source
    for b in blocks:
        d.connect(prev, b)
        prev = b
    return d.build()


def run(cl, T, **kw):
    return cl.simulate(T, rtol=1e-10, atol=1e-12, **kw)


def test_static_blocks_on_a_sine():
    d = Diagram("static")
    s = Sine("s", 2.0, 1.0)
    c = Constant("c", 0.5)
    blocks = {
        "gain": Gain("gain", -3.0),
        "sat": Saturation("sat", -1.0, 1.5),
        "dz": DeadZone("dz", -0.5, 1.0),
    }
    for b in blocks.values():
        d.connect(s, b)
    summ, prod = Sum("sum", {"a": "+", "b": "-"}), Product("prod", "*/")
    d.connect(s, summ["a"], prod["u1"])
    d.connect(c, summ["b"], prod["u2"])
    res = run(d.build(), 1.0)
    u = 2.0 * np.sin(2 * math.pi * res.t)
    assert np.allclose(res["gain.y"], -3 * u)
    assert np.allclose(res["sat.y"], np.clip(u, -1.0, 1.5))
    assert np.allclose(res["dz.y"], np.where(u > 1.0, u - 1.0, np.where(u < -0.5, u + 0.5, 0.0)))
    assert np.allclose(res["sum.y"], u - 0.5)
    assert np.allclose(res["prod.y"], u / 0.5)


def test_static_block_argument_errors():
    with pytest.raises(BlockError, match=r"lower \(1\.0+\) must be below upper"):
        Saturation("s", 1.0, -1.0)
    with pytest.raises(BlockError, match="signs"):
        Sum("s", "+*")
    with pytest.raises(BlockError, match="2 values for a signal of size 3"):
        Gain("g", [1.0, 2.0], size=3)
    with pytest.raises(BlockError, match="tau must be > 0"):
        LowPass("f", 0.0)


def test_lowpass_filtered_derivative_and_ideal_derivative():
    tau = 0.05
    d = Diagram("filters")
    ramp = Ramp("r", 3.0)
    lp, fd, dd = LowPass("lp", tau, gain=2.0), FilteredDerivative("fd", tau), Derivative("dd")
    d.connect(ramp, lp, fd, dd)
    res = run(d.build(), 0.5)
    t = res.t
    # lp: tau y' = 2 u - y with u = 3 t
    assert np.allclose(res["lp.y"], 6 * (t - tau * (1 - np.exp(-t / tau))), atol=1e-9)
    assert np.allclose(res["fd.y"], 3 * (1 - np.exp(-t / tau)), atol=1e-8)
    assert np.allclose(res["dd.y"][1:], 3.0)  # exact derivative of the ramp


def test_integrator_of_a_sine_and_its_limits():
    w = 2 * math.pi
    d = Diagram("int")
    s = Sine("s", 1.0, 1.0)
    free = Integrator("free", gain=2.0, initial=0.5)
    lim = Integrator("lim", upper=0.2, lower=-0.1)
    d.connect(s, free, lim)
    res = run(d.build(), 1.0, max_step=1e-3)
    t = res.t
    assert np.allclose(res["free.y"], 0.5 + 2 * (1 - np.cos(w * t)) / w, atol=1e-9)
    y = res["lim.y"]
    assert y.max() == pytest.approx(0.2, abs=1e-6) and y.min() == pytest.approx(-0.1, abs=1e-6)
    t_hit = math.acos(1 - 0.2 * w) / w  # (1 - cos wt)/w reaches 0.2
    held = (t > t_hit + 0.01) & (t < 0.5)
    assert np.allclose(y[held], 0.2, atol=1e-6)
    # after the input turns negative at t = 0.5 it integrates down from the limit
    down = 0.2 + (np.cos(w * 0.5) - np.cos(w * t)) / w
    later = t > 0.5
    assert np.allclose(y[later], np.maximum(down[later], -0.1), atol=1e-5)


def test_rate_limiter_follows_a_step_at_its_slope():
    rl = RateLimiter("rl", 2.0, -5.0, tau=1e-3)
    cl = chain(rl, source=Step("s", 1.0, time=0.1))
    res = run(cl, 1.0)
    t, y = res.t, res["rl.y"]
    ramp = (t > 0.1) & (t < 0.1 + (1 - 2e-3) / 2)
    assert np.allclose(y[ramp], 2.0 * (t[ramp] - 0.1), atol=1e-7)
    assert y[-1] == pytest.approx(1.0, abs=1e-9)
    assert np.max(np.diff(y) / np.diff(t)) < 2.0 + 1e-6


def test_transfer_function_step_responses():
    d = Diagram("tf")
    s = Step("s", 1.0)
    g2 = TransferFunction("g2", [1.0], [1.0, 2.0, 1.0])          # 1/(s+1)^2
    lead = TransferFunction("lead", [2.0, 1.0], [0.5, 1.0])      # (2 s + 1)/(0.5 s + 1)
    d.connect(s, g2, lead)
    res = run(d.build(), 3.0)
    t = res.t
    assert np.allclose(res["g2.y"], 1 - (1 + t) * np.exp(-t), atol=1e-9)
    # (2 s + 1)/(0.5 s + 1) step: 1 + 3 exp(-2 t)
    assert np.allclose(res["lead.y"], 1 + 3 * np.exp(-2 * t), atol=1e-9)
    with pytest.raises(BlockError, match="proper"):
        TransferFunction("bad", [1.0, 0.0, 0.0], [1.0, 1.0])


def test_pade_delay_frequency_response_and_time_response():
    T = 0.01
    num, den = pade(sp.Symbol("T"), 3)
    assert len(num) == len(den) == 4 and num[-1] == den[-1] == 1
    d = Delay("dl", T, order=3)
    nums, dens = [float(c) for c in d.num], [float(c) for c in d.den]
    for w in (10.0, 100.0, 300.0):
        h = np.polyval(nums, 1j * w) / np.polyval(dens, 1j * w)
        assert abs(h) == pytest.approx(1.0, abs=1e-12)
        err = abs(np.degrees(np.angle(h * np.exp(1j * w * T))))
        assert err < (0.9 if w <= 3 / T else 90)
    # a slow sine comes out delayed by T
    f = 5.0
    res = run(chain(Delay("dl", T), source=Sine("s", 1.0, f)), 0.6)
    late = res.t > 0.1
    want = np.sin(2 * math.pi * f * (res.t[late] - T))
    assert np.max(np.abs(res["dl.y"][late] - want)) < 1e-5


def first_order_integrator_plant():
    """x' = u (a capacitor of 1 F charged by a current source)."""
    g = lgraph.LinearGraph("int")
    g.add_through_source("S", "electrical", ("ground", "a"), "u")
    g.add_A("C", "electrical", ("a", "ground"), 1)
    return g.formulate()


def pi_loop(anti_windup, T=2.0):
    """PI on x' = u, u saturated at +-1, set point 5: saturated for about 5 s."""
    d = Diagram("pi")
    plant = d.plant(first_order_integrator_plant())
    c = PID("c", 2.0, 1.0, lower=-1.0, upper=1.0, anti_windup=anti_windup, tracking=0.5,
            derivative_on="measurement")
    d.connect(Constant("r", 5.0), c["r"])
    d.connect(plant["V_C"], c["y"])
    d.connect(c, plant["u"])
    return run(d.build(), T)


@pytest.mark.parametrize("mode", [None, "clamping", "back_calculation"])
def test_pid_anti_windup_laws_while_saturated(mode):
    res = pi_loop(mode)
    t, integral = res.t, res["c.I"]
    assert np.allclose(res["c.u"], 1.0)            # saturated throughout
    assert np.allclose(res["V_C"], t, atol=1e-8)   # x' = 1
    if mode is None:       # I' = ki e: the integral winds up
        assert np.allclose(integral, 5 * t - t**2 / 2, atol=1e-7)
    elif mode == "clamping":  # conditional integration: frozen
        assert np.max(np.abs(integral)) < 1e-12
    else:
        # I' = ki e + (u - v)/Tt with v = kp e + I: I' = e - 2 (2 e + I - 1); e = 5 - t
        from scipy.integrate import solve_ivp
        sol = solve_ivp(lambda s, y: [(5 - s) - 2 * (2 * (5 - s) + y[0] - 1)], (0, t[-1]), [0.0],
                        t_eval=t, rtol=1e-11, atol=1e-12)
        assert np.allclose(integral, sol.y[0], atol=1e-7)


def test_pd_and_pid_equations():
    pd = PD("pd", "K_p", "K_d", tau="T_f")
    e, x = pd.input_symbols("e")[0], pd.states[0]
    K_p, K_d, T_f = sp.symbols("K_p K_d T_f")
    assert pd.outputs["u"][0] - (K_p * e + K_d * (e - x) / T_f) == 0
    assert pd.rhs[0] == (e - x) / T_f
    pid = PID("pid", 1.0, 2.0)
    assert [s.name for s in pid.states] == ["pid.I"]
    assert pid.feedthrough() == {"u": {"e"}}
    with pytest.raises(BlockError, match="anti_windup"):
        PID("p", 1.0, 1.0, anti_windup="yes")
