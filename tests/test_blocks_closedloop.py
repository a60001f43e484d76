"""Closed loops (issue 5, items 4-6 and the acceptance criteria): PD on a mass-spring-damper
against the analytic second-order response, a 1 kHz discrete PD against the sampled-data
recursion and the first-order discretisation error, model-inverting controllers with exact
first-order error decay (a first-order plant, a hydraulic force loop) and the paper's
position loop (Eqs. 30-33) with an exact second-order error."""

import math

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp
from scipy.integrate import solve_ivp

import lgraph
from lgraph.blocks import (
    PD,
    BlockError,
    Constant,
    Diagram,
    DiscretePID,
    LowPass,
    RandomSignal,
    Sensor,
    Sine,
    Step,
    UserBlock,
)

MSD = dict(m=2.0, b=1.0, k=50.0)
GAINS = dict(k_p=400.0, k_d=40.0)


def msd_graph():
    """Mass m on spring k and damper b, force input F_in, position state x."""
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g


def msd_equations():
    return msd_graph().formulate()


def pd_loop(controller, r=0.01):
    d = Diagram("pd")
    plant = d.plant(msd_equations())
    d.connect(Step("r", r), controller["r"])
    d.connect(plant["x"], controller["y"])
    d.connect(controller, plant["F_in"])
    return d.build()


def step_response(t, r=0.01):
    """m x'' + (b + kd) x' + (k + kp) x = kp r, from rest."""
    m, b, k = MSD["m"], MSD["b"], MSD["k"]
    kp, kd = GAINS["k_p"], GAINS["k_d"]
    wn = math.sqrt((k + kp) / m)
    z = (b + kd) / (2 * math.sqrt((k + kp) * m))
    wd = wn * math.sqrt(1 - z * z)
    xs = kp * r / (k + kp)
    return xs * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                            * np.sin(wd * t)))


def test_pd_on_mass_spring_damper_matches_the_analytic_second_order_response():
    cl = pd_loop(PD("pd", "k_p", "k_d", derivative_on="measurement"))
    # the closed-loop equations are symbolic and linear: poles of m s^2 + (b+kd) s + (k+kp)
    eqs = cl.equations.subs({**MSD, **GAINS})
    A = np.array(sp.Matrix(eqs.rhs).jacobian(eqs.state_symbols).tolist(), dtype=float)
    poles = np.linalg.eigvals(A)
    want = np.roots([MSD["m"], MSD["b"] + GAINS["k_d"], MSD["k"] + GAINS["k_p"]])
    assert np.allclose(np.sort_complex(poles[np.abs(poles) > 1e-9]), np.sort_complex(want))
    res = cl.simulate(1.0, parameters={**MSD, **GAINS}, rtol=1e-10, atol=1e-13)
    assert np.max(np.abs(res["x"] - step_response(res.t))) < 1e-9
    # every block output by name, equal to its law
    assert np.allclose(res["pd.u"], GAINS["k_p"] * (res["r.y"] - res["x"])
                       - GAINS["k_d"] * res["v_M"], atol=1e-9)
    assert np.all(res["r.y"] == 0.01)


def _sampled_data_recursion(Ts, n, r=0.01):
    """Exact sampled-data loop: the plant discretised with a zero-order hold (matrix
    exponential) and u_k = kp (r - x_k) - kd (x_k - x_(k-1))/Ts."""
    m, b, k = MSD["m"], MSD["b"], MSD["k"]
    kp, kd = GAINS["k_p"], GAINS["k_d"]
    A = np.array([[-b / m, -k / m], [1.0, 0.0]])  # states v, x
    B = np.array([1 / m, 0.0])
    M = sla.expm(np.block([[A, B[:, None]], [np.zeros((1, 3))]]) * Ts)
    Phi, Gam = M[:2, :2], M[:2, 2]
    s = np.zeros(2)
    xs, prev = [], 0.0
    for _ in range(n):
        x = s[1]
        u = kp * (r - x) - kd * (x - prev) / Ts
        xs.append(x)
        prev = x
        s = Phi @ s + Gam * u
    return np.array(xs)


def test_discrete_pd_at_1khz_is_the_sampled_data_loop_and_within_the_discretisation_error():
    Ts, T = 1e-3, 1.0
    cl = pd_loop(DiscretePID("pd", "k_p", kd="k_d", sample_time=Ts,
                             derivative_on="measurement"))
    assert cl.sample_times == {"pd": Ts}
    res = cl.simulate(T, parameters={**MSD, **GAINS}, ignore_unknown=True,
                      t_eval=np.linspace(0.0, T, 1001), rtol=1e-10, atol=1e-13)
    # at the sample instants, exactly the discrete recursion
    exact = _sampled_data_recursion(Ts, 1000)
    assert np.max(np.abs(res["x"][:-1] - exact)) < 1e-9
    # held output: piecewise constant, equal to the law at the samples
    assert np.allclose(res["pd.u"][1:-1], GAINS["k_p"] * (0.01 - exact[1:])
                       - GAINS["k_d"] * np.diff(exact) / Ts, atol=1e-6)
    # against the continuous PD: the zero-order hold delays the loop by Ts/2 and the backward
    # difference the derivative by another Ts/2; to first order in Ts the error is
    # Ts/2 s_p + Ts s_d with sensitivities m s'' + (b+kd) s' + (k+kp) s = kp x' (resp. kd x'')
    m, b, k = MSD["m"], MSD["b"], MSD["k"]
    kp, kd = GAINS["k_p"], GAINS["k_d"]

    def f(t, y):
        x, v, sp, dsp, sd, dsd = y
        a = (kp * (0.01 - x) - (b + kd) * v - k * x) / m
        return [v, a, dsp, (kp * v - (b + kd) * dsp - (k + kp) * sp) / m,
                dsd, (kd * a - (b + kd) * dsd - (k + kp) * sd) / m]

    sol = solve_ivp(f, (0.0, T), [0.0] * 6, t_eval=res.t, method="DOP853", rtol=1e-11,
                    atol=1e-14)
    assert np.max(np.abs(sol.y[0] - step_response(res.t))) < 1e-10
    err = res["x"] - sol.y[0]
    predicted = Ts / 2 * sol.y[2] + Ts * sol.y[4]
    assert 0.9 < np.max(np.abs(err)) / np.max(np.abs(predicted)) < 1.1
    assert np.max(np.abs(err - predicted)) < 0.02 * np.max(np.abs(predicted))


def first_order_plant():
    """x' = -x/(R C) + u/C with R = C = 1: x' = u - x."""
    g = lgraph.LinearGraph("lag")
    g.add_through_source("S", "electrical", ("ground", "a"), "u")
    g.add_A("C", "electrical", ("a", "ground"), 1)
    g.add_D("R", "electrical", ("a", "ground"), 1)
    return g.formulate()


def test_model_inverting_controller_gives_an_exact_first_order_error_decay():
    """u = x + r' + k (r - x) inverts x' = u - x: e = r - x obeys e' = -k e for any r."""
    d = Diagram("inverse")
    plant = d.plant(first_order_plant())
    ref = RandomSignal("ref", rms=1.0, bandwidth=3.0, period=5.0, seed=4)
    c = UserBlock("c", inputs=["r", "x"], outputs={"u": "x + r_dot + k*(r - x)"})
    d.connect(ref, c["r"])
    d.connect(plant["V_C"], c["x"])
    d.connect(c, plant["u"])
    cl = d.build()
    # symbolically: d(r - x)/dt + k (r - x) = 0 (the closed loop is inspectable)
    x, k = cl.equations.state_symbols[0], cl.equations.parameters[0]
    r, r_dot = cl.equations.inputs
    assert (r_dot - cl.equations.rhs[0] + k * (r - x)).expand() == 0
    res = cl.simulate(2.0, parameters={"k": 8.0}, rtol=1e-11, atol=1e-13)
    e = res["ref.y"] - res["V_C"]
    assert abs(e[0]) > 0.1
    assert np.max(np.abs(e - e[0] * np.exp(-8.0 * res.t))) < 1e-8


def hydraulic_force_plant():
    """Supply P_s through a valve Q = G i sqrt(P_s - P) into a chamber C; a piston of area A
    pushes a load cell of stiffness K_s (constrained rod): one state, the chamber pressure."""
    g = lgraph.LinearGraph("force")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("V", "hydraulic", ("s", "p"), admittance="G*i_sv*signed_sqrt(across)")
    g.add_A("C1", "hydraulic", ("p", "ground"), "C")
    g.add_gyrator("pist", ("hydraulic", "translational"), (("p", "ground"), ("x", "ground")),
                  "A")
    g.add_T("Ks", "translational", ("x", "ground"), "1/K_s")
    g.declare_inputs("i_sv")
    return g.formulate()


def test_model_based_force_control_of_a_hydraulic_plant_tracks_a_random_force_exactly():
    """Paper Eqs. (26)-(29): F_s' = K_sv(P) i with K_sv = A G sqrt(P_s - P)/(C + A^2/K_s);
    i = (F_d' + K_F (F_d - F_s))/K_sv gives e_F' + K_F e_F = 0."""
    d = Diagram("mbfc")
    plant = d.plant(hydraulic_force_plant())
    F_d = RandomSignal("F_d", rms=500.0, bandwidth=5.0, period=4.0, seed=3, mean=5000.0)
    force = Sensor("F_s", plant["F_Ks"])
    pressure = Sensor("P", plant["P_C1"])
    c = UserBlock("mbfc", inputs=["F_d", "F_s", "P"],
                  outputs={"i": "(F_d_dot + K_F*(F_d - F_s))*(C + A**2/K_s)/(A*G*sqrt(p_s - P))"})
    d.add(force, pressure)
    d.connect(F_d, c["F_d"])
    d.connect(force, c["F_s"])
    d.connect(pressure, c["P"])
    d.connect(c, plant["i_sv"])
    d.connect(Constant("supply", "p_s"), plant["P_s"])
    cl = d.build()
    assert {u.name for u in cl.equations.inputs} == {"F_d.y", "F_d.y_dot"}
    par = dict(A=1e-3, C=1e-11, K_s=1e8, G=1e-7, p_s=100e5, K_F=100.0)
    res = cl.simulate(0.4, parameters=par, x0={"P_C1": 3e6}, t_eval=401, rtol=1e-10,
                      atol={"default": 1e-9, "P_C1": 1e-3})
    e = res["F_s.y"] - res["F_d.y"]
    assert abs(e[0]) > 1000.0
    assert np.max(np.abs(e - e[0] * np.exp(-100.0 * res.t))) < 1e-5 * abs(e[0])
    assert np.all(res["P_C1"] < par["p_s"])


def test_paper_position_loop_on_a_force_loop_gives_an_exact_second_order_error():
    """Eq. (32) F_d = M x_d'' + M (K_V e_p' + K_P e_p) + B v + F_gL, fed to the force law of
    Eq. (30); with exact derivatives (F_d' uses the acceleration of the plant equations, the
    role of Eq. (31)) and F(0) = F_d(0), the position error obeys Eq. (33) exactly."""
    g = lgraph.LinearGraph("servo")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("V", "hydraulic", ("s", "p"), admittance="G*i_sv*signed_sqrt(across)")
    g.add_A("C1", "hydraulic", ("p", "ground"), "C")
    g.add_gyrator("pist", ("hydraulic", "translational"), (("p", "ground"), ("m", "ground")),
                  "A")
    g.add_A("M", "translational", ("m", "ground"), "M_L")
    g.add_D("B", "translational", ("m", "ground"), "1/B_p")
    g.add_through_source("load", "translational", ("m", "ground"), "F_g")
    g.add_displacement("x", "translational", ("m", "ground"))
    g.declare_inputs("i_sv")
    d = Diagram("paper")
    plant = d.plant(g.formulate())
    xd = Sine("x_d", 0.02, 2.0, offset=0.05)
    pos = UserBlock("pos", inputs=["x_d", "v_d", "a_d", "x", "v"],
                    outputs={"F_d": "M_L*(a_d + K_V*(v_d - v) + K_P*(x_d - x)) + B_p*v + F_gL"})
    force = UserBlock(
        "force", inputs=["F_d", "F", "P", "v"],
        outputs={"i": "(F_d_dot + K_F*(F_d - F) + A**2*v/C)*C/(A*G*sqrt(p_s - P))"})
    d.connect(xd["y"], pos["x_d"])
    d.connect(xd["y_dot"], pos["v_d"])
    d.connect(xd["y_ddot"], pos["a_d"])
    d.connect(plant["x"], pos["x"])
    d.connect(plant["v_M"], pos["v"], force["v"])
    d.connect(pos, force["F_d"])
    d.connect(plant.output("A*P_C1", name="F_p"), force["F"])
    d.connect(plant["P_C1"], force["P"])
    d.connect(force, plant["i_sv"])
    d.connect(Constant("supply", "p_s"), plant["P_s"])
    d.connect(Constant("gravity", "F_gL"), plant["F_g"])
    cl = d.build()
    par = dict(A=2e-3, C=4e-9, G=2e-8, M_L=20.0, B_p=200.0, p_s=210e5, F_gL=4000.0,
               K_F=200.0, K_V=20.0, K_P=100.0)
    e0, vd0 = 0.01, 0.02 * 2 * math.pi * 2.0
    Fd0 = par["M_L"] * par["K_P"] * (-e0) + par["B_p"] * vd0 + par["F_gL"]
    x0 = {"x": 0.05 + e0, "v_M": vd0, "P_C1": Fd0 / par["A"]}
    res = cl.simulate(1.0, parameters=par, x0=x0, rtol=1e-10,
                      atol={"default": 1e-12, "P_C1": 1e-4})
    t = res.t
    assert np.max(np.abs(res["servo.F_p"] - res["pos.F_d"])) < 1e-6 * par["F_gL"]
    # K_V^2 = 4 K_P: critically damped, e(t) = e0 (1 + 10 t) exp(-10 t)
    e = res["x"] - res["x_d.y"]
    assert np.max(np.abs(e - e0 * (1 + 10 * t) * np.exp(-10 * t))) < 1e-8
    assert 0 < res["P_C1"].min() and res["P_C1"].max() < par["p_s"]


def dependent_storage():
    """Two capacitors in series with a source: V_C2' = (C1 V_s' - V_C2/R)/(C1 + C2)."""
    g = lgraph.LinearGraph("cc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_A("C1", "electrical", ("a", "b"), "C1")
    g.add_A("C2", "electrical", ("b", "ground"), "C2")
    g.add_D("R", "electrical", ("b", "ground"), "R")
    return g.formulate()


@pytest.mark.parametrize("driver", ["sine", "lowpass"])
def test_plant_input_derivatives_become_exact_derivatives_of_the_driver(driver):
    eqs = dependent_storage()
    assert eqs.input_derivatives  # V_s_dot appears
    d = Diagram("dep")
    plant = d.plant(eqs)
    w = 2 * math.pi * 5.0
    if driver == "sine":
        d.connect(Sine("v", 1.0, 5.0), plant["V_s"])
    else:
        f = LowPass("f", 0.01)
        d.connect(Step("one", 1.0), f)
        d.connect(f, plant["V_s"])
    cl = d.build()
    assert not cl.equations.input_derivatives
    assert all("V_s" not in str(e) for e in cl.equations.rhs)
    p = {"C1": 1.0, "C2": 1.0, "R": 0.05}
    res = cl.simulate(0.3, parameters=p, rtol=1e-10, atol=1e-12)
    t, tau = res.t, (p["C1"] + p["C2"]) * p["R"]
    if driver == "sine":
        # V' + V/tau = (w/2) cos(w t) from V(0) = 0
        c = (w / 2) / (1 / tau**2 + w**2)
        want = c * (np.cos(w * t) / tau + w * np.sin(w * t)) - c / tau * np.exp(-t / tau)
        assert np.max(np.abs(res["V_C2"] - want)) < 1e-8
    else:
        # V_s = 1 - exp(-t/0.01) drives V' = (C1 V_s' - V/R)/(C1 + C2)
        a = 0.01
        want = 0.5 * (np.exp(-t / tau) - np.exp(-t / a)) / (1 - a / tau)
        assert np.max(np.abs(res["V_C2"] - want)) < 1e-8


def test_a_held_discrete_signal_has_no_derivative_for_a_plant_that_needs_one():
    d = Diagram("dep")
    plant = d.plant(dependent_storage())
    h = DiscretePID("h", 1.0, sample_time=1e-3)
    d.connect(Step("one", 1.0), h)
    d.connect(h, plant["V_s"])
    with pytest.raises(BlockError, match="held discrete output"):
        d.build()


def test_an_exposed_plant_input_keeps_its_derivative_as_a_closed_loop_input():
    d = Diagram("open")
    plant = d.plant(dependent_storage())
    d.expose(plant["V_s"])
    d.add(Sensor("v", plant["V_C2"], lag=0.01))
    cl = d.build()
    assert {u.name: v.name for u, v in cl.equations.input_derivatives.items()} == {
        "V_s": "V_s_dot"}
    w, p = 2 * math.pi * 5.0, {"C1": 1.0, "C2": 1.0, "R": 0.05}
    res = cl.simulate(0.3, parameters=p, inputs={"V_s": Sine("src", 1.0, 5.0)}, rtol=1e-10,
                      atol=1e-12)
    t, tau = res.t, 0.1
    c = (w / 2) / (1 / tau**2 + w**2)
    want = c * (np.cos(w * t) / tau + w * np.sin(w * t)) - c / tau * np.exp(-t / tau)
    assert np.max(np.abs(res["V_C2"] - want)) < 1e-8
    assert np.allclose(res["V_s_dot"], w * np.cos(w * t))


def test_gains_change_without_recompiling():
    cl = pd_loop(PD("pd", "k_p", "k_d", derivative_on="measurement"))
    model = cl.compile({**MSD, **GAINS})
    stiffer = model.with_parameters({"k_p": 2 * GAINS["k_p"]})
    assert stiffer.model.parameters["k_p"] == 800.0 and model.values["k_p"] == 400.0
    res = stiffer.simulate(2.0, rtol=1e-10, atol=1e-13)
    # static gain k_p r/(k + k_p) with the new k_p
    assert res["x"][-1] == pytest.approx(800.0 * 0.01 / 850.0, rel=1e-4)


def test_a_closed_loop_is_not_changed_after_it_is_built():
    cl = pd_loop(PD("pd", "k_p", "k_d", derivative_on="measurement"))
    with pytest.raises(AttributeError, match="not changed after it is built"):
        cl.name = "other"
    assert cl.name == "pd" and cl.equations is cl.equations  # derived once, then kept
    assert cl.numeric_equations is cl.numeric_equations
    model = cl.compile({**MSD, **GAINS}, backend="python", cache=False)
    assert model.cached is False and model.with_parameters({"k_p": 1.0}).cached is False
    assert not hasattr(cl, "cached")  # the compiled model tells whether it reused cached code


def test_a_closed_loop_keeps_the_plant_range_constraints():
    """A plant's declared ranges hold in a closed loop as in the plant alone: a parameter
    out of range is refused at compile, and a run that leaves a range (here the mass passes
    an end position at x = 6 mm on the way to 7.9 mm) is refused with a RangeError at the
    first output time beyond it, the analytic crossing of the step response."""
    g = msd_graph()
    g.add_constraint("0.006 - x", "positive", "element 'K': travel to the end 0.006 - x",
                     owner="K", hint="move the end further out")
    d = Diagram("pd")
    plant = d.plant(g.formulate())
    ctl = PD("pd", "k_p", "k_d", derivative_on="measurement")
    d.connect(Step("r", 0.01), ctl["r"])
    d.connect(plant["x"], ctl["y"])
    d.connect(ctl, plant["F_in"])
    cl = d.build()
    assert any("travel to the end" in c.what for c in cl.equations.constraints)
    values = {**MSD, **GAINS}
    with pytest.raises(lgraph.ParameterError, match=r"'M'.*must be positive"):
        cl.compile({**values, "m": -2.0})
    m = cl.compile(values)
    t = np.linspace(0.0, 0.5, 5001)
    x = step_response(t)
    first = t[np.argmax(x >= 0.006)]
    with pytest.raises(lgraph.RangeError, match=r"travel to the end.*move the end") as info:
        m.simulate(0.5, t_eval=t, rtol=1e-10, atol=1e-13)
    assert info.value.time == pytest.approx(first)
    ok = m.simulate(first - 1e-4, t_eval=t[t < first], rtol=1e-10, atol=1e-13)  # up to it
    assert np.max(np.abs(ok["x"] - step_response(ok.t))) < 1e-9
