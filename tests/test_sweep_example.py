"""The robustness study example (docs/robustness.py): a sweep of the paper's compiled motion
loops over plant load mass x angle x frequency. Its numbers equal direct
ClosedLoopModel.simulate runs with the error computed here; the model-based controller tracks
better than PD at every point of the quick grid; the worst case over the angles and the heat
map."""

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


@pytest.fixture(scope="module")
def quick(example):
    return {kind: example.study(kind, executor="serial", progress=False, **example.QUICK)
            for kind in example.KINDS}


def by_hand(kind, M_L, theta_deg, f, *, beliefs="plant"):
    """The same run written out: plant at (M_L, theta), controller's load per ``beliefs``
    (the PD's always the nominal 100 kg at 30 deg), x_d = x_0 + 2 mm sin(2 pi f t), error over
    the last two periods after 1 s."""
    from lgraph.systems.servo.figures import held
    from lgraph.systems.servo.loops import ControllerSettings, compiled, loop_values
    from lgraph.systems.servo.parameters import ServoParameters

    plant = ServoParameters(M_L=M_L, theta_deg=theta_deg)
    c = (None if beliefs == "plant" and kind != "pd" else
         ControllerSettings(M_L=100.0, theta_deg=30.0))
    model = compiled(kind)[1].with_parameters(loop_values(plant, c, x_a=0.002, f_d=f))
    t_end = 1.0 + 2.0 / f
    res = model.simulate(t_end, x0=held(plant, plant.F_gL), t_eval=round(t_end * 2000) + 1)
    assert np.allclose(res["x_d.y"], plant.x_0 + 0.002 * np.sin(2 * np.pi * f * res.t))
    keep = res.t >= t_end - 2.0 / f - 1e-12
    e = (res["x_p"] - res["x_d.y"])[keep]
    return np.sqrt(np.mean(e**2)), np.max(np.abs(e))


@pytest.mark.slow
def test_sweep_numbers_equal_direct_closed_loop_runs(example, quick):
    for kind, t in quick.items():
        assert len(t) == 8 and t.parameters == ("M_L", "theta_deg", "f")
        for i in (0, 3, 6):  # a few points of each table: (50, 0, 1), (50, 90, 8), (500, 90, 1)
            M_L, th, f = t["M_L"][i], t["theta_deg"][i], t["f"][i]
            if t["status"][i] != "ok":
                continue
            rms, peak = by_hand(kind, M_L, th, f)
            assert t["rms_error"][i] == pytest.approx(rms, rel=1e-9), (kind, M_L, th, f)
            assert t["peak_error"][i] == pytest.approx(peak, rel=1e-9), (kind, M_L, th, f)
    assert set(quick["model_based"]["status"]) == {"ok"}, quick["model_based"]["error"]


def test_model_based_tracks_better_than_pd_everywhere_on_the_quick_grid(example, quick):
    mb, pd = quick["model_based"], quick["pd"]
    assert (mb["M_L"] == pd["M_L"]).all() and (mb["f"] == pd["f"]).all()
    a = np.asarray(mb["rms_error"], float)
    b = np.asarray(pd["rms_error"], float)
    # a PD point that fails to integrate (its rod runs away) counts as worse; the one point
    # where PD is not worse is 50 kg at 90 deg and 1 Hz: the load's weight along the axis
    # (490.5 N) is the nominal one PD compensates (100 kg at 30 deg), and at 1 Hz its missing
    # acceleration feedforward costs little
    same_weight = (mb["M_L"] == 50.0) & (mb["theta_deg"] == 90.0) & (mb["f"] == 1.0)
    assert np.all(np.isfinite(a)) and np.all(np.isnan(b) | (a < b) | same_weight), (a, b)
    # the model-based loop stays within a fraction of the 2 mm amplitude at every load
    assert np.all(a < 0.5 * 0.002)
    assert [(p["M_L"], p["theta_deg"], p["f"]) for p in example.summary(quick)["pd_not_worse"]
            ] == [(50.0, 90.0, 1.0)]


def test_model_based_full_tracks_better_than_model_based_everywhere_on_the_quick_grid(quick):
    """Beyond the paper (issue 24): the force law generated from the view with measured port
    pressures, Coulomb friction and piston mass beats the paper's law at every point of the
    quick grid (the controller knows the load in both)."""
    mb, full = quick["model_based"], quick["model_based_full"]
    assert (mb["M_L"] == full["M_L"]).all() and (mb["f"] == full["f"]).all()
    assert set(full["status"]) == {"ok"}, full["error"]
    a = np.asarray(mb["rms_error"], float)
    c = np.asarray(full["rms_error"], float)
    assert np.all(c < a), (a, c)


def test_worst_case_over_angles_and_heat_map(example, quick, tmp_path):
    pytest.importorskip("matplotlib")
    t = quick["model_based"]
    masses, freqs, worst = example.worst_over_angles(t, "rms_error")
    assert masses.tolist() == [50.0, 500.0] and freqs.tolist() == [1.0, 8.0]
    for i, m in enumerate(masses):
        for j, f in enumerate(freqs):
            sel = (t["M_L"] == m) & (t["f"] == f)
            assert worst[i, j] == np.max(t["rms_error"][sel])
    example.heatmap({"model-based": quick["model_based"], "PD": quick["pd"]}, "rms_error",
                    tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 1000
