"""Sources (issue 5, item 1): values and exact derivatives against closed forms, the random
signal's reproducibility and band limit, tables from CSV, sources as simulation signals."""

import math

import numpy as np
import pytest

import lgraph
from lgraph.blocks import (
    BlockError,
    Chirp,
    Constant,
    FunctionSource,
    Multisine,
    Ramp,
    RandomSignal,
    Sine,
    Source,
    Step,
    TableSource,
)
from lgraph.numerics import Signal, compile, simulate

TS = np.linspace(-0.3, 2.7, 37)


def numeric_derivative(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_sine_value_and_exact_derivatives():
    A, f, ph, c = 0.02, 1.5, 0.3, -0.1
    s = Sine("xd", A, f, phase=ph, offset=c)
    w = 2 * math.pi * f
    for t in TS:
        assert s.value(t) == pytest.approx(c + A * math.sin(w * t + ph), abs=1e-15)
        assert s.derivative(t) == pytest.approx(A * w * math.cos(w * t + ph), abs=1e-14)
        assert s.derivative(t, 2) == pytest.approx(-A * w**2 * math.sin(w * t + ph), abs=1e-13)
        assert s.derivative(t, 3) == pytest.approx(-A * w**3 * math.cos(w * t + ph), abs=1e-12)
    assert isinstance(s, Signal)


def test_step_ramp_constant():
    s = Step("r", 2.0, time=0.5, initial=1.0)
    assert [s.value(t) for t in (0.0, 0.4999, 0.5, 3.0)] == [1.0, 1.0, 3.0, 3.0]
    assert s.derivative(0.2) == 0.0 and s.derivative(0.7) == 0.0
    assert s.breakpoints == (0.5,)
    r = Ramp("r", -3.0, start=1.0, stop=2.0, initial=0.5)
    assert r.value(0.0) == 0.5 and r.value(1.5) == pytest.approx(-1.0)
    assert r.value(5.0) == pytest.approx(-2.5)
    assert r.derivative(1.5) == -3.0 and r.derivative(2.5) == 0.0
    assert r.breakpoints == (1.0, 2.0)
    assert Constant("c", 7.0).value(1e3) == 7.0 and Constant("c", 7.0).derivative(1.0) == 0.0


@pytest.mark.parametrize("method", ["linear", "exponential"])
def test_chirp_phase_is_the_integral_of_its_frequency(method):
    f0, f1, T = 2.0, 20.0, 1.5
    c = Chirp("u", 1.0, f0, f1, T, method=method, start=0.2)
    assert c.frequency(0.2) == pytest.approx(f0)
    assert c.frequency(0.2 + T) == pytest.approx(f1)
    assert c.frequency(5.0) == pytest.approx(f1)
    if method == "linear":
        assert c.frequency(0.2 + T / 2) == pytest.approx((f0 + f1) / 2)
    else:
        assert c.frequency(0.2 + T / 2) == pytest.approx(math.sqrt(f0 * f1))
    # d/dt of A sin(phi) = A cos(phi) * 2 pi f(t): the envelope of y' / (2 pi f) is A
    for t in np.linspace(0.25, 3.0, 41):
        y, dy = c.value(t), c.derivative(t)
        assert (dy / (2 * math.pi * c.frequency(t))) ** 2 + y**2 == pytest.approx(1.0, rel=1e-9)
        assert dy == pytest.approx(numeric_derivative(c.value, t), rel=1e-6, abs=1e-6)
    assert c.value(0.1) == 0.0


def test_multisine_and_schroeder_phases():
    m = Multisine("u", [1.0, 2.0, 5.0], [1.0, 0.5, 0.25], [0.0, 1.0, 2.0], offset=3.0)
    for t in TS:
        want = 3 + sum(a * math.sin(2 * math.pi * f * t + p)
                       for a, f, p in ((1.0, 1.0, 0.0), (0.5, 2.0, 1.0), (0.25, 5.0, 2.0)))
        assert m.value(t) == pytest.approx(want, abs=1e-12)
        dwant = sum(a * 2 * math.pi * f * math.cos(2 * math.pi * f * t + p)
                    for a, f, p in ((1.0, 1.0, 0.0), (0.5, 2.0, 1.0), (0.25, 5.0, 2.0)))
        assert m.derivative(t) == pytest.approx(dwant, abs=1e-12)
    # Schroeder phases lower the crest factor of an equal-amplitude multisine
    f = np.arange(1, 21)
    t = np.linspace(0, 1, 1001)[:-1]
    flat = Multisine("a", f.tolist())
    sch = Multisine("b", f.tolist(), phases="schroeder")
    crest = [max(abs(s.value(v)) for v in t) / math.sqrt(10) for s in (flat, sch)]
    assert crest[1] < 0.6 * crest[0]


def test_random_signal_reproducible_band_limited_and_of_the_given_rms():
    kw = dict(rms=250.0, band=(2.0, 12.0), period=4.0, mean=1000.0)
    a = RandomSignal("F_d", seed=7, **kw)
    b = RandomSignal("F_d", seed=7, **kw)
    c = RandomSignal("F_d", seed=8, **kw)
    t = np.linspace(0.0, 4.0, 4096, endpoint=False)  # one period, 1024 Hz sampling
    ya, yb, yc = a(t), b(t), c(t)
    assert np.array_equal(ya, yb)
    assert np.max(np.abs(ya - yc)) > 100.0
    assert np.sqrt(np.mean((ya - 1000.0) ** 2)) == pytest.approx(250.0, rel=1e-12)
    assert np.mean(ya) == pytest.approx(1000.0, abs=1e-9)
    spec = np.abs(np.fft.rfft(ya - 1000.0)) / len(t)
    freq = np.fft.rfftfreq(len(t), t[1] - t[0])
    inside = (freq >= 2.0 - 1e-9) & (freq <= 12.0 + 1e-9)
    assert np.max(spec[~inside]) < 1e-9 * np.max(spec)
    assert np.count_nonzero(spec[inside] > 1e-6 * np.max(spec)) == np.count_nonzero(inside)
    # derivatives are exact: compare with spectral differentiation
    dspec = np.fft.rfft(ya) * (2j * np.pi * freq)
    assert np.allclose(a.evaluate(t, 1), np.fft.irfft(dspec, len(t)), atol=1e-8 * 250 * 80)
    assert a.derivative(1.3) == pytest.approx(numeric_derivative(a.value, 1.3), rel=1e-6)
    assert a.value(1.3) == pytest.approx(a.value(1.3 + 4.0), abs=1e-9)  # periodic


def test_random_signal_content_names_everything_that_determines_it():
    """The derived-data store keys a loop with this source by ``content``: equal content,
    equal signal; any change of what determines the signal changes the content."""
    kw = dict(rms=250.0, band=(2.0, 12.0), period=4.0, mean=1000.0, seed=7)
    a = RandomSignal("F_d", **kw)
    assert a.content == RandomSignal("F_d", **kw).content
    t = np.linspace(0.0, 4.0, 97)
    for change in ({"seed": 8}, {"rms": 251.0}, {"band": (2.0, 11.0)}, {"period": 5.0},
                   {"mean": 0.0}, {"unit": "N"}):
        other = RandomSignal("F_d", **{**kw, **change})
        assert other.content != a.content, change
    assert RandomSignal("G", **kw).content != a.content
    assert " at 0x" not in repr(a.content)
    assert np.array_equal(RandomSignal("F_d", **kw)(t), a(t))
    from lgraph.blocks import FunctionSource

    assert FunctionSource("f", math.sin).content is None  # a callable is not content


def test_random_signal_rejects_an_empty_band():
    with pytest.raises(BlockError, match="no frequency"):
        RandomSignal("n", band=(0.26, 0.3), period=2.0)
    with pytest.raises(BlockError, match="exactly one"):
        RandomSignal("n", bandwidth=3.0, band=(1.0, 2.0))


def test_table_from_csv_interpolates_and_differentiates(tmp_path):
    t = np.linspace(0.0, 2.0, 9)
    p = tmp_path / "profile.csv"
    p.write_text("# desired force\ntime,F\n" + "".join(f"{a},{a**3 - a}\n" for a in t))
    lin = TableSource.from_csv("F_d", p, time="time", value="F")
    cub = TableSource.from_csv("F_d", p, value=1, interpolation="cubic")
    for v in np.linspace(0.01, 1.99, 23):
        k = min(int(v / 0.25), 7)
        a, b = t[k], t[k + 1]
        slope = ((b**3 - b) - (a**3 - a)) / (b - a)
        assert lin.value(v) == pytest.approx(a**3 - a + slope * (v - a), abs=1e-12)
        assert lin.derivative(v) == pytest.approx(slope, abs=1e-12)
        # a not-a-knot cubic spline reproduces a cubic exactly, with its derivatives
        assert cub.value(v) == pytest.approx(v**3 - v, abs=1e-12)
        assert cub.derivative(v) == pytest.approx(3 * v**2 - 1, abs=1e-11)
        assert cub.derivative(v, 2) == pytest.approx(6 * v, abs=1e-10)
    assert lin.value(-1.0) == 0.0 and lin.value(9.0) == pytest.approx(6.0)
    assert lin.derivative(9.0) == 0.0
    assert set(lin.breakpoints) == set(t.tolist())
    with pytest.raises(BlockError, match="no value column 'G'"):
        TableSource.from_csv("F_d", p, value="G")


def test_table_previous_periodic_and_errors():
    s = TableSource("u", [0.0, 1.0, 2.0], [1.0, 5.0, 1.0], interpolation="previous",
                    extrapolation="periodic")
    assert s.value(0.5) == 1.0 and s.value(1.5) == 5.0 and s.value(3.5) == 5.0
    assert s.derivative(0.5) == 0.0
    with pytest.raises(BlockError) as exc:
        TableSource("u", [0.0, 0.0, 1.0], [1.0, 2.0], interpolation="spline")
    assert len(exc.value.problems) == 2  # both problems at once
    with pytest.raises(BlockError, match="equal first and last"):
        TableSource("u", [0.0, 1.0], [0.0, 1.0], extrapolation="periodic")


def test_function_source_exact_and_numeric_derivatives():
    s = FunctionSource("x", math.sin, derivatives=[math.cos])
    assert s.derivative(0.7) == math.cos(0.7)
    assert s.derivative(0.7, 2) == pytest.approx(-math.sin(0.7), abs=1e-7)
    assert s(np.array([0.0, 0.5])).tolist() == [0.0, math.sin(0.5)]
    with pytest.raises(BlockError, match="callables"):
        FunctionSource("x", "sin(t)")


def test_symbolic_source_with_symbolic_parameters_is_not_a_signal():
    s = Source("xd", "X0*sin(w*t)")
    assert s.outputs["y_ddot"][0].has(s.expr.free_symbols.pop())
    with pytest.raises(BlockError, match="symbolic parameters"):
        s.value(0.0)


def test_sources_drive_a_plant_directly_as_signals():
    """An RC circuit driven by a Sine block matches the closed-form sinusoidal response."""
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
    w, tau = 2 * math.pi * 300, 1e-3
    res = simulate(m, 0.01, inputs={"V_s": Sine("v", 1.0, 300.0)}, t_eval=2001, rtol=1e-10,
                   atol=1e-13)
    a = 1 / (1 + (w * tau) ** 2)
    t = res.t
    x = a * (np.sin(w * t) - w * tau * np.cos(w * t)) + a * w * tau * np.exp(-t / tau)
    assert np.max(np.abs(res["V_C"] - x)) < 1e-8
