"""Long work is not silent: the progress display (tqdm or plain) and the log messages of
slow steps (the library logs; the CLI prints them on stderr)."""

import io
import logging
import time

import pytest

import lgraph
from lgraph import progress
from lgraph.progress import Progress, slow


def test_plain_progress_prints_counts_and_a_final_line():
    out = io.StringIO()
    with Progress(4, "sweep", unit="points", file=out, delay=0.0, backend="plain",
                  initial=1) as bar:
        for _ in range(3):
            bar.update()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("lgraph: sweep: 2/4 points (50%)")  # first update after 1
    assert lines[-1].startswith("lgraph: sweep: 4/4 points (100%) done in")


def test_short_work_shows_nothing():
    out = io.StringIO()
    with Progress(3, "sweep", file=out, backend="plain") as bar:  # default delay: 2 s
        bar.update(3)
    assert out.getvalue() == ""


def test_tqdm_bar_when_installed():
    pytest.importorskip("tqdm")
    out = io.StringIO()
    with Progress(5, "sweep", unit="points", file=out, delay=0.0, backend="tqdm") as bar:
        bar.update(5)
    assert "5/5" in out.getvalue() and "lgraph: sweep" in out.getvalue()


def test_a_slow_call_is_logged_while_it_runs_and_when_it_ends(monkeypatch, caplog):
    monkeypatch.setattr(progress, "DELAY", 0.05)

    @slow(lambda n: f"waiting {n} s")
    def wait(n):
        time.sleep(n)
        return n

    with caplog.at_level(logging.INFO, logger="lgraph"):
        assert wait(0.3) == 0.3
        wait(0.0)
    msgs = [r.getMessage() for r in caplog.records if r.name == "lgraph"]
    assert "waiting 0.3 s (still running after 0 s)" in msgs
    assert any(m.startswith("waiting 0.3 s: done after 0.") for m in msgs)
    assert not any(m.startswith("waiting 0.0 s") for m in msgs)  # quick calls: silent


def test_a_slow_failure_says_failed(monkeypatch, caplog):
    monkeypatch.setattr(progress, "DELAY", 0.0)

    @slow(lambda: "breaking")
    def boom():
        raise RuntimeError("no")

    with caplog.at_level(logging.INFO, logger="lgraph"), pytest.raises(RuntimeError):
        boom()
    assert any(r.getMessage().startswith("breaking: failed after") for r in caplog.records)


def test_simulate_and_compile_are_watched(monkeypatch, caplog):
    monkeypatch.setattr(progress, "DELAY", 0.0)
    g = lgraph.LinearGraph("RCwatch")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    with caplog.at_level(logging.INFO, logger="lgraph"):
        m = lgraph.compile(g.formulate(), {"R": 1.0, "C": 1.0}, backend="python")
        lgraph.simulate(m, 1.0, inputs={"V_s": 1.0})
    msgs = [r.getMessage() for r in caplog.records]
    assert any(s.startswith("generating the numeric code of 'RCwatch': done") for s in msgs)
    assert any(s.startswith("simulating 'RCwatch' over 1.0: done") for s in msgs)


def test_the_cli_prints_library_messages_on_stderr(monkeypatch, capsys, tmp_path):
    from lgraph.cli.main import main

    monkeypatch.setattr(progress, "DELAY", 0.0)
    assert main(["example", "line_tank", "--out", str(tmp_path)]) == 0
    assert main(["simulate", str(tmp_path / "line_tank.toml"), "--t-end", "0.01",
                 "--input", "P_s=7e6", "--backend", "python", "--points", "3"]) == 0
    err = capsys.readouterr().err
    assert "lgraph: simulating 'pressure source, line, tank with drain orifice'" in err
