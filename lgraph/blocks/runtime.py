"""Simulation of closed loops with discrete or Python blocks (the numeric shell).

The compiled :class:`~lgraph.numerics.NumericModel` holds the continuous closed loop. Its inputs
that are outputs of discrete blocks (held) or of Python blocks are mutable signals set here; its
extra pseudo-states ``probe:<block>.<input>`` have the shell blocks' input signals as
right-hand sides, so one call of the compiled right-hand side gives both the state derivatives
and every shell input (no separate output evaluation).

Integration runs segment by segment between sample instants (LSODA via
:func:`scipy.integrate.odeint` by default, with the analytic Jacobian unless Python blocks are
present, or any :func:`scipy.integrate.solve_ivp` method). At a sample instant the acting
discrete blocks sample their inputs, update their held outputs (zero-order hold) and states, in
signal order; the integration restarts from there. Results are right-continuous: a point at a
sample instant shows the new held values.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Mapping
from typing import Any

import networkx as nx
import numpy as np

from ..numerics.errors import InputError, SimulationError, SolverError
from ..numerics.result import SimulationResult, SolverRecord, VariableInfo
from ..numerics.signals import InputSet, as_signal

__all__ = ["add_signals", "run_shell", "sample_instants", "time_grid"]

#: Default number of output points.
DEFAULT_POINTS = 1001


class Slot:
    """A mutable signal (held or Python-block output) for the compiled model's InputSet."""

    __slots__ = ("v",)

    def __init__(self, v: float = 0.0):
        self.v = v

    def value(self, t: float) -> float:
        return self.v

    def derivative(self, t: float) -> float:  # pragma: no cover - never requested
        return 0.0


def time_grid(t_span, t_eval) -> tuple[float, float, np.ndarray]:
    """``(t0, tf, output times)`` from ``t_span`` (``tf`` or ``(t0, tf)``) and ``t_eval``."""
    try:
        t0, tf = (0.0, float(t_span)) if np.ndim(t_span) == 0 else map(float, t_span)
    except (TypeError, ValueError):
        raise SimulationError(f"t_span must be tf or (t0, tf), got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(tf) and tf > t0):
        raise SimulationError(f"t_span must satisfy t0 < tf (finite), got {t_span!r}")
    if t_eval is None:
        te = np.linspace(t0, tf, DEFAULT_POINTS)
    elif isinstance(t_eval, int) and not isinstance(t_eval, bool):
        if t_eval < 2:
            raise SimulationError("t_eval as a number of points must be at least 2")
        te = np.linspace(t0, tf, t_eval)
    else:
        te = np.asarray(t_eval, dtype=float).ravel()
        if te.size == 0 or np.any(np.diff(te) <= 0) or te[0] < t0 or te[-1] > tf:
            raise SimulationError("t_eval must be strictly increasing and inside t_span")
    return t0, tf, te


def sample_instants(blocks, t0: float, tf: float) -> list[tuple[float, list]]:
    """Sorted ``(time, [blocks acting])`` for discrete ``blocks`` in ``[t0, tf]``."""
    hits: dict[float, list] = {}
    for b in blocks:
        ts, off = b.sample_time, b.offset
        k = max(0, math.ceil((t0 - off) / ts - 1e-9))
        n_max = int((tf - off) / ts + 1e-9) + 1
        if n_max - k > 10_000_000:
            raise SimulationError(f"discrete block {b.name!r}: {n_max - k} samples in the run; "
                                  "shorten the run or lengthen the sample time")
        for j in range(k, n_max):
            tk = off + j * ts
            if tk <= tf + 1e-12 * max(1.0, abs(tf)):
                hits.setdefault(round(tk, 12), []).append(b)
    return sorted(hits.items())


def add_signals(res: SimulationResult, signals: Mapping) -> SimulationResult:
    """Add columns for numeric-source outputs that the model itself does not use."""
    for sym, sig in signals.items():
        src = getattr(sig, "source", None)
        if src is not None and hasattr(src, "evaluate"):
            vals = np.asarray(src.evaluate(res.t, sig.order), dtype=float)
        else:  # pragma: no cover - every numeric source has evaluate()
            vals = np.array([sig.value(float(v)) for v in res.t])
        res.data[sym.name] = vals
        res.info[sym.name] = VariableInfo(sym.name, "output", "", str(sym.name).split(".")[0])
    return res


def _generations(graph: nx.DiGraph, blocks: list) -> list[list]:
    sub = graph.subgraph([b.name for b in blocks])
    by_name = {b.name: b for b in blocks}
    return [[by_name[n] for n in sorted(gen)] for gen in nx.topological_generations(sub)]


class _Shell:
    """The hybrid right-hand side and the sampling of one run."""

    def __init__(self, clm, inputs: Mapping[str, Any] | None):
        cl = clm.closed_loop
        asm = cl.assembly
        model = clm.model
        self.nc = len(asm.equations.states)
        self.n_full = model.n_states
        self.slots: dict[str, Slot] = {}
        mapping: dict[str, Any] = {}
        given = {str(k): v for k, v in (inputs or {}).items()}
        missing, used = [], set()
        for sym, info in asm.exo.items():
            if info.kind == "signal":
                mapping[sym.name] = info.signal
            elif info.kind == "external":
                if sym.name not in given:
                    missing.append(sym.name)
                    continue
                mapping[sym.name] = as_signal(given[sym.name], sym.name)
                used.add(sym.name)
            else:
                mapping[sym.name] = self.slots.setdefault(sym.name, Slot())
        unknown = sorted(set(given) - used)
        problems = []
        if missing:
            problems.append(f"closed-loop inputs without a value: {missing}; give "
                            "inputs={name: number, callable of t or signal}")
        if unknown:
            problems.append(f"not inputs of the closed loop: {unknown} (external inputs are "
                            f"{cl.external_inputs})")
        if problems:
            raise InputError(problems)
        self.inset = InputSet(model, mapping)
        self.fun_c, self.jac_c = model.ode_functions(self.inset)
        probe_index = {s: self.nc + j for j, s in enumerate(asm.probes)}
        self.blocks = []  # (block, probe indices, output slots)
        for sb in asm.shell:
            self.blocks.append((sb.block, [probe_index[s] for s in sb.inputs],
                                [self.slots[s.name] for s in sb.outputs]))
        self.info = {b.name: (idx, outs) for b, idx, outs in self.blocks}
        self.python = [b for b, _, _ in self.blocks if b.kind == "function"]
        self.discrete = [b for b, _, _ in self.blocks if b.kind == "discrete"]
        self.py_offsets: dict[str, tuple[int, int]] = {}
        k = self.nc
        for b in self.python:
            self.py_offsets[b.name] = (k, k + len(b.state_names))
            k += len(b.state_names)
        self.graph = cl.shell_graph
        self.py_free = [b for b in self.python if not b.has_feedthrough]
        self.py_gens = _generations(self.graph, [b for b in self.python if b.has_feedthrough])
        self._plans: dict[frozenset, list[list]] = {}
        self.direct = {b.name: any(b.feedthrough().values()) for b in self.discrete}
        self.steppers = {b.name: b.prepare(clm.values) for b in self.discrete}
        self.dstate = {n: list(s.initial) for n, s in self.steppers.items()}
        self.zeros = [0.0] * (self.n_full - self.nc)

    # ------------------------------------------------------------- evaluation
    def full(self, y) -> np.ndarray:
        return np.concatenate([np.asarray(y[: self.nc], dtype=float), self.zeros])

    def _x(self, b, y) -> np.ndarray:
        lo, hi = self.py_offsets[b.name]
        return np.asarray(y[lo:hi], dtype=float)

    def _python_outputs(self, t, y, yf, gens) -> None:
        """Set the outputs of Python blocks (and of the discrete blocks in ``gens``), in
        signal order: one compiled call per generation gives the inputs it reads."""
        for b in self.py_free:
            for s, v in zip(self.info[b.name][1], b.evaluate_output(t, self._x(b, y),
                                                                    np.zeros(b.n_in)),
                            strict=True):
                s.v = v
        for gen in gens:
            vals = self.fun_c(t, yf)
            for b in gen:
                idx, outs = self.info[b.name]
                u = [vals[i] for i in idx]
                if b.kind == "function":
                    ys = b.evaluate_output(t, self._x(b, y), u)
                else:
                    ys, self.dstate[b.name] = self.steppers[b.name].step(t, self.dstate[b.name],
                                                                        u)
                for s, v in zip(outs, ys, strict=True):
                    s.v = v

    def rhs(self, t, y):
        yf = self.full(y)
        self._python_outputs(t, y, yf, self.py_gens)
        vals = self.fun_c(t, yf)
        out = list(vals[: self.nc])
        for b in self.python:
            if b.state_names:
                idx, _ = self.info[b.name]
                out += b.evaluate_derivative(t, self._x(b, y), [vals[i] for i in idx])
        return out

    def jac_discrete(self, t, y):
        J = np.asarray(self.jac_c(t, self.full(y)), dtype=float).reshape(self.n_full,
                                                                          self.n_full)
        return J[: self.nc, : self.nc]

    def sample(self, t: float, y, acting: list) -> None:
        """Discrete blocks acting at ``t``: outputs of those without feedthrough first (from
        their state), then the others in signal order, then the remaining state updates."""
        key = frozenset(b.name for b in acting)
        plan = self._plans.get(key)
        if plan is None:
            ft = [b for b in self.python if b.has_feedthrough]
            direct = [b for b in acting if self.direct[b.name]]
            plan = self._plans[key] = _generations(self.graph, [*ft, *direct])
        delayed = [b for b in acting if not self.direct[b.name]]
        for b in delayed:
            ys = self.steppers[b.name].output(t, self.dstate[b.name], b.n_in)
            for s, v in zip(self.info[b.name][1], ys, strict=True):
                s.v = v
        yf = self.full(y)
        self._python_outputs(t, y, yf, plan)
        if delayed:
            vals = self.fun_c(t, yf)
            for b in delayed:
                u = [vals[i] for i in self.info[b.name][0]]
                self.dstate[b.name] = self.steppers[b.name].step(t, self.dstate[b.name], u)[1]

    def input_row(self, t: float, y) -> list[float]:
        if self.python:
            self._python_outputs(t, y, self.full(y), self.py_gens)
        return list(self.inset.vector(t))

    def discrete_row(self) -> list[float]:
        return [v for b in self.discrete for v in self.dstate[b.name]]


def _integrate(fun, jac, y, times, *, method, rtol, atol, max_step, tcrit):
    """States at ``times`` (the first is the start) and (steps, rhs, jac) counts."""
    from scipy.integrate import ODEintWarning, odeint, solve_ivp

    if len(y) == 0:
        return np.zeros((len(times), 0)), "no states", (0, 0, 0)
    if method is None or (isinstance(method, str) and method.lower() == "odeint"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ODEintWarning)
            Y, info = odeint(fun, np.asarray(y, dtype=float), np.asarray(times), Dfun=jac,
                             tfirst=True, full_output=True, rtol=rtol, atol=atol,
                             mxstep=1_000_000, hmax=0.0 if max_step is None else max_step,
                             tcrit=np.asarray(tcrit) if len(tcrit) else None, printmessg=False)
        msg = str(info.get("message", ""))
        if not msg.startswith("Integration successful"):
            return None, msg, (0, 0, 0)
        return Y, msg, (int(info["nst"][-1]), int(info["nfe"][-1]), int(info["nje"][-1]))
    kw: dict[str, Any] = {"rtol": rtol, "atol": atol}
    if max_step is not None:
        kw["max_step"] = max_step
    if jac is not None and str(method).lower() in ("radau", "bdf", "lsoda"):
        kw["jac"] = jac
    sol = solve_ivp(fun, (times[0], times[-1]), np.asarray(y, dtype=float), method=method,
                    t_eval=np.asarray(times), **kw)
    if not sol.success:
        return None, sol.message, (0, 0, 0)
    return sol.y.T, sol.message, (len(sol.t), sol.nfev, sol.njev)


def run_shell(clm, t_span, *, x0, inputs, t_eval, method, rtol, atol, max_step
              ) -> SimulationResult:
    """Simulate a closed loop with discrete or Python blocks (see the module notes)."""
    clm.model.reset_warm_start()  # reproducible: the block solves start from the initial guess
    sh = _Shell(clm, inputs)
    t0, tf, te = time_grid(t_span, t_eval)
    y = np.array(clm.initial_vector(x0, sh), dtype=float)
    atol_v = clm.tolerance_vector(atol, sh)
    instants = sample_instants(sh.discrete, t0, tf)
    bps = sorted({b for b in sh.inset.breakpoints if t0 < b < tf})
    fun = sh.rhs
    jac = sh.jac_discrete if not sh.python else None
    edges = [t0, *(tk for tk, _ in instants if t0 < tk < tf - 1e-12 * max(1.0, abs(tf))), tf]
    acting = dict(instants)
    rows_t, rows_y, rows_u, rows_d = [], [], [], []
    counts = np.zeros(3, dtype=int)
    start = _time.perf_counter()
    for i in range(len(edges) - 1):
        a, b = edges[i], edges[i + 1]
        if round(a, 12) in acting:
            sh.sample(a, y, acting[round(a, 12)])
        last = i == len(edges) - 2
        tol = 1e-12 * max(1.0, abs(b))
        pts = te[(te >= a - tol) & ((te <= b + tol) if last else (te < b - tol))]
        inner = [p for p in pts if a + tol < p < b - tol]
        times = [a, *inner, b]
        tcrit = [c for c in bps if a + tol < c < b - tol]
        Y, msg, cnt = _integrate(fun, jac, y, times, method=method, rtol=rtol, atol=atol_v,
                                 max_step=max_step, tcrit=tcrit)
        if Y is None:
            raise SolverError(
                [f"integration of {clm.name!r} failed between t = {a:.9g} and {b:.9g} s: "
                 f"{msg.strip()}",
                 "try method='Radau' or 'BDF', a tighter rtol/atol, or max_step"],
                time=a, variables=dict(zip(clm.state_names(sh), y.tolist(), strict=False)))
        counts += cnt
        k = 0
        for p in pts:
            if last and p >= b - tol and round(b, 12) in acting:
                sh.sample(b, Y[-1], acting.pop(round(b, 12)))
            if p <= a + tol:
                yp = Y[0]
            elif p >= b - tol:
                yp = Y[-1]
            else:
                k += 1
                yp = Y[k]
            rows_t.append(p)
            rows_y.append(np.asarray(yp, dtype=float))
            rows_u.append(sh.input_row(p, yp))
            rows_d.append(sh.discrete_row())
        y = np.asarray(Y[-1], dtype=float)
    wall = _time.perf_counter() - start
    start = _time.perf_counter()
    res = _assemble(clm, sh, np.array(rows_t), np.array(rows_y), np.array(rows_u),
                    np.array(rows_d))
    rec = SolverRecord(method="odeint" if method is None else str(method), success=True,
                       message=f"{len(edges) - 1} segments", n_steps=int(counts[0]),
                       n_rhs=int(counts[1]), n_jac=int(counts[2]), n_lu=-1, wall_time=wall,
                       output_time=_time.perf_counter() - start, rtol=rtol, atol=atol_v)
    res.solver = rec
    return add_signals(res, clm.closed_loop.assembly.extra_signals)


def _assemble(clm, sh: _Shell, t, Y, U, D) -> SimulationResult:
    model = clm.model
    n = len(t)
    Xf = np.hstack([Y[:, : sh.nc], np.zeros((n, sh.n_full - sh.nc))])
    U = U.reshape(n, -1)
    model._warm.to_namespace()  # the grid's scalar solves start from the run's last solutions
    Z = model.algebraic_on_grid(t, Xf, U)
    out = model.outputs_on_grid(t, Xf, U, Z)
    data: dict[str, np.ndarray] = {}
    info: dict[str, VariableInfo] = {}
    states = []
    for i, s in enumerate(clm.closed_loop.equations.states):
        data[s.name] = Y[:, i].copy()
        info[s.name] = VariableInfo(s.name, "state", s.unit, s.element, s.variable)
        states.append(s.name)
    for b in sh.python:
        lo, _ = sh.py_offsets[b.name]
        for j, sn in enumerate(b.state_names):
            nm = f"{b.name}.{sn}"
            data[nm] = Y[:, lo + j].copy()
            info[nm] = VariableInfo(nm, "state", "", b.name, "block")
            states.append(nm)
    k = 0
    for b in sh.discrete:
        for sn in b.state_names:
            nm = f"{b.name}.{sn}"
            data[nm] = D[:, k].copy() if D.size else np.zeros(n)
            info[nm] = VariableInfo(nm, "state", "", b.name, "discrete")
            k += 1
    for j, zn in enumerate(model.algebraic):
        data[zn] = Z[:, j].copy()
        info[zn] = VariableInfo(zn, "algebraic")
    names_u = [*model.inputs, *model.input_derivatives]
    for j, un in enumerate(names_u):
        data[un] = U[:, j].copy()
        info[un] = VariableInfo(un, "input")
    for o in model.output_info:
        nm = o.symbol.name
        if nm not in data:
            data[nm] = out[nm]
        info.setdefault(nm, VariableInfo(nm, "output", o.unit, o.element, o.variable, o.port))
    return SimulationResult(t=t, data=data, info=info, solver=None,  # type: ignore[arg-type]
                            model_name=clm.name, states=tuple(states), inputs=tuple(names_u),
                            algebraic=model.algebraic, outputs=model.outputs,
                            parameters=model.parameters)
