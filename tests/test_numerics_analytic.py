"""Simulation against closed-form solutions (issue 3: RC, RLC, mass-spring-damper)."""

import math

import numpy as np
import pytest

import lgraph
from lgraph.numerics import FunctionSignal, compile, simulate

METHODS = [None, "LSODA", "Radau", "BDF", "RK45", "DOP853"]


def rc_model(R=1e3, C=1e-6):
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return compile(g.formulate(), {"R": R, "C": C})


@pytest.mark.parametrize("method", METHODS)
def test_rc_step(method):
    m = rc_model()
    tau = 1e-3
    res = simulate(m, 5 * tau, inputs={"V_s": 2.0}, method=method, rtol=1e-10, atol=1e-13)
    t = res.t
    assert np.max(np.abs(res["V_C"] - 2.0 * (1 - np.exp(-t / tau)))) < 1e-7
    # current through R from the element view, analytic too
    ref = 2.0 / 1e3 * np.exp(-t / tau)
    assert np.allclose(res.element("R").through, ref, rtol=1e-6, atol=1e-12)
    assert res.solver.success and res.solver.n_rhs > 0


def test_rc_sine_input_callable_and_initial_state_by_name():
    m = rc_model()
    tau, w = 1e-3, 2 * math.pi * 300
    res = simulate(m, (0.0, 0.01), x0={"V_C": 0.5}, inputs={"V_s": lambda t: math.sin(w * t)},
                   t_eval=np.linspace(0, 0.01, 2001), rtol=1e-10, atol=1e-13)
    t = res.t
    # x' = (sin wt - x)/tau: particular + homogeneous solution
    a = 1 / (1 + (w * tau) ** 2)
    xp = a * (np.sin(w * t) - w * tau * np.cos(w * t))
    x = xp + (0.5 + a * w * tau) * np.exp(-t / tau)
    assert np.max(np.abs(res["V_C"] - x)) < 1e-8
    assert np.allclose(res["V_s"], np.sin(w * t))


@pytest.mark.parametrize("method", [None, "Radau", "BDF"])
def test_series_rlc_underdamped_step(method):
    R, L, C, V = 10.0, 1e-3, 1e-6, 5.0
    g = lgraph.LinearGraph("RLC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_T("L", "electrical", ("b", "c"), "L")
    g.add_A("C", "electrical", ("c", "ground"), "C")
    m = compile(g.formulate(parameters={"V": V}), {"R": R, "L": L, "C": C, "V": V})
    w0, a = 1 / math.sqrt(L * C), R / (2 * L)
    wd = math.sqrt(w0**2 - a**2)
    res = simulate(m, 2e-3, rtol=1e-10, atol=1e-13, method=method, t_eval=4001)
    t = res.t
    vc = V * (1 - np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t)))
    i = V * C * np.exp(-a * t) * w0**2 / wd * np.sin(wd * t)
    assert np.max(np.abs(res["V_C"] - vc)) < 1e-6 * V
    assert np.max(np.abs(res["I_L"] - i)) < 1e-6 * np.max(np.abs(i))
    assert np.allclose(res["V_R"], R * res["I_L"], rtol=1e-12, atol=1e-15)


def test_mass_spring_damper_with_displacement():
    M, K, B, F = 2.0, 800.0, 16.0, 10.0
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "v"), "F0")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_T("K", "translational", ("v", "ground"), "1/K")
    g.add_D("B", "translational", ("v", "ground"), "1/B")
    g.add_displacement("x", "translational", ("v", "ground"))
    eqs = g.formulate(parameters={"F0": F})
    m = compile(eqs, {"M": M, "K": K, "B": B, "F0": F})
    res = simulate(m, 1.0, rtol=1e-10, atol=1e-13, t_eval=2001)
    t = res.t
    wn, z = math.sqrt(K / M), B / (2 * math.sqrt(K * M))
    wd = wn * math.sqrt(1 - z**2)
    x = F / K * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t)))
    assert np.max(np.abs(res["x"] - x)) < 1e-7 * F / K
    v = F / K * np.exp(-z * wn * t) * wn**2 / wd * np.sin(wd * t)
    assert np.max(np.abs(res["v_M"] - v)) < 1e-7 * np.max(np.abs(v))
    assert np.max(np.abs(np.abs(res["F_K"]) - K * np.abs(x))) < 1e-6 * F


def test_input_derivative_from_signal_and_from_numerical_difference():
    g = lgraph.LinearGraph("dep")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_A("C1", "electrical", ("a", "ground"), "C1")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C2", "electrical", ("b", "ground"), "C2")
    eqs = g.formulate()
    assert eqs.input_derivatives, "C1 across the source is dependent storage"
    C1, w = 1e-6, 2 * math.pi * 50
    m = compile(eqs, {"C1": C1, "R": 100.0, "C2": 1e-5})
    exact = FunctionSignal(lambda t: math.sin(w * t), lambda t: w * math.cos(w * t))
    r1 = simulate(m, 0.05, inputs={"V_s": exact}, rtol=1e-10, atol=1e-13)
    r2 = simulate(m, 0.05, inputs={"V_s": lambda t: math.sin(w * t)}, rtol=1e-10, atol=1e-13)
    ref = C1 * w * np.cos(w * r1.t)
    assert np.max(np.abs(r1["I_C1"] - ref)) < 1e-12 + 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(r2["I_C1"] - ref)) < 1e-7 * np.max(np.abs(ref))
    assert np.allclose(r1["V_C2"], r2["V_C2"], rtol=1e-7, atol=1e-10)


def test_parameters_are_a_runtime_vector():
    m = rc_model()
    m2 = m.with_parameters(R=2e3)
    assert m2._spec is m._spec  # same generated code, no recompilation
    for model, tau in [(m, 1e-3), (m2, 2e-3)]:
        r = simulate(model, 3e-3, inputs={"V_s": 1.0}, rtol=1e-10, atol=1e-13)
        assert np.max(np.abs(r["V_C"] - (1 - np.exp(-r.t / tau)))) < 1e-8
    r3 = simulate(m, 3e-3, inputs={"V_s": 1.0}, parameters={"C": 2e-6}, rtol=1e-10, atol=1e-13)
    assert np.max(np.abs(r3["V_C"] - (1 - np.exp(-r3.t / 2e-3)))) < 1e-8
    assert compile(m.equations, {"R": 5.0, "C": 1.0})._spec is m._spec


def test_breakpoints_are_honoured():
    m = rc_model()

    class Step:
        breakpoints = (1e-3,)

        def value(self, t):
            return 1.0 if t >= 1e-3 else 0.0

        def derivative(self, t):
            return 0.0

    for method in [None, "Radau"]:
        r = simulate(m, 4e-3, inputs={"V_s": Step()}, method=method, rtol=1e-10, atol=1e-13)
        t = r.t
        ref = np.where(t >= 1e-3, 1 - np.exp(-(t - 1e-3) / 1e-3), 0.0)
        assert np.max(np.abs(r["V_C"] - ref)) < 1e-7
