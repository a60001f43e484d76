"""`lgraph` options: labelled linearize output, --version, simulate options and formats,
plots, the component catalogue, and output paths that cannot be written."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import lgraph
from lgraph.cli.main import main
from lgraph.io.netlist import component_kinds

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml"

SIM = ["simulate", str(EXAMPLE), "--t-end", "0.02", "--input", "P_s=7e6", "--backend", "python"]


def _run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _parse_table(lines, start):
    """Rows of a labelled table printed by lgraph linearize, from its header line."""
    cols = lines[start + 1].split()
    rows = {}
    for line in lines[start + 2:]:
        parts = line.split()
        if len(parts) != len(cols) + 1:
            break
        rows[parts[0]] = [float(v) for v in parts[1:]]
    return cols, rows


def test_linearize_text_is_labelled_and_matches_json(capsys):
    args = ["linearize", str(EXAMPLE), "--input", "P_s=7e6"]
    code, text, _ = _run(capsys, *args)
    assert code == 0
    code, js, _ = _run(capsys, *args, "--format", "json")
    d = json.loads(js)
    lines = text.splitlines()
    assert f"outputs: {', '.join(d['outputs'])}" in lines
    for k, rownames, colnames in (("A", d["states"], d["states"]),
                                  ("B", d["states"], ["P_s"]),
                                  ("C", d["outputs"], d["states"]),
                                  ("D", d["outputs"], ["P_s"])):
        (start,) = [i for i, ln in enumerate(lines) if ln.startswith(f"{k} (rows:")]
        cols, rows = _parse_table(lines, start)
        assert cols == colnames and list(rows) == rownames
        np.testing.assert_allclose([rows[r] for r in rownames], d[k], rtol=1e-3, atol=0)


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"lgraph {lgraph.__version__}"


def test_simulate_json_points_and_solver_options(capsys, tmp_path):
    code, js, _ = _run(capsys, *SIM, "--format", "json", "--points", "11")
    assert code == 0
    d = json.loads(js)
    assert len(d["time"]) == 11 and d["time"][-1] == pytest.approx(0.02)
    assert d["units"]["P_Ctank"] == "Pa" and d["solver"]["method"] == "odeint"
    code, csv, _ = _run(capsys, *SIM, "--points", "11")
    rows = [ln.split(",") for ln in csv.splitlines()]
    col = rows[0].index("P_Ctank [Pa]")  # headers carry units
    np.testing.assert_array_equal([float(r[col]) for r in rows[1:]], d["signals"]["P_Ctank"])
    code, js2, _ = _run(capsys, *SIM, "--format", "json", "--points", "11", "--method",
                        "Radau", "--rtol", "1e-9", "--atol", "1e-6")
    d2 = json.loads(js2)
    assert d2["solver"]["method"] == "Radau" and d2["solver"]["rtol"] == 1e-9
    # two integrators at tight tolerances agree on the trajectory
    np.testing.assert_allclose(d2["signals"]["P_Ctank"], d["signals"]["P_Ctank"], rtol=1e-4,
                               atol=1.0)


@pytest.mark.needs_extra("matplotlib")
def test_simulate_writes_json_file_and_plot(capsys, tmp_path):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    code, stdout, err = _run(capsys, *SIM, "--format", "json", "--output", str(out),
                             "--plot", str(png), "--points", "21")
    assert code == 0 and stdout == "", err
    assert len(json.loads(out.read_text())["time"]) == 21
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = tmp_path / "r.svg"
    assert _run(capsys, *SIM, "--output", str(tmp_path / "r.csv"), "--plot", str(svg))[0] == 0
    assert "Q_Iline" in svg.read_text() and "P_Ctank" in svg.read_text()


def test_plot_without_matplotlib_is_a_clear_input_error(capsys, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    code, _, err = _run(capsys, *SIM, "--plot", str(tmp_path / "p.png"))
    assert code == 2 and "needs matplotlib" in err and "lgraph-dynamics[plot]" in err


@pytest.mark.parametrize("option", ["--output", "--plot"])
def test_missing_output_folder_is_an_input_error(capsys, tmp_path, option):
    target = tmp_path / "no" / "such" / "out.csv"
    code, _, err = _run(capsys, *SIM, option, str(target))
    assert code == 2
    assert "does not exist" in err and "internal error" not in err
    assert not target.parent.exists()


@pytest.mark.parametrize("args, needle", [
    (["--rtol", "0"], "--rtol must be a positive number"),
    (["--atol", "-1"], "--atol must be a positive number"),
    (["--points", "1"], "--points must be at least 2"),
])
def test_bad_simulate_options(capsys, args, needle):
    code, _, err = _run(capsys, *SIM, *args)
    assert code == 2 and needle in err


def test_components_lists_every_registered_kind(capsys):
    code, out, _ = _run(capsys, "components")
    assert code == 0
    listed = [ln.split()[0] for ln in out.splitlines()]
    assert listed == sorted(component_kinds())
    code, out, _ = _run(capsys, "components", "rotational")
    assert code == 0 and {ln.split()[0] for ln in out.splitlines()} == {
        k for k in component_kinds() if k.startswith("rotational.")}


def test_components_detail_shows_every_parameter_with_unit(capsys):
    cls = component_kinds()["hydraulic.Orifice"].load()
    code, out, _ = _run(capsys, "components", "hydraulic.Orifice")
    assert code == 0
    lines = out.splitlines()
    for p in cls.parameters:
        (row,) = [ln for ln in lines if ln.split()[:1] == [p.name]]
        assert p.unit in row and p.description in row
    assert "give exactly one of: C_R | C_d, A, rho" in out


def test_components_unknown_kind_suggests(capsys):
    code, _, err = _run(capsys, "components", "orifice")
    assert code == 2 and "did you mean 'hydraulic.Orifice'" in err
