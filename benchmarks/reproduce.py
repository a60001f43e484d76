"""Benchmark: the paper's fig6b closed loop (model-based motion control at 10 Hz) against the
open-loop servo it contains, both with the backend the figures use
(``lgraph.systems.servo.loops.backend()``: numba when installed), measured in the same run.

Prints build/compile times and the simulated-time / time ratio ("x real time", from the best
of ``--repeat`` runs, in wall time and in CPU time: on a shared machine the wall time grows
with the load) of:
- the open-loop plant (prebuilt ``servo``, 10 states) driven by a 10 Hz sine current;
- the closed loop of Fig. 6b at 10 Hz (plant + Eqs. 30-32), with the default solver (LSODA
  through odeint with the analytic Jacobian) and, for the choice of that default, LSODA with
  a finite-difference Jacobian and scipy's Radau and BDF; the largest deviation of each from
  the default run (piston position) is printed beside it;
- the same loop on the Python backend (the numba backend must give its results to solver
  tolerance);
- beyond the paper, the loop of ``model_based_full`` at 10 Hz (its CPU time as a ratio of
  the Fig. 6b loop's, same run).

Target: the Fig. 6b loop at least 20 times faster than real time with the default backend.

    python benchmarks/reproduce.py [--repeat N] [--t-end T] [--no-solvers]
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import sys
import time

import numpy as np

TARGET = 20.0  # x real time, Fig. 6b loop at 10 Hz, default backend


def best(fn, repeat: int) -> tuple[float, float, object]:
    """(wall, cpu, last result): the smallest of ``repeat`` runs.

    The garbage collector runs before each run: deriving and compiling the models (sympy)
    and importing numba leave some 10^5 to 10^6 tracked objects, and the full collection
    they trigger (0.1-0.15 s on the shared machine) otherwise lands in whichever run comes
    next, so that one run (``--repeat 1``) measured it instead of the simulation.
    """
    wall, cpu, out = math.inf, math.inf, None
    for _ in range(repeat):
        gc.collect()
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=1.0, help="simulated time [s]")
    ap.add_argument("--no-solvers", action="store_true", help="skip the solver comparison")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    from lgraph import numerics
    from lgraph.systems.servo import ServoParameters, symbolic_equations
    from lgraph.systems.servo.figures import held
    from lgraph.systems.servo.loops import backend, compiled, loop_values

    T = args.t_end
    p = ServoParameters()
    rows = []
    t0, c0 = time.perf_counter(), time.process_time()
    eqs = symbolic_equations("servo")
    names = {q.name for q in eqs.parameters}
    plant = numerics.compile(eqs, {k: v for k, v in p.symbol_values().items() if k in names},
                             backend=backend())
    rows.append(("open loop: derive + compile", time.perf_counter() - t0,
                 time.process_time() - c0, None, None, ""))
    x0 = held(p, p.F_gL)
    xv = [x0.get(s.name, 0.0) for s in eqs.states]

    def open_loop():
        return numerics.simulate(plant, T, x0=xv, inputs={
            "P_s": p.P_s, "i_sv": lambda t: 0.002 * math.sin(2 * math.pi * 10 * t)})
    open_loop()  # the first call pays numba's lazy compilation (or its disk cache)
    w, c, _ = best(open_loop, args.repeat)
    rows.append(("open loop: simulate 10 Hz current", w, c, T / w, T / c, ""))
    t0, c0 = time.perf_counter(), time.process_time()
    _, model = compiled("model_based")
    rows.append(("fig6b loop: build + compile", time.perf_counter() - t0,
                 time.process_time() - c0, None, None, ""))
    vals = loop_values(p, x_a=0.002, f_d=10.0)
    m = model.with_parameters(vals)

    def closed(model=m, **kw):
        return lambda: model.simulate(T, x0=x0, t_eval=2001, **kw)
    closed()()
    w, c, ref = best(closed(), args.repeat)
    met = f"target >= {TARGET:g}x: {'met' if T / c >= TARGET else 'NOT met'} (CPU), " \
          f"{'met' if T / w >= TARGET else 'not met'} (wall)"
    rows.append(("fig6b loop: simulate 10 Hz (LSODA, default)", w, c, T / w, T / c, met))
    x_ref, c_mb = ref["x_p"], c
    # beyond the paper: the loop of model_based_full (port pressure transducers, its law)
    full = compiled("model_based_full")[1].with_parameters(vals)
    closed(full)()
    w, c, _ = best(closed(full), args.repeat)
    rows.append(("model_based_full loop: simulate 10 Hz (LSODA)", w, c, T / w, T / c,
                 f"{c / c_mb:.2f} x the fig6b loop's CPU time"))

    def dev(res) -> str:
        return f"max |dx_p| {np.max(np.abs(res['x_p'] - x_ref)):.1e} m"
    cases = [] if args.no_solvers else [
        ("LSODA, finite-difference Jacobian", {"jacobian": False}),
        ("Radau", {"method": "Radau", "progress": False}),
        ("BDF", {"method": "BDF", "progress": False})]
    for label, kw in cases:
        closed(**kw)()
        w, c, res = best(closed(**kw), max(1, args.repeat - 1))
        rows.append((f"fig6b loop: {label}", w, c, T / w, T / c, dev(res)))
    if backend() == "numba":
        py = compiled("model_based")[0].closed_loop.compile(
            vals, ignore_unknown=True, backend="python")
        w, c, res = best(closed(py), 1)
        rows.append(("fig6b loop: Python backend (LSODA)", w, c, T / w, T / c, dev(res)))
    load1 = os.getloadavg()[0]
    width = max(len(r[0]) for r in rows)
    print(f"load average (1 min) {load0:.1f} at the start, {load1:.1f} at the end; backend "
          f"{backend()}; {T:g} s simulated\n")
    print(f"{'step':<{width}}  {'wall [s]':>8}  {'CPU [s]':>8}  {'x real time':>17}")
    print(f"{'':<{width}}  {'':>8}  {'':>8}  {'wall':>8} {'CPU':>8}")
    for label, wt, ct, rw, rc, note in rows:
        ratio = "" if rw is None else f"{rw:8.1f} {rc:8.1f}"
        print(f"{label:<{width}}  {wt:8.3f}  {ct:8.3f}  {ratio:>17}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
