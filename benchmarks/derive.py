"""Derivation benchmark: time and peak memory of ``formulate()`` on long fluid lines.

A fluid line of N lumped T-sections: a pressure source, then per section a resistance, an
inertance and a capacitance to tank; the far end is closed. The model has 2N states. Each size
is built with symbolic parameters (R_k, I_k, C_k) and with numbers. Wall time is the best of a
few runs without tracing; peak memory is measured with ``tracemalloc`` in a separate run.

Targets (issue 2): N = 100 under 1 s, N = 1000 under 10 s, growth exponent <= 1.2 (log-log
slope of time between the two largest sizes).

If ``lcapy`` or ``BondGraphTools`` is importable, an RLC ladder of 20 and 40 states (20 with
``--quick``) is also derived by it and by lgraph (``benchmarks/peers.py``): each peer's
equations are first checked against lgraph's (the script stops on a mismatch), then every
contender is timed the same way, cold (import and first derivation in a fresh process) and
warm (further derivations in that process), in interleaved rounds; the table gives medians
and the ratios to lgraph.

Usage::

    python benchmarks/derive.py            # N = 10, 100, 1000
    python benchmarks/derive.py --quick    # N = 10, 100; peers at 20 states
    python benchmarks/derive.py --no-peers # the fluid line only
"""

from __future__ import annotations

import argparse
import gc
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
    """Voltage source, then ``states // 2`` rungs of series R, series L, shunt C
    (``benchmarks/peers.py``, where lcapy and BondGraphTools build the same circuit)."""
    from peers import ladder_graph

    return ladder_graph(states)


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
def compare_tools(sizes=(20, 40), *, rounds: int = 3, warm: int = 3) -> list[str]:
    """lgraph, lcapy and BondGraphTools on the RLC ladder (``benchmarks/peers.py``): each
    peer's equations checked against lgraph's, then all timed alike (cold in a fresh process
    and warm, interleaved rounds); the table's lines. Raises ``peers.Mismatch`` if a peer's
    equations differ from lgraph's."""
    import peers

    return peers.timings(sizes, rounds=rounds, warm=warm)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="only N = 10 and 100; the peers at 20 states, 2 warm calls")
    parser.add_argument("--no-peers", action="store_true",
                        help="skip the comparison with lcapy and BondGraphTools")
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
    if not args.no_peers:
        print()
        for line in (compare_tools((20,), rounds=3, warm=2) if args.quick else compare_tools()):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
