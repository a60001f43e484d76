"""``lgraph sweep --units`` with JSON and store outputs: the JSON names each column's SI unit
and, with ``--units``, the display unit; a Parquet or SQLite output refuses ``--units`` it
could not apply (review finding 5)."""

import json
from pathlib import Path

import pytest

from lgraph.cli.main import main

TANK = str(Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml")
BASE = ["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "2",
        "--backend", "python", "--workers", "1", "--grid", "G_drain=2e-7"]


def test_json_carries_units_and_display_units(tmp_path):
    plain, shown = tmp_path / "a.json", tmp_path / "b.json"
    assert main([*BASE, "--out", str(plain)]) == 0
    assert main([*BASE, "--units", "bar", "--out", str(shown)]) == 0
    a, b = json.loads(plain.read_text()), json.loads(shown.read_text())
    assert a["units"]["final(P_Ctank)"] == "Pa" and "display_units" not in a
    assert b["display_units"]["final(P_Ctank)"] == "bar" and b["units"] == a["units"]
    # values stay SI (wall time aside, a measurement)
    assert [{**r, "wall_time": 0} for r in b["rows"]] == [{**r, "wall_time": 0}
                                                          for r in a["rows"]]
    assert set(a["units"]) == set(a["rows"][0]) and a["units"]["wall_time"] == "s"


@pytest.mark.parametrize("name", ["s.sqlite", "s.parquet"])
def test_store_outputs_refuse_units(tmp_path, capsys, name):
    assert main([*BASE, "--units", "bar", "--out", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert "--units 'bar'" in err and "SI" in err and ".csv or .json" in err
    assert not (tmp_path / name).exists()
