"""Benchmark: what display units cost when a result is written as CSV.

``SimulationResult.to_csv(units=...)`` writes each converted value as the shortest decimal
that reads back to the SI value exactly (``DisplayUnits.text`` of
:mod:`lgraph.expressions.display_units`), which costs more than ``repr`` of the SI float.
Two results of 1,001 rows: the servo trimmed at rest for 0.05 s (``lgraph simulate servo``;
its columns are nearly constant, and a repeated value is converted once) and a synthetic one
of the same columns whose every value differs (the worst case). Each is written in SI
(``units=True``) and in the servo's display units (bar, L/min, mm, N, mA), best of three; the
table gives the times and their ratio.

Run: ``python benchmarks/display_csv.py``. Prints one table.
"""

from __future__ import annotations

import time

import numpy as np


def best(f, n: int = 3) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    from lgraph import numerics
    from lgraph.cli.target import Target
    from lgraph.expressions.display_units import display_units
    from lgraph.systems.servo.parameters import DISPLAY_UNITS

    target = Target.open("servo")
    eqs, model = target.compile(backend="python")
    op = target.operating_point(model, eqs, {})
    res = numerics.simulate(model, (0.0, 0.05), inputs=dict(op.u), x0=op, t_eval=1001)
    rng = np.random.default_rng(0)
    varied = res.with_signals({c: res[c] * (1 + 1e-3 * rng.standard_normal(len(res.t)))
                               for c in res.columns()},
                              {c: res.info[c] for c in res.columns()})
    du = display_units(list(DISPLAY_UNITS))
    cells = len(res.t) * len(res.columns())
    print(f"{'result':<28}{'cells':>8}{'SI [s]':>10}{'display [s]':>13}{'ratio':>8}")
    for name, r in (("servo at rest (simulate)", res), ("every value different", varied)):
        si = best(lambda r=r: r.to_csv(units=True))
        shown = best(lambda r=r: r.to_csv(units=du))
        print(f"{name:<28}{cells:>8}{si:>10.3f}{shown:>13.3f}{shown / si:>8.1f}")


if __name__ == "__main__":
    main()
