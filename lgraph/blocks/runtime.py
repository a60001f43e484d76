"""Simulation of closed loops with discrete or Python blocks (the numeric shell).

The compiled :class:`~lgraph.numerics.NumericModel` holds the continuous closed loop. Its inputs
that are outputs of discrete blocks (held) or of Python blocks are mutable signals set here; its
extra pseudo-states ``probe:<block>.<input>`` have the shell blocks' input signals as
right-hand sides, so one call of the compiled right-hand side gives both the state derivatives
and every shell input (no separate output evaluation).

Integration is :func:`lgraph.numerics.simulate.integrate`, the driver :func:`simulate` uses,
segment by segment between sample instants (LSODA via :func:`scipy.integrate.odeint` by
default, with the analytic Jacobian unless Python blocks are present, or any
:func:`scipy.integrate.solve_ivp` method), with the same failure reports. At a sample instant
the acting discrete blocks sample their inputs, update their held outputs (zero-order hold)
and states, in signal order; the integration restarts from there. Results are
right-continuous: a point at a sample instant shows the new held values.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lgraph.numerics.errors import InputError, SimulationError
from lgraph.numerics.result import SimulationResult, SolverRecord, VariableInfo
from lgraph.numerics.signals import InputSet, as_signal
from lgraph.numerics.sim_progress import check_option, tracked
from lgraph.numerics.simulate import integrate, time_grid

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

__all__ = ["add_signals", "run_shell", "sample_instants"]

class Slot:
    """A mutable signal (held or Python-block output) for the compiled model's InputSet."""

    __slots__ = ("v",)

    def __init__(self, v: float = 0.0):
        self.v = v

    def value(self, t: float) -> float:
        return self.v

    def derivative(self, t: float) -> float:  # pragma: no cover - never requested
        return 0.0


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


def add_signals(res: SimulationResult, signals: Mapping,
                units: Mapping[str, str] | None = None) -> SimulationResult:
    """``res`` with columns for numeric-source outputs that the model itself does not use (of
    ``units[name]`` where known): a new result (``res`` itself when there are none)."""
    data, info = {}, {}
    for sym, sig in signals.items():
        src = getattr(sig, "source", None)
        if src is not None and hasattr(src, "evaluate"):
            vals = np.asarray(src.evaluate(res.t, sig.order), dtype=float)
        else:  # pragma: no cover - every numeric source has evaluate()
            vals = np.array([sig.value(float(v)) for v in res.t])
        data[sym.name] = vals
        info[sym.name] = VariableInfo(sym.name, "output", (units or {}).get(sym.name, ""),
                                      str(sym.name).split(".")[0])
    return res.with_signals(data, info) if data else res


def _generations(graph: nx.DiGraph, blocks: list) -> list[list]:
    import networkx as nx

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
        self.run = model.new_run()  # this run's own warm starts
        self.fun_c, self.jac_c = self.run.ode_functions(self.inset)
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
        J = self.jac_c(t, self.full(y))
        if hasattr(J, "toarray"):  # a plant compiled sparse: its Jacobian is scipy.sparse
            J = J.toarray()
        J = np.asarray(J, dtype=float).reshape(self.n_full, self.n_full)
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


def _compiled_segment(clm, sh: _Shell, atol_v, options: dict, engine: str = "compiled"):
    """The compiled engine's segment solver for this run and its module, or None (with the
    one-line note) where it cannot take it."""
    from lgraph.numerics.compiled import engine_module

    compiled = engine_module(engine)
    held = tuple(k for k, s in enumerate(sh.inset.signals) if isinstance(s, Slot))
    why = compiled.unsupported(clm.model, sh.inset, held=held, **options)
    if sh.python:
        why.append(f"closed loop {clm.name!r} has Python blocks")
    if why:
        compiled.note(why, engine=engine)
        return None
    from lgraph.numerics.compiled import KernelError

    try:
        cr = compiled.prepare(clm.model, sh.inset, atol_v, integrated=sh.nc, held=held)
    except KernelError as exc:  # no kernel for these inputs: today's path, noted
        compiled.note([str(exc)], engine=engine)
        return None
    step = {k: options[k] for k in ("max_step", "first_step", "jacobian")}
    D = cr.data(clm.model, sh.run, atol_v, inputs=sh.inset, **step)
    return compiled.shell_segment(cr, D, [(k, sh.inset.signals[k]) for k in held]), cr, D


def run_shell(clm, t_span, *, x0, inputs, t_eval, method, rtol, atol, max_step,
              first_step=None, jacobian: bool = True,
              progress: bool | None = None, engine: str = "scipy") -> SimulationResult:
    """Simulate a closed loop with discrete or Python blocks (see the module notes);
    ``engine="compiled"``: each segment by the compiled engine
    (:mod:`lgraph.numerics.compiled`), the sampling in Python between segments."""
    check_option(progress)
    sh = _Shell(clm, inputs)
    t0, tf, te = time_grid(t_span, t_eval)
    y = np.array(clm.initial_vector(x0, sh), dtype=float)
    atol_v = clm.tolerance_vector(atol, sh)
    segment = made = None
    if engine in ("compiled", "cvode"):
        made = _compiled_segment(clm, sh, atol_v, dict(
            method=method, max_step=max_step, first_step=first_step, jacobian=jacobian),
            engine)
        segment = None if made is None else made[0]
    elif engine != "scipy":
        raise InputError(f"engine={engine!r}: use 'scipy' (the default), 'compiled' or "
                         "'cvode'")
    acting = dict(sample_instants(sh.discrete, t0, tf))
    keys = sorted(acting)
    rows_u, rows_d = [], []

    def at_instant(t: float, yk):
        k = round(t, 12)
        if k not in acting:  # the driver's edge within rounding of an instant
            k = min(keys, key=lambda v: abs(v - t))
        sh.sample(t, yk, acting[k])

    def at_output(t: float, yk) -> None:
        rows_u.append(sh.input_row(t, yk))
        rows_d.append(sh.discrete_row())

    start = _time.perf_counter()
    try:
        with tracked(sh.rhs, te, progress=progress,
                     description=f"simulating {clm.name!r} to t = {tf:g} s") as rhs:
            Y, rec = integrate(rhs, sh.jac_discrete if jacobian and not sh.python else None,
                               y, te, t_span=(t0, tf), method=method, rtol=rtol,
                               atol=atol_v, max_step=max_step, first_step=first_step,
                               breakpoints=sh.inset.breakpoints, instants=keys,
                               at_instant=at_instant, at_output=at_output,
                               names=clm.state_names(sh), segment=segment)
    except Exception as exc:
        from lgraph.numerics.compiled import HandBack

        if not isinstance(exc, HandBack):
            raise
        res = run_shell(clm, t_span, x0=x0, inputs=inputs, t_eval=t_eval, method=method,
                        rtol=rtol, atol=atol, max_step=max_step, first_step=first_step,
                        jacobian=jacobian, progress=progress)
        message = (f"{res.solver.message}; the {engine} engine handed the run to odeint: "
                   f"{exc.args[0]}")
        return replace(res, solver=replace(res.solver, message=message))
    wall = _time.perf_counter() - start
    if made is not None:
        _, cr, D = made
        counts = cr.record(D, rec["n_rhs"])
        rec.update({k: counts[k] for k in ("method", "n_steps", "n_jac", "n_lu")})
    start = _time.perf_counter()
    res = _assemble(clm, sh, np.asarray(te, dtype=float), Y, np.array(rows_u),
                    np.array(rows_d))
    segments = rec.pop("segments")
    rec["message"] = f"{rec['message']}; {segments} segments"
    res = replace(res, solver=SolverRecord(**rec, wall_time=wall,
                                           output_time=_time.perf_counter() - start,
                                           rtol=rtol, atol=atol_v))
    asm = clm.closed_loop.assembly
    return add_signals(res, asm.extra_signals, asm.units)


def _assemble(clm, sh: _Shell, t, Y, U, D) -> SimulationResult:
    model = clm.model
    n = len(t)
    Xf = np.hstack([Y[:, : sh.nc], np.zeros((n, sh.n_full - sh.nc))])
    U = U.reshape(n, -1)
    Z = sh.run.algebraic_on_grid(t, Xf, U)  # scalar solves from the run's last solutions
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
        info[zn] = VariableInfo(zn, "algebraic", clm.closed_loop.assembly.units.get(zn, ""))
    names_u = [*model.inputs, *model.input_derivatives]
    for j, un in enumerate(names_u):
        data[un] = U[:, j].copy()
        info[un] = VariableInfo(un, "input", clm.closed_loop.assembly.units.get(un, ""))
    for o in model.output_info:
        nm = o.symbol.name
        if nm not in data:
            data[nm] = out[nm]
        info.setdefault(nm, VariableInfo(nm, "output", o.unit, o.element, o.variable, o.port))
    return SimulationResult(t=t, data=data, info=info, solver=None,  # type: ignore[arg-type]
                            model_name=clm.name, states=tuple(states), inputs=tuple(names_u),
                            algebraic=model.algebraic, outputs=model.outputs,
                            parameters=model.parameters)
