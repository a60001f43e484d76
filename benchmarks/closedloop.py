"""Closed loops on the prebuilt servo: ``Diagram.build`` plus ``compile``, cold and cached.

Three representative loops: the linearising force controller (generated from the controller's
ideal-supply view) on ``servo-constrained``, the same force controller on ``servo`` in free
motion, and a PD on the piston position of ``servo``. Each is measured in a new process twice:
*cold* (an empty cache folder) and *cached* (a second process with the folder the first one
filled). The baseline, measured in the same run, is compiling the open-loop plant (also in a
new process). ``--main DIR`` also times a checkout of another version (e.g. ``main``) the same
way, with ``--timeout`` seconds per loop.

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
t0 = time.perf_counter()
from lgraph.blocks import Constant, Diagram, PD, Step, linearizing_controller
from lgraph.numerics import compile
from systems.servo import ServoParameters, symbolic_equations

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
t1 = time.perf_counter()
if which.startswith("plant:"):
    eqs = symbolic_equations(which[6:])
    t2 = time.perf_counter()
    t3 = t2
    compile(eqs, values(eqs))
else:
    d, vals = {"force-constrained": lambda: force("servo-constrained"),
               "force-free": lambda: force("servo"), "pd-position": pd}[which]()
    t2 = time.perf_counter()
    cl = d.build()
    t3 = time.perf_counter()
    cl.compile(vals)
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "setup": t2 - t1, "build": t3 - t2, "compile": t4 - t3}))
'''

LOOPS = ("force-constrained", "force-free", "pd-position")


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
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = {}
        for variant in ("servo-constrained", "servo"):
            r = run(ROOT, f"plant:{variant}", str(Path(tmp) / f"p-{variant}"), args.timeout)
            base[variant] = r["compile"]
            rows.append((f"open-loop {variant} compile (baseline)", r["compile"], None, None))
        for loop in LOOPS:
            folder = str(Path(tmp) / loop)
            cold = run(ROOT, loop, folder, args.timeout)
            hot = run(ROOT, loop, folder, args.timeout)
            ref = base["servo-constrained" if loop == "force-constrained" else "servo"]
            other = None
            if args.main is not None:
                t0 = time.perf_counter()
                m = run(args.main.resolve(), loop, str(Path(tmp) / f"main-{loop}"),
                        args.timeout)
                other = (m["build"] + m["compile"]) if m else -(time.perf_counter() - t0)
            rows.append((loop, cold["build"] + cold["compile"], hot["build"] + hot["compile"],
                         other, ref, cold, hot))
    print(f"{'closed loop':<42} {'cold [s]':>9} {'cached [s]':>10} {'cold/plant':>10} "
          f"{'main [s]':>9}")
    for row in rows:
        if row[2] is None:
            print(f"{row[0]:<42} {row[1]:9.2f}")
            continue
        label, cold, hot, other, ref = row[:5]
        main_txt = "" if other is None else (f"{other:9.2f}" if other > 0
                                             else f">{-other:8.0f}")
        print(f"{label:<42} {cold:9.2f} {hot:10.2f} {cold / ref:10.2f} {main_txt}")
    print("\ncold = Diagram.build + ClosedLoop.compile in a new process with an empty cache; "
          "cached = the same in a second process;\nmain = the same under --main (a negative "
          "entry '>N' timed out after N s). Details (build | compile):")
    for row in rows:
        if row[2] is not None:
            c, h = row[5], row[6]
            print(f"  {row[0]:<20} cold {c['build']:.2f} | {c['compile']:.2f}   cached "
                  f"{h['build']:.2f} | {h['compile']:.2f}   (setup: derive + controller "
                  f"{c['setup']:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
