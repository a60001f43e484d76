"""Closed loops without a single state: a resistive plant driven by blocks simulates, with
the closed-form values at every output instant (continuous and sampled drivers)."""

from __future__ import annotations

import numpy as np

import lgraph
from lgraph.blocks import Diagram, Gain, Sine, ZeroOrderHold


def divider():
    g = lgraph.LinearGraph("divider")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_in")
    g.add_D("R1", "electrical", ("a", "b"), "R_1")
    g.add_D("R2", "electrical", ("b", "ground"), "R_2")
    return g.formulate()


VALUES = {"R_1": 1e3, "R_2": 3e3, "k": 2.0}
T = np.linspace(0.0, 1.0, 21)


def test_a_pure_block_loop_without_states_simulates():
    """V_R2 = k sin(2 pi t) R_2/(R_1 + R_2): a sine through a gain into the divider."""
    d = Diagram("no states")
    plant = d.plant(divider())
    d.connect(Sine("r", 1.0, 1.0), (gain := Gain("K", "k"))["u"])
    d.connect(gain, plant["V_in"])
    cl = d.build()
    assert cl.equations.states == ()
    res = cl.simulate((0.0, 1.0), parameters=VALUES, t_eval=T)
    want = 2.0 * np.sin(2 * np.pi * T) * 3e3 / 4e3
    np.testing.assert_allclose(np.asarray(res["V_R2"]), want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.asarray(res["K.y"]), 2.0 * np.sin(2 * np.pi * T),
                               atol=1e-12)


def test_a_sampled_driver_without_states_holds_between_samples():
    """A zero-order hold at 0.1 s: V_R2 is the sine at the last sample instant, scaled."""
    d = Diagram("sampled, no states")
    plant = d.plant(divider())
    hold = ZeroOrderHold("h", sample_time=0.1)
    d.connect(Sine("r", 1.0, 1.0), hold["u"])
    d.connect(hold, plant["V_in"])
    cl = d.build()
    res = cl.simulate((0.0, 1.0), parameters={"R_1": 1e3, "R_2": 3e3}, t_eval=T)
    sampled = np.sin(2 * np.pi * np.floor(T / 0.1 + 1e-9) * 0.1)
    np.testing.assert_allclose(np.asarray(res["V_R2"]), 0.75 * sampled, atol=1e-12)
