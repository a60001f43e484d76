"""Benchmark: what ``backend="auto"`` should mean for a single run (compile and simulate once).

Each case runs in a fresh process (as a user's script does): the servo at its nominal point for
a short and a longer run, with the Python right-hand side, numba with a cold cache (a new
``LGRAPH_CACHE_DIR``) and numba from its cache. Times are wall clock for compile + trim +
simulate (import and derivation excluded), printed with the ratio to Python.

Run: ``python benchmarks/backend_choice.py``. Prints one table.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

CASE = r"""
import sys, time
from lgraph import numerics
from lgraph.io.prebuilt import get_system
s = get_system("servo")
eqs = s.derive({})
nom = s.nominal_point({})
t = time.perf_counter()
m = numerics.compile(eqs, s.values({}), backend=sys.argv[1])
known = {k: v for k, v in nom.inputs.items() if k not in nom.solve_for}
op = numerics.trim(m, known, fix=dict(nom.fix), solve_for=list(nom.solve_for),
                   guess=dict(nom.guess))
numerics.simulate(m, (0.0, float(sys.argv[2])), x0=op, inputs=dict(op.u))
print(time.perf_counter() - t)
"""


def run(backend: str, t_end: float, cache: str) -> float:
    env = {**os.environ, "LGRAPH_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", CASE, backend, str(t_end)], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    print(f"{'servo, simulated':>18} | {'python':>8} | {'numba cold':>12} | {'numba cached':>13}")
    for t_end in (0.5, 10.0):
        with tempfile.TemporaryDirectory() as cache:
            py = run("python", t_end, cache)
            cold = run("numba", t_end, cache)
            warm = run("numba", t_end, cache)
        print(f"{t_end:>16g} s | {py:>6.2f} s | {cold:>6.2f} s {cold / py:>3.1f}x | "
              f"{warm:>6.2f} s {warm / py:>4.1f}x")


if __name__ == "__main__":
    main()
