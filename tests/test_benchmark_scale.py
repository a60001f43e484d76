"""``benchmarks/scale.py``'s simulation case: the raised-cosine pressure step (value, exact
derivative, continuity where it ends) and a small run of its sparse/dense table, whose two
Jacobian forms must end in the same state to solver tolerance."""

from __future__ import annotations

import importlib.util
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def scale():
    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location("bench_scale", BENCH / "scale.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.path.remove(str(BENCH))


def test_raised_step_values_and_exact_derivative(scale):
    s = scale.RaisedStep(1e6, 0.01)
    assert s.value(-1.0) == 0.0 and s.value(0.0) == 0.0
    assert s.value(0.005) == pytest.approx(0.5e6, rel=1e-12)  # half way at half the rise
    assert s.value(0.01) == 1e6 and s.value(1.0) == 1e6
    assert s.breakpoints == (0.01,)
    h = 1e-7
    for t in np.linspace(1e-4, 0.0099, 17):
        numeric = (s.value(t + h) - s.value(t - h)) / (2 * h)
        assert s.derivative(t) == pytest.approx(numeric, rel=1e-6, abs=1e-3)
    # continuous and flat at both ends: no jump in value or slope for the solver to meet
    assert s.value(0.01 - 1e-9) == pytest.approx(1e6, rel=1e-12)
    assert s.derivative(0.01 - 1e-9) == pytest.approx(0.0, abs=1e-3 * 1e6 / 0.01)
    assert s.derivative(0.0) == 0.0 and s.derivative(0.02) == 0.0
    assert s.derivative(0.005) == pytest.approx(0.5e6 * math.pi / 0.01, rel=1e-12)


def test_sharp_step(scale):
    s = scale.RaisedStep(2.0, 0.0)
    assert s.value(0.0) == 2.0 and s.value(-1e-12) == 0.0 and s.derivative(0.5) == 0.0
    assert s.breakpoints == ()


@pytest.mark.slow
def test_small_simulation_table_sparse_equals_dense(scale, capsys):
    lines = scale.simulate_ratio(40, 0.02, 120.0, rise=0.005, methods=("Radau", "BDF"))
    text = "\n".join(lines)
    assert "rising over 5 ms" in text
    diffs = re.findall(r"sparse vs dense at t = 0.02 s: max \|difference\| = (\S+) x", text)
    assert len(diffs) == 2, text  # both solvers ended in both forms
    assert all(float(d) < 1.0 for d in diffs), text
