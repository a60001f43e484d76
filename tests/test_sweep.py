"""lgraph.sweep: grids and samples give the closed-form numbers, the same serially and in a
process pool; failed points are kept with their error; metrics against closed forms."""

import math
import sqlite3

import numpy as np
import pytest
from sweep_util import T_END, quadratic, rc_final, rc_model

import lgraph
from lgraph.sweeps import RmsError, SettlingTime, SweepError, parse_metric

GRID = {"R": [500.0, 1e3, 2e3], "C": [1e-6, 3e-6]}
RC = dict(metrics=["final:V_C", "peak:I_R"], t_span=T_END, inputs={"V_s": 1.0},
          simulate={"rtol": 1e-9, "atol": 1e-12})


@pytest.fixture(scope="module")
def model():
    return rc_model()


@pytest.mark.needs_extra("pandas")
def test_grid_of_a_model_matches_the_closed_form_serially_and_in_a_pool(model):
    serial = lgraph.sweep(model, grid=GRID, executor="serial", **RC)
    pool = lgraph.sweep(model, grid=GRID, workers=2, chunksize=2, **RC)
    assert serial.columns == ["R", "C", "final(V_C)", "peak(I_R)", "status", "error",
                              "wall_time"]
    assert len(serial) == 6 and set(serial["status"]) == {"ok"}
    # full factorial, last name fastest
    assert serial["R"].tolist() == [500.0, 500.0, 1e3, 1e3, 2e3, 2e3]
    assert serial["C"].tolist() == [1e-6, 3e-6] * 3
    want = [rc_final(R, C) for R, C in zip(serial["R"], serial["C"], strict=True)]
    assert np.allclose(serial["final(V_C)"], want, rtol=1e-6)
    assert np.allclose(serial["peak(I_R)"], 1.0 / serial["R"], rtol=1e-6)  # V_s/R at t=0
    for col in ("R", "C", "final(V_C)", "peak(I_R)"):
        assert np.array_equal(serial[col], pool[col]), col
    assert np.all(pool["wall_time"] > 0)
    df = pool.to_pandas()
    assert list(df.columns) == pool.columns and len(df) == 6


def test_an_input_can_be_swept_like_a_parameter(model):
    t = lgraph.sweep(model, grid={"V_s": [1.0, 2.0]}, executor="serial",
                     **{**RC, "inputs": {"V_s": 0.0}})
    assert np.allclose(t["final(V_C)"], [rc_final(1e3, 1e-6, v) for v in (1.0, 2.0)],
                       rtol=1e-6)


def test_latin_hypercube_and_random_samples_serial_equals_pool():
    ranges = {"a": (0.0, 2.0), "b": (1.0, 5.0)}
    for method in ("lhs", "random"):
        s = lgraph.sweep(quadratic, samples=8, ranges=ranges, method=method, seed=3,
                         executor="serial")
        p = lgraph.sweep(quadratic, samples=8, ranges=ranges, method=method, seed=3,
                         workers=2)
        assert np.array_equal(s["a"], p["a"]) and np.array_equal(s["f"], p["f"])
        assert np.allclose(s["f"], s["a"] ** 2 + s["b"])
        assert np.all((s["a"] >= 0) & (s["a"] <= 2) & (s["b"] >= 1) & (s["b"] <= 5))
    # a Latin hypercube puts exactly one point in each of the n slices of every axis
    lhs = lgraph.sweep(quadratic, samples=8, ranges=ranges, seed=3, executor="serial")
    assert sorted(np.floor(lhs["a"] / 0.25).astype(int)) == list(range(8))
    assert sorted(np.floor((lhs["b"] - 1.0) / 0.5).astype(int)) == list(range(8))


def test_a_failing_point_is_recorded_with_its_error_and_the_study_completes():
    for ex in ("serial", None):
        t = lgraph.sweep(quadratic, grid={"a": [1.0, 2.0], "b": [-1.0, 4.0]}, executor=ex,
                         workers=2)
        assert t["status"].tolist() == ["failed", "ok", "failed", "ok"]
        assert t["error"][0] == "ValueError: b = -1.0 must be >= 0"
        assert t["error"][1] == ""
        assert math.isnan(t["f"][0]) and t["f"][1] == 5.0 and t["g"][3] == 2.0
        assert len(t.failed) == 2


def test_a_point_the_model_refuses_fails_with_the_models_message(model):
    t = lgraph.sweep(model, grid={"R": [1e3, -1.0]}, executor="serial", **RC)
    assert t["status"].tolist() == ["ok", "failed"]
    assert "R" in t["error"][1] and "ParameterError" in t["error"][1]


def test_a_closed_loop_is_swept_without_recompiling():
    from test_blocks_closedloop import GAINS, MSD, pd_loop, step_response

    from lgraph.blocks import PD

    cl = pd_loop(PD("pd", "k_p", "k_d", derivative_on="measurement"))
    clm = cl.compile({**MSD, **GAINS})
    opts = dict(metrics={"peak": "peak:x", "fin": "final:x"}, t_span=1.0,
                simulate={"rtol": 1e-10, "atol": 1e-13})
    s = lgraph.sweep(clm, grid={"m": [1.0, 2.0]}, executor="serial", **opts)
    p = lgraph.sweep(clm, grid={"m": [1.0, 2.0]}, workers=2, **opts)
    assert np.array_equal(s["peak"], p["peak"])
    t = np.linspace(0, 1.0, 100001)
    import test_blocks_closedloop as tb

    for m, peak in zip(s["m"], s["peak"], strict=True):
        old = tb.MSD["m"]
        tb.MSD["m"] = m
        try:
            assert peak == pytest.approx(np.max(step_response(t)), rel=1e-6)
        finally:
            tb.MSD["m"] = old


def test_standard_metrics_against_closed_forms(model):
    res = lgraph.simulate(model, T_END, inputs={"V_s": 1.0}, rtol=1e-10, atol=1e-13,
                          t_eval=4001)
    tau = 1e-3
    # rms of V_C - 1 = -exp(-t/tau) over [0, T]
    want = math.sqrt(tau / 2 * (1 - math.exp(-2 * T_END / tau)) / T_END)
    assert RmsError("V_C", 1.0)(res) == pytest.approx(want, rel=1e-5)
    assert parse_metric("rms_error:V_C:V_Vs")(res) == pytest.approx(want, rel=1e-5)
    # last time |y - y(T)| > 2 % of y(T) - y(0)
    yf = 1 - math.exp(-T_END / tau)
    ts = -tau * math.log(0.02 * yf + math.exp(-T_END / tau))
    assert SettlingTime("V_C")(res) == pytest.approx(ts, abs=2 * T_END / 4000)
    assert parse_metric("final:V_C")(res) == pytest.approx(yf, rel=1e-8)


def test_bad_studies_are_refused_with_every_problem_named(model, tmp_path):
    with pytest.raises(SweepError, match="either grid"):
        lgraph.sweep(quadratic, executor="serial")
    with pytest.raises(SweepError, match=r"L_x: not parameters or inputs of 'RC'.*R"):
        lgraph.sweep(model, grid={"L_x": [1.0]}, **RC)
    with pytest.raises(SweepError, match="needs t_span"):
        lgraph.sweep(model, grid={"R": [1.0]}, metrics=["final:V_C"])
    with pytest.raises(SweepError, match="unknown kind 'mean'"):
        lgraph.sweep(model, grid={"R": [1.0]}, metrics=["mean:V_C"], t_span=1.0)
    with pytest.raises(SweepError) as err:
        lgraph.sweep(quadratic, samples=0, ranges={"a": (2, 1)}, method="sobol")
    assert len(err.value.problems) == 3  # count, method and range, all in one error
    assert "low 2 must be below high 1" in str(err.value)
    with pytest.raises(SweepError, match="only for a compiled model"):
        lgraph.sweep(quadratic, grid={"a": [1]}, metrics=["peak:x"])
    with pytest.raises(SweepError, match="parquet files cannot"):
        lgraph.sweep(quadratic, grid={"a": [1], "b": [1]}, store=tmp_path / "x.parquet")


def test_the_store_is_plain_sqlite_and_refuses_another_study(tmp_path):
    db = tmp_path / "study.sqlite"
    t = lgraph.sweep(quadratic, grid={"a": [1.0, 2.0], "b": [-1.0, 4.0]}, store=db,
                     executor="serial")
    with sqlite3.connect(db) as con:
        rows = con.execute('SELECT point, a, b, status, error, f FROM points '
                           'ORDER BY point').fetchall()
    assert rows[1] == (1, 1.0, 4.0, "ok", None, 5.0)
    assert rows[0][3:5] == ("failed", "ValueError: b = -1.0 must be >= 0")
    again = lgraph.sweep(quadratic, grid={"a": [1.0, 2.0], "b": [-1.0, 4.0]}, store=db,
                         executor="serial")
    assert again.computed == 0 and again["f"][1] == t["f"][1]
    assert again["error"][0] == t["error"][0]
    assert lgraph.sweep(quadratic, grid={"a": [1.0, 2.0], "b": [-1.0, 4.0]}, store=db,
                        executor="serial", retry_failed=True).computed == 2
    with pytest.raises(SweepError, match="holds another study"):
        lgraph.sweep(quadratic, grid={"a": [1.0, 3.0], "b": [-1.0, 4.0]}, store=db)
