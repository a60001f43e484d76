"""Ctrl-C on a parallel sweep stops it at once with exit 130 and one line; no pool worker
outlives its sweep, even one killed by SIGKILL; the store resumes after either (issue 27)."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import lgraph

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads child processes from /proc")
HERE = Path(__file__).resolve().parent
RANGES = {"a": (0, 2), "b": (0, 4)}
SCRIPT = """
import sys
sys.path.insert(0, {here!r})
import lgraph
from test_sweep_interrupts import slower
try:
    lgraph.sweep(slower, samples=60, ranges={{"a": (0, 2), "b": (0, 4)}}, seed=3,
                 store={db!r}, workers=2, chunksize=8, progress=False)
except KeyboardInterrupt:  # as lgraph.cli.main does (test_the_cli_exits_130_...)
    print("lgraph: interrupted", file=sys.stderr)
    sys.exit(130)
"""


def slower(a, b):
    """0.3 s per point: a queued task of 8 points takes 2.4 s."""
    time.sleep(0.3)
    return {"f": a * a + b}


def _finished(db):
    try:
        with sqlite3.connect(db) as con:
            return con.execute("SELECT count(*) FROM points WHERE status != 'pending'"
                               ).fetchone()[0]
    except sqlite3.Error:
        return 0


def _children(pid):
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _start(tmp_path, db):
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT.format(here=str(HERE), db=str(db))],
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while _finished(db) < 8 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read()
    workers = _children(proc.pid)
    assert len(workers) >= 2
    return proc, workers


def _gone(pids, seconds=5.0):
    """The pids still alive after ``seconds`` (those are then killed: a failing test must
    not leave them running)."""
    deadline = time.monotonic() + seconds
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [p for p in pids if _alive(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    return left


@pytest.mark.slow
def test_ctrl_c_stops_a_parallel_sweep_at_once_and_leaves_no_worker(tmp_path):
    db = tmp_path / "s.sqlite"
    proc, workers = _start(tmp_path, db)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
    _, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == ["lgraph: interrupted"]
    assert took < 2, f"took {took:.1f} s: it waited for the queued points"
    assert not _gone(workers)
    t = lgraph.sweep(slower, samples=60, ranges=RANGES, seed=3, store=db, workers=2,
                     progress=False, chunksize=16)  # it resumes
    assert set(t["status"]) == {"ok"}


@pytest.mark.slow
def test_a_sigkilled_sweep_leaves_no_worker_and_its_store_resumes(tmp_path):
    db = tmp_path / "s.sqlite"
    proc, workers = _start(tmp_path, db)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not _gone(workers), "pool workers outlived their killed sweep"
    before = _finished(db)
    assert 8 <= before < 60
    t = lgraph.sweep(slower, samples=60, ranges=RANGES, seed=3, store=db, workers=2,
                     progress=False, chunksize=16)
    assert t.computed == 60 - before and set(t["status"]) == {"ok"}
    assert (abs(t["f"] - (t["a"] ** 2 + t["b"])) < 1e-12).all()


def test_the_cli_exits_130_with_one_line_on_ctrl_c(monkeypatch, capsys):
    from lgraph.cli import main
    from lgraph.cli import sweep as cli_sweep

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_sweep, "cmd_sweep", interrupted)
    tank = str(HERE.parent / "examples" / "line_tank.toml")
    try:
        code = main(["sweep", tank, "--grid", "G_drain=1e-7:2e-7:2", "--metric",
                     "final:P_Ctank", "--t-end", "1"])
    except KeyboardInterrupt:  # not caught: a traceback for the user
        pytest.fail("lgraph.cli.main let KeyboardInterrupt through")
    assert code == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("lgraph: interrupted")
