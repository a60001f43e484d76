"""Benchmark: the component-built servo with the valve's intermediates inline vs named.

The same 10-state servo (supply line R-C-I, four-land servovalve, return line I-C-R, single-rod
cylinder, force sensor, load with gravity) is built twice: ``Servovalve(intermediates=
"inline")`` writes the land conductances into every law, ``"named"`` keeps ``G_PA``, ``G_PB``
and the four land flows as named intermediates. Printed per variant: formulation time, size of
the printed equations (characters of ``str(eqs)``), compile time, and the time of one
right-hand-side call of the generated Python code, with ratios named/inline measured in the
same run (after a warm-up build of each, so neither pays for imports).

Run: ``python benchmarks/intermediates.py`` (``--repeat N``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import lgraph
from lgraph.components.hydraulic import Cylinder, Line, PressureSource, Servovalve
from lgraph.components.mechanical import Damper, Gravity, Mass, Spring

LPM = 1e-3 / 60
X = {"P_L1_C1": 6.9e6, "Q_L1_I1": 2e-5, "Q_L2_I1": 2e-5, "P_L2_C1": 1e4, "P_cyl_C1": 2.5e6,
     "P_cyl_C2": 4.5e6, "v_cyl_M": 0.0, "F_Ks": 490.5, "v_ML": 0.0, "x_p": 0.1}


def servo(intermediates: str) -> lgraph.LinearGraph:
    line = {"d": 0.016, "rho": 870.0, "mu": 0.02784, "beta": 1.0e9, "N": 1, "L": 2.0}
    g = lgraph.LinearGraph(f"servo ({intermediates})")
    for c in (
        PressureSource("Ps", ("s", "ground"), p="P_s"),
        Line("L1", ("s", "p"), config="RCI", **line),
        Servovalve.from_datasheet("SV", {"P": "p", "T": "t", "A": "a", "B": "b"},
                                  Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=70e5,
                                  i_N=0.04, intermediates=intermediates),
        Line("L2", ("t", "ground"), config="ICR", **line),
        Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
                 V_02=3e-5, beta=1e9, M_p=5.0, x="x_p", B_p=1000.0),
        Spring("Ks", ("r", "l"), K=2e8),
        Damper("Bs", ("r", "l"), B=4.32e4),
        Mass("ML", ["l"], M=100.0),
        Gravity("FgL", ["l"], m=100.0, theta=math.pi / 6),
    ):
        c.add_to(g)
    return g


def measure(intermediates: str, repeat: int) -> dict:
    g = servo(intermediates)
    t0 = time.perf_counter()
    eqs = g.formulate()
    t_form = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = lgraph.compile(eqs, backend="python")
    t_comp = time.perf_counter() - t0
    x = [X[s] for s in model.states]
    u = {"P_s": 7e6, "i_sv": 0.002}
    model.rhs(0.0, x, u)
    n = 2000
    t_rhs = min(timeit.repeat(lambda: model.rhs(0.0, x, u), number=n, repeat=repeat)) / n
    return {"formulate": t_form, "chars": len(str(eqs)), "compile": t_comp, "rhs": t_rhs}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    for k in ("inline", "named"):  # warm-up: imports and sympy caches on both paths
        measure(k, 1)
    rows = {k: measure(k, args.repeat) for k in ("inline", "named")}
    print(f"{'variant':>8} {'formulate [s]':>14} {'printed [chars]':>16} {'compile [s]':>12} "
          f"{'rhs call [us]':>14}")
    for k, r in rows.items():
        print(f"{k:>8} {r['formulate']:>14.3f} {r['chars']:>16d} {r['compile']:>12.3f} "
              f"{r['rhs'] * 1e6:>14.2f}")
    a, b = rows["named"], rows["inline"]
    print(f"{'ratio':>8} {a['formulate'] / b['formulate']:>14.2f} "
          f"{a['chars'] / b['chars']:>16.3f} {a['compile'] / b['compile']:>12.2f} "
          f"{a['rhs'] / b['rhs']:>14.2f}   (named / inline)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
