"""Closed loops on the prebuilt servo: derive, build and compile, cold and cached.

The paper's four closed loops as the figures build them (``lgraph.systems.servo.loops``: the
constrained force loop of Figs. 5a-5b, the free-motion force loop of Fig. 5c, the
model-based and the PD motion loops of Fig. 6), and three loops assembled here from the
generic blocks (the linearising force controller generated from the controller's ideal-supply
view on ``servo-constrained`` and on ``servo``, a PD on the piston position). Each is measured
in a new process twice: *cold* (an empty cache folder: the plant's equations derived, the
control law generated, the loop assembled and its code generated) and *cached* (a second
process with the folder the first one filled). Times are of deriving the plant and the
controller, ``Diagram.build`` and ``compile``, without the imports; CPU time is given beside
wall time because on a shared machine the wall time grows with the load. Targets: under 5 s
cold and under 1 s cached for the paper's loops. The baseline, measured in the same run, is
compiling the open-loop plant (also in a new process). The paper's loops run on numba (the
figures' backend), which compiles the right-hand side and the Jacobian lazily at the first
``simulate()``: that time is printed separately, cold (numba's own compilation) and cached
(loaded from numba's disk cache). ``--main DIR`` also times a checkout of
another version (e.g. ``main``) the same way, with ``--timeout`` seconds per loop.

    python benchmarks/closedloop.py [--main ../main] [--timeout 300]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = r'''
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from lgraph.blocks import Constant, Diagram, PD, Step, linearizing_controller
from lgraph.numerics import compile
from lgraph.systems.servo import ServoParameters, symbolic_equations

def values(eqs):
    names = {q.name for q in eqs.parameters}
    return {k: v for k, v in ServoParameters().symbol_values().items() if k in names}

def force(variant):
    plant_eqs = symbolic_equations(variant)
    view = symbolic_equations(variant, ideal_supply=True)
    d = Diagram("force")
    plant = d.plant(plant_eqs)
    c = linearizing_controller("mbfc", view, output="A_1*P_1 - A_2*P_2", input="i_sv",
                               gain="K_F", u_max="i_N", assumptions={"G_in": 0},
                               parameters={**values(view), "K_F": 100.0}, measure=plant)
    d.connect(Constant("Ps", "P_sup")["y"], plant["P_s"], c["P_s"])
    d.connect(Step("Fd", 2000.0)["y"], c["y_d"])
    d.connect(c, plant["i_sv"])
    return d, {**values(plant_eqs), "P_sup": 2.1e7}

def pd():
    plant_eqs = symbolic_equations("servo")
    d = Diagram("pd")
    plant = d.plant(plant_eqs)
    ctl = PD("pd", "k_p", "k_d", derivative_on="measurement")
    d.connect(Constant("Ps", "P_sup")["y"], plant["P_s"])
    d.connect(Step("xr", 0.11)["y"], ctl["r"])
    d.connect(plant["x_p"], ctl["y"])
    d.connect(ctl, plant["i_sv"])
    return d, {**values(plant_eqs), "k_p": 1.0, "k_d": 0.01, "P_sup": 2.1e7}

which = sys.argv[1]
loop = None
t1, c1 = time.perf_counter(), time.process_time()
if which.startswith("plant:"):
    eqs = symbolic_equations(which[6:])
    t2 = time.perf_counter()
    t3 = t2
    compile(eqs, values(eqs))
elif which.startswith("paper:"):
    from lgraph.systems.servo.loops import compiled
    from lgraph.blocks import RandomSignal
    name = which[6:]
    args = (RandomSignal("F_d", rms=100.0, band=(1.0, 5.0), period=4.0, seed=5),) \
        if name == "free" else ()
    t2 = t3 = time.perf_counter()  # derive + build + compile, as the figures do
    _, loop = compiled(name, *args)
else:
    d, vals = {"force-constrained": lambda: force("servo-constrained"),
               "force-free": lambda: force("servo"), "pd-position": pd}[which]()
    t2 = time.perf_counter()
    cl = d.build()
    t3 = time.perf_counter()
    cl.compile(vals)
t4, c4 = time.perf_counter(), time.process_time()
jit = None  # numba's compilation (or disk-cache load) of the rhs and Jacobian, done lazily
if loop is not None and loop.model.backend == "numba":  # at the first simulate()
    loop.model.compiled_rhs(), loop.model.compiled_jac()
    jit = time.perf_counter() - t4
print(json.dumps({"import": t1 - t0, "setup": t2 - t1, "build": t3 - t2, "compile": t4 - t3,
                  "total": t4 - t1, "cpu": c4 - c1, "jit": jit}))
'''

PAPER = ("paper:constrained", "paper:free", "paper:model_based", "paper:pd")
LOOPS = (*PAPER, "force-constrained", "force-free", "pd-position")
#: seconds (build + compile of each of the paper's loops): cold, cached across processes
TARGET_COLD, TARGET_CACHED = 5.0, 1.0


def run(root: Path, which: str, cache: str, timeout: float) -> dict | None:
    env = dict(os.environ, LGRAPH_CACHE_DIR=cache, PYTHONPATH=str(root))
    try:
        out = subprocess.run([sys.executable, "-c", CHILD, which], cwd=root, env=env,
                             capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return None
    except subprocess.CalledProcessError as exc:
        raise SystemExit(f"{which} failed under {root}:\n{exc.stderr}") from None
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--main", type=Path, help="a checkout of the version to compare with")
    ap.add_argument("--timeout", type=float, default=300.0)
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    rows, base = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for variant in ("servo-constrained", "servo"):
            r = run(ROOT, f"plant:{variant}", str(Path(tmp) / f"p-{variant}"), args.timeout)
            base[variant] = r
        for loop in LOOPS:
            folder = str(Path(tmp) / loop.replace(":", "-"))
            cold = run(ROOT, loop, folder, args.timeout)
            hot = run(ROOT, loop, folder, args.timeout)
            other = None
            if args.main is not None and not loop.startswith("paper:"):
                t0 = time.perf_counter()
                m = run(args.main.resolve(), loop, str(Path(tmp) / f"main-{loop}"),
                        args.timeout)
                other = m["total"] if m else -(time.perf_counter() - t0)
            rows.append((loop, cold, hot, other))
    load1 = os.getloadavg()[0]
    print(f"load average (1 min) {load0:.1f} at the start, {load1:.1f} at the end; "
          "times in s, wall | CPU\n")
    print(f"{'':<36} {'cold':>13} {'cached':>13}   targets (CPU): cold < {TARGET_COLD:g} s, "
          f"cached < {TARGET_CACHED:g} s")
    for variant, r in base.items():
        print(f"{'open-loop ' + variant + ' compile':<36} {r['compile']:6.2f} |{'':>5} "
              "(baseline: derived equations compiled)")
    for loop, cold, hot, other in rows:
        line = (f"{loop:<36} {cold['total']:6.2f} |{cold['cpu']:5.2f} "
                f"{hot['total']:6.2f} |{hot['cpu']:5.2f}")
        if loop in PAPER:
            ok = cold["cpu"] < TARGET_COLD and hot["cpu"] < TARGET_CACHED
            wall = cold["total"] < TARGET_COLD and hot["total"] < TARGET_CACHED
            line += f"   {'met' if ok else 'NOT met'} (wall time: {'met' if wall else 'not met'})"
        if other is not None:
            line += f"   main {other:.2f}" if other > 0 else f"   main >{-other:.0f} (timeout)"
        print(line)
    print("\ncold = derive the plant and the controller, Diagram.build and compile in a new "
          "process with an empty cache;\ncached = the same in a second process (plant, law, "
          "loop and generated code from the private disk caches).\nDetails, wall "
          "(setup: derive + controller | build | compile):")
    for loop, cold, hot, _ in rows:
        print(f"  {loop:<22} cold {cold['setup']:.2f} | {cold['build']:.2f} | "
              f"{cold['compile']:.2f}   cached {hot['setup']:.2f} | {hot['build']:.2f} | "
              f"{hot['compile']:.2f}")
    jits = [(loop, cold["jit"], hot["jit"]) for loop, cold, hot, _ in rows
            if cold.get("jit") is not None]
    if jits:
        print("\nnumba (the figures' backend) compiles the right-hand side and the Jacobian "
              "at the first simulate(),\nnot in compile(); once per machine, then loaded "
              "from its disk cache (wall s, not in the targets):")
        for loop, cold_j, hot_j in jits:
            print(f"  {loop:<22} cold {cold_j:6.2f}   cached {hot_j:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
