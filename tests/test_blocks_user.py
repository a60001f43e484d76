"""User blocks (issue 5, item 3): sympy expressions that stay symbolic in the closed loop, and
Python functions with their own states, against their symbolic twins."""

import math

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.blocks import (
    BlockError,
    Diagram,
    FunctionBlock,
    LowPass,
    Sine,
    Step,
    UserBlock,
)


def msd_equations():
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g.formulate()


P = {"m": 2.0, "b": 1.0, "k": 50.0}


def test_user_block_states_parameters_and_derivatives():
    b = UserBlock("obs", inputs={"u": 1, "w": 2}, states={"z": 1.5},
                  derivatives={"z": "-a*z + u + w_0*w_1"}, outputs={"y": "c*z + u_dot",
                                                                    "v": ["w_1", "t"]})
    z, u, w0, w1 = sp.symbols("obs.z obs.u obs.w[0] obs.w[1]")
    a, c = sp.symbols("a c")
    assert b.rhs == (-a * z + u + w0 * w1,)
    assert b.initial == (sp.Float(1.5),)
    assert b.outputs["y"] == (c * z + sp.Symbol("obs.u_dot"),)
    assert b.outputs["v"] == (w1, lgraph.t)
    assert [p.name for p in b.parameters] == ["a", "c"]
    assert b.feedthrough() == {"y": {"u"}, "v": {"w"}}
    with pytest.raises(BlockError, match=r"states \['z'\] have no derivative"):
        UserBlock("bad", outputs={"y": "z"}, states={"z": 0})
    with pytest.raises(BlockError, match="not states"):
        UserBlock("bad", outputs={"y": "1"}, derivatives={"q": "1"})


def controller(python: bool):
    """PD force F = 400 (r - x) - 40 v, filtered by a first-order lag of 10 ms."""
    if python:
        c = FunctionBlock("c", inputs=["r", "x", "v"], outputs=["u"],
                          output=lambda t, x, u: [400.0 * (u[0] - u[1]) - 40.0 * u[2]])
        f = FunctionBlock("f", inputs=["u"], outputs=["y"], states={"s": 0.0},
                          output=lambda t, x, u: [x[0]],
                          derivative=lambda t, x, u: [(u[0] - x[0]) / 0.01], feedthrough=False)
    else:
        c = UserBlock("c", inputs=["r", "x", "v"], outputs={"u": "400*(r - x) - 40*v"})
        f = LowPass("f", 0.01)
    d = Diagram("loop")
    plant = d.plant(msd_equations())
    d.connect(Step("ref", 0.01), c["r"])
    d.connect(plant["x"], c["x"])
    d.connect(plant["v_M"], c["v"])
    d.connect(c, f)
    d.connect(f, plant["F_in"])
    return d.build()


def test_python_blocks_with_states_match_their_symbolic_twins():
    sym = controller(False).simulate(0.5, parameters=P, rtol=1e-10, atol=1e-12)
    cl = controller(True)
    assert cl.inputs == {"c.u": "python", "f.y": "python"}
    py = cl.simulate(0.5, parameters=P, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(py["x"] - sym["x"])) < 1e-9
    assert np.max(np.abs(py["c.u"] - sym["c.u"])) < 1e-6
    assert np.max(np.abs(py["f.s"] - sym["f.x"])) < 1e-6
    assert np.allclose(py["c.x"], py["x"]) and np.allclose(py["f.u"], py["c.u"])
    assert py.info["f.s"].kind == "state"


def test_chain_of_python_blocks_with_feedthrough_is_evaluated_in_order():
    """sine -> square -> double: both Python, both feeding through, in one rhs call."""
    d = Diagram("chain")
    sq = FunctionBlock("sq", inputs=["u"], outputs=["y"], output=lambda t, x, u: [u[0] ** 2])
    dbl = FunctionBlock("dbl", inputs=["u"], outputs=["y"], output=lambda t, x, u: [2 * u[0]])
    acc = LowPass("acc", 1.0)
    d.connect(dbl, acc)  # declared before its input on purpose
    d.connect(sq, dbl)
    d.connect(Sine("s", 1.0, 1.0), sq)
    res = d.build().simulate(1.0, rtol=1e-10, atol=1e-12)
    assert np.allclose(res["dbl.y"], 2 * np.sin(2 * math.pi * res.t) ** 2, atol=1e-12)
    # acc' = 2 sin^2(2 pi t) - acc = 1 - cos(4 pi t) - acc, from 0
    w = 4 * math.pi
    t = res.t
    want = 1 - np.exp(-t) - (np.cos(w * t) + w * np.sin(w * t) - np.exp(-t)) / (1 + w**2)
    assert np.max(np.abs(res["acc.y"] - want)) < 1e-8


def test_function_block_errors_name_the_block():
    bad = FunctionBlock("bad", inputs=["u"], outputs=["y"], output=lambda t, x, u: [1.0, 2.0])
    d = Diagram("d")
    d.connect(Sine("s", 1.0, 1.0), bad)
    with pytest.raises(BlockError, match="function block 'bad': output\\(\\) returned 2 values"):
        d.build().simulate(0.1)
    with pytest.raises(BlockError, match="need derivative="):
        FunctionBlock("b", outputs=["y"], output=lambda t, x, u: [0.0], states=["s"])
