"""Large models end to end: formulate, to_matrices, compile, right-hand side, simulation.

Models (as in ``benchmarks/derive.py``): the N-section fluid line (pressure source, per section
R -> I -> C to tank; 2N states), with numbers and with symbols, and the RLC ladder (symbols).
For each size (states) the table gives wall time of

- ``formulate()``: line with numbers / line with symbols / RLC ladder;
- ``to_matrices()``: numeric line (``sparse=True``) / symbolic ladder;
- ``compile()`` (Python backend; at this size the sparse linear split);
- ``numba split``: the first numba compile (cold cache: an empty ``$LGRAPH_CACHE_DIR``) of
  the split model (``compile(sparse=True, backend="numba")``: its right-hand side and its
  Jacobian, the two kernels the integrators call), at every size;
- ``numba dense``: the first numba compile (cold cache) of the right-hand side of the unsplit
  model (``compile(sparse=False)``), up to :data:`NUMBA_MAX` states (its generated code grows
  with the states: 48-49 s at 1,000 in the first measurement). This row was ``numba`` before
  split models had a numba flavour. numba is imported before both (about 1 s, not counted);
- ``rhs`` and ``rhs numba``: one right-hand-side call as an integrator makes it
  (``fun(t, y)`` of ``ode_functions``; best of 5 batches) of the Python-backend model (split
  from 400 states) and of the numba split model. The "before" column of the numba rows
  holds the first measurement's figures for the unsplit numba model (the only numba form
  then);

wall and CPU time (the machine is shared: CPU time is the load-independent figure), the
peak resident memory of the process after each step (each size runs in its own process),
the growth exponent (log-log slope) from 1,000 to 10,000 states, and the numbers of the first
measurement (before this work, same machine class: 2 cores) side by side. Then the 2,000-state
line simulates 1 s of a 1 MPa pressure step that rises over 10 ms (:class:`RaisedStep`, as a
valve opens it; ``--sim-rise 0`` for a sharp step) with Radau (``--sim-methods Radau BDF`` adds
BDF), once with the sparse Jacobian and once with the same Jacobian dense, and prints the
ratio. Last, lcapy and BondGraphTools on the ladder if importable (``benchmarks/derive.py``).

Targets: 10,000-state line formulate < 10 s, to_matrices < 5 s, compile < 10 s, numba
compile < 30 s cold, exponent <= 1.1 per step; sparse/dense simulation ratio >= 10; no step
above 2 GB.

Usage::

    python benchmarks/scale.py                      # 100, 1000, 10000 states; 1 s step
    python benchmarks/scale.py --sizes 100 1000 --sim-time 0.01
    python benchmarks/scale.py --sizes --sim-states 2000 --sim-time 0.001 --sim-rise 0 \
        --sim-methods Radau BDF --sim-timeout 900   # a sharp step: every mode rings

Each simulation case (solver x Jacobian form) runs through lgraph's integration driver on 101
output times (rtol 1e-6, atol per state: rtol times the state's scale, :func:`sim_atol`) in its
own process, killed after ``--sim-timeout`` seconds; its row (wall and CPU time, steps,
Jacobian evaluations, LU decompositions, peak resident memory) is printed as soon as it ends.
A case that did not end is shown as ``> N s (timed out)`` and its ratio as a lower bound. Where
both forms end, the final states are compared in units of the solver tolerance
(``atol + rtol |y|``).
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
    1000: {"formulate num": 1.5, "compile": 15.5, "numba dense": 48.5, "numba split": 48.5,
           "rhs": 160e-6, "rhs numba": 5e-6},
    2000: {"formulate num": 3.0, "formulate sym": 2.6, "to_matrices num": 35.3,
           "to_matrices sym": 24.6, "compile": math.inf},
    10000: {"formulate num": 21.0, "formulate sym": 12.9, "to_matrices num": 200.8},
}
NUMBA_MAX = 100
STEPS = ["formulate num", "formulate sym", "formulate ladder", "to_matrices num",
         "to_matrices sym", "compile", "numba split", "numba dense", "rhs", "rhs numba"]


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed(fn):
    """``(result, wall seconds)``; the CPU seconds of the last call in ``CPU[0]``."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    CPU[0] = time.process_time() - c0
    return out, time.perf_counter() - t0


CPU = [0.0]


def per_call(model, states: int, batches: int = 5) -> tuple:
    """One right-hand-side call as an integrator makes it (``fun(t, y)``, ``y`` a numpy
    array, constant input): (wall seconds, peak MB, CPU seconds), each per call, the best of
    ``batches`` batches of at least 200 calls (one batch of 20 calls at 10,000 states was
    noise on the shared machine)."""
    import numpy as np

    from lgraph.numerics.signals import InputSet

    f, _ = model.new_run().ode_functions(InputSet(model, {"P_s": 1e6}))
    y = np.zeros(model.n_states)
    f(0.0, y)
    n_calls = max(200, 2_000_000 // states)
    wall = cpu = math.inf
    for _ in range(batches):
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(n_calls):
            f(0.0, y)
        wall = min(wall, (time.perf_counter() - t0) / n_calls)
        cpu = min(cpu, (time.process_time() - c0) / n_calls)
    return wall, peak_mb(), cpu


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
    res["rhs"] = per_call(model, states)
    import os
    import tempfile

    from lgraph.numerics import jit

    if jit.available():
        import numba  # noqa: F401 - imported before the timings (about 1 s)

        os.environ["LGRAPH_CACHE_DIR"] = tempfile.mkdtemp()  # a cold cache
        try:  # first: numba's in-process caches are cold too
            m = compile(eqs, sparse=True, backend="numba")
            _, s = timed(lambda: (m.compiled_rhs(), m.compiled_jac()))
            res["numba split"] = (s, peak_mb(), CPU[0])
            res["rhs numba"] = per_call(m, states)
        except Exception as exc:
            res["numba split"] = (f"failed: {type(exc).__name__}", peak_mb())
        if states <= NUMBA_MAX:
            os.environ["LGRAPH_CACHE_DIR"] = tempfile.mkdtemp()
            try:
                m = compile(eqs, sparse=False, backend="numba")
                _, s = timed(m.compiled_rhs)
                res["numba dense"] = (s, peak_mb(), CPU[0])
            except Exception as exc:
                res["numba dense"] = (f"failed: {type(exc).__name__}", peak_mb())
    split = model.linear_split
    res["split"] = split.describe() if split else "not split"
    return res


#: Solvers of the simulation table by default (``--sim-methods``; BDF is also offered: on this
#: lightly damped line its step is held to the fastest mode's period, see ``docs/numerics.md``).
SIM_METHODS = ("Radau",)
SIM_KINDS = ("sparse", "dense")
SIM_RTOL = 1e-6
SIM_STEP = 1e6  # Pa, the pressure step
#: Rise time of the pressure step, seconds (a raised cosine, :class:`RaisedStep`); 0: sharp.
SIM_RISE = 0.01
#: Output points of a simulation case (the integrator keeps only these, not every step).
SIM_POINTS = 101


def sim_atol(model):
    """One absolute tolerance per state: ``rtol`` times the state's scale, the step for the
    pressures (1 Pa) and the line's surge flow ``P_s / sqrt(I / C)`` (2.2e-4 m^3/s) for the
    flows (2.2e-10 m^3/s). One number for both (1e-3 before) leaves the flows, whose size is
    below it, uncontrolled, and compares them between sparse and dense runs in units that
    cannot show a difference."""
    import numpy as np
    from derive import NUMERIC

    surge = SIM_STEP / math.sqrt(NUMERIC["I"] / NUMERIC["C"])
    scale = {"Pa": SIM_STEP, "m^3/s": surge}
    return SIM_RTOL * np.array([scale[u] for u in model.state_units])


class RaisedStep:
    """The pressure step as a source opens it: ``P (1 - cos(pi t / rise)) / 2`` for
    ``0 <= t <= rise``, ``P`` after, with its exact derivative (``rise = 0``: a sharp step).

    A sharp step excites every mode of the lumped line alike, and each rings for the whole
    run (all are damped at ``R / (2 I) = 2`` 1/s): resolving the fastest (a 2.9 us period at
    2,000 states) to rtol 1e-6 takes about 4 million steps for 1 s, with any method. A valve
    opens in milliseconds; over ``rise`` the raised cosine's spectrum falls off as
    ``1 / w^3`` above ``1 / rise``, so only the line's first modes ring and an L-stable
    implicit method steps over the rest (what the sparse Jacobian is for)."""

    def __init__(self, amplitude: float, rise: float):
        self.amplitude, self.rise = float(amplitude), float(rise)
        self.breakpoints = (self.rise,) if self.rise > 0 else ()

    def value(self, t: float) -> float:
        if t >= self.rise:
            return self.amplitude
        if t <= 0.0:
            return 0.0
        return 0.5 * self.amplitude * (1.0 - math.cos(math.pi * t / self.rise))

    def derivative(self, t: float) -> float:
        if t <= 0.0 or t >= self.rise:
            return 0.0
        return 0.5 * self.amplitude * math.pi / self.rise * math.sin(math.pi * t / self.rise)


def simulate_case(states: int, t_end: float, method: str, kind: str, out: str | None, *,
                  rise: float = SIM_RISE) -> dict:
    """One simulation case, in this process: the line (with numbers) from rest, a 1 MPa
    pressure step rising over ``rise`` seconds (:class:`RaisedStep`), ``method`` with the
    sparse Jacobian or the same Jacobian as a dense array (same right-hand side, same solver),
    through lgraph's integration driver
    (:func:`lgraph.numerics.integrate`, as :func:`~lgraph.numerics.simulate` runs it) on
    :data:`SIM_POINTS` output times. The final state is saved to ``out`` (``.npy``)."""
    import numpy as np
    from derive import fluid_line

    from lgraph.numerics import compile, integrate
    from lgraph.numerics.signals import InputSet

    model = compile(fluid_line(states // 2, numeric=True).formulate(), sparse=True)
    step = RaisedStep(SIM_STEP, rise)
    inputs = InputSet(model, {"P_s": step})
    fun, sjac = model.new_run().ode_functions(inputs)

    def djac(t, y):
        return sjac(t, y).toarray()

    # progress for a case that is killed: the simulated time reached, written about once a second
    progress, last = Path(f"{out}.t") if out else None, [time.perf_counter()]

    def rhs(t, y):
        if progress is not None and time.perf_counter() - last[0] > 1.0:
            last[0] = time.perf_counter()
            progress.write_text(repr(float(t)))
        return fun(t, y)

    atol = sim_atol(model)
    te = np.linspace(0.0, t_end, SIM_POINTS)
    print("solving", flush=True)  # the parent's time limit counts from here
    c0, t0 = time.process_time(), time.perf_counter()
    Y, rec = integrate(rhs, sjac if kind == "sparse" else djac, np.zeros(model.n_states), te,
                       t_span=(0.0, t_end), method=method, rtol=SIM_RTOL, atol=atol,
                       names=model.states, sparse_jac=kind == "sparse",
                       breakpoints=[b for b in inputs.breakpoints if 0.0 < b < t_end])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if out:
        np.save(out, Y[-1])
        np.save(f"{out}.atol.npy", atol)
    return {"t_end": t_end, "wall": wall, "cpu": cpu, "steps": rec["n_steps"],
            "nfev": rec["n_rhs"], "njev": rec["n_jac"], "nlu": rec["n_lu"], "peak": peak_mb(),
            "status": rec["message"]}


def _vm_hwm_mb(pid: int) -> float | None:
    """Peak resident memory of a live process (Linux ``/proc``), MB; None where unknown."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return None


def run_case(states: int, t_end: float, method: str, kind: str, timeout: float,
             out: str, *, rise: float = SIM_RISE) -> dict:
    """:func:`simulate_case` in its own process, killed ``timeout`` seconds (wall) after its
    integration started (building the model is not counted).

    Returns its row, or ``{"timeout": timeout, "peak": MB at the kill}`` if it did not end."""
    cmd = [sys.executable, __file__, "--sim-case", method, kind, "--sim-states", str(states),
           "--sim-time", str(t_end), "--sim-rise", str(rise), "--sim-out", out]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()  # "solving": the model is built, the integration starts
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        peak = _vm_hwm_mb(proc.pid)
        proc.kill()
        proc.communicate()
        try:
            reached = float(Path(f"{out}.t").read_text())
        except (OSError, ValueError):
            reached = None
        return {"timeout": timeout, "peak": peak, "reached": reached}
    if proc.returncode:
        return {"failed": stderr.strip().splitlines()[-1] if stderr.strip() else
                f"exit status {proc.returncode}"}
    return json.loads(stdout.strip().splitlines()[-1])


def case_row(method: str, kind: str, r: dict) -> str:
    """One printed row of the simulation table."""
    head = f"  {method:5s} {kind:6s}"
    if "failed" in r:
        return f"{head}  failed: {r['failed']}"
    peak = f"{r['peak']:8.0f}" if r.get("peak") is not None else f"{'?':>8s}"
    if "timeout" in r:
        limit = f"> {r['timeout']:g} s (timed out)"
        reached = (f"  reached t = {r['reached']:.3g} s" if r.get("reached") is not None
                   else "  reached t = ?")
        return f"{head}  {limit:>34s}{peak}{reached}"
    return (f"{head}  {r['wall']:10.2f} {r['cpu']:8.2f} {r['steps']:7d} {r['njev']:5d} "
            f"{r['nlu']:6d}{peak}  {r['status']}")


def ratio_line(method: str, sparse: dict, dense: dict) -> str:
    """dense / sparse wall time (CPU time beside it), a lower bound if dense timed out."""
    head = f"  {method:5s} dense / sparse:"
    if "timeout" in sparse and "timeout" in dense:
        if sparse.get("reached") and dense.get("reached"):
            rate = (sparse["reached"] / sparse["timeout"]) / (dense["reached"] / dense["timeout"])
            return (f"{head} both timed out; simulated time reached per wall second, sparse / "
                    f"dense: {rate:.1f}x (an estimate; target >= 10x)")
        return f"{head} unknown (both timed out)"
    if "wall" not in sparse:
        return f"{head} unknown (sparse did not finish)"
    if "timeout" in dense:
        bound = dense["timeout"] / sparse["wall"]
        rate = ""
        if dense.get("reached"):
            est = (sparse["t_end"] / sparse["wall"]) / (dense["reached"] / dense["timeout"])
            rate = f"; by simulated time per wall second about {est:.0f}x"
        return (f"{head} > {bound:.1f}x wall (sparse at least {bound:.1f}x faster{rate}; "
                "target >= 10x)")
    if "wall" not in dense:
        return f"{head} unknown (dense failed)"
    return (f"{head} {dense['wall'] / sparse['wall']:.1f}x wall, "
            f"{dense['cpu'] / max(sparse['cpu'], 1e-9):.1f}x CPU (target >= 10x)")


def simulate_ratio(states: int, t_end: float, timeout: float, *, rise: float = SIM_RISE,
                   methods: tuple[str, ...] = SIM_METHODS) -> list[str]:
    """``methods``, sparse and dense Jacobian, each case in its own process with a time
    limit; every row is printed as soon as its case ends. Returns the lines printed."""
    import tempfile

    import numpy as np

    printed: list[str] = []

    def emit(line: str) -> None:
        printed.append(line)
        print(line, flush=True)

    shape = f"rising over {rise * 1e3:g} ms (raised cosine)" if rise > 0 else "sharp"
    emit(f"{states}-state line, {t_end:g} s of a 1 MPa pressure step {shape} (rtol "
         f"{SIM_RTOL:g}, atol "
         f"rtol x scale: 1 Pa, 2.2e-10 m^3/s), each case in its own process, limit "
         f"{timeout:g} s wall:")
    emit(f"  {'solver':5s} {'jac':6s}  {'wall s':>10s} {'cpu s':>8s} {'steps':>7s} {'jac':>5s} "
         f"{'LU':>6s}{'peak MB':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for method in methods:
            rows = {}
            for kind in SIM_KINDS:
                out = str(Path(tmp) / f"{method}-{kind}.npy")
                rows[kind] = run_case(states, t_end, method, kind, timeout, out, rise=rise)
                emit(case_row(method, kind, rows[kind]))
            emit(ratio_line(method, rows["sparse"], rows["dense"]))
            if all("wall" in rows[k] for k in SIM_KINDS):
                ys, yd = (np.load(str(Path(tmp) / f"{method}-{k}.npy")) for k in SIM_KINDS)
                atol = np.load(str(Path(tmp) / f"{method}-sparse.npy.atol.npy"))
                err = np.max(np.abs(ys - yd) / (atol + SIM_RTOL * np.abs(ys)))
                emit(f"  {method:5s} sparse vs dense at t = {t_end:g} s: max |difference| = "
                     f"{err:.2g} x (atol + rtol |y|)")
    return printed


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
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 1000, 10000])
    ap.add_argument("--sim-states", type=int, default=2000, help="0: no simulation")
    ap.add_argument("--sim-time", type=float, nargs="+", default=[1.0],
                    help="simulated seconds; several values: one table each")
    ap.add_argument("--sim-timeout", type=float, default=600.0,
                    help="wall-time limit of each simulation case, seconds (default 600)")
    ap.add_argument("--sim-rise", type=float, default=SIM_RISE,
                    help="rise time of the pressure step, seconds (raised cosine; default "
                         f"{SIM_RISE:g}); 0: a sharp step")
    ap.add_argument("--sim-methods", nargs="+", choices=("Radau", "BDF"),
                    default=list(SIM_METHODS), help="solvers (default: Radau)")
    ap.add_argument("--no-peers", action="store_true", help="skip the lcapy/BondGraphTools part")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--sim-case", nargs=2, metavar=("METHOD", "KIND"), help=argparse.SUPPRESS)
    ap.add_argument("--sim-out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one)))
        return 0
    if args.sim_case:
        method, kind = args.sim_case
        print(json.dumps(simulate_case(args.sim_states, args.sim_time[0], method, kind,
                                       args.sim_out, rise=args.sim_rise)))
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
    if sizes:
        print(head + f"{'exponent':>10s}")
    for step in STEPS if sizes else []:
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
        for t_end in args.sim_time:
            simulate_ratio(args.sim_states, t_end, args.sim_timeout, rise=args.sim_rise,
                           methods=tuple(args.sim_methods))
    if args.no_peers:
        return 0
    try:
        from derive import compare_tools

        for line in compare_tools():
            print(line)
    except Exception as exc:
        print(f"peer comparison skipped: {exc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
