"""The compiled integration paths (``simulate(..., engine="compiled")`` and
``engine="cvode"``) against today's path.

Cases (1 s simulated, outputs at 10 Hz, rtol 1e-6, atol 1e-9, numba backend):

- ``servo open loop``: the prebuilt servo trimmed at its nominal point, then a valve-current
  step of 10 % of the rated current;
- ``Fig. 6b model-based`` / ``Fig. 6b PD``: the paper's motion loops (Eq. 32 or the PD, with
  the force law Eq. 30) tracking 2 mm at 5 Hz, the controller inside the compiled kernel.

Contenders, measured in the same run, interleaved, repeated (median CPU time per run):

- ``compiled``: ``simulate(..., engine="compiled")`` (numbalsoda's C++ LSODA calling a numba
  cfunc; no Python between steps);
- ``cvode``: ``simulate(..., engine="cvode")`` (the model's C flavour and SUNDIALS CVODE, BDF
  with the analytic Jacobian, in one shared library; no Python between steps);
- ``today``: ``simulate(...)`` (scipy's odeint calling the numba kernels through Python at
  every right-hand-side and Jacobian call);
- ``python-driven``: scipy's ``odeint`` driven from Python through the model's public
  ``rhs``/``jacobian`` (the baseline of the issue).

Each engine's time is given for the whole ``simulate`` call and for its integration alone
(the compiled LSODA call; today's ``integrate`` over the numba functions), all CPU time;
``python-driven`` is an integration alone (no output step). Ratios: baseline time / compiled
time (same run). ``x RT``: simulated seconds per CPU second. The largest relative deviation
of compiled from today's states (max over states of max |difference| / max |today|) is shown
at rtol 1e-6 and at rtol 1e-10.

A second table gives the CVODE engine against the same baselines and against ``compiled``,
with CVODE's step, right-hand-side and Jacobian counts (``--no-cvode``: without it; it needs
a C compiler and SUNDIALS).

``--study N``: the robustness study of ``docs/robustness.py`` (model-based and PD, its runs:
1 s settling plus two periods, 2000 outputs per second, rms tracking error) at N random points
per controller over load mass 50-500 kg x angle 0-90 deg x frequency 1-10 Hz, serial in this
process, with each engine (compiled, today, compiled again; the better compiled time is
kept; then CVODE's engine); prints points per second, the number of points the compiled
engine runs in the time today's path takes for 200 (linear scaling: the points are
independent), the outcome of each point compared (ok, or the error kind and its time: a rod
that leaves its stroke is a RangeError with either engine) and the time spent on the failing
runs.

    python benchmarks/compiled.py [--repeat N] [--no-cvode] [--study N [--main DIR]]

The machine this was written on is shared (2 cores, about 8 processes): absolute times are
inflated by the load, the ratios much less so (every contender runs interleaved with the
others).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

T_END = 1.0
TE = np.linspace(0.0, T_END, 11)


def servo_case():
    import lgraph
    from lgraph.io.prebuilt import get_system

    system = get_system("servo")
    model = lgraph.compile(system.derive(), system.values(), backend="numba")
    nom = system.nominal_point()
    op = lgraph.trim(model, dict(nom.inputs), fix=dict(nom.fix),
                     solve_for=list(nom.solve_for), guess=dict(nom.guess))
    inputs = {"P_s": op.u["P_s"], "i_sv": op.u["i_sv"] + 0.1 * system.settings()["i_N"]}
    x0 = [op.x[s] for s in model.states]
    return model, x0, inputs, lambda **kw: lgraph.simulate(model, T_END, x0=op, inputs=inputs,
                                                           t_eval=TE, **kw)


def loop_case(kind: str, f_d: float = 5.0):
    from lgraph.systems.servo.figures import held, motion_values
    from lgraph.systems.servo.loops import compiled
    from lgraph.systems.servo.parameters import ServoParameters

    p = ServoParameters()
    _, loop = compiled(kind)
    m = loop.with_parameters(motion_values(kind, p, x_a=0.002, f_d=f_d))
    x0 = held(p, p.F_gL)
    start = m.initial_vector(x0)
    inputs = dict(m.input_signals)
    return m.model, start, inputs, lambda **kw: m.simulate(T_END, x0=x0, t_eval=TE, **kw)


def python_driven(model, x0, inputs):
    """odeint through the model's public rhs and jacobian (inputs as the model takes them)."""
    from scipy.integrate import odeint

    from lgraph.numerics.signals import InputSet

    inp = InputSet(model, inputs)

    def f(y, t):
        return model.rhs(t, y, inp.vector(t))

    def j(y, t):
        return model.jacobian(t, y, inp.vector(t))

    def go():
        return odeint(f, np.array(x0, dtype=float), TE, Dfun=j, rtol=1e-6, atol=1e-9,
                      mxstep=1_000_000)

    return go


def deviation(a, b, states) -> float:
    return max(float(np.max(np.abs(a[s] - b[s])) / (np.max(np.abs(b[s])) + 1e-300))
               for s in states)


def cpu(fn):
    c0 = time.process_time()
    out = fn()
    return time.process_time() - c0, out


def integration_only(model, x0, inputs):
    """The two integrations alone, without ``simulate``'s set-up and output step: the
    compiled engine's LSODA call and today's ``integrate`` over the numba functions."""
    from lgraph.numerics import compiled, cvode
    from lgraph.numerics.integrator import integrate
    from lgraph.numerics.signals import InputSet

    inp = InputSet(model, inputs)
    cr = compiled.prepare(model, inp, 1e-9)
    y0 = np.array(x0, dtype=float)
    cv = cvode.prepare(model, inp) if WITH_CVODE else None

    def new_cvode():
        D = cv.data(model, model.new_run(), 1e-9, inputs=inp)
        Y, why, _ = cv.integrate(D, y0, TE, (0.0, T_END), inp.breakpoints, rtol=1e-6, atol=1e-9)
        assert Y is not None, why
        return Y

    def new():
        D = cr.data(model, model.new_run(), 1e-9, inputs=inp)
        Y, why, _ = cr.integrate(D, y0, TE, (0.0, T_END), inp.breakpoints, rtol=1e-6, atol=1e-9)
        assert Y is not None, why
        return Y

    def old():
        fun, dfun = model.new_run().ode_functions(inp, None, reuse=True)
        return integrate(fun, dfun, y0, TE, t_span=(0.0, T_END), rtol=1e-6, atol=1e-9,
                         breakpoints=inp.breakpoints, names=model.states)[0]

    return new, old, new_cvode


def numba_kernel(fn):
    """``fn()`` with the compiled engine's numba kernel (``LGRAPH_COMPILED_KERNEL=numba``)."""
    from lgraph.numerics.compiled import KERNEL_ENV

    old = os.environ.get(KERNEL_ENV)
    os.environ[KERNEL_ENV] = "numba"
    try:
        return fn()
    finally:
        if old is None:
            del os.environ[KERNEL_ENV]
        else:
            os.environ[KERNEL_ENV] = old


def kernel_calls(model, inputs, res, repeat: int = 20_000) -> dict[str, float]:
    """CPU seconds per kernel call of each engine's compiled code (inputs and right-hand side
    at the run's output points, each repeated ``repeat`` times, in one compiled loop: the
    engines' ``on_grid``)."""
    from lgraph.numerics import compiled, cvode
    from lgraph.numerics.signals import InputSet

    inp = InputSet(model, inputs)
    Y = np.repeat(np.array([res[s] for s in model.states]).T, repeat, axis=0)
    te = np.repeat(res.t, repeat)
    out = {}
    for key, cr in (("numba kernel", compiled.prepare(model, inp, 1e-9)),
                    ("C kernel", cvode.prepare(model, inp))):
        D = cr.data(model, model.new_run(), 1e-9, inputs=inp)
        cr.on_grid(D, te[:10], Y[:10])
        out[key] = cpu(lambda cr=cr, D=D: cr.on_grid(D, te, Y))[0] / len(te)
    return out


_FIRST_RUN = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
import compiled as B
model, x0, inputs, sim = B.servo_case()
w0 = time.perf_counter()
res = sim(engine="compiled")
print(time.perf_counter() - w0, res.solver.method)
"""


def first_run(kernel: str) -> tuple[float, str]:
    """Wall seconds of the first ``engine="compiled"`` run of the servo in a fresh process,
    caches warm (run once before), with the ``kernel`` (``LGRAPH_COMPILED_KERNEL``)."""
    import subprocess

    from lgraph.numerics.compiled import KERNEL_ENV

    env = {**os.environ, KERNEL_ENV: kernel}
    here = str(Path(__file__).resolve().parent)
    out = ""
    for _ in range(2):  # the first fills the caches
        out = subprocess.run([sys.executable, "-c", _FIRST_RUN, here], env=env, check=True,
                             capture_output=True, text=True).stdout.strip().splitlines()[-1]
    seconds, method = out.split(" ", 1)
    return float(seconds), method


#: Whether the CVODE engine is measured (``--no-cvode``: not; set in :func:`main`).
WITH_CVODE = True


def measure(name, case, repeat):
    model, x0, inputs, sim = case
    sim(engine="compiled")  # compile / load the caches
    sim()
    drive = python_driven(model, x0, inputs)
    new_int, old_int, cv_int = integration_only(model, x0, inputs)
    keys = ["compiled", "compiled int", "today", "today int", "python-driven", "numba kernel run"]
    runs = [lambda: sim(engine="compiled"), new_int, sim, old_int, drive,
            lambda: numba_kernel(lambda: sim(engine="compiled"))]
    if WITH_CVODE:
        sim(engine="cvode")
        keys += ["cvode", "cvode int"]
        runs += [lambda: sim(engine="cvode"), cv_int]
    for fn in runs:
        fn()
    t = {k: [] for k in keys}
    for _ in range(repeat):  # interleaved
        for k, fn in zip(keys, runs, strict=True):
            t[k].append(cpu(fn)[0])
    med = {k: statistics.median(v) for k, v in t.items()}
    if WITH_CVODE:
        med.update(kernel_calls(model, inputs, sim()))
    dev = {}
    for eng in ("compiled", "cvode") if WITH_CVODE else ("compiled",):
        new, old = sim(engine=eng), sim()
        d6 = deviation(new, old, new.states)
        counts = new.solver
        new, old = sim(engine=eng, rtol=1e-10, atol=1e-13), sim(rtol=1e-10, atol=1e-13)
        dev[eng] = (d6, deviation(new, old, new.states), counts)
    return name, med, dev


def study(n: int, engine: str, seed: int = 1):
    """``n`` points per controller of the robustness study of ``docs/robustness.py`` (its
    runs: 1 s settling plus two periods, 2000 outputs per second, rms error over the last
    two periods); the points drawn uniformly over load mass 50-500 kg x angle 0-90 deg x
    frequency 1-10 Hz. Returns (CPU seconds, runs, failures, rms errors)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs"))
    import robustness

    from lgraph.errors import LGraphError

    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(50.0, 500.0, n), rng.uniform(0.0, 90.0, n),
                           rng.uniform(1.0, 10.0, n)])
    out, fails, each, kinds = [], 0, [], []
    targets = [robustness.MotionTracking(kind, engine=engine) for kind in KINDS]
    for target in targets:
        for M_L, th, f in pts:
            c0 = time.process_time()
            try:
                out.append(target(M_L=float(M_L), theta_deg=float(th), f=float(f))["rms_error"])
                kinds.append(("ok", math.nan))
            except LGraphError as exc:  # the rod leaves its stroke, LSODA gives up: as the sweep
                fails += 1
                out.append(math.nan)
                kinds.append((type(exc).__name__, getattr(exc, "time", None) or math.nan))
            each.append(time.process_time() - c0)
    study.kinds = kinds
    return np.array(each), 2 * n, fails, np.array(out)


#: The controllers of the study (docs/robustness.py's paper controllers).
KINDS = ("model_based", "pd")


MAIN_CHILD = r'''
import json, math, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1] + "/docs")
import robustness
from lgraph.errors import LGraphError
n, seed = int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(seed)
pts = np.column_stack([rng.uniform(50.0, 500.0, n), rng.uniform(0.0, 90.0, n),
                       rng.uniform(1.0, 10.0, n)])
targets = [robustness.MotionTracking(kind) for kind in ("model_based", "pd")]
out, fails, each = [], 0, []
for target in targets:
    for M_L, th, f in pts:
        c0 = time.process_time()
        try:
            out.append(target(M_L=float(M_L), theta_deg=float(th), f=float(f))["rms_error"])
        except LGraphError:
            fails += 1
            out.append(math.nan)
        each.append(time.process_time() - c0)
print(json.dumps({"each": each, "fails": fails, "rms": out}))
'''


def study_checkout(folder: str, n: int, seed: int = 1):
    """:func:`study` with today's engine in another checkout (e.g. ``main``, before this
    engine and the speed-ups of the parameter and range checks), in a new process."""
    import json
    import subprocess

    env = {**os.environ, "PYTHONPATH": folder}
    r = subprocess.run([sys.executable, "-c", MAIN_CHILD, folder, str(n), str(seed)],
                       capture_output=True, text=True, env=env, check=True, cwd=folder)
    d = json.loads(r.stdout.strip().splitlines()[-1])
    return np.array(d["each"]), 2 * n, d["fails"], np.array(d["rms"], dtype=float)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="interleaved repeats (default 7)")
    ap.add_argument("--study", type=int, default=0, metavar="N",
                    help="also a robustness study of N points per controller")
    ap.add_argument("--no-cvode", action="store_true", help="without the CVODE engine")
    ap.add_argument("--main", metavar="DIR", help="with --study: also today's engine in "
                    "the checkout DIR (e.g. main; its lgraph/components and lgraph/systems "
                    "as in a source checkout), in a new process")
    args = ap.parse_args(argv)
    from lgraph.numerics import compiled

    if not compiled.available():
        print("numbalsoda is not installed (pip install 'lgraph-dynamics[compiled]'): "
              "nothing to measure")
        return 0
    import warnings

    warnings.simplefilter("error", RuntimeWarning)  # a run handed to scipy would be unfair
    global WITH_CVODE
    from lgraph.numerics import cvode

    WITH_CVODE = not args.no_cvode and cvode.available()
    load = os.getloadavg()[0]
    rows = [measure("servo open loop", servo_case(), args.repeat),
            measure("Fig. 6b model-based 5 Hz", loop_case("model_based"), args.repeat),
            measure("Fig. 6b PD 5 Hz", loop_case("pd"), args.repeat)]
    print(f"1 s simulated, 11 outputs, rtol 1e-6, atol 1e-9; median CPU ms of {args.repeat} "
          f"interleaved runs; load average {load:.1f} on {os.cpu_count()} cores\n")
    print(f"{'case':26s} | {'compiled':>8s} {'(integr.)':>9s} {'x RT':>6s} | {'today':>7s} "
          f"{'(integr.)':>9s} | {'py-odeint':>9s} | {'today/c':>7s} {'integr.':>7s} "
          f"{'py/c':>6s} {'py/c int':>8s} | {'dev 1e-6':>8s} {'dev 1e-10':>9s}")
    for name, m, dev in rows:
        d6, d10, _ = dev["compiled"]
        c, ci, o, oi, py = (m[k] * 1e3 for k in ("compiled", "compiled int", "today",
                                                 "today int", "python-driven"))
        print(f"{name:26s} | {c:8.2f} {ci:9.2f} {1e3 * T_END / c:6.0f} | {o:7.2f} {oi:9.2f} | "
              f"{py:9.2f} | {o / c:7.1f} {oi / ci:7.1f} {py / c:6.1f} {py / ci:8.1f} | "
              f"{d6:8.1e} {d10:9.1e}")
    print(f"\nsolver of the compiled runs: {rows[0][2]['compiled'][2].method}; '(integr.)': "
          "the integration alone (CPU; no set-up, no output step); 'integr.' ratio: today's "
          "integration / the compiled one; py/c int: python-driven odeint / the compiled "
          "integration")
    print("the same engine over the numba kernel (LGRAPH_COMPILED_KERNEL=numba): "
          + "; ".join(f"{name}: {m['numba kernel run'] * 1e3:.2f} ms "
                      f"({m['numba kernel run'] / m['compiled']:.2f}x the C kernel's)"
                      for name, m, _ in rows))
    firsts = [first_run(k) for k in ("c", "numba")]
    print("first compiled run of the servo in a fresh process, caches warm (wall): "
          + "; ".join(f"{m}: {sec:.3f} s" for sec, m in firsts))
    if WITH_CVODE:
        print(f"\n{'case':26s} | {'cvode':>7s} {'(integr.)':>9s} {'x RT':>6s} | {'today/cv':>8s} "
              f"{'py/cv':>6s} {'py/cv int':>9s} | {'cv/compiled':>11s} {'integr.':>7s} | "
              f"{'steps':>6s} {'rhs':>6s} {'jac':>4s} | {'dev 1e-6':>8s} {'dev 1e-10':>9s}")
        for name, m, dev in rows:
            d6, d10, rec = dev["cvode"]
            v, vi, c, ci, o, py = (m[k] * 1e3 for k in ("cvode", "cvode int", "compiled",
                                                        "compiled int", "today",
                                                        "python-driven"))
            print(f"{name:26s} | {v:7.2f} {vi:9.2f} {1e3 * T_END / v:6.0f} | {o / v:8.1f} "
                  f"{py / v:6.1f} {py / vi:9.1f} | {v / c:11.2f} {vi / ci:7.2f} | "
                  f"{rec.n_steps:6d} {rec.n_rhs:6d} {rec.n_jac:4d} | {d6:8.1e} {d10:9.1e}")
        print(f"\nsolver: {rows[0][2]['cvode'][2].method}; counts of the rtol 1e-6 run; "
              "cv/compiled: the CVODE engine's time over numbalsoda's (above 1: slower)")
        print("\nper kernel call (inputs and right-hand side, in a compiled loop): "
              + "; ".join(f"{name}: numba {m['numba kernel'] * 1e6:.3f} us, C "
                          f"{m['C kernel'] * 1e6:.3f} us" for name, m, _ in rows))
    if args.study:
        n = args.study
        each_new, runs, f_new, e_new = study(n, "compiled")
        k_new = study.kinds
        each_old, _, f_old, e_old = study(n, "scipy")
        k_old = study.kinds
        each_new = np.minimum(each_new, study(n, "compiled")[0])  # interleaved: new, old, new
        each_nb = numba_kernel(lambda: study(n, "compiled"))[0]
        same = sum(a[0] == b[0] for a, b in zip(k_new, k_old, strict=True))
        dt = [abs(a[1] - b[1]) for a, b in zip(k_new, k_old, strict=True)
              if a[0] == b[0] != "ok"]
        kinds_new = {k: sum(a[0] == k for a in k_new) for k in sorted({a[0] for a in k_new})}
        kinds_old = {k: sum(a[0] == k for a in k_old) for k in sorted({a[0] for a in k_old})}
        ok = ~(np.isnan(e_new) | np.isnan(e_old))
        rel = float(np.max(np.abs(e_new[ok] - e_old[ok]) / e_old[ok])) if ok.any() else math.nan
        t_new, t_old = float(each_new.sum()), float(each_old.sum())
        print(f"\nrobustness study (docs/robustness.py's runs): {runs} runs ({n} points x "
              "model-based and PD), serial in this process, CPU time")
        print(f"  compiled: {t_new:7.2f} s ({runs / t_new:6.1f} runs/s), failures {f_new}; "
              f"on the {int(ok.sum())} runs both finish: {each_new[ok].sum():.2f} s")
        nb_ok = each_nb[ok].sum()
        print(f"  compiled over the numba kernel: {float(each_nb.sum()):7.2f} s; on the runs "
              f"both finish {nb_ok:.2f} s ({nb_ok / each_new[ok].sum():.2f}x the C kernel's)")
        print(f"  today:    {t_old:7.2f} s ({runs / t_old:6.1f} runs/s), failures {f_old}; "
              f"on the {int(ok.sum())} runs both finish: {each_old[ok].sum():.2f} s")
        print(f"  ratio today/compiled {t_old / t_new:.2f} (all runs), "
              f"{each_old[ok].sum() / each_new[ok].sum():.2f} (runs both finish); in today's "
              f"time for 200 runs the compiled engine runs {200 * t_old / t_new:.0f} (linear "
              f"scaling); rms errors agree to {rel:.1e} (relative, max)")
        failed = np.isnan(e_old) | np.isnan(e_new)
        print(f"  outcome per point (ok or error kind) equal at {same} of {runs} runs; "
              f"compiled {kinds_new}, today {kinds_old}; failure times of equal kinds "
              f"differ by at most {max(dt, default=0.0):.2e} s")
        print(f"  on the {int(failed.sum())} failing runs: compiled "
              f"{each_new[failed].sum():.2f} s, today {each_old[failed].sum():.2f} s")
        if WITH_CVODE:
            each_cv, _, f_cv, e_cv = study(n, "cvode")
            k_cv = study.kinds
            t_cv = float(each_cv.sum())
            same_cv = sum(a[0] == b[0] for a, b in zip(k_cv, k_old, strict=True))
            kinds_cv = {k: sum(a[0] == k for a in k_cv) for k in sorted({a[0] for a in k_cv})}
            ok = ~(np.isnan(e_cv) | np.isnan(e_old))
            rel = float(np.max(np.abs(e_cv[ok] - e_old[ok]) / e_old[ok])) if ok.any() \
                else math.nan
            print(f"  cvode:    {t_cv:7.2f} s ({runs / t_cv:6.1f} runs/s), failures {f_cv}; "
                  f"ratio today/cvode {t_old / t_cv:.2f}: in today's time for 200 runs it runs "
                  f"{200 * t_old / t_cv:.0f}; cvode/compiled {t_cv / t_new:.2f}; rms errors "
                  f"agree with today's to {rel:.1e}; outcome equal to today's at {same_cv} of "
                  f"{runs} runs: {kinds_cv}")
            for name, each, kinds in (("cvode", each_cv, k_cv), ("compiled", each_new, k_new),
                                      ("today", each_old, k_old)):
                stalls = [e for e, k in zip(each, kinds, strict=True) if k[0] == "SolverError"]
                print(f"  {name}: its {len(stalls)} SolverError runs (a million steps between "
                      f"two outputs) took {sum(stalls):.2f} s, "
                      f"{min(stalls, default=0):.2f}-{max(stalls, default=0):.2f} s each")
        if args.main:
            each_main, _, f_main, e_main = study_checkout(args.main, n)
            t_main = float(each_main.sum())
            ok = ~(np.isnan(e_new) | np.isnan(e_main))
            rel = float(np.max(np.abs(e_new[ok] - e_main[ok]) / e_main[ok]))
            print(f"  {args.main}: {t_main:7.2f} s ({runs / t_main:6.1f} runs/s), failures "
                  f"{f_main}; ratio {args.main}/compiled {t_main / t_new:.2f}: in its time for "
                  f"200 runs the compiled engine runs {200 * t_main / t_new:.0f}; rms errors "
                  f"agree to {rel:.1e}")
            both = ok & ~np.isnan(e_main)
            print(f"  on the {int(both.sum())} runs all finish: {args.main} "
                  f"{each_main[both].sum():.2f} s, compiled {each_new[both].sum():.2f} s, ratio "
                  f"{each_main[both].sum() / each_new[both].sum():.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
