"""The same study on a Dask LocalCluster of two worker processes gives the serial numbers
(skipped when dask.distributed is not installed: the optional extra ``distributed``)."""

import os
from pathlib import Path

import numpy as np
import pytest
from sweep_util import T_END, quadratic, rc_model

import lgraph

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    here = str(Path(__file__).resolve().parent)  # workers import sweep_util from here
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = here + (os.pathsep + old if old else "")
    try:
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                           processes=True, dashboard_address=":0")
        c = distributed.Client(cluster)
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = old
    yield c
    c.close()
    cluster.close()


def test_a_model_grid_on_a_local_cluster_equals_the_serial_run(client):
    model = rc_model()
    opts = dict(grid={"R": [500.0, 1e3, 2e3], "C": [1e-6, 3e-6]}, metrics=["final:V_C"],
                t_span=T_END, inputs={"V_s": 1.0}, simulate={"rtol": 1e-9, "atol": 1e-12})
    serial = lgraph.sweep(model, executor="serial", **opts)
    dask = lgraph.sweep(model, executor=client.get_executor(), chunksize=2, **opts)
    assert np.array_equal(serial["final(V_C)"], dask["final(V_C)"])
    assert set(dask["status"]) == {"ok"}


def test_samples_on_a_local_cluster_equal_the_serial_run_failures_included(client):
    opts = dict(samples=10, ranges={"a": (0.0, 2.0), "b": (-1.0, 4.0)}, seed=11)
    serial = lgraph.sweep(quadratic, executor="serial", **opts)
    dask = lgraph.sweep(quadratic, executor=client.get_executor(), **opts)
    assert np.array_equal(serial["f"], dask["f"], equal_nan=True)
    assert serial["status"].tolist() == dask["status"].tolist()
    assert "failed" in serial["status"].tolist()  # b < 0 somewhere in the sample
    assert serial["error"].tolist() == dask["error"].tolist()


def test_the_documented_local_cluster_example_runs():
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    section = text.split("### On a Dask cluster", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert "LocalCluster(n_workers=2" in code
    exec(compile(code, "docs/sweeps.md", "exec"), {"__name__": "__main__"})
