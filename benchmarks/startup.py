"""Benchmark: start-up, what a user waits for before anything runs.

Each case is a fresh process, timed from outside (wall clock, the best and the median of
``--repeat`` runs, the cases interleaved so that a drifting machine hits all alike): an empty
Python, ``import sympy`` and ``import scipy.integrate`` (the floors lgraph stands on), then
``import lgraph``, importing a component (``lgraph.components.hydraulic``), ``lgraph
--version``, ``lgraph equations servo`` (warm memo) and ``lgraph equations`` of the shipped
``line_tank`` netlist. The table gives each case's ratio to ``import sympy`` measured in the
same run, and the number of lgraph modules and whether scipy is loaded at the end of each.

Run: ``python benchmarks/startup.py [--repeat N]``. Prints one table.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PROBE = ("import sys; print(sum(m == 'lgraph' or m.startswith('lgraph.') for m in sys.modules),"
         " 'scipy' in sys.modules, file=sys.stderr)")


def cases(folder: Path) -> dict[str, list[str]]:
    py = sys.executable
    lg = shutil.which("lgraph") or "lgraph"
    return {
        "python (empty)": [py, "-c", "pass"],
        "import sympy": [py, "-c", f"import sympy; {PROBE}"],
        "import scipy.integrate": [py, "-c", f"import scipy.integrate; {PROBE}"],
        "import lgraph": [py, "-c", f"import lgraph; {PROBE}"],
        "import lgraph.components.hydraulic": [
            py, "-c", f"import lgraph.components.hydraulic; {PROBE}"],
        "lgraph --version": [lg, "--version"],
        "lgraph equations line_tank.toml": [lg, "equations", str(folder / "line_tank.toml")],
        "lgraph equations servo": [lg, "equations", "servo"],
    }


def once(cmd: list[str]) -> tuple[float, str]:
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return time.perf_counter() - t, r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        subprocess.run([shutil.which("lgraph") or "lgraph", "example", "line_tank"], cwd=folder,
                       check=True, capture_output=True)
        todo = cases(folder)
        for cmd in todo.values():  # warm the disk caches and the memo once
            once(cmd)
        times: dict[str, list[float]] = {k: [] for k in todo}
        probe: dict[str, str] = {}
        for _ in range(args.repeat):
            for name, cmd in todo.items():
                dt, p = once(cmd)
                times[name].append(dt)
                probe[name] = p
    base = statistics.median(times["import sympy"])
    print(f"start-up, {args.repeat} interleaved runs per case (Python {sys.version.split()[0]},"
          f" {os.cpu_count()} CPUs)\n")
    print("| case | best [s] | median [s] | median / import sympy | lgraph modules, scipy |")
    print("|---|---|---|---|---|")
    for name, ts in times.items():
        med = statistics.median(ts)
        mods = probe[name].replace(" ", ", ") if probe[name] else "-"
        print(f"| {name} | {min(ts):.3f} | {med:.3f} | {med / base:.2f} | {mods} |")


if __name__ == "__main__":
    main()
