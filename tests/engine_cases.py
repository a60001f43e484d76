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


def msd_pd(constraint=False, backend="numba"):
    """A PD position loop on a mass-spring-damper, reference step 10 mm at t = 0 (with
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
    d = Diagram("pd")
    plant = d.plant(g.formulate())
    ctl = PD("pd", "k_p", "k_d", derivative_on="measurement")
    d.connect(Step("r", 0.01), ctl["r"])
    d.connect(plant["x"], ctl["y"])
    d.connect(ctl, plant["F_in"])
    return d.build().compile(MSD, backend=backend, cache=False)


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
