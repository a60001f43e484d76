"""Sensors (issue 5, item 2): lag, Padé transport delay, seeded noise, quantisation, and the
sampled sensor's exact whole-sample delay."""

import math

import numpy as np
import pytest

import lgraph
from lgraph.blocks import BlockError, Diagram, Ramp, SampledSensor, Sensor, Sine


def rc_plant():
    g = lgraph.LinearGraph("rc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g.formulate()


def measured(sensor_factory, source, T, **kw):
    d = Diagram("meas")
    plant = d.plant(rc_plant())
    d.connect(source, plant["V_s"])
    d.add(sensor_factory(plant))
    return d.build().simulate(T, parameters={"R": 1.0, "C": 0.01}, **kw)


def test_lag_on_a_plant_expression():
    """The current in R (an expression of the state and the input) through a 5 ms lag."""
    tau, lag = 0.01, 0.005
    res = measured(lambda p: Sensor("i", p.output("(V_s - V_C)/R", name="i_R"), lag=lag),
                   Ramp("v", 1.0), 0.1, rtol=1e-10, atol=1e-12)
    t = res.t
    i = tau * (1 - np.exp(-t / tau))  # RC ramp response: i = C dV_C/dt
    # y' = (i - y)/lag, from 0
    want = tau * (1 - (tau * np.exp(-t / tau) - lag * np.exp(-t / lag)) / (tau - lag))
    assert np.allclose(res["rc.i_R"], i, atol=1e-10)
    assert np.max(np.abs(res["i.y"] - want)) < 1e-9


def test_pade_delay_sensor_on_a_slow_sine():
    T = 0.004
    res = measured(lambda p: Sensor("v", p["V_Vs"], delay=T), Sine("s", 2.0, 4.0), 0.5,
                   rtol=1e-10, atol=1e-12)
    late = res.t > 0.05
    want = 2.0 * np.sin(2 * math.pi * 4.0 * (res.t[late] - T))
    # phase error of the order-3 Pade at w T = 0.1 rad is 5e-9 rad
    assert np.max(np.abs(res["v.y"][late] - want)) < 1e-6
    assert [s.name for s in Sensor("v", delay=T).states] == ["v.p1", "v.p2", "v.p3"]


def test_noise_is_seeded_band_limited_and_quantisation_rounds():
    def run(seed):
        return measured(lambda p: Sensor("n", p["V_C"], noise=0.1, noise_bandwidth=50.0,
                                         seed=seed, quantization=0.01),
                        Sine("s", 0.0, 1.0), 1.0, t_eval=np.linspace(0, 1, 1001)[:-1])

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a["n.y"], b["n.y"]) and not np.array_equal(a["n.y"], c["n.y"])
    noise = a["n.noise"]
    assert np.sqrt(np.mean(noise**2)) == pytest.approx(0.1, rel=1e-9)  # one period of 1 s
    spec = np.abs(np.fft.rfft(noise))
    assert np.max(spec[51:]) < 1e-9 * np.max(spec)  # nothing above 50 Hz
    y = a["n.y"]
    assert np.allclose(y / 0.01, np.round(y / 0.01))
    assert np.max(np.abs(y - noise)) <= 0.005 + 1e-12  # V_C = 0: the reading is the noise
    with pytest.raises(BlockError, match="noise_bandwidth"):
        Sensor("n", noise=0.1)


def test_sampled_sensor_delays_by_whole_samples_and_adds_white_noise():
    Ts = 1e-3

    def run(**kw):
        return measured(lambda p: SampledSensor("x", p["V_Vs"], sample_time=Ts, **kw),
                        Ramp("r", 10.0), 0.05, t_eval=np.arange(50) * Ts)

    res = run(delay=3e-3, quantization=1e-3)
    k = np.arange(50)
    want = np.where(k >= 3, 10.0 * (k - 3) * Ts, 0.0)
    assert np.allclose(res["x.y"], np.round(want / 1e-3) * 1e-3, atol=1e-12)
    n1, n2 = run(noise=0.5, seed=9)["x.y"], run(noise=0.5, seed=9)["x.y"]
    assert np.array_equal(n1, n2)
    e = n1 - 10.0 * k * Ts
    assert 0.3 < np.std(e) < 0.7 and abs(np.mean(e)) < 0.25
    with pytest.raises(BlockError, match="whole number of samples"):
        SampledSensor("x", sample_time=1e-3, delay=2.5e-3)
    lagged = run(lag=2e-3)["x.y"]
    a, y = math.exp(-Ts / 2e-3), 0.0
    for kk in range(50):
        y = a * y + (1 - a) * 10.0 * kk * Ts
        assert lagged[kk] == pytest.approx(y, abs=1e-12)
