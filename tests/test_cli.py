"""The `lgraph` command: output formats, JSON keys, and errors without tracebacks."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "line_tank.toml"


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "lgraph", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_equations_json_keys():
    r = run("equations", EXAMPLE, "--format", "json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"order", "states", "inputs", "parameters", "rhs", "algebraic", "linear"} <= set(d)
    assert d["order"] == 2
    assert [s["variable"] for s in d["states"]] == ["through", "across"]
    assert d["inputs"] == ["P_s"] and d["parameters"] == [] and d["linear"] is False


def test_equations_text_latex_markdown():
    for fmt, needle in (("text", "dP_Ctank/dt"), ("latex", r"\begin{aligned}"),
                        ("markdown", "## 1. Normal tree")):
        r = run("equations", EXAMPLE, "--format", fmt)
        assert r.returncode == 0 and needle in r.stdout, (fmt, r.stderr)


@pytest.mark.parametrize("args, needle", [
    (("equations", "/no/such.toml"), "cannot read netlist"),
    (("equations", "{bad}"), "not valid TOML"),
    (("linearize", EXAMPLE, "--input", "Q=1"), "unknown input"),
    (("linearize", EXAMPLE, "--input", "P_s"), "NAME=VALUE"),
])
def test_bad_input_exits_nonzero_without_traceback(tmp_path, args, needle):
    args = [str(tmp_path / "bad.toml") if a == "{bad}" else a for a in args]
    (tmp_path / "bad.toml").write_text("name = = 1\n")
    r = run(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_parameter_values_are_named(tmp_path):
    text = EXAMPLE.read_text().replace("C_tank = 2.0e-12", "")
    f = tmp_path / "open.toml"
    f.write_text(text)
    r = run("linearize", f)
    assert r.returncode == 2 and "C_tank" in r.stderr and "Traceback" not in r.stderr
