"""Prebuilt systems on the command line: listing, equations, trimmed linearisation with modes,
--set for systems and netlists, compare-paper, and the errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from lgraph.cli.main import main
from lgraph.io.prebuilt import NominalPoint, PrebuiltSystem, Setting, SystemError_, systems

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = str(ROOT / "examples" / "line_tank.toml")


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_systems_lists_both_servos(capsys):
    code, out, _ = run(capsys, "systems")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == ["servo", "servo-constrained"]
    assert set(systems()) >= {"servo", "servo-constrained"}


def test_equations_of_the_servo(capsys):
    code, out, _ = run(capsys, "equations", "servo")
    assert code == 0
    assert out.count("/dt = ") == 10 and out.count("[solve for ") == 2
    for name in ("P_CL1", "Q_L1", "P_1", "P_2", "Q_L2", "P_CL2", "v_p", "F_Ks", "v_L", "x_p"):
        assert f"d{name}/dt" in out


def test_linearize_servo_trims_the_bias_current_and_lists_modes(capsys):
    code, out, _ = run(capsys, "linearize", "servo", "--format", "json")
    assert code == 0
    data = json.loads(out)
    for key in ("states", "inputs", "operating_point", "A", "B", "C", "D", "outputs",
                "eigenvalues"):
        assert key in data
    assert set(data["inputs"]) == {"P_s", "i_sv"}
    assert data["solved_inputs"] == ["i_sv"]
    assert data["operating_point"]["v_p"] == 0.0 and data["operating_point"]["x_p"] == 0.1
    assert -1e-3 < data["inputs"]["i_sv"] < 0  # holds the load with P_1 below P_s/2
    pairs = [m for m in data["modes"] if m["eigenvalue"][1] > 0]
    assert any(60 < m["frequency_hz"] < 100 for m in pairs)  # the hydraulic mode
    code, text, _ = run(capsys, "linearize", "servo")
    assert code == 0 and "solved inputs: i_sv = " in text and "modes (frequency [Hz]" in text


def test_set_changes_a_system_parameter(capsys):
    _, out, _ = run(capsys, "linearize", "servo", "--format", "json")
    base = json.loads(out)["inputs"]["i_sv"]
    code, out, _ = run(capsys, "linearize", "servo", "--format", "json", "--set", "M_L=500",
                       "--set", "theta_deg=90")
    assert code == 0
    heavy = json.loads(out)
    assert heavy["inputs"]["i_sv"] > base  # more load to hold: current towards extension
    assert heavy["operating_point"]["F_Ks"] == pytest.approx(500 * 9.81, rel=1e-9)


def test_bad_settings_are_all_named(capsys):
    code, _, err = run(capsys, "linearize", "servo", "--set", "M_X=1", "--set", "bore=2",
                       "--set", "M_L=abc")
    assert code == 2
    assert "M_L=abc" in err and "NAME=VALUE" in err
    code, _, err = run(capsys, "linearize", "servo", "--set", "M_X=1", "--set", "bore=2")
    assert code == 2 and "'M_X'" in err and "'bore'" in err and "settable parameters" in err
    code, _, err = run(capsys, "equations", "no-such-system")
    assert code == 2 and "no netlist file or prebuilt system named 'no-such-system'" in err
    assert "servo" in err


def test_set_on_a_netlist(capsys, tmp_path):
    code, out, _ = run(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--format", "json")
    assert code == 0
    base = json.loads(out)
    code, out, _ = run(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--format",
                       "json", "--set", "C_tank=4e-12")
    assert code == 0
    slow = json.loads(out)
    assert slow["operating_point"] == pytest.approx(base["operating_point"])  # statics
    assert slow["eigenvalues"] != base["eigenvalues"]                          # dynamics
    code, out, err = run(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--format",
                         "json", "--set", "nope=1", "--set", "C_tank=-1")
    assert code == 2 and "has no parameter 'nope'" in err and "C_tank" in err


def test_simulate_a_system_starts_at_its_operating_point(capsys, tmp_path):
    csv = tmp_path / "servo.csv"
    code, _, err = run(capsys, "simulate", "servo", "--t-end", "0.01", "--points", "11",
                       "--output", str(csv), "--backend", "python")
    assert code == 0, err
    rows = csv.read_text().splitlines()
    header = rows[0].split(",")
    last = dict(zip(header, rows[-1].split(","), strict=True))
    # the servo's display units (issue 25): the rod position in mm
    assert float(last["x_p [mm]"]) == pytest.approx(100, abs=1e-3)  # held at rest by the bias


@pytest.mark.slow
def test_compare_paper_json_and_errors(capsys, tmp_path, shared_comparison):
    out_file = tmp_path / "cmp.json"
    code, _, err = run(capsys, "compare-paper", "servo", "--format", "json", "--output",
                       str(out_file))
    assert code == 0, err
    data = json.loads(out_file.read_text())
    assert data["system"] == "servo" and len(data["findings"]) == 17
    code, _, err = run(capsys, "compare-paper", EXAMPLE)
    assert code == 2 and "works on a prebuilt system" in err


def test_prebuilt_system_contract():
    import lgraph

    def eqs(settings):
        g = lgraph.LinearGraph("rc")
        g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        g.add_D("R", "electrical", ("a", "b"), "R")
        g.add_A("C", "electrical", ("b", "ground"), "C")
        return g.formulate()

    rc = PrebuiltSystem("rc", "RC", eqs, (Setting("R", 1e3, "Ohm", "r"),
                                          Setting("C", 1e-6, "F", "c")),
                        nominal=lambda s: NominalPoint({"V_s": 1.0}))
    assert rc.values({"R": 10.0}) == {"R": 10.0, "C": 1e-6}
    assert rc.nominal_point().inputs == {"V_s": 1.0}
    with pytest.raises(SystemError_) as err:
        rc.values({"L": 1.0, "R": math.inf})
    assert "no parameter 'L'" in str(err.value) and "finite" in str(err.value)
    with pytest.raises(SystemError_, match="has no 'compare-paper'"):
        rc.command("compare-paper")


def test_draw_a_system(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    svg = tmp_path / "servo.svg"
    code, _, err = run(capsys, "draw", "servo", "--out", str(svg))
    assert code == 0, err
    text = svg.read_text()
    for label in ("SV_R1", "SV_R4", "cyl_C1", "FS_K", "ML"):
        assert label in text
