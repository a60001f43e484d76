"""Peers on the RLC ladder: lgraph, lcapy and BondGraphTools derive the same circuit.

The circuit: a voltage source ``V_s``, then ``states // 2`` rungs of a series resistance
``R_k``, a series inductance ``L_k`` and a shunt capacitance ``C_k`` to ground (node ``n_k``),
the last capacitor open at the far end. Its state equations, in lgraph's variables
(inductor currents ``I_Lk``, capacitor voltages ``V_Ck``)::

    L_k dI_Lk/dt = V_C(k-1) - R_k I_Lk - V_Ck      (V_C0 = V_s)
    C_k dV_Ck/dt = I_Lk - I_L(k+1)                 (I_L(n+1) = 0)

All three tools get symbolic parameters. Before any timing, :func:`check` derives each peer's
equations and holds them against lgraph's, state by state, with exact rational values for the
parameters: lcapy's ``A x + B u`` in its states ``i_Lk(t)``, ``v_Ck(t)``; BondGraphTools'
constitutive relations ``dx_i - f_i(x, u) = 0`` in its momenta ``p = L_k I_Lk`` and charges
``q = C_k V_Ck`` (so ``f_i(T x) = T_i x'_i``), one relation per state and no algebraic
constraint left over. A mismatch raises :class:`Mismatch` naming the tool, the size and the
state.

:func:`timings` then times every contender the same way: each measurement is a fresh Python
process (``python benchmarks/peers.py --worker TOOL STATES WARM``) that times, in CPU and wall
seconds, its *cold* call (importing the tool, then building and deriving the ladder once) and
then ``WARM`` *warm* calls (a new circuit each time, the tool already imported). The processes
run in rounds, the contenders in a rotating order within each round, so that a drifting
machine hits all alike; the table gives medians over the rounds and the ratios to lgraph.

Usage::

    python benchmarks/peers.py                    # 20 and 40 states, 3 rounds
    python benchmarks/peers.py --states 20 --rounds 2
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
#: Contenders in table order; lgraph is the baseline of the ratios.
TOOLS = ("lgraph", "lcapy", "BondGraphTools")


class Mismatch(RuntimeError):
    """A peer's equations differ from lgraph's (the benchmark stops)."""


# ------------------------------------------------------------------ the ladder, three ways
def ladder_graph(states: int):
    """The ladder as an lgraph linear graph (voltage source, ``states // 2`` rungs)."""
    import sympy as sp

    import lgraph

    g = lgraph.LinearGraph(f"RLC ladder {states}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), sp.Symbol("V_s"))
    for k in range(1, states // 2 + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"a{k}"), sp.Symbol(f"R{k}"))
        g.add_T(f"L{k}", "electrical", (f"a{k}", f"n{k}"), sp.Symbol(f"L{k}"))
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), sp.Symbol(f"C{k}"))
    return g


def lgraph_ladder(states: int):
    """lgraph: the ladder's state equations (a new graph each call)."""
    return ladder_graph(states).formulate()


def lcapy_ladder(states: int):
    """lcapy: the ladder as a netlist; returns its state-space model (``.ss``, derived)."""
    from lcapy import Circuit

    lines = ["Vs n0 0 {V_s}"]
    for k in range(1, states // 2 + 1):
        lines += [f"R{k} n{k - 1} a{k}", f"L{k} a{k} n{k}", f"C{k} n{k} 0"]
    ss = Circuit("\n".join(lines)).ss
    ss.A, ss.B  # noqa: B018 - forces the state-space derivation
    return ss


def bgt_ladder(states: int, *, leftover_junction: bool = False):
    """BondGraphTools: Se on a 1-junction (R_k, I_k in series), a 0-junction (C_k to ground)
    per rung, the next rung's 1-junction on it; returns the model with its constitutive
    relations derived.

    ``leftover_junction=True`` rebuilds the defect of the page's earlier script: a 1-junction
    after the last rung with no other bond, which forces the last capacitor's effort to zero
    (one relation too many); :func:`check` refuses it.
    """
    import BondGraphTools as bgt
    import sympy as sp

    model = bgt.new(name="ladder")
    se = bgt.new("Se", name="Vs")
    prev = bgt.new("1")
    bgt.add(model, se, prev)
    bgt.connect(se, prev)
    rungs = states // 2
    for k in range(1, rungs + 1):
        r = bgt.new("R", name=f"R{k}", value=sp.Symbol(f"R{k}"))
        ind = bgt.new("I", name=f"L{k}", value=sp.Symbol(f"L{k}"))
        zero, c = bgt.new("0"), bgt.new("C", name=f"C{k}", value=sp.Symbol(f"C{k}"))
        bgt.add(model, r, ind, zero, c)
        bgt.connect(prev, r)
        bgt.connect(prev, ind)
        bgt.connect(prev, zero)
        bgt.connect(zero, c)
        if k < rungs or leftover_junction:
            prev = bgt.new("1")
            bgt.add(model, prev)
            bgt.connect(zero, prev)
    model.relations = model.constitutive_relations  # forces the derivation
    return model


DERIVE = {"lgraph": lgraph_ladder, "lcapy": lcapy_ladder, "BondGraphTools": bgt_ladder}
MODULE = {"lgraph": "lgraph", "lcapy": "lcapy", "BondGraphTools": "BondGraphTools"}


# ------------------------------------------------------------------ the check
def _values(states: int) -> dict:
    """Exact, distinct rational parameter values by name (no two elements alike)."""
    import sympy as sp

    out = {"V_s": sp.Rational(17, 19)}
    for k in range(1, states // 2 + 1):
        out[f"R{k}"] = sp.Rational(2 * k + 1, 7)
        out[f"L{k}"] = sp.Rational(3 * k + 2, 11)
        out[f"C{k}"] = sp.Rational(5 * k + 3, 13)
    return out


def _numbers(expr, values: dict, states: dict):
    """``expr`` with parameters by name replaced by ``values`` and states by ``states``."""
    return expr.xreplace({s: values[s.name] if s.name in values else states[s.name]
                          for s in expr.free_symbols})


def reference(states: int) -> dict:
    """lgraph's right-hand sides at :func:`_values`: state name -> expression in the states."""
    eqs = lgraph_ladder(states)
    names = {s.symbol.name for s in eqs.states}
    expected = {f"I_L{k}" for k in range(1, states // 2 + 1)} | {
        f"V_C{k}" for k in range(1, states // 2 + 1)}
    if names != expected or eqs.algebraic_symbols:
        raise Mismatch(f"lgraph, RLC ladder {states}: states {sorted(names)}, expected "
                       f"{sorted(expected)} and no algebraic unknown")
    vals = _values(states)
    syms = {s.symbol.name: s.symbol for s in eqs.states}
    return {s.symbol.name: _numbers(f, vals, syms)
            for s, f in zip(eqs.states, eqs.rhs, strict=True)}


def _compare(tool: str, states: int, got: dict, ref: dict) -> None:
    import sympy as sp

    if set(got) != set(ref):
        raise Mismatch(f"{tool}, RLC ladder {states}: states {sorted(got)}, lgraph has "
                       f"{sorted(ref)}")
    for name, f in ref.items():
        if sp.expand(got[name] - f) != 0:
            raise Mismatch(f"{tool}, RLC ladder {states}: d{name}/dt = {got[name]}, lgraph: "
                           f"{f} (parameters at exact test values)")


def lcapy_rhs(ss, states: int, syms: dict) -> dict:
    """lcapy's ``A x + B u`` in lgraph's state names."""
    import sympy as sp

    vals = _values(states)
    xs = []
    for x in ss.x:
        name = str(x).removesuffix("(t)")
        kind, _, element = name.partition("_")
        xs.append({"i": "I_", "v": "V_"}[kind] + element)
    (u,) = [str(v) for v in ss.u]
    if u != "V_s":
        raise Mismatch(f"lcapy, RLC ladder {states}: input {u}, expected V_s")
    A, B = sp.Matrix(ss.A), sp.Matrix(ss.B)
    out = {}
    for i, name in enumerate(xs):
        row = sum((_numbers(A[i, j], vals, syms) * syms[xs[j]] for j in range(len(xs))),
                  sp.S.Zero)
        out[name] = row + _numbers(B[i, 0], vals, syms) * vals["V_s"]
    return out


def bgt_rhs(model, states: int, syms: dict) -> dict:
    """BondGraphTools' relations ``dx_i - f_i = 0`` solved for ``x'_i`` in lgraph's states:
    ``x_i = T_i s_i`` (``T_i`` = ``L_k`` for a momentum, ``C_k`` for a charge), so
    ``s'_i = f_i(T s) / T_i``. Every relation must be one state's (no constraint left)."""
    import sympy as sp

    vals = _values(states)
    relations = list(model.relations)
    if len(relations) != len(model.state_vars):
        raise Mismatch(f"BondGraphTools, RLC ladder {states}: {len(relations)} relations for "
                       f"{len(model.state_vars)} states (a constraint is left over: the "
                       "circuit is not the ladder)")
    scale, mine = {}, {}
    for x, (comp, _) in model.state_vars.items():  # an I's momentum, a C's charge
        mine[x] = {"I": "I_", "C": "V_"}[comp.metamodel] + comp.name
        scale[x] = vals[comp.name]
    (u,) = model.control_vars
    subs = {sp.Symbol(x): scale[x] * syms[mine[x]] for x in mine}
    subs[sp.Symbol(u)] = vals["V_s"]
    out = {}
    for rel in relations:
        dx = [s for s in rel.free_symbols if s.name.startswith("dx_")]
        if len(dx) != 1 or rel.coeff(dx[0]) != 1:
            raise Mismatch(f"BondGraphTools, RLC ladder {states}: relation {rel} is not "
                           "dx_i - f_i(x, u)")
        x = dx[0].name[1:]
        f = dx[0] - rel
        f = f.xreplace({s: vals[s.name] for s in f.free_symbols if s.name in vals})
        out[mine[x]] = sp.expand(f.xreplace(subs) / scale[x])
    return out


def check(tool: str, states: int, ref: dict | None = None) -> None:
    """Derive ``tool``'s ladder and hold it against lgraph's; raises :class:`Mismatch`."""
    if ref is None:
        ref = reference(states)
    eqs = lgraph_ladder(states)
    syms = {s.symbol.name: s.symbol for s in eqs.states}
    if tool == "lgraph":
        return
    if tool == "lcapy":
        got = lcapy_rhs(lcapy_ladder(states), states, syms)
    elif tool == "BondGraphTools":
        got = bgt_rhs(bgt_ladder(states), states, syms)
    else:
        raise ValueError(f"unknown tool {tool!r}; choose from {', '.join(TOOLS)}")
    _compare(tool, states, got, ref)


# ------------------------------------------------------------------ timing
def worker(tool: str, states: int, warm: int) -> dict:
    """In a fresh process: the cold call (import + one derivation), then ``warm`` calls."""
    c0, w0 = time.process_time(), time.perf_counter()
    importlib.import_module(MODULE[tool])
    derive = DERIVE[tool]
    derive(states)
    cold = (time.process_time() - c0, time.perf_counter() - w0)
    warm_cpu, warm_wall = [], []
    for _ in range(warm):
        gc.collect()
        c0, w0 = time.process_time(), time.perf_counter()
        derive(states)
        warm_cpu.append(time.process_time() - c0)
        warm_wall.append(time.perf_counter() - w0)
    return {"cold_cpu": cold[0], "cold_wall": cold[1], "warm_cpu": warm_cpu,
            "warm_wall": warm_wall}


def _spawn(tool: str, states: int, warm: int) -> dict:
    r = subprocess.run([sys.executable, str(HERE), "--worker", tool, str(states), str(warm)],
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise RuntimeError(f"{tool}, {states} states: the worker failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def available() -> list[str]:
    """The contenders importable here (lgraph always)."""
    return [t for t in TOOLS if importlib.util.find_spec(MODULE[t]) is not None]


def timings(sizes, *, rounds: int, warm: int, tools=None) -> list[str]:
    """Check every peer at every size, then time all contenders, interleaved; the table."""
    tools = list(tools or available())
    missing = [t for t in TOOLS if t not in tools]
    for states in sizes:  # the equations first: a mismatch stops before any timing
        ref = reference(states)
        for tool in tools:
            check(tool, states, ref)
    runs = {(t, s): [] for t in tools for s in sizes}
    for k in range(rounds):
        for states in sizes:
            order = tools[k % len(tools):] + tools[:k % len(tools)]
            for tool in order:
                runs[tool, states].append(_spawn(tool, states, warm))
    med = statistics.median
    out = [f"RLC ladder, symbolic parameters: each peer's equations checked against lgraph's "
           f"(exact values, state by state) before timing; {rounds} rounds of fresh "
           f"processes, contenders interleaved; cold = import + first derivation, warm = "
           f"median of {warm} further derivations in the same process; medians over the "
           "rounds", "",
           "| tool | states | cold CPU [s] | cold wall [s] | warm CPU [s] | warm wall [s] | "
           "cold / lgraph | warm / lgraph |", "|---|---|---|---|---|---|---|---|"]
    for states in sizes:
        base = {}
        for tool in tools:
            rs = runs[tool, states]
            row = {"cold_cpu": med(r["cold_cpu"] for r in rs),
                   "cold_wall": med(r["cold_wall"] for r in rs),
                   "warm_cpu": med(med(r["warm_cpu"]) for r in rs),
                   "warm_wall": med(med(r["warm_wall"]) for r in rs)}
            base = base or row
            out.append(f"| {tool} | {states} | {row['cold_cpu']:.3f} | {row['cold_wall']:.3f} "
                       f"| {row['warm_cpu']:.4f} | {row['warm_wall']:.4f} | "
                       f"{row['cold_cpu'] / base['cold_cpu']:.1f}x | "
                       f"{row['warm_cpu'] / base['warm_cpu']:.0f}x |")
    out += ["", "ratios: CPU time of the tool over lgraph's at the same size, same run"]
    out += [f"{t}: not installed (no comparison; pip install -e \".[bench]\")" for t in missing]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, nargs="+", default=[20, 40],
                    help="ladder sizes (even numbers of states)")
    ap.add_argument("--rounds", type=int, default=3, help="fresh processes per contender")
    ap.add_argument("--warm", type=int, default=3, help="warm calls per process")
    ap.add_argument("--worker", nargs=3, metavar=("TOOL", "STATES", "WARM"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))  # this checkout's lgraph, in workers too
    if args.worker:
        tool, states, warm = args.worker
        print(json.dumps(worker(tool, int(states), int(warm))))
        return 0
    bad = [n for n in args.states if n < 2 or n % 2]
    if bad:
        ap.error(f"--states {' '.join(map(str, bad))}: give even numbers >= 2 (two states "
                 "per rung)")
    for line in timings(args.states, rounds=args.rounds, warm=args.warm):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
