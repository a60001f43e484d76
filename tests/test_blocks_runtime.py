"""The closed-loop runtime (discrete and Python blocks) runs on simulate's integration driver:
the same options as simulate() and the same failure reports."""

import math

import numpy as np
import pytest

from lgraph.blocks import Diagram, LowPass, Step, UserBlock, ZeroOrderHold
from lgraph.numerics import NonFiniteError, ParameterError, SolverError
from lgraph.numerics.simulate import integrate


def held_lowpass():
    """A step through a zero-order hold (sampled every 10 ms) into a first-order lag tau."""
    d = Diagram("held lag")
    h = ZeroOrderHold("h", sample_time=0.01)
    d.connect(Step("s", 1.0, time=0.005), h)
    d.connect(h, LowPass("f", "tau"))
    return d.build()


def test_closed_loop_simulate_takes_simulate_options():
    """parameters=, first_step=, jacobian= on the shell path: the held step reaches the lag at
    the first sample after it (t = 0.01), then y = 1 - exp(-(t - 0.01)/tau) exactly."""
    m = held_lowpass().compile({"tau": 0.02})
    t = np.linspace(0.0, 0.1, 101)
    kw = dict(t_eval=t, rtol=1e-11, atol=1e-13)
    for tau, res in ((0.05, m.simulate(0.1, parameters={"tau": 0.05}, **kw)),
                     (0.05, m.with_parameters({"tau": 0.05}).simulate(0.1, **kw)),
                     (0.02, m.simulate(0.1, first_step=1e-7, **kw)),
                     (0.02, m.simulate(0.1, method="Radau", jacobian=False, **kw)),
                     (0.02, m.simulate(0.1, method="BDF", **kw))):
        want = np.where(t >= 0.01, 1 - np.exp(-(t - 0.01) / tau), 0.0)
        np.testing.assert_allclose(res["f.y"], want, atol=2e-8)
    assert "segments" in res.solver.message and res.solver.n_steps > 0
    with pytest.raises(ParameterError, match="taux"):
        m.simulate(0.1, parameters={"taux": 1.0})


def test_shell_failure_reports_like_simulate():
    """x' = x^2 from 1 blows up at t = 1; the report names the time, the state and what to
    try, as simulate()'s does."""
    d = Diagram("blowup")
    b = UserBlock("b", outputs={"y": "x"}, states={"x": 1.0}, derivatives={"x": "x**2"})
    d.connect(b, ZeroOrderHold("h", sample_time=0.1))
    cl = d.build().compile({})
    for method in (None, "Radau"):
        with pytest.raises((SolverError, NonFiniteError)) as err:
            cl.simulate(2.0, method=method)
        e = err.value
        assert e.time is not None and 0.9 < e.time <= 1.0 + 1e-6, (method, e.time)
        assert "b.x" in str(e)
        if isinstance(e, SolverError):
            assert "try" in str(e) and ("fastest-moving" in str(e) or "blew up" in str(e))


def test_integrate_segments_and_callbacks():
    """A relay switched at sample instants and a breakpoint inside a segment: y' = s, s
    flips at t = 1 and 2; outputs are right-continuous and at_output sees the held value of
    its segment."""
    held = [1.0]
    seen = []

    def sample(t, y):
        held[0] = -held[0]

    def record(t, y):
        seen.append((t, held[0]))

    te = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    for method in (None, "RK45"):
        held[0], seen[:] = 1.0, []
        Y, rec = integrate(lambda t, y: [held[0]], None, [0.0], te, t_span=(0.0, 3.0),
                           method=method, rtol=1e-10, atol=1e-12, breakpoints=[0.7],
                           instants=[1.0, 2.0], at_instant=sample, at_output=record)
        np.testing.assert_allclose(Y[:, 0], [0.0, 0.5, 1.0, 0.5, 0.0, 0.5, 1.0], atol=1e-9)
        assert [s for _, s in seen] == [1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0]
        assert rec["segments"] == 3
    # zero states: the segments still run
    Y, rec = integrate(lambda t, y: [], None, [], te, t_span=(0.0, 3.0), instants=[1.0],
                       at_instant=sample)
    assert Y.shape == (7, 0) and rec["method"] == "none"
    assert math.isfinite(rec["n_steps"])
