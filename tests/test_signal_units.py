"""Units of inputs and block signals: declared by the graph (a source's variable, a
component's modulating input), by a block (``units=``), or carried along connections and
through blocks whose ports share a unit, where that is unambiguous; shown in results."""

import pytest

import lgraph
from lgraph.blocks import PD, BlockError, Diagram, Step, UserBlock, ZeroOrderHold
from lgraph.blocks.signal_units import port_units
from lgraph.components.hydraulic import Capacitance, PressureSource, Servovalve
from lgraph.errors import ElementError
from lgraph.numerics import compile, simulate

PARAMS = {"m": 2.0, "b": 1.0, "k": 50.0, "k_p": 400.0, "k_d": 40.0}


def msd():
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g


def pd_loop(*, hold=False):
    d = Diagram("pd")
    plant = d.plant(msd().formulate())
    pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
    d.connect(Step("r", 0.01), pd["r"])
    d.connect(plant["x"], pd["y"])
    if hold:
        d.connect(pd, ZeroOrderHold("h", sample_time=1e-3))
        d.connect("h.y", plant["F_in"])
    else:
        d.connect(pd, plant["F_in"])
    return d


def test_source_values_take_the_unit_of_the_variable_they_set():
    g = lgraph.LinearGraph("two")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "ground"), "R")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    assert g.input_units() == {"V_s": "V", "F_in": "N"}
    eqs = g.formulate()
    res = simulate(compile(eqs, {"R": 1.0, "m": 1.0}), 0.1, inputs={"V_s": 1.0, "F_in": 2.0},
                   t_eval=3)
    assert res.info["V_s"].unit == "V" and res.info["F_in"].unit == "N"
    assert "F_in [N]" in res.to_csv(units=True).splitlines()[0].split(",")


def test_an_input_setting_variables_of_two_units_gets_none():
    g = lgraph.LinearGraph("odd")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "u")
    g.add_D("R", "electrical", ("a", "ground"), "R")
    g.add_through_source("F", "translational", ("ground", "m"), "u")
    g.add_A("M", "translational", ("m", "ground"), "m")
    assert g.input_units() == {}


def test_declared_units_and_their_errors():
    g = lgraph.LinearGraph("d")
    g.declare_inputs("w", units={"w": "rad/s"})
    assert g.input_units() == {"w": "rad/s"}
    with pytest.raises(ElementError, match="'q': not a declared input"):
        g.declare_inputs("p", units={"q": "A"})


def test_servovalve_current_is_in_ampere_through_to_the_result():
    g = lgraph.LinearGraph("sv")
    PressureSource("Ps", ("p", "ground"), p="P_s").add_to(g)
    Servovalve.from_datasheet("SV", {"P": "p", "T": "ground", "A": "a", "B": "b"},
                              Q_N=19e-3 / 60, dp_N=70e5, Q_lk=0.5e-3 / 60, P_s=70e5,
                              i_N=0.04).add_to(g)
    for k, n in enumerate("ab"):
        Capacitance(f"C{k}", (n, "ground"), V=1e-4, beta=1e9).add_to(g)
    eqs = g.formulate()
    assert eqs.input_units == {"P_s": "Pa", "i_sv": "A"}
    res = simulate(compile(eqs), 1e-3, inputs={"P_s": 70e5, "i_sv": 0.01}, t_eval=3)
    assert (res.info["i_sv"].unit, res.info["P_s"].unit) == ("A", "Pa")
    d = Diagram("loop")
    plant = d.plant(eqs)
    assert plant["i_sv"].unit == "A"


def test_pd_loop_signals_carry_units_and_plot_on_their_own_axes():
    d = pd_loop()
    units = port_units(d)
    assert units[("pd", "u")] == "N"  # drives the force source
    assert units[("pd", "y")] == "m" and units[("pd", "r")] == "m"  # r - y: one unit
    assert units[("r", "y")] == "m"  # the reference, through PD's r
    res = d.build().simulate(0.2, parameters=PARAMS, t_eval=21)
    assert res.info["pd.u"].unit == "N" and res.info["r.y"].unit == "m"
    header = res.to_csv(units=True).splitlines()[0].split(",")
    assert "pd.u [N]" in header and "r.y [m]" in header
    pytest.importorskip("matplotlib").use("Agg")
    fig = res.plot("x", "r.y", "pd.u")
    labels = {a.get_ylabel(): sorted(ln.get_label() for ln in a.get_lines()) for a in fig.axes}
    assert labels == {"position x, r.y [m]": ["r.y", "x"], "force pd.u [N]": ["pd.u"]}


def test_held_signals_of_the_shell_carry_units():
    res = pd_loop(hold=True).build().simulate(0.05, parameters=PARAMS, t_eval=11)
    assert res.info["h.y"].unit == "N" and res.info["pd.u"].unit == "N"


def test_user_block_units_and_ambiguity():
    d = Diagram("amb")
    plant = d.plant(msd().formulate())
    c = UserBlock("c", inputs=["a"], outputs={"f": "g*a"}, units={"a": "m"})
    s = Step("s", 1.0)
    d.connect(s, plant["F_in"], c["a"])  # one unitless signal into N and m: no unit
    d.connect(c, UserBlock("sink", inputs=["z"], outputs={"q": "z"}, units={"q": "N"})["z"])
    units = port_units(d)
    assert ("s", "y") not in units and ("c", "f") not in units
    assert units[("c", "a")] == "m" and units[("sink", "q")] == "N"


def test_bad_block_units_are_refused_with_block_and_port():
    with pytest.raises(BlockError) as exc:
        UserBlock("c", inputs=["e"], outputs={"u": "k*e"}, units={"u": "mA", "e": "furlong"})
    text = str(exc.value)
    assert "block 'c', port 'u'" in text and "not an SI unit" in text
    assert "block 'c', port 'e'" in text and "unknown unit 'furlong'" in text


def test_derivative_integrator_and_source_derivatives_derive_their_units():
    from lgraph.blocks import Derivative, FilteredDerivative, Integrator, LowPass

    d = Diagram("rates")
    plant = d.plant(msd().formulate())
    dx, fd, ix, lp = (Derivative("dx"), FilteredDerivative("fd", 0.01), Integrator("ix"),
                      LowPass("lp", 0.01, gain=3.0, gain_unit="N/m"))
    d.connect(plant["x"], dx["u"], fd["u"], ix["u"], lp["u"])
    r = Step("r", 1.0)
    d.connect(r, plant["F_in"])
    units = port_units(d)
    assert units[("dx", "y")] == "m/s" and units[("fd", "y")] == "m/s"
    assert units[("ix", "y")] == "m*s" and units[("lp", "y")] == "N"
    assert units[("r", "y_dot")] == "N/s" and units[("r", "y_ddot")] == "N/s^2"
    # carried backwards too: an integrator whose output is a position takes a velocity
    d2 = Diagram("back")
    p2 = d2.plant(msd().formulate())
    i2 = Integrator("i2")
    d2.connect(i2, p2["F_in"])
    assert port_units(d2)[("i2", "u")] == "N/s"


def test_a_gain_with_a_unit_sets_its_output_and_a_gain_without_one_leaves_it_unknown():
    from lgraph.blocks import Gain

    d = Diagram("spring")
    plant = d.plant(msd().formulate())
    k = Gain("k", "k_s", unit="N/m")
    d.connect(plant["x"], k["u"])
    d.connect(k, plant["F_in"])
    assert port_units(d)[("k", "y")] == "N"
    d = Diagram("bare")
    plant = d.plant(msd().formulate())
    g = Gain("g", "k_s")
    d.connect(plant["x"], g["u"])
    d.connect(g, plant["F_in"])
    assert ("g", "y") in port_units(d) and port_units(d)[("g", "y")] == "N"  # from the plant
    assert port_units(d)[("g", "u")] == "m"  # nothing derived: both ends are the plant's
    with pytest.raises(BlockError, match="block 'bad', unit of the gain: unit 'mm' is not an SI"):
        Gain("bad", 2.0, unit="mm")


def test_a_gain_of_the_wrong_unit_is_an_error_naming_the_block():
    from lgraph.blocks import Gain

    d = Diagram("wrong")
    plant = d.plant(msd().formulate())
    k = Gain("k", "k_s", unit="N*s/m")  # a damping gain on a position
    d.connect(plant["x"], k["u"])
    d.connect(k, plant["F_in"])
    with pytest.raises(BlockError) as exc:
        d.build()
    text = str(exc.value)
    assert "unit mismatch at block 'k' (Gain, y is u times N*s/m)" in text
    assert "is in m (from msd.x)" in text and "(from msd.F_in)" in text


def test_a_sum_of_different_units_is_an_error_naming_the_blocks_and_the_sources():
    from lgraph.blocks import Sum

    d = Diagram("sum")
    plant = d.plant(msd().formulate())
    e = Sum("e", {"r": "+", "m": "-"})
    d.connect(plant["x"], e["r"])
    d.connect(plant["v_M"], e["m"])
    d.connect(e, UserBlock("c", inputs=["z"], outputs={"f": "g*z"})["z"])
    d.connect("c.f", plant["F_in"])
    with pytest.raises(BlockError) as exc:
        d.build()
    text = str(exc.value)
    assert "unit mismatch at block 'e' (Sum, its ports share one unit)" in text
    assert "(from msd.x)" in text and "(from msd.v_M)" in text and "m/s" in text


def test_a_pid_comparing_different_units_is_an_error():
    d = Diagram("cmp")
    plant = d.plant(msd().formulate())
    pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
    d.connect(Step("r", 0.01, unit="N"), pd["r"])
    d.connect(plant["x"], pd["y"])
    d.connect(pd, plant["F_in"])
    with pytest.raises(BlockError, match=r"unit mismatch at block 'pd' \(PD, its ports share "
                                         r"one unit\).*pd\.r.* N \(from r\.y\)"):
        d.build()
