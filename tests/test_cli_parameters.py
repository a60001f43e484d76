"""``lgraph parameters``: the parameter sheet of a prebuilt system or a netlist (issue 25's
interface: JSON is a list of objects with ``name``, ``value`` (SI), ``unit`` (SI),
``description``, ``source`` and, for derived values, ``formula``)."""

import csv
import io
import json
import math

import pytest

from lgraph.cli import main
from lgraph.io import gallery
from lgraph.systems.servo import ServoParameters
from lgraph.systems.servo.parameters import DERIVED


def _run(capsys, *args):
    capsys.readouterr()
    assert main(["parameters", *args]) == 0
    return capsys.readouterr().out


def test_servo_sheet_lists_every_parameter_with_value_unit_and_source(capsys):
    rows = json.loads(_run(capsys, "servo", "--format", "json"))
    by = {r["name"]: r for r in rows}
    primary = ServoParameters.describe()
    assert {p["name"] for p in primary} | set(DERIVED) <= set(by)
    for p in primary:
        r = by[p["name"]]
        assert list(r)[:5] == ["name", "value", "unit", "description", "source"]
        assert r["value"] == pytest.approx(p["default"]) and r["unit"] == p["unit"]
        assert r["source"] == p["source"] and r["description"] == p["description"]
    nominal = ServoParameters()
    for name in DERIVED:  # derived values are the parameter set's own, with their formula
        assert by[name]["source"] == "derived" and by[name]["formula"]
        assert by[name]["value"] == pytest.approx(float(getattr(nominal, name)))
    assert by["A_1"]["formula"] == "pi D^2/4" and by["A_1"]["unit"] == "m^2"


def test_set_shows_in_the_sheet_and_in_what_is_derived_from_it(capsys):
    rows = {r["name"]: r for r in json.loads(_run(capsys, "servo", "--set", "M_L=500",
                                                   "--format", "json"))}
    assert rows["M_L"]["value"] == 500.0 and rows["M_L"]["source"] == "--set"
    want = ServoParameters(M_L=500.0)
    assert rows["F_gL"]["value"] == pytest.approx(want.F_gL)
    assert rows["B_s"]["value"] == pytest.approx(want.B_s)
    assert rows["F_gL"]["value"] == pytest.approx(500 * 9.81 * math.sin(math.radians(30)))


def test_netlist_sheet_and_the_other_formats(tmp_path, capsys):
    gallery.write("line_tank", tmp_path)
    net = str(tmp_path / "line_tank.toml")
    rows = json.loads(_run(capsys, net, "--set", "C_tank=3e-12", "--format", "json"))
    by = {r["name"]: r for r in rows}
    assert by["C_tank"] == {"name": "C_tank", "value": 3e-12, "unit": "m^3/Pa",
                            "description": "", "source": "--set"}
    assert by["R_line"]["value"] == 4.53e8 and by["R_line"]["source"].startswith("netlist")
    table = list(csv.DictReader(io.StringIO(_run(capsys, net, "--format", "csv"))))
    assert [r["name"] for r in table] == [r["name"] for r in rows]
    md = _run(capsys, net, "--format", "markdown").splitlines()
    assert md[0] == "| name | value | unit | description | source | formula |"
    assert len(md) == 2 + len(rows)
    text = _run(capsys, net).splitlines()
    assert text[0].split()[:5] == ["name", "value", "unit", "description", "source"]


def test_unknown_setting_is_refused(capsys):
    assert main(["parameters", "servo", "--set", "nonsense=1"]) == 2
    assert "nonsense" in capsys.readouterr().err
