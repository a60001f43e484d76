"""Prebuilt servo: derivation time of each variant, the CLI's answer time, the comparison.

Prints a table; the baseline, measured in the same run, is formulating the hand-wired
10-state servo of ``benchmarks/simulate.py`` (the same physics, no components, no renaming).

    python benchmarks/servo.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from simulate import servo_graph as hand_graph

    from lgraph.systems.servo import plant

    base = best(lambda: hand_graph().formulate(), args.repeat)
    rows = [("hand-wired servo formulate (baseline)", base)]
    for variant in plant.VARIANTS:
        for ideal in (False, True):
            def derive(variant=variant, ideal=ideal):
                plant.symbolic_equations.cache_clear()
                plant.symbolic_equations(variant, ideal_supply=ideal)
            label = f"derive {variant}" + (" (ideal supply)" if ideal else "")
            rows.append((label, best(derive, args.repeat)))
    for cmd in (["equations", "servo"], ["linearize", "servo", "--format", "json"]):
        def run(cmd=cmd):
            subprocess.run([sys.executable, "-m", "lgraph", *cmd], check=True,
                           stdout=subprocess.DEVNULL)
        rows.append(("lgraph " + " ".join(cmd) + " (new process)", best(run, args.repeat)))
    # compare-paper in a fresh cache folder: the first run derives and compares, the second
    # loads the findings cached per model view (systems/servo/report.py, comparison)
    cmd = ["compare-paper", "servo", "--format", "json"]
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "LGRAPH_CACHE_DIR": tmp}
        outs = []
        for label in ("first run, empty cache", "second run, cache hit"):
            t0 = time.perf_counter()
            outs.append(subprocess.run([sys.executable, "-m", "lgraph", *cmd], check=True,
                                       env=env, capture_output=True).stdout)
            rows.append((f"lgraph {' '.join(cmd)} (new process, {label})",
                         time.perf_counter() - t0))
        if outs[0] != outs[1]:
            raise SystemExit("compare-paper: the cached report differs from the first one")
    width = max(len(r[0]) for r in rows)
    print(f"{'step':<{width}}  {'time [s]':>9}  {'ratio':>7}")
    for label, t in rows:
        print(f"{label:<{width}}  {t:9.3f}  {t / base:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
