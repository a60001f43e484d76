"""lgraph sweep on the command line: a textbook circuit (line, tank, drain orifice) against its
steady state in closed form, every output format, resuming from the store, clear errors."""

import csv
import json
import math
import sqlite3
from pathlib import Path

import pytest

from lgraph.cli.main import main

TANK = str(Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml")
P_S, R_LINE = 7e6, 4.53e8
BASE = ["sweep", TANK, "--input", f"P_s={P_S}", "--metric", "final:P_Ctank", "--t-end", "2",
        "--backend", "python", "--workers", "1"]


def steady_pressure(G, R=R_LINE):
    """(P_s - P)/R = G sqrt(P): sqrt(P) solves x^2 + R G x - P_s = 0."""
    x = (-R * G + math.sqrt((R * G) ** 2 + 4 * P_S)) / 2
    return x * x


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_grid_of_a_netlist_parameter_reaches_the_closed_form_steady_state(tmp_path):
    out = tmp_path / "tank.csv"
    assert main([*BASE, "--grid", "G_drain=1e-7:3e-7:3", "--out", str(out)]) == 0
    got = rows(out)
    assert [float(r["G_drain"]) for r in got] == pytest.approx([1e-7, 2e-7, 3e-7])
    for r in got:
        assert r["status"] == "ok" and r["error"] == ""
        assert float(r["final(P_Ctank)"]) == pytest.approx(
            steady_pressure(float(r["G_drain"])), rel=1e-4)


def test_samples_to_json_and_sqlite_and_a_rerun_computes_nothing(tmp_path, capsys):
    js, db = tmp_path / "s.json", tmp_path / "s.sqlite"
    args = [*BASE, "--samples", "3", "--range", "G_drain=1e-7:3e-7", "--seed", "5"]
    assert main([*args, "--out", str(js)]) == 0
    data = json.loads(js.read_text())
    assert data["parameters"] == ["G_drain"] and data["metrics"] == ["final(P_Ctank)"]
    for r in data["rows"]:
        assert r["final(P_Ctank)"] == pytest.approx(steady_pressure(r["G_drain"]), rel=1e-4)
    assert main([*args, "--out", str(db)]) == 0
    capsys.readouterr()
    assert main([*args, "--out", str(db)]) == 0
    assert "3 points (0 computed, 0 failed)" in capsys.readouterr().err
    with sqlite3.connect(db) as con:
        vals = [r[0] for r in con.execute("SELECT G_drain FROM points ORDER BY point")]
    assert vals == [r["G_drain"] for r in data["rows"]]


def test_bad_command_lines_exit_2_naming_the_problem(tmp_path, capsys):
    assert main([*BASE, "--grid", "G_drain=1:2"]) == 2
    assert "--grid 'G_drain=1:2': write NAME=START:STOP:COUNT" in capsys.readouterr().err
    assert main([*BASE, "--grid", "L_x=1:2:2"]) == 2
    err = capsys.readouterr().err
    assert "L_x: not parameters or inputs" in err and "G_drain" in err
    assert main([*BASE]) == 2
    assert "give --grid" in capsys.readouterr().err
    assert main([*BASE, "--grid", "G_drain=1e-7", "--out", str(tmp_path / "no" / "x.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad_metric = [a if a != "final:P_Ctank" else "mean:P_Ctank" for a in BASE]
    assert main([*bad_metric, "--grid", "G_drain=1e-7"]) == 2
    assert "unknown kind 'mean'" in capsys.readouterr().err


def test_a_system_setting_is_swept_from_its_operating_point(capsys):
    # the open-loop servo starts at its trim (rod at x_0, at rest) for every load mass
    assert main(["sweep", "servo", "--grid", "M_L=50,500", "--metric", "final:x_p", "--t-end",
                 "0.01", "--backend", "python", "--workers", "1", "--points", "11"]) == 0
    got = list(csv.DictReader(capsys.readouterr().out.splitlines()))
    assert [r["status"] for r in got] == ["ok", "ok"]
    for r in got:
        assert float(r["final(x_p)"]) == pytest.approx(0.1, abs=1e-9)
