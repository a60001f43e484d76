"""Derivation benchmark: time and peak memory of ``formulate()`` on long fluid lines.

A fluid line of N lumped T-sections: a pressure source, then per section a resistance, an
inertance and a capacitance to tank; the far end is closed. The model has 2N states. Each size
is built with symbolic parameters (R_k, I_k, C_k) and with numbers. Wall time is the best of a
few runs without tracing; peak memory is measured with ``tracemalloc`` in a separate run.

Targets (issue 2): N = 100 under 1 s, N = 1000 under 10 s, growth exponent <= 1.2 (log-log
slope of time between the two largest sizes).

If ``lcapy`` or ``BondGraphTools`` is importable, an RLC ladder of 20 and 40 states is also
derived by it and by lgraph, and the time ratio is printed.

Usage::

    python benchmarks/derive.py            # N = 10, 100, 1000
    python benchmarks/derive.py --quick    # N = 10, 100
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import math
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sympy as sp

import lgraph

#: Section values for the numeric variant: 1 m of 16 mm steel line cut into sections.
NUMERIC = {"R": 1.731e7, "I": 4.327e6, "C": 2.011e-13}
TARGETS = {100: 1.0, 1000: 10.0}
MAX_EXPONENT = 1.2


def fluid_line(n: int, *, numeric: bool) -> lgraph.LinearGraph:
    """Pressure source, then ``n`` sections R -> I -> C-to-tank, closed end."""
    g = lgraph.LinearGraph(f"fluid line N={n}")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), sp.Symbol("P_s"))
    for k in range(1, n + 1):
        if numeric:
            r, i, c = NUMERIC["R"] / n, NUMERIC["I"] / n, NUMERIC["C"] / n
        else:
            r, i, c = sp.symbols(f"R_{k} I_{k} C_{k}")
        g.add_D(f"R{k}", "hydraulic", (f"n{k - 1}", f"m{k}"), r)
        g.add_T(f"L{k}", "hydraulic", (f"m{k}", f"n{k}"), i)
        g.add_A(f"C{k}", "hydraulic", (f"n{k}", "ground"), c)
    return g


def rlc_ladder(states: int) -> lgraph.LinearGraph:
    """Voltage source, then ``states // 2`` rungs of series R, series L, shunt C."""
    g = lgraph.LinearGraph(f"RLC ladder {states}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), sp.Symbol("V_s"))
    for k in range(1, states // 2 + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"a{k}"), sp.Symbol(f"R{k}"))
        g.add_T(f"L{k}", "electrical", (f"a{k}", f"n{k}"), sp.Symbol(f"L{k}"))
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), sp.Symbol(f"C{k}"))
    return g


def time_call(fn, *, repeat: int) -> float:
    """Best wall time of ``repeat`` calls (garbage collected before each)."""
    best = math.inf
    for _ in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def peak_memory(fn) -> float:
    """Peak traced memory of one call, in MiB."""
    gc.collect()
    tracemalloc.start()
    try:
        fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / 2**20


def run_line(n: int, *, numeric: bool) -> dict:
    graph = fluid_line(n, numeric=numeric)
    eqs = graph.formulate()
    assert eqs.order == 2 * n, f"N={n}: order {eqs.order}, expected {2 * n}"
    repeat = 3 if n <= 100 else 1
    # a fresh graph per call, so no cache inside a LinearGraph can hide the work
    graphs = [fluid_line(n, numeric=numeric) for _ in range(repeat + 1)]
    wall = time_call(lambda: graphs.pop().formulate(), repeat=repeat)
    mem = peak_memory(lambda: graphs.pop().formulate())
    return {"N": n, "kind": "numeric" if numeric else "symbolic", "states": eqs.order,
            "time": wall, "mem": mem}


def exponent(rows: list[dict], kind: str) -> float:
    """Log-log slope of time between the two largest sizes of one kind."""
    r = sorted((x for x in rows if x["kind"] == kind), key=lambda x: x["N"])[-2:]
    return math.log(r[1]["time"] / r[0]["time"]) / math.log(r[1]["N"] / r[0]["N"])


# ------------------------------------------------------------------ other tools (optional)
def lcapy_ladder(states: int) -> None:
    from lcapy import Circuit

    lines = ["Vs n0 0 {V_s}"]
    for k in range(1, states // 2 + 1):
        lines += [f"R{k} n{k - 1} a{k}", f"L{k} a{k} n{k}", f"C{k} n{k} 0"]
    Circuit("\n".join(lines)).ss.A  # noqa: B018 - forces the state-space derivation


def bgt_ladder(states: int) -> None:
    import BondGraphTools as bgt

    model = bgt.new(name="ladder")
    se = bgt.new("Se", name="Vs")
    prev = bgt.new("1")
    bgt.add(model, se, prev)
    bgt.connect(se, prev)
    for k in range(1, states // 2 + 1):
        r, ind = bgt.new("R", name=f"R{k}", value=1.0), bgt.new("I", name=f"L{k}", value=1.0)
        zero, c = bgt.new("0"), bgt.new("C", name=f"C{k}", value=1.0)
        one = bgt.new("1")
        bgt.add(model, r, ind, zero, c, one)
        bgt.connect(prev, r)
        bgt.connect(prev, ind)
        bgt.connect(prev, zero)
        bgt.connect(zero, c)
        bgt.connect(zero, one)
        prev = one
    model.constitutive_relations  # noqa: B018 - forces the derivation


def compare_tools() -> list[str]:
    out = []
    tools = {"lcapy": lcapy_ladder, "BondGraphTools": bgt_ladder}
    for name, fn in tools.items():
        if importlib.util.find_spec(name) is None:
            out.append(f"{name}: not installed (no comparison)")
            continue
        for states in (20, 40):
            ours = time_call(lambda s=states: rlc_ladder(s).formulate(), repeat=3)
            try:
                theirs = time_call(lambda s=states, f=fn: f(s), repeat=1)
            except Exception as exc:  # a foreign tool's failure is a result, not a crash
                out.append(f"{name}, RLC ladder {states} states: failed ({type(exc).__name__}: "
                           f"{exc}); lgraph {ours:.3f} s")
                continue
            out.append(f"{name}, RLC ladder {states} states: {theirs:.3f} s vs lgraph "
                       f"{ours:.3f} s -> ratio {theirs / ours:.1f}x")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only N = 10 and 100")
    args = parser.parse_args(argv)
    sizes = (10, 100) if args.quick else (10, 100, 1000)

    rows = []
    print(f"{'N':>6} {'states':>7} {'values':>9} {'time [s]':>10} {'peak [MiB]':>11}  target")
    for kind in ("symbolic", "numeric"):
        for n in sizes:
            row = run_line(n, numeric=kind == "numeric")
            rows.append(row)
            target = TARGETS.get(n)
            verdict = "" if target is None else (
                f"< {target:g} s " + ("ok" if row["time"] < target else "MISSED"))
            print(f"{n:>6} {row['states']:>7} {kind:>9} {row['time']:>10.4f} "
                  f"{row['mem']:>11.2f}  {verdict}", flush=True)
    lo, hi = sizes[-2:]
    for kind in ("symbolic", "numeric"):
        k = exponent(rows, kind)
        verdict = "ok" if k <= MAX_EXPONENT else "MISSED"
        print(f"growth exponent ({kind}, N={lo}..{hi}): {k:.2f}  (target <= {MAX_EXPONENT}: "
              f"{verdict})")
    for line in compare_tools():
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
