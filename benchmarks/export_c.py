"""Benchmark: the servo's controllers exported as C (``lgraph export c servo``), per call, and
the command's time.

Per call, for each declared controller (``force``, ``position``, ``model_based_full``), at 1,000
operating points of the servo (chamber pressures between 5 % and 95 % of the supply, the
piston within its stroke, force errors up to 200 N), all measured in this one run:

- the Python law: the loops' own block expression through ``sympy.lambdify`` (math module),
  the position laws composed from their two blocks (the baseline, ratio 1; what
  ``tests/test_export_c.py`` compares with);
- the exported C called from Python through ctypes (structs built beforehand);
- the exported C in a C loop (a small harness compiled with the law, ``cc -O2``): what a
  real-time target pays, without Python's call.

Command time: ``lgraph export c servo --out DIR`` against ``lgraph equations servo`` (derive
and print), each in a fresh process, best of three.

Run: ``python benchmarks/export_c.py [--calls N]``. Prints one table.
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

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

_HARNESS = r"""
#include <stdio.h>
#include <time.h>
#include "@P@.h"
int main(void) {
    @P@_params p = @P@_params_default();
    @P@_inputs in = {@INIT@};
    @P@_outputs o;
    double acc = 0.0, dt;
    long k, n = @N@;
    clock_t t0 = clock();
    for (k = 0; k < n; ++k) {
        in.F_s = 2000.0 + (double)(k % 100);
        if (@P@_law(&p, &in, &o) == 0) acc += o.i;
    }
    dt = (double)(clock() - t0) / CLOCKS_PER_SEC;
    printf("%.9e %.17g\n", dt / (double)n, acc);
    return 0;
}
"""


def _best_wall(cmd: list[str], runs: int = 3) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    import test_export_c as T

    from lgraph.export import export_c
    from lgraph.systems.servo.loops import loop_values

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2_000_000, help="calls in the C loop")
    args = ap.parse_args()
    cc_bin = shutil.which("cc") or shutil.which("gcc")
    if cc_bin is None:
        sys.exit("needs a C compiler (cc or gcc)")
    values = loop_values()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        out = export_c("servo", folder)
        for name, cc in out.controllers.items():
            law, default, _, Inp, Out = T.build(cc, folder)
            ref = T._reference(name)
            points = list(T._points(np.random.default_rng(5), 1000))
            prm = {pn: values[pn] for pn, _ in cc.parameters}
            full = [{**v, **prm} for v in points]
            t_py = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                for v in full:
                    ref(v)
                t_py = min(t_py, (time.perf_counter() - t0) / len(full))
            p, y = default(), Out()
            ins = [Inp(*(v[n] for n, _ in cc.inputs)) for v in points]
            pp, py_ = ctypes.byref(p), ctypes.byref(y)
            best = float("inf")
            for _ in range(5):
                t0 = time.perf_counter()
                for i in ins:
                    law(pp, i, py_)
                best = min(best, (time.perf_counter() - t0) / len(ins))
            t_ct = best
            init = ", ".join(repr(points[0][n]) for n, _ in cc.inputs)
            h = folder / f"h_{cc.prefix}.c"
            h.write_text(_HARNESS.replace("@P@", cc.prefix).replace("@INIT@", init)
                         .replace("@N@", str(args.calls)))
            exe = folder / f"h_{cc.prefix}"
            subprocess.run([cc_bin, "-std=c99", "-O2", "-I", str(folder), "-o", str(exe), str(h),
                            str(folder / f"{cc.prefix}.c"), "-lm"], check=True)
            t_c = min(float(subprocess.run([str(exe)], check=True, capture_output=True,
                                           text=True).stdout.split()[0]) for _ in range(3))
            rows.append((name, t_py, t_ct, t_c))
        lg = [sys.executable, "-m", "lgraph"]
        t_exp = _best_wall([*lg, "export", "c", "servo", "--out", str(folder / "cli")])
        t_eq = _best_wall([*lg, "equations", "servo"])
    print("servo controllers, per call (1,000 operating points, best of 3-5 passes; C loop: "
          f"{args.calls} calls)")
    print(f"{'controller':<18} | {'Python law':>11} | {'C via ctypes':>18} | "
          f"{'C in a C loop':>18}")
    for name, t_py, t_ct, t_c in rows:
        print(f"{name:<18} | {t_py * 1e6:>8.2f} us | {t_ct * 1e6:>6.2f} us ({t_ct / t_py:.3f}x) "
              f"| {t_c * 1e9:>6.1f} ns ({t_c / t_py:.4f}x)")
    print()
    print(f"{'command (fresh process, best of 3)':<40} | {'wall':>8} | vs equations")
    print(f"{'lgraph equations servo':<40} | {t_eq:>6.2f} s | 1.00x")
    print(f"{'lgraph export c servo --out DIR':<40} | {t_exp:>6.2f} s | {t_exp / t_eq:.2f}x")


if __name__ == "__main__":
    main()
