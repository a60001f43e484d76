"""``compare-paper``'s findings cached per model view (``report.comparison``): a second run
loads them (and says so), a changed parameter derives them again, and an entry that is not
authenticated is never unpickled."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import servo_memo

from lgraph.systems.servo import report
from lgraph.systems.servo.compare import Finding
from lgraph.systems.servo.parameters import ServoParameters

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def counted(monkeypatch, tmp_path):
    """A private cache root and a ``compare`` that counts its calls (a cheap stand-in: the
    cache does not look at what the findings say)."""
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("LGRAPH_CLOSEDLOOP_CACHE", raising=False)
    calls = []

    def compare(views):
        calls.append(views)
        derived = f"derived for M_L = {views['full'].values['M_L']}"
        return [Finding("20", "agrees", "printed", derived,
                        "0", "")]

    monkeypatch.setattr(report, "compare", compare)
    return calls


def test_a_second_run_loads_the_findings_and_a_changed_parameter_misses(counted, tmp_path):
    views = servo_memo.model_views()
    log1, log2, log3 = [], [], []
    first = report.comparison(views, step=log1.append)
    second = report.comparison(views, step=log2.append)
    assert len(counted) == 1 and second == first
    assert any("comparing the printed equations" in m for m in log1)
    assert log2 == ["comparison loaded from the cache (same model views, parameters and "
                    "lgraph)"]
    other = servo_memo.model_views(ServoParameters(M_L=500.0))
    third = report.comparison(other, step=log3.append)
    assert len(counted) == 2 and third != first
    assert any("comparing the printed equations" in m for m in log3)
    assert list((tmp_path / "cache" / "derived").glob("*.pickle"))


class _Boom:
    def __reduce__(self):
        return (os.mkdir, (str(Path(os.environ["LGRAPH_CACHE_DIR"]) / "UNPICKLED"),))


def test_an_unauthenticated_entry_is_never_unpickled(counted, tmp_path):
    views = servo_memo.model_views()
    report.comparison(views)
    entries = list((tmp_path / "cache" / "derived").glob("*.pickle"))
    assert entries
    for e in entries:  # a forged entry: a plain pickle that would run code when loaded
        e.write_bytes(pickle.dumps(_Boom()))
    log = []
    report.comparison(views, step=log.append)
    assert not (tmp_path / "cache" / "UNPICKLED").exists()
    assert len(counted) == 2 and "loaded from the cache" not in " ".join(log)


@pytest.mark.slow
def test_the_command_twice_gives_the_identical_report_the_second_from_the_cache(tmp_path):
    env = {**os.environ, "LGRAPH_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("LGRAPH_CLOSEDLOOP_CACHE", None)

    def run(*extra):
        r = subprocess.run([sys.executable, "-m", "lgraph", "compare-paper", "servo", *extra],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        return r

    first, second = run(), run()
    assert "loaded from the cache" not in first.stderr
    assert "loaded from the cache" in second.stderr
    assert second.stdout == first.stdout
    changed = run("--set", "M_L=500")
    assert "loaded from the cache" not in changed.stderr
