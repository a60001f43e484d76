"""The `lgraph` command: output formats, JSON keys, and errors without tracebacks.

Two tests run the command as a user does (`python -m lgraph` in a fresh process: exit status,
stdout and stderr of the real entry point); the others call ``lgraph.cli.main.main`` in this
process, which is what `python -m lgraph` runs (``sys.exit(main())``), without the seconds of
start-up per command.
"""

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import lgraph.numerics
from lgraph.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "line_tank.toml"


def run(*args, cwd=ROOT):
    """`python -m lgraph ARGS` in a fresh process."""
    return subprocess.run([sys.executable, "-m", "lgraph", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def call(capsys, *args):
    """``main(ARGS)`` in this process, with what `python -m lgraph ARGS` would give: the exit
    status (argparse's usage errors exit), stdout and stderr. An uncaught exception (which
    would print a traceback) fails the test."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)


def test_equations_json_keys():
    r = run("equations", EXAMPLE, "--format", "json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"order", "states", "inputs", "parameters", "rhs", "algebraic", "linear"} <= set(d)
    assert d["order"] == 2
    assert [s["variable"] for s in d["states"]] == ["through", "across"]
    assert d["inputs"] == ["P_s"] and d["parameters"] == [] and d["linear"] is False


def test_equations_text_latex_markdown(capsys):
    for fmt, needle in (("text", "dP_Ctank/dt"), ("latex", r"\begin{aligned}"),
                        ("markdown", "## 1. Normal tree")):
        r = call(capsys, "equations", EXAMPLE, "--format", fmt)
        assert r.returncode == 0 and needle in r.stdout, (fmt, r.stderr)


@pytest.mark.parametrize("args, needle", [
    (("equations", "/no/such.toml"), "cannot read netlist"),
    (("equations", "{bad}"), "not valid TOML"),
    (("linearize", EXAMPLE, "--input", "Q=1"), "unknown input"),
    (("linearize", EXAMPLE, "--input", "P_s"), "NAME=VALUE"),
])
def test_bad_input_exits_nonzero_without_traceback(tmp_path, capsys, args, needle):
    args = [str(tmp_path / "bad.toml") if a == "{bad}" else a for a in args]
    (tmp_path / "bad.toml").write_text("name = = 1\n")
    # the first case in a fresh process (the real entry point's exit status), the rest in this
    r = run(*args) if args[1] == "/no/such.toml" else call(capsys, *args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_parameter_values_are_named(tmp_path, capsys):
    text = EXAMPLE.read_text().replace("C_tank = 2.0e-12", "")
    f = tmp_path / "open.toml"
    f.write_text(text)
    r = call(capsys, "linearize", f)
    assert r.returncode == 2 and "C_tank" in r.stderr and "Traceback" not in r.stderr


def test_linearize_json_operating_point_is_the_hand_steady_state(capsys):
    r = call(capsys, "linearize", EXAMPLE, "--input", "P_s=7e6", "--format", "json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"states", "operating_point", "A", "B", "C", "D", "eigenvalues"} <= set(d)
    # steady state by hand: P_s - P = R Q and Q = G sqrt(P)  =>  x^2 + R G x - P_s = 0, x = sqrt(P)
    R, G, Ps = 4.53e8, 1.0e-7, 7e6
    x = (-R * G + (R * G * R * G + 4 * Ps) ** 0.5) / 2
    op = d["operating_point"]
    assert abs(op["P_Ctank"] - x * x) < 1e-6 * Ps
    assert abs(op["Q_Iline"] - G * x) < 1e-9 * G * x * 1e3
    # the linearised tank row: dP'/dP = -G/(2 sqrt(P)) / C, and dP'/dQ = 1/C
    C = 2.0e-12
    a = d["A"][d["states"].index("P_Ctank")]
    assert abs(a[d["states"].index("Q_Iline")] - 1 / C) < 1e-9 / C
    assert abs(a[d["states"].index("P_Ctank")] + G / (2 * x) / C) < 1e-6 * G / (2 * x) / C
    assert all(len(e) == 2 and e[0] < 0 for e in d["eigenvalues"])


def test_simulate_csv_columns(tmp_path, capsys):
    out = tmp_path / "run.csv"
    r = call(capsys, "simulate", EXAMPLE, "--t-end", "0.01", "--input", "P_s=7e6", "--output", out)
    assert r.returncode == 0, r.stderr
    header = [h.split(" [")[0] for h in out.read_text().splitlines()[0].split(",")]
    assert out.read_text().startswith("time [s],")
    assert {"Q_Iline", "P_Ctank", "P_Drain", "Q_Drain", "P_Rline", "Q_Rline"} <= set(header)


@pytest.mark.parametrize("backend", ["python", "numba"])
def test_simulate_backends_write_the_same_csv(tmp_path, capsys, backend):
    if backend == "numba" and not lgraph.numerics.jit.available():
        pytest.skip("numba (optional extra 'fast') not installed")
    ref, out = tmp_path / "ref.csv", tmp_path / "out.csv"
    common = ("--t-end", "0.01", "--input", "P_s=7e6")
    assert call(capsys, "simulate", EXAMPLE, *common, "--output", ref, "--backend", "python"
                ).returncode == 0
    r = call(capsys, "simulate", EXAMPLE, *common, "--output", out, "--backend", backend)
    assert r.returncode == 0, r.stderr
    assert out.read_text() == ref.read_text()
    bad = call(capsys, "simulate", EXAMPLE, *common, "--backend", "fortran")
    assert bad.returncode != 0 and "--backend" in bad.stderr
