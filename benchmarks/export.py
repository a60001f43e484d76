"""Benchmark: the exported servo FMU's right-hand side against the numba flavour, and the
time of ``lgraph export fmu servo``.

Right-hand side per call at the servo's trimmed rest (the warm starts converged, as along an
integration), all measured in this one run:

- Python flavour (``Run.rhs``), numba flavour called from Python (``jit_rhs``: the baseline,
  ratio 1), the C flavour called from Python through ctypes (``lgm_rhs`` of
  :func:`lgraph.numerics.ccode.c_source` compiled with ``cc -O2``), the FMU through fmpy
  (``fmi2SetContinuousStates`` + ``fmi2GetDerivatives``, as an FMI importer written in Python
  calls it);
- without Python's call overhead: the C function in a C loop (a small harness compiled with
  the model) and the numba function in a numba loop.

Accuracy: fmpy simulating the exported FMU (Model Exchange with CVode, Co-Simulation with the
embedded ROS2) from the trimmed rest with a 2 mA valve-current step, against ``lgraph
simulate`` of the same case (``simulate(model, x0=op, inputs=...)``), with wall times.

Command time: ``lgraph export fmu servo --out servo.fmu`` (derive, compile, generate C, compile
it, zip) against ``lgraph equations servo`` (derive and print), each in a fresh process.

Run: ``python benchmarks/export.py [--calls N] [--repeat R]``. Prints one table.
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _best(fn, calls: int, repeat: int) -> float:
    """Best over ``repeat`` of the mean seconds per call of ``calls`` calls."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t) / calls)
    return best


HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "model.c"
double lgm_bench(int calls, double t, const double *x, const double *u, const double *P,
                 const double *K, double *W, double *F) {
    struct timespec a, b;
    int i, st = 0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (i = 0; i < calls; ++i) st |= lgm_rhs(t, x, u, P, K, W, F);
    clock_gettime(CLOCK_MONOTONIC, &b);
    return st ? -1.0 : ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / calls;
}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    import numba
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    from lgraph.cli.target import Target
    from lgraph.export import export_fmu
    from lgraph.numerics.jit import jit_rhs

    cc = shutil.which("cc") or shutil.which("gcc")
    target = Target.open("servo")
    eqs, model = target.compile()
    op = target.operating_point(model, eqs, {})
    x = np.array(list(op.x.values()))
    u = np.array(list(op.u.values()))
    P, K = np.array(model._P), np.array(model._K)
    rows = []

    run = model.new_run()
    rows.append(("Python flavour, Run.rhs", _best(lambda: run.rhs(0.0, x, u), a.calls // 10,
                                                  a.repeat)))
    jr = jit_rhs(model._spec)
    W = np.array(run.W, dtype=float)
    F = np.empty(len(x))
    jr(0.0, x, u, P, K, W, F)
    rows.append(("numba flavour from Python (baseline)",
                 _best(lambda: jr(0.0, x, u, P, K, W, F), a.calls, a.repeat)))

    tmp = Path(tempfile.mkdtemp(prefix="lgraph-bench-"))
    src = model.c_source()
    (tmp / "model.c").write_text(src.text)
    (tmp / "bench.c").write_text(HARNESS)
    subprocess.run([cc, "-std=c99", "-O2", "-fPIC", "-shared", "-I", str(tmp), "-o",
                    str(tmp / "bench.so"), str(tmp / "bench.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp / "bench.so"))
    vec = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.lgm_rhs.restype = ctypes.c_int
    lib.lgm_rhs.argtypes = [ctypes.c_double, vec, vec, vec, vec, vec, vec]
    lib.lgm_bench.restype = ctypes.c_double
    lib.lgm_bench.argtypes = [ctypes.c_int, ctypes.c_double, vec, vec, vec, vec, vec, vec]
    Wc = np.array(src.warm_start)
    assert lib.lgm_rhs(0.0, x, u, P, K, Wc, F) == 0
    rows.append(("C flavour from Python (ctypes, checked arrays)",
                 _best(lambda: lib.lgm_rhs(0.0, x, u, P, K, Wc, F), a.calls, a.repeat)))
    raw = lib.lgm_rhs_raw = ctypes.CDLL(str(tmp / "bench.so")).lgm_rhs
    raw.restype = ctypes.c_int
    raw.argtypes = [ctypes.c_double, *[ctypes.c_void_p] * 6]
    ptrs = [v.ctypes.data for v in (x, u, P, K, Wc, F)]
    rows.append(("C flavour from Python (ctypes, raw pointers)",
                 _best(lambda: raw(0.0, *ptrs), a.calls, a.repeat)))

    fmu = tmp / "servo.fmu"
    export_fmu(model, fmu, start=op)
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu))
    inst = FMU2Model(guid=md.guid, unzipDirectory=unzip,
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName="bench")
    inst.instantiate()
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    inst.enterContinuousTimeMode()
    xs = np.array(x)
    dx = np.empty(len(x))
    cx = xs.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    cdx = dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def fmu_call():
        inst.setContinuousStates(cx, len(x))
        inst.getDerivatives(cdx, len(x))

    fmu_call()
    np.testing.assert_allclose(dx, F, rtol=1e-12)
    rows.append(("FMU through fmpy (set states + get derivatives)",
                 _best(fmu_call, a.calls // 4, a.repeat)))
    inst.terminate()
    inst.freeInstance()

    rows.append(("C flavour in a C loop", min(lib.lgm_bench(a.calls, 0.0, x, u, P, K, Wc, F)
                                              for _ in range(a.repeat))))

    @numba.njit
    def loop(f, calls, x, u, P, K, W, F):
        st = 0
        for _ in range(calls):
            st |= f(0.0, x, u, P, K, W, F)
        return st

    loop(jr, 10, x, u, P, K, W, F)
    best = float("inf")
    for _ in range(a.repeat):
        t = time.perf_counter()
        loop(jr, a.calls, x, u, P, K, W, F)
        best = min(best, (time.perf_counter() - t) / a.calls)
    rows.append(("numba flavour in a numba loop", best))

    # accuracy: fmpy simulating the FMU against lgraph simulate (2 mA step from the rest)
    from fmpy import simulate_fmu

    from lgraph.numerics import simulate

    fmu2 = tmp / "servo_both.fmu"
    export_fmu(model, fmu2, start=op, kind="both")
    t_end, step = 0.05, 2e-3
    grid = np.linspace(0.0, t_end, 501)
    acc = []
    t = time.perf_counter()
    ref = simulate(model, (0.0, t_end), x0=op, inputs={**op.u, "i_sv": op.u["i_sv"] + step},
                   rtol=1e-10, atol=1e-12, t_eval=grid)
    acc.append(("lgraph simulate (odeint, rtol 1e-10), baseline", time.perf_counter() - t,
                0.0, 0.0, 0.0))
    for kind, rtol in (("ModelExchange", 1e-10), ("CoSimulation", 1e-8)):
        t = time.perf_counter()
        res = simulate_fmu(str(fmu2), fmi_type=kind, start_time=0.0, stop_time=t_end,
                           relative_tolerance=rtol, output_interval=t_end / 500,
                           start_values={"i_sv": op.u["i_sv"] + step},
                           output=["P_1", "P_2", "x_p"])
        wall = time.perf_counter() - t
        d = [float(np.max(np.abs(res[n] - ref[n])) / np.max(np.abs(ref[n])))
             for n in ("P_1", "P_2", "x_p")]
        label = ("fmpy ME (CVode, rtol 1e-10)" if kind == "ModelExchange"
                 else "fmpy CS (embedded ROS2, rtol 1e-8)")
        acc.append((label, wall, *d))

    base = rows[1][1]
    print("servo, 2 mA valve-current step from the trimmed rest, 0.05 s, 501 points:")
    print("largest difference to lgraph simulate, relative to the signal's largest value")
    print(f"{'simulation':<50} | {'wall':>8} | {'vs lgraph':>9} | {'P_1':>8} | {'P_2':>8} | "
          f"{'x_p':>8}")
    for name, wall, *d in acc:
        print(f"{name:<50} | {wall:>6.2f} s | {wall / acc[0][1]:>8.2f}x | "
              + " | ".join(f"{v:>8.1e}" for v in d))
    print()
    print("servo right-hand side per call (trimmed rest, warm starts converged)")
    print(f"{'evaluation':<50} | {'per call':>10} | {'vs numba from Python':>20}")
    for name, t in rows:
        print(f"{name:<50} | {t * 1e6:>7.2f} us | {t / base:>19.2f}x")

    def wall(*argv) -> float:
        best = float("inf")
        for _ in range(max(1, a.repeat // 2)):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "lgraph", *argv], check=True,
                           capture_output=True)
            best = min(best, time.perf_counter() - t)
        return best

    eq = wall("equations", "servo")
    ex = wall("export", "fmu", "servo", "--out", str(tmp / "cli.fmu"))
    both = wall("export", "fmu", "servo", "--out", str(tmp / "both.fmu"), "--kind", "both")
    print()
    print(f"{'command (fresh process, best of runs)':<50} | {'wall':>10} | "
          f"{'vs lgraph equations':>20}")
    for name, t in (("lgraph equations servo (baseline)", eq),
                    ("lgraph export fmu servo", ex),
                    ("lgraph export fmu servo --kind both", both)):
        print(f"{name:<50} | {t:>8.2f} s | {t / eq:>19.2f}x")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
