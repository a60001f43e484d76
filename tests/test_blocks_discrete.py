"""Discrete blocks (issue 5, item 4): zero-order hold, discretisation methods against their
recursions, unit delays, multi-rate timing, user difference equations."""

import math

import numpy as np
import pytest
from scipy.signal import cont2discrete

from lgraph.blocks import (
    PID,
    BlockError,
    Derivative,
    Diagram,
    Discrete,
    DiscreteFunction,
    DiscreteUserBlock,
    Gain,
    LowPass,
    RateLimiter,
    Sine,
    Step,
    Sum,
    TransferFunction,
    UnitDelay,
    ZeroOrderHold,
)


def sampled(block, source, T, t_eval):
    d = Diagram("d")
    d.connect(source, block)
    return d.build().simulate(T, t_eval=t_eval, rtol=1e-10, atol=1e-12)


def test_zoh_discretisation_of_a_lowpass_is_exact_at_the_samples_for_a_step():
    tau, Ts = 0.05, 0.01
    blk = Discrete(LowPass("f", tau), Ts, method="zoh")
    t = np.arange(0, 30) * Ts
    res = sampled(blk, Step("s", 1.0), 0.3, t)
    # y_k = x_k, the continuous filter state at t_k (input held = 1)
    assert np.allclose(res["f.y"], 1 - np.exp(-t / tau), atol=1e-12)
    assert res["f.x"][-1] == pytest.approx(1 - math.exp(-0.3 / tau), abs=1e-12)


@pytest.mark.parametrize("method, scipy_name", [("tustin", "bilinear"), ("euler", "euler"),
                                                 ("backward", "backward_diff")])
def test_linear_discretisations_follow_their_state_space_recursion(method, scipy_name):
    Ts = 0.02
    tf = TransferFunction("g", [1.0, 3.0], [1.0, 2.0, 5.0])
    blk = Discrete(tf, Ts, method=method)
    t = np.arange(0, 40) * Ts
    res = sampled(blk, Sine("s", 1.0, 1.3), 0.8, t)
    A, B, C, D = (np.array(m.tolist(), dtype=float) for m in tf.linear_form())
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), Ts, method=scipy_name)
    x = np.zeros(2)
    ys = []
    for tk in t:
        u = np.array([math.sin(2 * math.pi * 1.3 * tk)])
        ys.append((Cd @ x + Dd @ u)[0])
        x = Ad @ x + Bd @ u
    assert np.allclose(res["g.y"], ys, atol=1e-12)


def test_nonlinear_blocks_run_by_forward_euler():
    Ts = 0.01
    blk = Discrete(RateLimiter("rl", 10.0, tau=0.05), Ts)
    assert blk.method == "euler"
    t = np.arange(0, 20) * Ts
    res = sampled(blk, Step("s", 1.0), 0.2, t)
    x, ys = 0.0, []
    for _ in t:
        ys.append(x)
        x += Ts * min(max((1.0 - x) / 0.05, -10.0), 10.0)
    assert np.allclose(res["rl.y"], ys, atol=1e-14)
    with pytest.raises(BlockError, match="needs a linear time-invariant block"):
        Discrete(RateLimiter("rl", 1.0), Ts, method="tustin")
    with pytest.raises(BlockError, match="exact input derivatives"):
        Discrete(Derivative("d"), Ts)
    with pytest.raises(BlockError, match="sample_time must be > 0"):
        Discrete(LowPass("f", 1.0), 0.0)


def test_unit_delay_accumulator_breaks_the_loop():
    """y_k = u_k + y_(k-1): a running sum, through a delay in the loop."""
    Ts = 0.1
    d = Diagram("acc")
    s = Sum("s", "++")
    z = UnitDelay("z", sample_time=Ts)
    h = ZeroOrderHold("h", sample_time=Ts)
    d.connect(Step("one", 1.0), h)
    d.connect(h, s["u1"])
    d.connect(z, s["u2"])
    d.connect(s, z)
    res = d.build().simulate(0.55, t_eval=np.arange(6) * Ts)
    assert res["s.y"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert res["z.y"].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_multirate_sample_instants_and_offsets():
    d = Diagram("rates")
    fast = ZeroOrderHold("fast", sample_time=0.01)
    slow = ZeroOrderHold("slow", sample_time=0.05, offset=0.02)
    src = Sine("s", 1.0, 3.0)
    d.connect(src, fast, slow)
    t = np.linspace(0, 0.2, 201)
    res = d.build().simulate(0.2, t_eval=t)
    k_fast = np.floor(t / 0.01 + 1e-9) * 0.01
    assert np.allclose(res["fast.y"], np.sin(6 * math.pi * k_fast), atol=1e-12)
    k_slow = np.floor((t - 0.02) / 0.05 + 1e-9) * 0.05 + 0.02
    want = np.where(t < 0.02, 0.0, np.sin(6 * math.pi * k_slow))
    assert np.allclose(res["slow.y"], want, atol=1e-12)


def test_discrete_user_block_and_function_block():
    Ts = 0.1
    d = Diagram("du")
    avg = DiscreteUserBlock("avg", sample_time=Ts, inputs=["u"], states={"p": 0.0},
                            update={"p": "u"}, outputs={"y": "a*(u + p)/2"})
    cnt = DiscreteFunction("cnt", sample_time=Ts, outputs=["n"], states={"k": 0.0},
                           output=lambda t, x, u: [x[0]], update=lambda t, x, u: [x[0] + 1])
    d.connect(Step("s", 1.0, time=0.15), avg)
    d.add(cnt)
    cl = d.build()
    assert cl.parameters == ("a",)
    res = cl.simulate(0.45, parameters={"a": 4.0}, t_eval=np.arange(5) * Ts)
    assert res["avg.y"].tolist() == [0.0, 0.0, 2.0, 4.0, 4.0]
    assert res["cnt.n"].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert res["cnt.k"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]  # state after the update


def test_a_continuous_pid_can_be_discretised_generically():
    """Discrete(PID) by Euler equals the hand-written forward-Euler PI recursion."""
    Ts = 0.01
    assert Discrete(PID("c", 2.0, 5.0), Ts).method == "tustin"  # linear: Tustin by default
    c = Discrete(PID("c", 2.0, 5.0), Ts, method="euler")
    t = np.arange(0, 10) * Ts
    res = sampled(c, Step("s", 1.0), 0.1, t)
    integral, ys = 0.0, []
    for _ in t:
        ys.append(2.0 + integral)
        integral += Ts * 5.0
    assert np.allclose(res["c.u"], ys, atol=1e-12)
    g = Gain("g", 2.0)
    assert Discrete(g, Ts).feedthrough() == {"y": {"u"}}


def test_shell_integration_with_an_implicit_solve_ivp_method():
    d = Diagram("m")
    f = LowPass("f", 0.02)
    h = ZeroOrderHold("h", sample_time=0.01)
    d.connect(Step("s", 1.0), h)
    d.connect(h, f)
    cl = d.build()
    t = np.linspace(0, 0.1, 11)
    a = cl.simulate(0.1, t_eval=t, rtol=1e-10, atol=1e-12)
    b = cl.simulate(0.1, t_eval=t, method="Radau", rtol=1e-10, atol=1e-12)
    assert np.allclose(a["f.y"], 1 - np.exp(-t / 0.02), atol=1e-9)
    assert np.allclose(b["f.y"], a["f.y"], atol=1e-8)
