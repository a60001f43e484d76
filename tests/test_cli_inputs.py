"""Time-varying inputs from the command line (``--input NAME=step(...)`` and the other kinds),
``lgraph simulate --plot``, and the README's main job: the servo's rod moves.

Signals are checked against closed forms: an RC circuit (tau = R C = 1 ms) driven by a step
and by a ramp has the textbook responses ``V (1 - exp(-(t - t0)/tau))`` and
``k ((t - t0) - tau (1 - exp(-(t - t0)/tau)))``; a table of the ramp's samples gives the ramp's
response (two independent sources, one answer).
"""

from __future__ import annotations

import csv
import importlib.util
import math
import shlex
from pathlib import Path

import numpy as np
import pytest

from lgraph.cli.inputs import parse_inputs
from lgraph.cli.main import main
from lgraph.cli.target import TargetError

ROOT = Path(__file__).resolve().parents[1]

RC = """
name = "rc"
[parameters]
R = 1.0e3
C = 1.0e-6

[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
value = "R"

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["b", "ground"]
value = "C"
"""
TAU = 1e-3


def _rc(tmp_path) -> str:
    path = tmp_path / "rc.toml"
    path.write_text(RC)
    return str(path)


def _read(path) -> dict[str, np.ndarray]:
    """The CSV's columns in SI (a header ``x_p [mm]`` is converted by its unit's factor)."""
    from lgraph.expressions.units import parse_unit

    rows = list(csv.reader(Path(path).read_text().splitlines()))
    cols = {}
    for k, h in enumerate(rows[0]):
        name, _, unit = h.partition(" [")
        factor = float(parse_unit(unit.rstrip("]")).factor) if unit else 1.0
        cols[name] = np.array([float(r[k]) for r in rows[1:]]) * factor
    return cols


def _simulate(capsys, *argv) -> tuple[int, str]:
    code = main(["simulate", *argv])
    return code, capsys.readouterr().err


# ---------------------------------------------------------------- parsing, closed forms
def test_each_kind_gives_its_closed_form():
    units = {"u": "A", "P": "Pa"}
    g = parse_inputs(["u=step(10 ms, 1 mA, 3 mA)", "P=70 bar"], units)
    assert g.constants == {"P": 7e6}
    s = g.signals["u"]
    assert [s.value(t) for t in (0.0, 0.00999, 0.01, 1.0)] == pytest.approx(
        [1e-3, 1e-3, 3e-3, 3e-3])
    assert tuple(s.breakpoints) == (0.01,)
    r = parse_inputs(["u=ramp(1, 3, 0, 4)"], units).signals["u"]
    assert [r.value(t) for t in (0.5, 1.0, 2.0, 3.0, 9.0)] == pytest.approx([0, 0, 2, 4, 4])
    assert r.derivative(2.0) == pytest.approx(2.0) and r.derivative(5.0) == 0.0
    p = parse_inputs(["u=pulse(1, 500 ms, -1, 2)"], units).signals["u"]
    assert [p.value(t) for t in (0.9, 1.0, 1.49, 1.5, 3.0)] == pytest.approx([-1, 2, 2, -1, -1])
    assert set(p.breakpoints) == {1.0, 1.5}
    w = parse_inputs(["u=sine(2, 5 Hz, 1, 90 deg)"], units).signals["u"]
    for t in (0.0, 0.013, 0.31):
        assert w.value(t) == pytest.approx(1 + 2 * math.sin(2 * math.pi * 5 * t + math.pi / 2))
        assert w.derivative(t) == pytest.approx(
            2 * 2 * math.pi * 5 * math.cos(2 * math.pi * 5 * t + math.pi / 2))


def test_every_problem_is_named_at_once():
    units = {"i_1": "A", "i_2": "A", "i_3": "A", "P_1": "Pa", "P_2": "Pa", "P_3": "Pa"}
    with pytest.raises(TargetError) as exc:
        parse_inputs(["i_1=stp(0.01, 0, 1)", "Q=1", "P_1=step(0.01, 0)",
                      "i_2=step(0, 1 bar, 2 mA)", "P_2=ramp(2, 1, 0, 1 bar)",
                      "P_3=sine(1 bar, 0)", "i_3=table(no-such-file.csv)", "i_1=0"], units)
    text = str(exc.value)
    assert "8 problems" in text and "i_1 is given twice" in text
    assert "unknown signal kind 'stp'" in text and "step(t0, before, after)" in text
    assert "unknown input 'Q'" in text and "i_1, i_2, i_3, P_1, P_2, P_3" in text
    assert "step takes 3 arguments (t0, before, after), got 2" in text
    assert "before = '1 bar'" in text and "expected unit is A" in text   # dimension
    assert "t1 (1 s) must come after t0 (2 s)" in text
    assert "frequency must be positive" in text
    assert "cannot read 'no-such-file.csv'" in text


def test_given_twice_and_no_signal_where_constants_are_needed():
    with pytest.raises(TargetError, match="given twice"):
        parse_inputs(["u=1", "u=step(0, 0, 1)"], {"u": ""})
    with pytest.raises(TargetError, match="a time-varying input is for lgraph simulate"):
        parse_inputs(["u=step(0, 0, 1)"], {"u": ""}, signals=False)
    with pytest.raises(TargetError, match="has no known unit"):
        parse_inputs(["u=2 mA"], {"u": ""})


@pytest.mark.parametrize("hostile", [
    "step(__import__('os').system('touch pwned'), 0, 1)",
    "step(0, (lambda: 1)(), 1)",
    "sine(1, ().__class__, 0)",
])
def test_arguments_go_through_the_safe_parser(hostile, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TargetError, match=r"cannot read|not allowed"):
        parse_inputs([f"u={hostile}"], {"u": ""})
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize("form", ["{p}", "step({p}, 0, 1)", "sine(1, 1, {p})",
                                  "table({p})", "ramp(0, 1, 0, {p})"])
def test_hostile_inputs_run_nothing_on_the_command_line(form, capsys, tmp_path):
    marker = tmp_path / "PWNED"
    payloads = ["__import__('os').system('touch {m}')", "open('{m}', 'w')",
                "(lambda: open('{m}', 'w'))()"]
    for payload in payloads:
        value = form.format(p=payload.format(m=marker))
        code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.001", "--input",
                              f"V_s={value}")
        assert code == 2 and "--input" in err, err
        assert not marker.exists(), f"{value} ran code"


def test_a_huge_value_is_refused_unread():
    with pytest.raises(TargetError, match="the value is too long"):
        parse_inputs(["u=step(" + "1, " * 100_000 + "1)"], {"u": ""})


def test_table_reads_units_from_its_header(tmp_path):
    path = tmp_path / "i.csv"
    path.write_text("time [ms],i_sv [mA]\n0,0\n10,0\n20,4\n")
    s = parse_inputs([f"i=table({path})"], {"i": "A"}).signals["i"]
    assert [s.value(t) for t in (0.005, 0.015, 0.02, 1.0)] == pytest.approx(
        [0, 2e-3, 4e-3, 4e-3])
    named = tmp_path / "two.csv"
    named.write_text("t [s],a [V],b [mV]\n0,1,0\n1,1,1000\n")
    b = parse_inputs([f"u=table({named}, b)"], {"u": "V"}).signals["u"]
    assert b.value(0.5) == pytest.approx(0.5)
    with pytest.raises(TargetError, match="no column 'c'; its columns are t, a, b"):
        parse_inputs([f"u=table({named}, c)"], {"u": "V"})
    with pytest.raises(TargetError, match="expected unit is V"):
        parse_inputs([f"u=table({path})"], {"u": "V"})


# ---------------------------------------------------------------- the command line, RC
def test_simulate_a_step_matches_the_rc_response(capsys, tmp_path):
    out = tmp_path / "s.csv"
    code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.006", "--points", "601",
                          "--input", "V_s=step(1 ms, 0, 2 V)", "--output", str(out))
    assert code == 0, err
    d = _read(out)
    t = d["time"]
    expect = np.where(t < 1e-3, 0.0, 2.0 * (1 - np.exp(-(t - 1e-3) / TAU)))
    assert np.max(np.abs(d["V_C"] - expect)) < 1e-5
    assert np.array_equal(d["V_s"], np.where(t < 1e-3, 0.0, 2.0))


def test_steady_start_takes_the_value_before_a_step_at_zero(capsys, tmp_path):
    """--x0 steady with a step at t0 = 0: the operating point is at the step's 'before' value
    (V_C = 1 V), and the step acts from t = 0: V_C = 1 + (1 - exp(-t/tau))."""
    out = tmp_path / "s.csv"
    code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.004", "--points", "401",
                          "--x0", "steady", "--input", "V_s=step(0, 1, 2)", "--output",
                          str(out))
    assert code == 0, err
    d = _read(out)
    assert np.max(np.abs(d["V_C"] - (2.0 - np.exp(-d["time"] / TAU)))) < 1e-5


def test_a_table_of_the_ramp_gives_the_ramps_response(capsys, tmp_path):
    k = 1000.0  # V/s, from t0 = 1 ms to t1 = 3 ms (0 V to 2 V)
    runs = {}
    table = tmp_path / "samples.csv"
    table.write_text("time [ms],V_s [mV]\n0,0\n1,0\n3,2000\n10,2000\n")
    for label, spec in (("ramp", "ramp(1 ms, 3 ms, 0, 2 V)"), ("table", f"table({table})")):
        out = tmp_path / f"{label}.csv"
        code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.005", "--points", "501",
                              "--input", f"V_s={spec}", "--output", str(out))
        assert code == 0, err
        runs[label] = _read(out)
    t = runs["ramp"]["time"]
    s = np.clip(t - 1e-3, 0, None)
    during = k * (s - TAU * (1 - np.exp(-s / TAU)))
    at_t1 = k * (2e-3 - TAU * (1 - math.exp(-2.0)))
    after = 2.0 + (at_t1 - 2.0) * np.exp(-(t - 3e-3) / TAU)
    expect = np.where(t <= 3e-3, during, after)
    for label in runs:
        assert np.max(np.abs(runs[label]["V_C"] - expect)) < 1e-5, label
    assert np.max(np.abs(runs["ramp"]["V_C"] - runs["table"]["V_C"])) < 1e-6


def test_simulate_refuses_bad_inputs_with_one_message(capsys, tmp_path):
    code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.001", "--input",
                          "V_s=square(1)", "--input", "V_x=step(0, 1 A, 1)", "--input",
                          "V_s=1")
    assert code == 2
    assert "3 problems" in err and "unknown signal kind 'square'" in err
    assert "unknown input 'V_x'" in err and "V_s is given twice" in err
    code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.001", "--input",
                          "V_s=step(0, 1 A, 1)")
    assert code == 2 and "expected unit is V" in err
    code = main(["linearize", _rc(tmp_path), "--input", "V_s=step(0, 0, 1)"])
    err = capsys.readouterr().err
    assert code == 2 and "a time-varying input is for lgraph simulate" in err


@pytest.mark.needs_extra("matplotlib")
@pytest.mark.parametrize("suffix", ["png", "svg", "pdf"])
def test_simulate_plot_writes_the_format_of_its_suffix(capsys, tmp_path, suffix):
    plot = tmp_path / f"rc.{suffix}"
    code, err = _simulate(capsys, _rc(tmp_path), "--t-end", "0.003", "--points", "31",
                          "--input", "V_s=step(1 ms, 0, 1)", "--output",
                          str(tmp_path / "rc.csv"), "--plot", str(plot))
    assert code == 0, err
    head = plot.read_bytes()[:64]
    magic = {"png": b"\x89PNG\r\n\x1a\n", "pdf": b"%PDF-"}
    if suffix == "svg":
        assert b"<svg" in plot.read_bytes()[:2000]
    else:
        assert head.startswith(magic[suffix])
    assert "time-varying inputs" in err


# ---------------------------------------------------------------- the README's main job
def _readme_simulate() -> list[str]:
    """The ``lgraph simulate`` part of the README's first command, as the wheel check runs
    it (.ci/wheel_check.py: the commands after the install)."""
    spec = importlib.util.spec_from_file_location("wheel_check", ROOT / ".ci" / "wheel_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    first = module.readme_commands()[0]
    found = [p.strip() for p in first.split("&&") if p.strip().startswith("lgraph simulate")]
    assert len(found) == 1, first
    return shlex.split(found[0])[1:]


@pytest.mark.needs_extra("matplotlib")
def test_the_readme_main_job_shows_the_rod_move(capsys, tmp_path, monkeypatch):
    argv = _readme_simulate()
    assert "--plot" in argv and "--output" in argv and "--input" in argv
    monkeypatch.chdir(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 0, err
    # the step starts from 0 A, not from the trimmed bias: said on stderr, not hidden
    assert "the run starts at the nominal operating point, where i_sv = -0.172318 mA" in err
    assert "is 0 mA at t = 0" in err  # in the servo's display units, not SI
    csv_file = tmp_path / argv[argv.index("--output") + 1]
    plot = tmp_path / argv[argv.index("--plot") + 1]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    d = _read(csv_file)
    t, x, v, i = d["time"], d["x_p"], d["v_p"], d["i_sv"]
    step = float(t[np.argmax(i > i[0])])
    assert step == pytest.approx(0.02)
    before = t < step
    assert np.ptp(x[before]) < 5e-5          # at rest at mid-stroke before the step (< 0.05 mm)
    assert x[0] == pytest.approx(0.1)
    moved = x[-1] - x[0]
    assert 4.5e-3 < moved < 5.5e-3           # README: the rod moves about 4.9 mm in 0.2 s
    # the position column is the time integral of the velocity column
    integral = float(np.sum(np.diff(t) * (v[1:] + v[:-1]) / 2))
    assert integral == pytest.approx(moved, rel=1e-3)


# ---------------------------------------------------------------- long steps say so
def test_operating_point_and_linearisation_report_their_duration(capsys, tmp_path, monkeypatch):
    """With the delay at zero every decorated step counts as long: the command line prints
    what it did and how long it took (lgraph.progress.slow, logger 'lgraph' on stderr)."""
    import lgraph.progress

    monkeypatch.setattr(lgraph.progress, "DELAY", 0.0)
    assert main(["linearize", _rc(tmp_path), "--input", "V_s=1"]) == 0
    err = capsys.readouterr().err
    assert "lgraph: finding the operating point of 'rc': done after" in err
    assert "lgraph: linearising 'rc': done after" in err
    assert main(["linearize", "servo", "--format", "json"]) == 0
    err = capsys.readouterr().err
    assert "lgraph: trimming 'servo' (solving for i_sv): done after" in err
    monkeypatch.setattr(lgraph.progress, "DELAY", 60.0)
    assert main(["linearize", _rc(tmp_path), "--input", "V_s=1"]) == 0
    assert "done after" not in capsys.readouterr().err  # quick steps stay silent


def test_sweep_inputs_take_units_and_refuse_signals(capsys, tmp_path):
    """lgraph sweep holds its inputs constant: units as for simulate, a signal refused."""
    out = tmp_path / "sweep.csv"
    assert main(["sweep", _rc(tmp_path), "--input", "V_s=1500 mV", "--grid", "R=1e3,2e3",
                 "--metric", "final:V_C", "--t-end", "0.001", "--workers", "1",
                 "--backend", "python", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.read_text().splitlines()))
    for row, R in zip(rows, (1e3, 2e3), strict=True):  # V_C(1 ms) = 1.5 V (1 - exp(-t/RC))
        assert float(row["final(V_C)"]) == pytest.approx(1.5 * (1 - math.exp(-1e-3 / (R * 1e-6))),
                                                        rel=1e-4)
    capsys.readouterr()
    assert main(["sweep", _rc(tmp_path), "--input", "V_s=step(0, 0, 1)", "--grid",
                 "R=1e3,2e3", "--metric", "final:V_C", "--t-end", "0.001"]) == 2
    assert "a time-varying input is for lgraph simulate" in capsys.readouterr().err


def test_a_very_long_value_without_equals_is_not_echoed():
    from lgraph.expressions.parser import LIMITS

    long = "x" * 100_000
    with pytest.raises(TargetError) as err:
        parse_inputs([long, "i_sv=" + "1" * (LIMITS["characters"] + 5)], {"i_sv": "A"})
    text = str(err.value)
    assert "the value is too long (100000 characters" in text
    assert "i_sv" in text and len(text) < 1000  # both said once, neither echoed in full
