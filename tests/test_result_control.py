"""``SimulationResult.to_control()``: a python-control ``TimeResponseData`` with lgraph's
signal names, whose data python-control's own simulation of the same linear system matches."""

from __future__ import annotations

import numpy as np
import pytest

import lgraph

pytestmark = pytest.mark.needs_extra("control")

R, C = 1e3, 1e-6


def _rc_result():
    g = lgraph.LinearGraph("RC")
    _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    _ = g.add_D("R", "electrical", ("a", "b"), "R")
    _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    model = lgraph.compile(g.formulate(), {"R": R, "C": C})
    return lgraph.simulate(model, 5e-3, inputs={"V_s": 1.0}, rtol=1e-10, atol=1e-14,
                           t_eval=np.linspace(0.0, 5e-3, 201))


def test_to_control_labels_and_data():
    import control

    res = _rc_result()
    resp = res.to_control()
    assert isinstance(resp, control.TimeResponseData)
    assert resp.state_labels == ["V_C"] and resp.input_labels == ["V_s"]
    assert resp.output_labels == list(res.outputs) and "I_R" in resp.output_labels
    assert resp.sysname == "RC" and resp.params == {"C": C, "R": R}
    np.testing.assert_array_equal(resp.time, res.t)
    np.testing.assert_array_equal(resp.outputs[resp.output_labels.index("I_R")], res["I_R"])
    # python-control's own simulation of the same RC circuit (x' = (u - x)/RC, y = x)
    sys = control.ss([[-1 / (R * C)]], [[1 / (R * C)]], [[1.0]], [[0.0]])
    ref = control.forced_response(sys, T=resp.time, U=resp.inputs, X0=0.0)
    np.testing.assert_allclose(resp.states[0], ref.states[0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(resp.states[0], 1 - np.exp(-res.t / (R * C)), rtol=0, atol=1e-8)


def test_to_control_chosen_outputs_and_unknown_names():
    res = _rc_result()
    resp = res.to_control(outputs=["V_C", "I_C"])
    assert resp.output_labels == ["V_C", "I_C"] and resp.outputs.shape == (2, len(res.t))
    with pytest.raises(KeyError, match="no_such"):
        res.to_control(outputs=["no_such"])
