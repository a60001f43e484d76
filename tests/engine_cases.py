"""Cases shared by the tests of the compiled engines (``tests/test_compiled_engine.py``,
numbalsoda; ``tests/test_cvode_engine.py``, CVODE): an RC circuit (tau = 1 ms), a PD loop on
a mass-spring-damper with its analytic step response, the servo open loop, and helpers."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

import lgraph
from lgraph.blocks import PD, Diagram, Step
from lgraph.numerics import compile as ncompile

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TIGHT = dict(rtol=1e-10, atol=1e-13)
MSD = dict(m=2.0, b=1.0, k=50.0, k_p=400.0, k_d=40.0)


def rc(backend="numba"):
    """V_s through R into C; state: the capacitor charge or voltage (tau = R C = 1 ms)."""
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return ncompile(g.formulate(), {"R": 1e3, "C": 1e-6}, backend=backend)


def capacitor_voltage(res):
    (state,) = res.states
    return res[state] / 1e-6 if "q" in state.lower() else res[state]


def msd_graph(constraint=False):
    """A mass-spring-damper driven by the force ``F_in``, position ``x`` (with
    ``constraint``: the spring's travel must stay below 6 mm)."""
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    if constraint:
        g.add_constraint("0.006 - x", "positive", "element 'K': travel to the end 0.006 - x",
                         owner="K", hint="move the end further out")
    return g


def _position_loop(name, ctl, graph, backend, **options):
    d = Diagram(name)
    plant = d.plant(graph.formulate())
    d.connect(Step("r", 0.01), ctl["r"])
    d.connect(plant["x"], ctl["y"])
    d.connect(ctl, plant["F_in"])
    return d.build().compile(MSD, backend=backend, cache=False, **options)


def msd_pd(constraint=False, backend="numba"):
    """A PD position loop on the mass-spring-damper, reference step 10 mm at t = 0."""
    return _position_loop("pd", PD("pd", "k_p", "k_d", derivative_on="measurement"),
                          msd_graph(constraint), backend)


def msd_discrete_pd(backend="numba"):
    """The same loop with a 1 kHz discrete PD (zero-order hold)."""
    from lgraph.blocks import DiscretePID

    ctl = DiscretePID("pd", "k_p", kd="k_d", sample_time=1e-3, derivative_on="measurement")
    return _position_loop("dpd", ctl, msd_graph(), backend, ignore_unknown=True)


def fig6b_loops(backend):
    """The paper's Fig. 6b motion loops (model-based and PD) at 2 mm, 5 Hz, and their
    initial state: ``(kind, loop, x0)``."""
    from lgraph.systems.servo.figures import held, motion_values
    from lgraph.systems.servo.loops import loop_values, motion_loop
    from lgraph.systems.servo.parameters import ServoParameters

    p = ServoParameters()
    for kind in ("model_based", "pd"):
        loop = motion_loop(kind).closed_loop.compile(loop_values(), ignore_unknown=True,
                                                     backend=backend)
        yield kind, loop.with_parameters(motion_values(kind, p, x_a=0.002, f_d=5.0)), \
            held(p, p.F_gL)


def assert_same_run(new, old, names, rel, method) -> None:
    """``new`` by the solver ``method`` (a predicate of its name) and ``old`` by odeint agree
    to ``rel`` of each variable's largest value."""
    assert method(new.solver.method) and old.solver.method == "odeint"
    for s in names:
        scale = np.max(np.abs(old[s])) + 1e-30
        assert np.max(np.abs(new[s] - old[s])) <= rel * scale, s


def assert_range_left_as_today(engine, backend, monkeypatch) -> None:
    """The engine locates the crossing itself: the same constraint, the same first failing
    output time (the analytic crossing, on the grid), the same text as today's report; and
    no odeint call (today's path patched out for the compiled run)."""
    import pytest

    m = msd_pd(constraint=True, backend=backend)
    t = np.linspace(0.0, 0.5, 5001)
    with pytest.raises(lgraph.RangeError) as old:
        m.simulate(0.5, t_eval=t, **TIGHT)
    with monkeypatch.context() as mp:
        without_odeint(mp)
        with pytest.raises(lgraph.RangeError) as new:
            m.simulate(0.5, t_eval=t, engine=engine, **TIGHT)
    first = t[np.argmax(step_response(t) >= 0.006)]
    assert new.value.time == old.value.time == pytest.approx(first)
    assert report(new.value) == report(old.value)
    assert "travel to the end 0.006 - x must be positive" in str(new.value)


def assert_failure_reported_as_today(engine, backend):
    """V_s = exp(1e5 t) overflows near t = ln(1.8e308) / 1e5 = 7.1 ms: the kernel reports a
    non-finite value, the run goes to odeint, whose report is today's, word for word.
    Returns the error."""
    import pytest

    from lgraph.blocks import Source

    model = rc(backend)
    u = {"V_s": Source("u", "exp(100000*t)")}
    with pytest.raises(lgraph.NonFiniteError) as new:
        lgraph.simulate(model, 0.01, inputs=u, t_eval=11, engine=engine)
    with pytest.raises(lgraph.NonFiniteError) as old:
        lgraph.simulate(model, 0.01, inputs=u, t_eval=11)
    assert str(new.value) == str(old.value)
    assert new.value.time == pytest.approx(math.log(np.finfo(float).max) / 1e5, rel=1e-2)
    return new.value


def step_response(t, r=0.01):
    """m x'' + (b + kd) x' + (k + kp) x = kp r, from rest."""
    m, b, k, kp, kd = (MSD[n] for n in ("m", "b", "k", "k_p", "k_d"))
    wn = math.sqrt((k + kp) / m)
    z = (b + kd) / (2 * math.sqrt((k + kp) * m))
    wd = wn * math.sqrt(1 - z * z)
    xs = kp * r / (k + kp)
    return xs * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                            * np.sin(wd * t)))


def without_odeint(monkeypatch):
    """No Python integration may run: the compiled engine must not hand the run back."""
    import importlib

    sim = importlib.import_module("lgraph.numerics.simulate")

    def refuse(*a, **k):
        raise AssertionError("the compiled run was handed to odeint")

    monkeypatch.setattr(sim, "integrate", refuse)


def report(exc) -> str:
    """A RangeError's report without the values (which differ within the solver tolerance
    near a crossing)."""
    return re.sub(r"it is \S+ at", "it is ... at", str(exc))


def servo_open_loop(backend="numba"):
    """The prebuilt servo trimmed at its nominal point and a valve-current step of 10 % of
    the rated current: ``(model, operating point, inputs)``."""
    from lgraph.io.prebuilt import get_system

    system = get_system("servo")
    model = lgraph.compile(system.derive(), system.values(), backend=backend)
    nom = system.nominal_point()
    op = lgraph.trim(model, dict(nom.inputs), fix=dict(nom.fix),
                     solve_for=list(nom.solve_for), guess=dict(nom.guess))
    step = {"P_s": op.u["P_s"], "i_sv": op.u["i_sv"] + 0.1 * system.settings()["i_N"]}
    return model, op, step


def assert_runs_follow_their_inputs(engine: str) -> None:
    """Runs of one model one after the other with other constant inputs and other source
    numbers each give their own analytic RC response (the kernel is made once for the form
    of the inputs: the numbers are data), and one kernel serves the sweep over a step's
    amplitude and time."""
    import lgraph
    from lgraph.blocks import Step

    model = rc("python" if engine == "cvode" else "numba")
    t = np.linspace(0.0, 0.005, 11)
    for v in (1.0, 2.0, -0.5):
        res = lgraph.simulate(model, 0.005, inputs={"V_s": v}, t_eval=t, engine=engine,
                              **TIGHT)
        assert np.max(np.abs(capacitor_voltage(res) - v * (1.0 - np.exp(-t / 1e-3)))) < 1e-8
    before = len(model.compiled_cache)
    for amp, t0 in ((2.0, 0.001), (3.5, 0.002), (-1.0, 0.0015)):
        res = lgraph.simulate(model, 0.005, inputs={"V_s": Step("s", amp, time=t0)},
                              t_eval=t, engine=engine, **TIGHT)
        want = np.where(t < t0, 0.0, amp * (1.0 - np.exp(-(t - t0) / 1e-3)))
        assert np.max(np.abs(capacitor_voltage(res) - want)) < 1e-8, (amp, t0)
    assert len(model.compiled_cache) == before + 1  # one kernel for the three steps
