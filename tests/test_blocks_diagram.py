"""Diagrams (issue 5, item 5): ports by objects and names checked at once, unconnected inputs,
size/unit mismatches and algebraic loops found at build time with the blocks on the loop."""

import math

import numpy as np
import pytest

import lgraph
from lgraph.blocks import (
    BlockError,
    Constant,
    Demux,
    Derivative,
    Diagram,
    DiscretePID,
    FunctionBlock,
    Gain,
    LowPass,
    Mux,
    Plant,
    Sensor,
    Step,
    Sum,
    UnitDelay,
    UserBlock,
    ZeroOrderHold,
)
from lgraph.numerics import InputError, ParameterError


def msd_equations():
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g.formulate()


def test_ports_by_object_and_by_name():
    d = Diagram("names")
    plant = d.plant(msd_equations())
    g = Gain("g", -3.0)
    d.connect("msd.x", g)           # block -> its main input
    d.connect(g, "F_in")            # a plant port by its bare name
    assert d.driver(plant["F_in"]) is g.out
    assert d.driver(g["u"]) is plant["x"]
    assert d.port("g.y") is g["y"]
    assert {(s.path, t.path) for s, t in d.connections} == {("msd.x", "g.u"), ("g.y", "msd.F_in")}
    assert d.build().equations.derivative("v_M").has(plant.equations.state_symbols[2])


def test_connect_checks_at_once_and_reports_every_problem():
    d = Diagram("checks")
    plant = d.plant(msd_equations())
    with pytest.raises(BlockError, match="no block 'pl'"):
        d.connect("pl.x", Gain("a", 1.0))
    with pytest.raises(BlockError, match="has no port 'X'") as exc:
        d.connect(plant["x"], "msd.X")
    assert "F_in" in str(exc.value)  # lists what exists
    with pytest.raises(BlockError, match="is an input"):
        d.connect(plant["F_in"], Gain("b", 1.0))
    m = Mux("m", [2])
    with pytest.raises(BlockError, match=r"size mismatch: msd\.x has 1 elements, m\.u1 takes 2"):
        d.connect(plant["x"], m["u1"])
    s = Sensor("s", unit="Pa")
    with pytest.raises(BlockError, match=r"type mismatch: msd\.x is in m, s\.u expects Pa"):
        d.connect(plant["x"], s)
    d.connect(plant["x"], "b.u")
    with pytest.raises(BlockError) as exc:
        d.connect(plant["v_M"], "b.u", "a.u", "msd.x")
    msgs = exc.value.problems
    assert len(msgs) == 2
    assert "already driven by msd.x" in msgs[0] and "is an output" in msgs[1]
    with pytest.raises(BlockError, match="unique name"):
        d.add(Gain("b", 2.0))


def test_unconnected_inputs_are_all_reported_at_build():
    d = Diagram("open")
    d.plant(msd_equations())
    s = Sum("s", "+-")
    d.connect(Constant("r", 1.0), s["u1"])
    d.add(LowPass("f", 0.1))
    with pytest.raises(BlockError) as exc:
        d.build()
    text = str(exc.value)
    for p in ("msd.F_in", "s.u2", "f.u"):
        assert f"{p} is not connected" in text
    assert len(exc.value.problems) == 3


def test_algebraic_loop_through_plant_feedthrough_names_its_blocks_in_order():
    """F_in -> F_F (a through source's force is its input) -> sum -> gain -> F_in."""
    d = Diagram("loop")
    plant = d.plant(msd_equations())
    s, g = Sum("s", "+-"), Gain("g", 2.0)
    d.connect(Constant("r", 1.0), s["u1"])
    d.connect(plant["F_F"], s["u2"])
    d.connect(s, g)
    d.connect(g, plant["F_in"])
    with pytest.raises(BlockError) as exc:
        d.build()
    (msg,) = exc.value.problems
    assert "algebraic loop" in msg
    assert "through blocks msd -> s -> g -> msd" in msg
    assert "signals F_in -> s.u2 -> s.y -> g.u -> g.y -> F_in" in msg
    # dynamics on the loop break it
    d2 = Diagram("loop")
    plant = d2.plant(msd_equations())
    f = LowPass("f", 0.01)
    d2.connect(plant["F_F"], f)
    d2.connect(f, Gain("g", -2.0))
    d2.connect("g", plant["F_in"])
    cl = d2.build()
    assert [s.name for s in cl.equations.states][-1] == "f.x"


def test_several_loops_are_reported_together():
    d = Diagram("two")
    a, b = Gain("a", 1.0), Sum("b", "++")
    d.connect(a, b["u1"])
    d.connect(b, a)
    d.connect(Constant("c", 1.0), b["u2"])
    p, q = Gain("p", 1.0), Gain("q", 2.0)
    d.connect(p, q)
    d.connect(q, p)
    with pytest.raises(BlockError) as exc:
        d.build()
    loops = [m for m in exc.value.problems if "algebraic loop" in m]
    assert len(loops) == 2
    assert any("a -> b -> a" in m for m in loops) and any("p -> q -> p" in m for m in loops)


def test_an_ideal_derivative_of_a_velocity_fed_back_as_force_is_an_algebraic_loop():
    """v' depends on F, so D(v) in F needs F: reported through the state equation."""
    d = Diagram("dloop")
    plant = d.plant(msd_equations())
    D = Derivative("D", gain=-1.0)
    d.connect(plant["v_M"], D)
    d.connect(D, plant["F_in"])
    with pytest.raises(BlockError, match=r"msd -> D -> msd; signals dv_M/dt -> D.u_dot"):
        d.build()
    # the derivative of a position is the velocity: no loop, exact
    d = Diagram("ok")
    plant = d.plant(msd_equations())
    D = Derivative("D", gain=-2)
    d.connect(plant["x"], D)
    d.connect(D, plant["F_in"])
    v, F_K, _ = plant.equations.state_symbols
    b, _, m = plant.equations.parameters
    assert (d.build().equations.derivative("v_M") - (-F_K - b * v - 2 * v) / m).expand() == 0


def test_discrete_feedthrough_loops_and_a_unit_delay_breaks_them():
    d = Diagram("dl")
    plant = d.plant(msd_equations())
    h = ZeroOrderHold("h", sample_time=1e-3)
    d.connect(plant["F_F"], h)
    d.connect(h, Gain("g", -0.5))
    d.connect("g", plant["F_in"])
    with pytest.raises(BlockError, match="through blocks msd -> h -> g -> msd"):
        d.build()
    d = Diagram("dl")
    plant = d.plant(msd_equations())
    z = UnitDelay("z", sample_time=1e-3)
    d.connect(plant["F_F"], z)
    d.connect(z, Gain("g", -0.5))
    d.connect("g", plant["F_in"])
    cl = d.build()
    assert cl.inputs == {"z.y": "held"}


def test_loop_of_python_blocks_with_feedthrough():
    d = Diagram("py")
    f1 = FunctionBlock("f1", inputs=["u"], outputs=["y"], output=lambda t, x, u: [u[0]])
    f2 = FunctionBlock("f2", inputs=["u"], outputs=["y"], output=lambda t, x, u: [u[0]])
    d.connect(f1, f2)
    d.connect(f2, f1)
    with pytest.raises(BlockError, match="f1 -> f2 -> f1"):
        d.build()


def test_parameters_must_not_shadow_plant_variables():
    d = Diagram("clash")
    plant = d.plant(msd_equations())
    c = UserBlock("c", inputs=["e"], outputs={"u": "-k_p*e - 10*v_M"})
    d.connect(plant["x"], c)
    d.connect(c, plant["F_in"])
    with pytest.raises(BlockError, match="uses v_M as a parameter, but it is a variable"):
        d.build()


def test_exposed_inputs_are_given_at_simulation():
    d = Diagram("ext")
    plant = d.plant(msd_equations())
    s, g = Sum("e", "+-"), Gain("kp", "k_p")
    name = d.expose(s["u1"], name="r")
    d.connect(plant["x"], s["u2"])
    d.connect(s, g)
    d.connect(g, plant["F_in"])
    cl = d.build()
    assert name == "r" and cl.external_inputs == ["r"]
    # (b = k = 0 would be refused, as by the plant alone: resistance 1/b, inductance 1/k)
    p = {"m": 1.0, "b": 2.0, "k": 1.0, "k_p": 4.0}
    model = cl.compile(p)
    with pytest.raises(InputError, match="without a value: r"):
        model.simulate(1.0)
    with pytest.raises(InputError, match="not inputs"):
        model.simulate(1.0, inputs={"r": 1.0, "q": 2.0})
    res = model.simulate(1.0, inputs={"r": 1.0}, rtol=1e-10, atol=1e-12)
    # x'' + 2 x' + x = 4 (1 - x): x = 0.8 (1 - exp(-t) (cos 2t + sin(2t)/2))
    t = res.t
    assert np.allclose(res["x"], 0.8 * (1 - np.exp(-t) * (np.cos(2 * t) + 0.5 * np.sin(2 * t))),
                       atol=1e-8)
    with pytest.raises(ParameterError, match=r"without a value in 'ext': \['k_p'\]"):
        cl.compile({"m": 1.0, "b": 2.0, "k": 1.0})
    with pytest.raises(ParameterError, match="not parameters"):
        cl.compile({**p, "zeta": 1.0})


def test_vector_signals_state_feedback_through_mux_and_matrix_gain():
    """u = -K [x, v] with K = [k1, k2] equals a PD loop: x'' = -(k + k1) x - (b + k2) v."""
    d = Diagram("sf")
    plant = d.plant(msd_equations())
    mux = Mux("mux", 2)
    K = Gain("K", [[-30.0, -4.0]])
    d.connect(plant["x"], mux["u1"])
    d.connect(plant["v_M"], mux["u2"])
    d.connect(mux, K)
    d.connect(K, plant["F_in"])
    split = Demux("split", [1, 1])
    d.connect(mux, split)
    d.add(split)
    cl = d.build()
    res = cl.simulate(2.0, parameters={"m": 1.0, "b": 1.0, "k": 70.0},
                      x0={"x": 1.0, "F_K": 70.0},  # spring force k x(0)
                      rtol=1e-10, atol=1e-12)
    # x'' + 5 x' + 100 x = 0, x(0) = 1, x'(0) = 0 (b = 0 would be refused: resistance 1/b)
    wd = math.sqrt(100 - 2.5**2)
    want = np.exp(-2.5 * res.t) * (np.cos(wd * res.t) + 2.5 / wd * np.sin(wd * res.t))
    assert np.max(np.abs(res["x"] - want)) < 1e-8
    assert np.array_equal(res["split.y1"], res["x"]) and np.array_equal(res["mux.y[1]"],
                                                                         res["v_M"])


def test_plant_expression_ports_and_sensor_auto_wiring():
    eqs = msd_equations()
    plant = Plant(eqs, name="rig")
    power = plant.output("F_in*v_M", name="P_in")
    with pytest.raises(BlockError, match="give name="):
        plant.output("2*x")
    with pytest.raises(BlockError, match="not variables or parameters"):
        plant.output("2*y", name="q")
    d = Diagram("wired")
    d.add(plant)
    d.connect(Step("f", 1.0), plant["F_in"])
    s = d.add(Sensor("pwr", power))
    assert d.driver(s["u"]) is power
    res = d.build().simulate(1.0, parameters={"m": 1.0, "b": 2.0, "k": 5.0})
    assert np.allclose(res["pwr.y"], res["v_M"] * 1.0)
    assert np.allclose(res["rig.P_in"], res["v_M"])


def test_discrete_block_reads_fresh_values_of_the_blocks_it_depends_on():
    """Two held blocks in series at the same instant: no extra sample of delay."""
    d = Diagram("chain")
    a = ZeroOrderHold("a", sample_time=0.1)
    b = DiscretePID("b", 2.0, sample_time=0.1)
    d.connect(Step("s", 1.0, time=0.05), a)
    d.connect(a, b)
    d.add(LowPass("sink", 1.0))
    d.connect(b, "sink")
    res = d.build().simulate(0.35, t_eval=np.array([0.0, 0.05, 0.1, 0.15, 0.2]))
    assert res["a.y"].tolist() == [0.0, 0.0, 1.0, 1.0, 1.0]
    assert res["b.u"].tolist() == [0.0, 0.0, 2.0, 2.0, 2.0]


def test_initial_states_by_name_and_block_defaults():
    d = Diagram("init")
    f = LowPass("f", 0.1, initial=2.0)
    d.connect(Constant("zero", 0.0), f)
    cl = d.build()
    res = cl.simulate(0.3, rtol=1e-10, atol=1e-12)
    assert np.allclose(res["f.y"], 2.0 * np.exp(-res.t / 0.1), atol=1e-9)
    res = cl.simulate(0.3, x0={"f.x": -1.0}, rtol=1e-10, atol=1e-12)
    assert res["f.y"][0] == -1.0
    with pytest.raises(InputError, match=r"not states of 'init': \['g.x'\]"):
        cl.simulate(0.3, x0={"g.x": 1.0})


def test_a_plant_with_algebraic_node_blocks_closes_without_a_false_loop():
    """The servovalve bridge's nodes are algebraic blocks inside the plant: a block's residual
    uses its own unknown, which is not a loop; feeding a node pressure back to the valve
    current through a gain is one."""
    from test_numerics_nonlinear import BRIDGE, bridge_graph

    from lgraph.numerics import compile

    eqs = bridge_graph().formulate(parameters=BRIDGE)
    d = Diagram("pl")
    plant = d.plant(eqs)
    e, k = Sum("e", "+-"), Gain("k", "k_c")
    d.connect(Constant("r", 1e6), e["u1"])
    d.connect(plant.output("P_CA - P_CB", name="P_L"), e["u2"])
    d.connect(e, k)
    d.connect(k, plant["i_v"])
    cl = d.build()
    assert [b.size for b in cl.equations.algebraic] == [1, 1]
    # the closed loop is the plant with i_v = k_c (r - P_L), at random states
    kc = 2e-7
    closed = compile(cl.equations, {**BRIDGE, "k_c": kc}, backend="python")
    open_ = compile(eqs, BRIDGE, backend="python")
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = [rng.uniform(-3e-5, 3e-5), rng.uniform(-3e-5, 3e-5), rng.uniform(1e6, 6e6),
             rng.uniform(1e6, 6e6)]
        i = kc * (1e6 - (x[2] - x[3]))
        assert np.allclose(closed.rhs(0.0, x), open_.rhs(0.0, x, {"i_v": i}), rtol=1e-10)
    # a node pressure (an algebraic unknown) straight back to the current: a real loop
    d2 = Diagram("pl")
    plant = d2.plant(eqs)
    d2.connect(plant["P_O1"], Gain("g", 1e-7))
    d2.connect("g", plant["i_v"])
    with pytest.raises(BlockError, match="algebraic loop"):
        d2.build()
