"""Review findings on display units: the mapping form honoured by tables and ``show``,
torque told from energy, empty entries refused, a negative zero kept, a repeated unit named."""

import math

import pytest

from lgraph.display.tables import parameter_table
from lgraph.expressions.display_units import display_units
from lgraph.expressions.units import UnitProblem

ROWS = [{"name": "P_s", "value": 7e6, "unit": "Pa"}, {"name": "x_0", "value": 0.02, "unit": "m"}]


def _values(table):
    return {r["name"]: (r["value"], r["unit"]) for r in table.rows}


def test_mapping_by_unit_and_by_name_is_honoured_by_parameter_table():
    assert _values(parameter_table(ROWS, units={"Pa": "bar"})) == {
        "P_s": (pytest.approx(70.0, rel=1e-15), "bar"), "x_0": (0.02, "m")}
    assert _values(parameter_table(ROWS, units={"x_0": "mm"})) == {
        "P_s": (7e6, "Pa"), "x_0": (pytest.approx(20.0, rel=1e-15), "mm")}
    # exact text (CSV) through the mapping reads back bit for bit
    du = display_units({"Pa": "bar"})
    text = parameter_table(ROWS, units={"Pa": "bar"}, exact=True).rows[0]["value"]
    assert text == "70.0" and du.to_si(text, "Pa") == 7e6


@pytest.mark.parametrize("units, words", [
    ({"P_s": "mm"}, ["'mm'", "P_s", "Pa"]),
    ({"Q_nominal": "L/min"}, ["'Q_nominal'", "neither", "P_s"]),
])
def test_mapping_that_cannot_be_honoured_is_refused(units, words):
    with pytest.raises(UnitProblem) as err:
        parameter_table(ROWS, units=units)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_mapping_show_and_text():
    du = display_units({"Pa": "bar"})
    assert du.show(7e6, "Pa") == "70 bar" and du.unit_of("m") == "m"
    assert display_units({"P_1": "bar"}).show(7e6, "Pa", name="P_1") == "70 bar"
    assert display_units({"P_1": "bar"}).show(7e6, "Pa", name="P_2") == "7e+06 Pa"
    with pytest.raises(UnitProblem, match="'mm'"):
        display_units({"Pa": "mm"}).show(7e6, "Pa")


def test_torque_and_energy_are_different_kinds():
    assert display_units("kJ").unit_of("N m") == "N m"
    assert display_units("kJ").unit_of("J") == "kJ"
    assert display_units("mN m").unit_of("J") == "J"
    assert display_units("mN m").convert("N m") == ("mN m", 1000.0)
    assert str(display_units("kJ,mN m")) == "kJ,mN m"  # one of each, no 'second unit'


@pytest.mark.parametrize("spec", ["bar,,mm", ",", " ", "", "bar,", []])
def test_empty_entries_are_refused(spec):
    with pytest.raises(UnitProblem, match=r"empty entry.*'si' for SI"):
        display_units(spec, what="--units")


def test_negative_zero_reads_back_with_its_sign():
    du = display_units("bar")
    assert du.text(-0.0, "Pa") == "-0.0"
    assert math.copysign(1.0, du.to_si("-0.0", "Pa")) == -1.0
    assert math.copysign(1.0, du.to_si("0.0", "Pa")) == 1.0


def test_a_unit_given_twice_says_so():
    with pytest.raises(UnitProblem) as err:
        display_units("mm,mm")
    assert "'mm' is given twice" in str(err.value) and "second" not in str(err.value)
