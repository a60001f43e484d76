"""``lgraph reproduce``: the figures' JSON keys as the interface fixes them, the command line,
and the paper's comparison (model-based beats PD in every case of Fig. 6a and at every
frequency of Fig. 6b)."""

import cmath
import json
import math

import numpy as np
import pytest
from figure_checks import legend_overlaps, png_size_and_dpi, repeated_styles

from lgraph.cli.main import main
from lgraph.systems.servo.figures import FIG6A_CASES, FIG6B_FREQUENCIES, STEP, fig5b, fig6a, fig6b


@pytest.fixture(scope="module", autouse=True)
def _command_backend():
    """The figures run on the backend ``lgraph reproduce`` uses (``loops.backend()``: numba
    when installed, else Python), not the Python right-hand side the suite pins (conftest.py): the
    Fig. 6a PD run whose current saturates and chatters takes minutes on the Python backend.
    The loops are compiled once per session (``lgraph.systems.servo.loops.compiled``) and their
    generated code comes from the closed-loop disk cache when present."""
    mp = pytest.MonkeyPatch()
    mp.delenv("LGRAPH_BACKEND", raising=False)
    yield
    mp.undo()


@pytest.mark.slow
@pytest.mark.needs_extra("matplotlib")
def test_cli_reproduce_fig5a_writes_png_and_the_fixed_json(tmp_path, capsys):
    assert main(["reproduce", "fig5a", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig5a.png").stat().st_size > 1000
    data = json.loads((tmp_path / "fig5a.json").read_text())
    assert set(data) == {"figure", "K_F", "tau_ideal", "tau_measured", "tau_full",
                         "model_based_full"}
    assert data["figure"] == "5a" and data["K_F"] == 100.0 and data["tau_ideal"] == 0.01
    # the printed Eq. (27) (issue 24: 11.26 ms); the law as derived, with A_p v_p / K_sv
    assert data["tau_measured"] == pytest.approx(0.01126, rel=0.02)
    assert data["tau_full"] == pytest.approx(0.01003, rel=0.02)
    # beyond the paper: the port pressures measured leave the Coulomb friction's 0.02-0.03 ms
    # (docs/reproduction.md, lgraph reproduce effects); against a wall a_hat = 0, so the law's
    # friction term has nothing to act on
    assert set(data["model_based_full"]) == {"tau_measured"}
    assert 0.01 < data["model_based_full"]["tau_measured"] < data["tau_full"]
    assert "fig5a: start" in capsys.readouterr().err  # progress on stderr


@pytest.mark.needs_extra("matplotlib")
def test_fig5b_starts_from_the_loops_rest_and_does_not_drift_before_the_step():
    """Fig. 5b starts from the closed loop's equilibrium at the initial 2000 N (the chamber
    pressures where the closed valve's leakage balances), so nothing moves before the step
    (from an arbitrary P_2 = 20 bar the pressures drifted by 0.8 MPa in the first 0.2 s)."""
    d = fig5b()
    before = d["t"] < STEP[2]
    for k in ("P_1", "P_2"):
        assert np.ptp(d[k][before]) < 10.0, k  # Pa
    assert np.ptp(d["i"][before]) < 1e-9  # A
    assert d["metrics"]["max_abs_command"] > 1e-4  # the step itself still moves the valve


def test_cli_reproduce_unknown_figure_names_the_known_ones(tmp_path, capsys):
    assert main(["reproduce", "fig9", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "fig9" in err and "fig5a" in err and "fig6b" in err


@pytest.mark.slow
@pytest.mark.needs_extra("matplotlib")
def test_model_based_beats_pd_in_every_case_of_fig6a_and_every_frequency_of_fig6b(tmp_path):
    run_6a = fig6a(tmp_path)
    a = json.loads(json.dumps(run_6a["metrics"]))
    width, _, dpi = png_size_and_dpi(tmp_path / "fig6a.png")  # the real figure, as written
    assert width >= 1000 and dpi >= 149.5
    assert legend_overlaps(run_6a["figure"]) == [] and repeated_styles(run_6a["figure"]) == []
    assert set(a) == {"figure", "cases"} and a["figure"] == "6a"
    assert [(c["M_L"], c["theta_deg"]) for c in a["cases"]] == list(FIG6A_CASES)
    left = []
    for c in a["cases"]:
        assert set(c) == {"M_L", "theta_deg", "model_based", "pd", "model_based_full"}
        assert set(c["model_based"]) == {"rms_error"}
        assert set(c["model_based_full"]) == {"rms_error"}
        # beyond the paper: the law from the richer view tracks better than the paper's, and
        # to within 0.15 mm rms whatever the load (the paper's: up to 1.85 mm)
        assert c["model_based_full"]["rms_error"] < c["model_based"]["rms_error"], c
        assert c["model_based_full"]["rms_error"] < 1.5e-4, c
        assert set(c["pd"]) in ({"rms_error"}, {"rms_error", "left_stroke_at"})
        assert c["model_based"]["rms_error"] < c["pd"]["rms_error"], c
        if "left_stroke_at" in c["pd"]:
            left.append((c["M_L"], c["theta_deg"]))
            assert 0.5 < c["pd"]["left_stroke_at"] < 2.0, c
    # the PD cannot hold 500 kg: the rod leaves its stroke (a chamber volume reaches zero,
    # docs/reproduction.md); every other run stays inside it
    assert left == [(500.0, 30.0), (500.0, 90.0)]
    b = json.loads((lambda m: json.dumps(m))(fig6b(tmp_path)["metrics"]))
    assert set(b) == {"figure", "frequencies_hz", "model_based", "pd", "model_based_full",
                      "amplitudes"} and b["figure"] == "6b"
    assert b["frequencies_hz"] == list(FIG6B_FREQUENCIES)
    mb, pd, full = b["model_based"], b["pd"], b["model_based_full"]
    for d in (mb, pd, full):
        assert set(d) == {"amplitude_ratio", "phase_deg", "peak_error", "saturated_fraction"}
    assert [lv["x_a"] for lv in b["amplitudes"]] == [0.002, 0.001, 0.004]
    assert b["amplitudes"][0]["model_based_full"] == full
    # issue 24's acceptance (2 mm and 1 mm): ratio within 0.03 of 1, phase within 3 deg
    for d in (full, b["amplitudes"][1]["model_based_full"]):
        assert all(abs(r - 1) < 0.03 for r in d["amplitude_ratio"]), d
        assert all(abs(ph) < 3.0 for ph in d["phase_deg"]), d
        assert not any(d["saturated_fraction"]), d
    # at 4 mm: the same wherever the valve current stays inside +-i_N; from 7 Hz the command
    # saturates (the valve cannot pass the flow 2 pi f x_a A_1) and no law can keep up
    d4 = b["amplitudes"][2]["model_based_full"]
    for k, f in enumerate(FIG6B_FREQUENCIES):
        ok = abs(d4["amplitude_ratio"][k] - 1) < 0.03 and abs(d4["phase_deg"][k]) < 3.0
        assert ok == (d4["saturated_fraction"][k] == 0.0), (f, d4)
    assert [f for k, f in enumerate(FIG6B_FREQUENCIES) if d4["saturated_fraction"][k]] == [
        7.0, 8.0, 9.0, 10.0]
    worse_amplitude = []
    for k, f in enumerate(FIG6B_FREQUENCIES):
        assert abs(mb["phase_deg"][k]) < abs(pd["phase_deg"][k]), f
        assert mb["peak_error"][k] < pd["peak_error"][k], f
        # the complex tracking error |G - 1| (amplitude and phase together)
        g = [r * cmath.exp(1j * math.radians(ph)) for r, ph in
             ((mb["amplitude_ratio"][k], mb["phase_deg"][k]),
              (pd["amplitude_ratio"][k], pd["phase_deg"][k]))]
        assert abs(g[0] - 1) < abs(g[1] - 1), f
        if not abs(mb["amplitude_ratio"][k] - 1) < abs(pd["amplitude_ratio"][k] - 1):
            worse_amplitude.append(f)
    # the one contradiction docs/reproduction.md reports: near 2 Hz the PD loop's resonance
    # (amplitude ratio 1.18 at 1 Hz falling through 1) puts its amplitude ratio closer to 1
    # than the model-based loop's 0.93, at a phase lag of 41 deg against 9 deg
    assert worse_amplitude == [2.0]
    assert json.loads((tmp_path / "fig6b.json").read_text()) == b
