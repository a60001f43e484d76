"""Benchmark: the paper's fig6b closed loop (model-based motion control at 10 Hz) against the
open-loop servo it contains, both with the default backend, measured in the same run.

Prints build/compile times and the simulated-time / wall-time ratio ("x real time") of:
- the open-loop plant (prebuilt ``servo``, 10 states) driven by a 10 Hz sine current;
- the closed loop of Fig. 6b at 10 Hz (plant + amplifier lag + Eqs. 30-32).

    python benchmarks/reproduce.py [--repeat N] [--t-end T]
"""

from __future__ import annotations

import argparse
import math
import sys
import time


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
    ap.add_argument("--t-end", type=float, default=1.0, help="simulated time [s]")
    args = ap.parse_args(argv)
    from lgraph import numerics
    from systems.servo import ServoParameters, symbolic_equations
    from systems.servo.figures import held
    from systems.servo.loops import compiled, loop_values

    p = ServoParameters()
    rows = []
    t0 = time.perf_counter()
    eqs = symbolic_equations("servo")
    names = {q.name for q in eqs.parameters}
    plant = numerics.compile(eqs, {k: v for k, v in p.symbol_values().items() if k in names})
    rows.append(("open loop: derive + compile", time.perf_counter() - t0, None))
    x0 = held(p, p.F_gL)
    xv = [x0.get(s.name, 0.0) for s in eqs.states]
    i0 = 0.0

    def open_loop():
        numerics.simulate(plant, args.t_end, x0=xv, inputs={
            "P_s": p.P_s, "i_sv": lambda t: i0 + 0.002 * math.sin(2 * math.pi * 10 * t)})
    open_loop()  # first call pays numba's lazy compilation
    w = best(open_loop, args.repeat)
    rows.append(("open loop: simulate 10 Hz current", w, args.t_end / w))
    t0 = time.perf_counter()
    _, model = compiled("model_based")
    rows.append(("fig6b loop: build + compile", time.perf_counter() - t0, None))
    m = model.with_parameters(loop_values(p, x_a=0.002, f_d=10.0))

    def closed_loop():
        m.simulate(args.t_end, x0=x0, t_eval=2001)
    closed_loop()
    w = best(closed_loop, args.repeat)
    rows.append(("fig6b loop: simulate 10 Hz", w, args.t_end / w))
    width = max(len(r[0]) for r in rows)
    print(f"{'step':<{width}}  {'time [s]':>9}  {'x real time':>11}")
    for label, t, ratio in rows:
        print(f"{label:<{width}}  {t:9.3f}  {'' if ratio is None else f'{ratio:11.1f}'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
