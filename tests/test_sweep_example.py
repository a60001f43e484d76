"""The robustness study example (docs/robustness.py): the grid through a target function,
the worst case over the angles, the heat map; the open-loop servo target follows the
integrator's 1/f law."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("robustness", ROOT / "docs" / "robustness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def closed_form(M_L, theta_deg, f):
    return {"err": M_L * np.sin(np.radians(theta_deg)) / f}


def test_study_grid_and_worst_case_over_angles(example, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    t = example.study(closed_form, masses=[50.0, 500.0], angles=[0.0, 30.0, 90.0],
                      frequencies=[1.0, 10.0], executor="serial")
    assert len(t) == 12 and t.parameters == ("M_L", "theta_deg", "f")
    masses, freqs, worst = example.worst_over_angles(t, "err")
    assert masses.tolist() == [50.0, 500.0] and freqs.tolist() == [1.0, 10.0]
    assert np.allclose(worst, np.outer(masses, 1 / freqs))  # sin 90 deg = 1 is the worst
    example.heatmap(t, "err", tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 1000


def test_open_loop_servo_excursion_falls_as_one_over_frequency(example):
    t = example.study(example.open_loop_servo, masses=[100.0], angles=[30.0],
                      frequencies=[2.0, 4.0], executor="serial")
    assert set(t["status"]) == {"ok"}, t["error"]
    slow, fast = t["rms_excursion"]
    # open loop the rod integrates the valve flow: excursion ~ amplitude / (2 pi f)
    assert slow / fast == pytest.approx(2.0, rel=0.03)
    assert np.all(t["peak_P_1"] > 0) and np.all(t["peak_P_1"] < 7e6 * 1.01)
