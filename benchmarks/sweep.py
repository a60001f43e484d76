"""Benchmark: sweep throughput on 1 and 2 processes and on a Dask LocalCluster, and the
per-point overhead of ``lgraph.sweep`` over a bare ``simulate()`` loop.

The study: the prebuilt open-loop servo (10 states, numba right-hand side when installed),
trimmed at its nominal point, then a step of the valve current of 10 % of the rated current;
N points over the load mass M_L (50-500 kg), 0.2 s simulated each, two metrics (final rod
position, peak head-side pressure). Every variant computes the same points:

- ``bare loop``: ``simulate(model, ..., parameters={"M_L": m})`` and the metrics, in a Python
  loop (the baseline of the overhead);
- ``sweep serial``: ``lgraph.sweep(..., executor="serial")`` (same process: the overhead of
  the sweep machinery itself);
- ``new pool of 1 / 2 (cold)``: the default process pool, created by the call (times
  include starting the pool and installing the model in each worker);
- ``pool of 1 / 2 (warm)``: a second study on a ``ProcessPoolExecutor`` whose workers already
  hold the model (the throughput of the points themselves);
- ``dask LocalCluster of 2``: ``Client(LocalCluster(n_workers=2, threads_per_worker=1))
  .get_executor()``, first study (workers import lgraph and install the model) and a second
  one (cluster start-up excluded, printed separately), if dask.distributed is installed (the
  optional extra ``distributed``).

Ratios: throughput against the warm pool of 1 (target for 2 processes on 2 idle cores:
>= 1.8), and the overhead ``sweep serial / bare loop - 1`` (target < 10 %). Peak memory: the
largest resident set of this process and of its worker processes.

Run: ``python benchmarks/sweep.py [--points N] [--quick]``. Prints one table. The machine's
load average is printed too: on shared cores the process-pool ratio measures the share of
the CPUs this run got, not the sweep.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import lgraph
from lgraph.io.prebuilt import get_system

T_END = 0.2


def servo():
    system = get_system("servo")
    model = lgraph.compile(system.derive(), system.values())
    nom = system.nominal_point()
    op = lgraph.trim(model, dict(nom.inputs), fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    inputs = {"P_s": op.u["P_s"], "i_sv": op.u["i_sv"] + 0.1 * system.settings()["i_N"]}
    return model, op, inputs


def _mib(kib: float) -> float:
    return kib / 1024.0  # ru_maxrss is in KiB on Linux


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=48, help="points of the study (default 48)")
    ap.add_argument("--quick", action="store_true", help="24 points")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for the in-process "
                    "variants and the warm pools (default 3)")
    args = ap.parse_args(argv)
    n = 24 if args.quick else args.points
    model, op, inputs = servo()
    masses = np.linspace(50.0, 500.0, n).tolist()
    metrics = ["final:x_p", "peak:P_1"]
    opts = dict(grid={"M_L": masses}, metrics=metrics, t_span=T_END, inputs=inputs,
                simulate={"x0": op, "t_eval": 201}, progress=False)
    from lgraph.sweeps.metrics import parse_metric

    fns = [parse_metric(m) for m in metrics]
    lgraph.simulate(model, T_END, x0=op, inputs=inputs, t_eval=201)  # warm (numba cache)

    rows: list[tuple[str, float]] = []

    def loop():
        out = []
        for m in masses:
            res = lgraph.simulate(model, T_END, x0=op, inputs=inputs, t_eval=201,
                                  parameters={"M_L": m})
            out.append([f(res) for f in fns])
        return out

    tables: dict = {}

    cpu: dict[str, float] = {}

    def timed(label, key, repeat=1, **kw):
        """Best of ``repeat`` studies (the shared machine's noise only ever adds time); for
        this process, its CPU time too (what waiting for a shared core does not inflate)."""
        times = []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            tables[key] = loop() if key == "bare" else lgraph.sweep(model, **opts, **kw)
            times.append(time.perf_counter() - t0)
            cpu[label] = min(cpu.get(label, math.inf), time.process_time() - c0)
        rows.append((label, min(times)))

    for _ in range(2):  # alternate the two in-process variants: equal shares of the noise
        timed("bare simulate() loop", "bare", repeat=args.repeat)
        timed("sweep serial", "serial", repeat=args.repeat, executor="serial")
    best = {}
    for label, t in rows:
        best[label] = min(t, best.get(label, t))
    rows[:] = list(best.items())
    serial = tables["serial"]
    assert np.array_equal(serial["final(x_p)"], [b[0] for b in tables.pop("bare")])

    for w in (1, 2):  # cold: the pool starts and receives the model inside the timing
        timed(f"sweep, new pool of {w} (cold)", f"cold{w}", workers=w)
    from concurrent.futures import ProcessPoolExecutor

    for w in (1, 2):  # warm: a second study on a pool whose workers hold the model
        with ProcessPoolExecutor(max_workers=w) as pool:
            lgraph.sweep(model, executor=pool, **opts)
            timed(f"sweep, pool of {w} (warm)", f"warm{w}", repeat=args.repeat, executor=pool)
    dask_note = "dask.distributed not installed (optional extra distributed)"
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        Client = None
    if Client is not None:
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
        start = time.perf_counter() - t0
        try:
            timed("dask LocalCluster of 2 (cold)", "dask_cold", executor=client.get_executor())
            timed("dask LocalCluster of 2 (warm)", "dask", executor=client.get_executor())
            rss = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
            dask_rss = max(rss.values())
        finally:
            client.close()
            cluster.close()
        dask_note = (f"dask cluster start-up {start:.2f} s (excluded); worker peak RSS "
                     f"{_mib(dask_rss):.0f} MiB")
    for k, t in tables.items():
        assert np.array_equal(t["final(x_p)"], serial["final(x_p)"]), k
        assert set(t["status"]) == {"ok"}, (k, t.failed[:1])

    base = dict(rows)["sweep, pool of 1 (warm)"]
    bare_t = rows[0][1]
    print(f"servo open loop, {n} points x {T_END} s, backend {model.backend}; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print(f"{'variant':<30} {'time [s]':>9} {'points/s':>9} {'vs pool of 1':>13} "
          f"{'vs bare loop':>13}")
    for label, t in rows:
        print(f"{label:<30} {t:>9.3f} {n / t:>9.2f} {base / t:>12.2f}x {t / bare_t:>12.3f}x")
    overhead = dict(rows)["sweep serial"] / bare_t - 1
    c_bare, c_sweep = cpu["bare simulate() loop"], cpu["sweep serial"]
    ratio = base / dict(rows)["sweep, pool of 2 (warm)"]
    print(f"per-point overhead of the sweep over the bare loop: {100 * overhead:+.1f} % wall "
          f"time, {100 * (c_sweep / c_bare - 1):+.1f} % CPU time of this process "
          f"({1e3 * (c_sweep - c_bare) / n:+.2f} ms per point on {1e3 * c_bare / n:.1f} ms; "
          "target < 10 %)")
    print(f"2 processes vs 1 (warm pools): {ratio:.2f}x (target >= 1.8 on 2 idle cores)")
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"peak RSS: this process {_mib(me):.0f} MiB, largest pool worker {_mib(kids):.0f} "
          f"MiB; {dask_note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
