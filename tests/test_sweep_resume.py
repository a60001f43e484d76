"""An interrupted study resumes from its store and computes only the rest; a worker process
that dies loses only its own point."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from sweep_util import crash_at_three, quadratic

import lgraph

HERE = Path(__file__).resolve().parent
GRID = {"a": [0.0, 1.0, 2.0, 3.0], "b": [1.0, 4.0, 9.0]}


class StopAfter:
    """quadratic, but Ctrl-C (KeyboardInterrupt) after ``k`` points; counts its calls."""

    def __init__(self, k):
        self.k, self.calls = k, []

    def __call__(self, a, b):
        if len(self.calls) == self.k:
            raise KeyboardInterrupt
        self.calls.append((a, b))
        return quadratic(a, b)


def test_a_study_interrupted_after_k_points_resumes_with_the_rest(tmp_path):
    db = tmp_path / "s.sqlite"
    first = StopAfter(5)
    with pytest.raises(KeyboardInterrupt):
        lgraph.sweep(first, grid=GRID, store=db, executor="serial")
    assert len(first.calls) == 5
    second = StopAfter(10**6)
    t = lgraph.sweep(second, grid=GRID, store=db, executor="serial")
    assert t.computed == 7 and len(second.calls) == 7
    assert not set(first.calls) & set(second.calls)  # nothing computed twice
    full = lgraph.sweep(quadratic, grid=GRID, executor="serial")
    assert np.array_equal(t["f"], full["f"]) and set(t["status"]) == {"ok"}


def _finished(db):
    try:
        with sqlite3.connect(db) as con:
            return con.execute("SELECT count(*) FROM points WHERE status != 'pending'"
                               ).fetchone()[0]
    except sqlite3.Error:
        return 0


SCRIPT = """
import sys
sys.path.insert(0, {here!r})
import lgraph
from sweep_util import slow_quadratic
lgraph.sweep(slow_quadratic, samples=24, ranges={{"a": (0, 2), "b": (0, 4)}}, method="random",
             store={db!r}, executor="serial", progress=False)
"""


def test_a_killed_process_resumes_without_recomputing_finished_points(tmp_path, monkeypatch):
    db, calls = tmp_path / "s.sqlite", tmp_path / "calls.txt"
    monkeypatch.setenv("SWEEP_CALLS", str(calls))
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT.format(here=str(HERE), db=str(db))])
    try:
        deadline = time.monotonic() + 120
        while _finished(db) < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)  # no clean-up of any kind
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = _finished(db)
    assert 4 <= before < 24
    started = len(calls.read_text().splitlines())  # the killed point may have been started
    from sweep_util import slow_quadratic

    t = lgraph.sweep(slow_quadratic, samples=24, ranges={"a": (0, 2), "b": (0, 4)},
                     method="random", store=db, executor="serial", progress=False)
    assert t.computed == 24 - before
    assert len(calls.read_text().splitlines()) - started == 24 - before
    assert set(t["status"]) == {"ok"}
    assert np.allclose(t["f"], t["a"] ** 2 + t["b"])  # the seed drawn first was reused


def test_a_worker_that_dies_loses_only_its_point(tmp_path):
    db = tmp_path / "crash.sqlite"
    t = lgraph.sweep(crash_at_three, grid={"k": list(range(8))}, workers=2, chunksize=4,
                     store=db)
    assert t["status"].tolist() == ["ok"] * 3 + ["failed"] + ["ok"] * 4
    assert "worker process died" in t["error"][3]
    assert t["k2"].tolist()[:3] == [0.0, 1.0, 4.0] and t["k2"][7] == 49.0
    assert os.getpid() not in set(t["pid"][~np.isnan(t["pid"])])  # ran in workers
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT status FROM points WHERE point = 3").fetchone() == \
            ("failed",)


def test_a_pool_whose_workers_vanished_unnoticed_loses_its_pending_tasks(monkeypatch):
    # concurrent.futures can wait forever when a worker dies while the pool's queue is being
    # fed; the sweep's watchdog sees that no worker is alive and hands the points back
    from concurrent.futures import Executor, Future

    from lgraph.sweeps import run
    from lgraph.sweeps.design import grid_design

    class Silent(Executor):  # accepts tasks, never runs them, has no worker processes
        def submit(self, fn, /, *args, **kwargs):
            return Future()

    monkeypatch.setattr(run, "WATCHDOG", 0.05)
    # no living worker (other tests' processes must not keep this one waiting)
    monkeypatch.setattr(run.multiprocessing, "active_children", list)
    design = grid_design({"k": [0, 1, 2, 3, 4]})
    done = []
    lost, hung = run._submit(Silent(), "token", None, design, [[0, 1], [2, 3], [4]],
                             done.extend, own=True)
    assert (lost, hung, done) == ([0, 1, 2, 3, 4], True, [])
