"""``lgraph equations --units`` with ``--format json`` and ``latex`` (review finding 5): JSON
names the SI unit of the parameters it lists and the display unit of each value; LaTeX,
which has no values to convert, refuses ``--units``."""

import json
from pathlib import Path

from lgraph.cli.main import main
from lgraph.io.netlist import load

TANK = str(Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml")


def test_json_carries_parameter_units_and_display_units(capsys):
    assert main(["equations", TANK, "--symbolic", "--format", "json", "--units",
                 "bar,L/min"]) == 0
    d = json.loads(capsys.readouterr().out)
    units = load(TANK).units
    assert d["parameter_units"] == {k: units.get(k, "") for k in d["parameter_values"]}
    assert d["parameter_units"]["C_tank"] == "m^3/Pa"
    assert d["display_units"]["P_Ctank"] == "bar" and d["display_units"]["Q_Drain"] == "L/min"
    assert set(d["display_units"]) == set(d["units"])
    assert main(["equations", TANK, "--symbolic", "--format", "json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "display_units" not in plain and plain["parameter_units"] == d["parameter_units"]


def test_latex_refuses_units(capsys):
    assert main(["equations", TANK, "--format", "latex", "--units", "bar"]) == 2
    err = capsys.readouterr().err
    assert "--units 'bar' with --format latex" in err and "leave --units out" in err
    assert main(["equations", TANK, "--format", "latex"]) == 0
