"""Units a user writes: quantities checked against the declared unit and converted to SI.

Reference values are independent of lgraph and of sympy: the definitions of the units
(1 bar = 1e5 Pa, 1 L = 1e-3 m^3, 1 psi = 6894.757293168 Pa (NIST SP 811), 1 rpm = 2 pi/60
rad/s).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph import ElementError, parse_value
from lgraph.cli.main import main
from lgraph.expressions.parser import ValueProblem, parse_number, unit_of
from lgraph.expressions.units import (
    UnitProblem,
    element_value_unit,
    from_si,
    known_units,
    parse_unit,
)

CASES = [
    ("70 bar", "Pa", 70e5),
    ("19 L/min", "m^3/s", 19e-3 / 60),
    ("1 GPa", "Pa", 1e9),
    ("1500 rpm", "rad/s", 1500 * 2 * math.pi / 60),
    ("90 deg", "rad", math.pi / 2),
    ("1 psi", "Pa", 6894.757293168),
    ("3 mm^2", "m^2", 3e-6),
    ("1 kN m", "N m", 1e3),
    ("2.5e-3 m^3/(s Pa^0.5)", "m^3/(s Pa^0.5)", 2.5e-3),
    ("1 bar/(L/min)", "Pa s/m^3", 1e5 / (1e-3 / 60)),
    ("-3.5 mm", "m", -3.5e-3),
    ("2*pi rad/s", "rad/s", 2 * math.pi),
    ("(1 + 1/2) ms", "s", 1.5e-3),
    ("10 uF", "F", 10e-6),
    ("4.7 kOhm", "Ohm", 4.7e3),
    ("250 kg", "kg", 250.0),
    ("1 min^-1", "Hz", 1 / 60),
]


@pytest.mark.parametrize("text, unit, si", CASES)
def test_quantities_convert_to_si(text, unit, si):
    assert parse_number(text, unit=unit) == pytest.approx(si, rel=1e-12)


@pytest.mark.parametrize("text, unit", [("2 m", "Pa"), ("1 bar", "m^3/s"), ("3 L", "m^2"),
                                        ("5 kg", "N"), ("1 GPa m", "Pa")])
def test_wrong_dimension_names_given_and_expected_unit(text, unit):
    given = text.split(" ", 1)[1]
    with pytest.raises(UnitProblem, match=rf"is in {re.escape(given)} .*expected unit is "
                                          rf"{re.escape(unit)} "):
        parse_value(text, unit=unit)


def test_hz_is_not_taken_for_rad_per_second():
    with pytest.raises(UnitProblem, match="Hz counts cycles"):
        parse_value("50 Hz", unit="rad/s")
    with pytest.raises(UnitProblem, match="Hz counts cycles"):
        parse_value("50 rpm", unit="Hz")


def test_a_unit_needs_a_known_expected_unit():
    for text in ("70 bar", "1 m"):
        with pytest.raises(ValueProblem, match="only where the expected unit is known"):
            parse_value(text)
    with pytest.raises(ValueProblem, match="no fixed unit"):
        parse_value("3 Pa", unit="unit of u")


def test_a_unit_only_follows_a_number():
    """Names in the number part are parameters, names in the unit part are units."""
    assert parse_value("2*L", unit="m^3") == 2 * sp.Symbol("L")
    assert parse_value("2 L", unit="m^3") == pytest.approx(2e-3)
    with pytest.raises(ValueProblem, match="may only follow a number"):
        parse_value("P_s bar", unit="Pa")
    assert unit_of("2 L") == "L" and unit_of("2*L") is None and unit_of("x.y") is None


def test_no_unit_is_called_t_pi_or_like_a_digit():
    names = known_units()
    assert not {"t", "pi", "l", "degC", "degF"} & set(names)
    with pytest.raises(UnitProblem, match="did you mean 'L'"):
        parse_unit("l")


def test_unit_names_colliding_with_functions_are_units():
    assert parse_unit("min").factor == 60 and parse_unit("L/min").factor == sp.Rational(1, 60000)


def test_every_declared_component_unit_is_readable_or_not_fixed():
    import lgraph.components.electrical
    import lgraph.components.hydraulic
    import lgraph.components.mechanical  # noqa: F401
    from lgraph.components.base import REGISTRY

    not_fixed = []
    for cls in REGISTRY.values():
        for p in cls.parameters:
            if not p.unit:
                continue
            try:
                parse_unit(p.unit)
            except UnitProblem:
                not_fixed.append(p.unit)
    assert all("unit of" in u for u in not_fixed), not_fixed


def test_element_value_units_follow_the_domain():
    # capacitance = through x time / across, resistance across / through
    assert parse_unit(element_value_unit("A", "hydraulic")).dimension == \
        parse_unit("m^3/Pa").dimension
    assert parse_unit(element_value_unit("T", "translational")).dimension == \
        parse_unit("m/N").dimension
    assert parse_unit(element_value_unit("D", "electrical")).dimension == \
        parse_unit("Ohm").dimension
    assert element_value_unit("transformer", "hydraulic") is None


def test_component_call_with_units_equals_si_call():
    from lgraph.components.hydraulic import Capacitance, ReliefValve

    a = Capacitance("C1", ["a", "ground"], V="1 L", beta="1.5 GPa")
    b = Capacitance("C1", ["a", "ground"], V=1e-3, beta=1.5e9)
    assert float(a.V) == float(b.V) and float(a.beta) == float(b.beta)
    r = ReliefValve("RV", ["a", "b"], p_set="70 bar", G=1e-6, p_open="5 bar")
    assert float(r.p_set) == 7e6 and float(r.p_open) == 5e5


def test_component_call_with_sympy_units():
    from sympy.physics import units as u

    from lgraph.components.hydraulic import Capacitance

    c = Capacitance("C1", ["a", "ground"], V=2 * u.liter, beta=1 * u.giga * u.pascal)
    assert float(c.V) == pytest.approx(2e-3) and float(c.beta) == pytest.approx(1e9)
    with pytest.raises(ElementError, match=r"'V'.*expected unit is m\^3"):
        Capacitance("C1", ["a", "ground"], V=2 * u.meter, beta=1e9)


def test_component_wrong_unit_names_element_parameter_and_units():
    from lgraph.components.hydraulic import Capacitance

    with pytest.raises(ElementError) as exc:
        Capacitance("C9", ["a", "ground"], V="1 bar", beta="1 GPa m")
    problems = [p for p in exc.value.problems if "is in" in p]
    assert len(problems) == 2  # both parameters, in one round
    assert "element 'C9'" in problems[0] and "'V'" in problems[0]
    assert "is in bar" in problems[0] and "expected unit is m^3" in problems[0]
    assert "'beta'" in problems[1] and "expected unit is Pa" in problems[1]


def test_graph_element_value_with_unit():
    g = lgraph.LinearGraph()
    g.add_element("C", "A", "hydraulic", ["a", "ground"], "2e-3 L/bar")
    assert float(g.element("C").value) == pytest.approx(2e-6 / 1e5)
    with pytest.raises(ElementError, match=r"element 'R'.*expected unit is Pa\*s/m\^3"):
        g.add_element("R", "D", "hydraulic", ["a", "ground"], "1 bar")


NETLIST = """
[parameters]
P_s = {ps}
R1 = {r}
C1 = {c}

[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"

[[element]]
name = "R"
kind = "D"
domain = "hydraulic"
nodes = ["s", "a"]
value = "R1"

[[element]]
name = "C"
kind = "hydraulic.Capacitance"
nodes = ["a", "ground"]
V = "C1"
beta = {beta}
"""


def test_netlist_quantities_give_the_same_equations_as_si():
    from lgraph.io import netlist

    with_units = netlist.loads(NETLIST.format(ps='"70 bar"', r='"1 bar/(L/min)"',
                                              c='"0.5 L"', beta='"1.4 GPa"'))
    si = netlist.loads(NETLIST.format(ps=7e6, r=1e5 / (1e-3 / 60), c=0.5e-3, beta=1.4e9))
    assert with_units.parameters == pytest.approx(si.parameters, rel=1e-12)
    assert with_units.units == {"P_s": "Pa", "R1": "Pa*s/m^3", "C1": "m^3"}
    a, b = with_units.formulate(), si.formulate()
    for ea, eb in zip(a.rhs, b.rhs, strict=True):
        assert abs(float(sp.simplify(ea - eb).subs({s: 1.0 for s in ea.free_symbols}))) < 1e-6


def test_netlist_wrong_parameter_unit_reported_with_other_problems():
    from lgraph.io import netlist

    text = NETLIST.format(ps='"70 m"', r='"-1 bar/(L/min)"', c='"0.5 L"', beta='"1.4 GPa"')
    with pytest.raises(lgraph.ValidationError) as exc:
        netlist.loads(text + "\n")
    msgs = "\n".join(exc.value.problems)
    assert "parameter 'P_s'" in msgs and "is in m" in msgs and "expected unit is Pa" in msgs
    assert "element 'R'" in msgs and "must be positive" in msgs


def test_cli_set_with_unit_equals_si(tmp_path, capsys):
    path = tmp_path / "n.toml"
    path.write_text(NETLIST.format(ps=1.0, r=1e9, c=1e-3, beta=1e9))
    assert main(["linearize", str(path), "--set", "P_s=50 bar", "--set", "beta=2 GPa",
                 "--format", "json"]) == 2  # beta is a literal, not a parameter
    capsys.readouterr()
    outs = []
    for sets in (["C1=2 L", "R1=1 bar/(L/min)"], [f"C1={2e-3!r}", f"R1={1e5 / (1e-3 / 60)!r}"]):
        args = ["linearize", str(path)]
        for s in sets:
            args += ["--set", s]
        assert main(args) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    assert main(["linearize", str(path), "--set", "C1=2 bar"]) == 2
    err = capsys.readouterr().err
    assert "--set C1" in err and "expected unit is m^3" in err


def test_cli_set_with_unit_on_a_system(capsys):
    assert main(["equations", "servo", "--set", "M_L=250 m"]) == 2
    assert "expected unit is kg" in capsys.readouterr().err


def test_display_conversion():
    np.testing.assert_allclose(from_si([1e5, 7e6], "Pa", "bar"), [1.0, 70.0])
    np.testing.assert_allclose(from_si([1e-3 / 60], "m^3/s", "L/min"), [1.0])
    with pytest.raises(UnitProblem, match="display unit 'mm'"):
        from_si([1.0], "Pa", "mm")


#: compound units and their names with powers (the independent form of each)
COMPOUND = {"m^3/(s Pa)": {"m": 3, "s": -1, "Pa": -1}, "Pa^(1/2)": {"Pa": sp.Rational(1, 2)},
            "L/min": {"L": 1, "min": -1}, "kN*mm": {"kN": 1, "mm": 1}, "N m": {"N": 1, "m": 1},
            "deg/s": {"deg": 1, "s": -1}, "rpm/s": {"rpm": 1, "s": -1},
            "mA/V": {"mA": 1, "V": -1}, "kg m^2": {"kg": 1, "m": 2},
            "uF*kOhm": {"uF": 1, "kOhm": 1}, "psi^-1": {"psi": -1}, "ms^2": {"ms": 2},
            "W/(m kg)": {"W": 1, "m": -1, "kg": -1}}


def test_units_composed_from_the_names_table_equal_sympys_own_conversion():
    """``parse_unit`` composes a unit's factor and dimension from each name's (the table the
    derived-data cache keeps); sympy.physics.units converting the whole expression at once
    is the independent derivation."""
    from lgraph.expressions import units as U

    known = U.known_units()
    cases = {**{n: {n: 1} for n in known}, **COMPOUND}
    for text, powers in cases.items():
        got = U.parse_unit(text)
        e = sp.Mul(*(known[n] ** p for n, p in powers.items()))
        assert sp.simplify(got.factor - U._scale(e)) == 0, text
        assert got.dimension == U._dimension(e), text
