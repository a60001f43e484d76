"""Large models end to end: formulate, to_matrices, compile, right-hand side, simulation.

Models (as in ``benchmarks/derive.py``): the N-section fluid line (pressure source, per section
R -> I -> C to tank; 2N states), with numbers and with symbols, and the RLC ladder (symbols).
For each size (states) the table gives wall time of

- ``formulate()``: line with numbers / line with symbols / RLC ladder;
- ``to_matrices()``: numeric line (``sparse=True``) / symbolic ladder;
- ``compile()`` (Python backend; at this size the sparse linear split);
- the first numba compile (cold cache), where a model has a numba flavour (the split models
  do not: they run ``A @ x`` in scipy.sparse), measured on ``compile(sparse=False)`` up to
  :data:`NUMBA_MAX` states;
- one right-hand-side call of the compiled model;

wall and CPU time (the machine is shared: CPU time is the load-independent figure), the
peak resident memory of the process after each step (each size runs in its own process),
the growth exponent (log-log slope) from 1,000 to 10,000 states, and the numbers of the first
measurement (before this work, same machine class: 2 cores) side by side. Then the 2,000-state
line simulates a pressure step with Radau and BDF, once with the sparse Jacobian and once with
the same Jacobian dense, and prints the ratio. Last, lcapy and BondGraphTools on the ladder if
importable (``benchmarks/derive.py``).

Targets: 10,000-state line formulate < 10 s, to_matrices < 5 s, compile < 10 s, exponent
<= 1.1 per step; sparse/dense simulation ratio >= 10; no step above 2 GB.

Usage::

    python benchmarks/scale.py                      # 100, 1000, 10000 states; 1 s step
    python benchmarks/scale.py --sizes 100 1000 --sim-time 0.01
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

#: First measurement (issue text), seconds: states -> step -> value.
BEFORE = {
    1000: {"formulate num": 1.5, "compile": 15.5, "numba": 48.5, "rhs": 160e-6},
    2000: {"formulate num": 3.0, "formulate sym": 2.6, "to_matrices num": 35.3,
           "to_matrices sym": 24.6, "compile": math.inf},
    10000: {"formulate num": 21.0, "formulate sym": 12.9, "to_matrices num": 200.8},
}
NUMBA_MAX = 100
STEPS = ["formulate num", "formulate sym", "formulate ladder", "to_matrices num",
         "to_matrices sym", "compile", "numba", "rhs"]


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed(fn):
    """``(result, wall seconds)``; the CPU seconds of the last call in ``CPU[0]``."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    CPU[0] = time.process_time() - c0
    return out, time.perf_counter() - t0


CPU = [0.0]


def measure(states: int) -> dict:
    """One size, in this process: {step: (seconds, peak MB after it)}."""
    from derive import fluid_line, rlc_ladder

    from lgraph.numerics import compile

    res: dict = {}
    g_num, g_sym, g_lad = (fluid_line(states // 2, numeric=True),
                           fluid_line(states // 2, numeric=False), rlc_ladder(states))
    eqs, s = timed(g_num.formulate)
    res["formulate num"] = (s, peak_mb(), CPU[0])
    eqs_sym, s = timed(g_sym.formulate)
    res["formulate sym"] = (s, peak_mb(), CPU[0])
    del eqs_sym
    lad, s = timed(g_lad.formulate)
    res["formulate ladder"] = (s, peak_mb(), CPU[0])
    _, s = timed(lambda: eqs.to_matrices(sparse=True))
    res["to_matrices num"] = (s, peak_mb(), CPU[0])
    _, s = timed(lad.to_matrices)
    res["to_matrices sym"] = (s, peak_mb(), CPU[0])
    model, s = timed(lambda: compile(eqs, backend="python"))
    res["compile"] = (s, peak_mb(), CPU[0])
    import numpy as np

    from lgraph.numerics.signals import InputSet

    # the right-hand side as an integrator calls it: fun(t, y), y a numpy array
    f, _ = model.new_run().ode_functions(InputSet(model, {"P_s": 1e6}))
    y = np.zeros(model.n_states)
    n_calls = max(20, 200000 // states)
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(n_calls):
        f(0.0, y)
    res["rhs"] = ((time.perf_counter() - t0) / n_calls, peak_mb(),
                  (time.process_time() - c0) / n_calls)
    if states <= NUMBA_MAX:
        import os
        import tempfile

        from lgraph.numerics import jit

        if jit.available():
            os.environ["LGRAPH_CACHE_DIR"] = tempfile.mkdtemp()  # a cold cache
            try:
                m = compile(eqs, sparse=False, backend="numba")
                _, s = timed(m.compiled_rhs)
                res["numba"] = (s, peak_mb(), CPU[0])
            except Exception as exc:
                res["numba"] = (f"failed: {type(exc).__name__}", peak_mb())
    split = model.linear_split
    res["split"] = split.describe() if split else "not split"
    return res


def simulate_ratio(states: int, t_end: float) -> list[str]:
    """The line (with numbers) from rest, a 1 MPa pressure step: Radau and BDF with the sparse
    Jacobian and with the same Jacobian as a dense array (same right-hand side, same solver)."""
    import numpy as np
    from derive import fluid_line
    from scipy.integrate import solve_ivp

    from lgraph.numerics import compile

    model = compile(fluid_line(states // 2, numeric=True).formulate(), sparse=True)
    from lgraph.numerics.signals import InputSet

    fun, sjac = model.new_run().ode_functions(InputSet(model, {"P_s": 1e6}))

    def djac(t, y):
        return sjac(t, y).toarray()

    out = [f"{states}-state line, {t_end:g} s of a 1 MPa pressure step (rtol 1e-6, atol 1e-3):"]
    for method in ("Radau", "BDF"):
        times = {}
        for kind, jac in (("sparse", sjac), ("dense", djac)):
            t0 = time.perf_counter()
            r = solve_ivp(fun, (0.0, t_end), np.zeros(model.n_states), method=method, jac=jac,
                          rtol=1e-6, atol=1e-3)
            times[kind] = time.perf_counter() - t0
            out.append(f"  {method:5s} {kind:6s}: {times[kind]:8.2f} s  ({r.nfev} rhs, "
                       f"{r.njev} jac, {r.nlu} LU, {'ok' if r.success else r.message})")
        out.append(f"  {method:5s} dense / sparse: {times['dense'] / times['sparse']:.1f}x "
                   "(target >= 10x)")
    return out


def fmt(v) -> str:
    if isinstance(v, str):
        return v
    if v is None:
        return ""
    if v == math.inf:
        return "fails"
    return f"{v * 1e6:.0f} us" if v < 1e-2 else f"{v:.2f} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--sim-states", type=int, default=2000, help="0: no simulation")
    ap.add_argument("--sim-time", type=float, default=1.0)
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one)))
        return 0
    rows = {}
    for n in args.sizes:
        proc = subprocess.run([sys.executable, __file__, "--one", str(n)], capture_output=True,
                              text=True, check=False)
        if proc.returncode:
            print(f"{n} states failed:\n{proc.stderr[-2000:]}")
            continue
        rows[n] = json.loads(proc.stdout.strip().splitlines()[-1])
        print(f"measured {n} states ({rows[n]['split']}): {json.dumps(rows[n])}", flush=True)
    sizes = list(rows)
    head = f"{'step':18s}" + "".join(f"{f'{n} st':>11s}{'cpu':>10s}{'peak MB':>8s}{'before':>9s}"
                                        for n in sizes)
    print(head + f"{'exponent':>10s}")
    for step in STEPS:
        line = f"{step:18s}"
        for n in sizes:
            v = rows[n].get(step)
            cpu = fmt(v[2]) if v and len(v) > 2 else ""
            line += f"{fmt(v[0]) if v else '':>11s}{cpu:>10s}{(f'{v[1]:.0f}' if v else ''):>8s}"
            line += f"{fmt(BEFORE.get(n, {}).get(step)):>9s}"
        if 1000 in rows and 10000 in rows and step in rows[1000] and step in rows[10000]:
            a, b = rows[1000][step][-1], rows[10000][step][-1]  # CPU time: load-independent
            if isinstance(a, float) and isinstance(b, float) and a > 0:
                line += f"{math.log(b / a) / math.log(10):10.2f}"
        print(line)
    if args.sim_states:
        for line in simulate_ratio(args.sim_states, args.sim_time):
            print(line, flush=True)
    try:
        from derive import compare_tools

        for line in compare_tools():
            print(line)
    except Exception as exc:
        print(f"peer comparison skipped: {exc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
