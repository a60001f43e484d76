"""What one point of a study runs: a compiled model, a closed loop or a user function.

Each target is a picklable callable ``target(point) -> {metric: value}``. A compiled target
holds the model compiled once; a point only swaps its parameter vector
(:meth:`~lgraph.numerics.NumericModel.with_parameters` shares the compiled code). The worker
functions at the end receive a target once per process (as pickled bytes, cached by their
hash) and then only points.
"""

from __future__ import annotations

import hashlib
import math
import os
import pickle
import signal
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from lgraph.sweeps.design import SweepError

__all__ = ["CallableTarget", "ClosedLoopTarget", "ModelTarget", "make_target"]

#: Keyword options a model or closed-loop target passes to the simulation.
SIMULATE_OPTIONS = ("x0", "t_eval", "method", "rtol", "atol", "max_step", "first_step")


def _options(options: Mapping[str, Any] | None, allowed=SIMULATE_OPTIONS) -> dict[str, Any]:
    opts = dict(options or {})
    bad = sorted(set(opts) - set(allowed))
    if bad:
        raise SweepError(f"simulate options {bad} are not known; use {', '.join(allowed)} "
                         "(give inputs with inputs=, the time span with t_span=)")
    return opts


class ModelTarget:
    """Simulate a :class:`~lgraph.numerics.NumericModel` at each point and compute metrics.

    A point's names are model parameters (swapped without recompiling) or model inputs
    (constant values replacing those of ``inputs``).
    """

    def __init__(self, model, metrics: Mapping[str, Callable], t_span, inputs=None,
                 options=None):
        self.model, self.metrics, self.t_span = model, dict(metrics), t_span
        self.inputs = dict(inputs or {})
        self.options = _options(options)

    @property
    def description(self) -> str:
        return f"model {self.model.name!r}"

    def fingerprint_fields(self, swept=()) -> dict[str, Any]:
        """What decides a point's result besides its values (see
        :mod:`lgraph.sweeps.fingerprint`): the model's content, its fixed parameter values,
        the time span, the inputs, the simulation options and the metric definitions (the
        ``swept`` names are left out of the values and inputs: each point sets them)."""
        return {"target": self.description, "model": self._content(),
                "values": {k: v for k, v in self._values().items() if k not in swept},
                "t_span": self.t_span,
                "inputs": {k: v for k, v in self.inputs.items() if k not in swept},
                "options": self.options, "metrics": self.metrics}

    def _content(self) -> str:
        from lgraph.sweeps.fingerprint import model_content

        return model_content(self.model)

    def _values(self) -> dict[str, float]:
        return dict(self.model.parameters)

    def check(self, names) -> None:
        params, inputs = set(self.model.parameter_names), set(self.model.inputs)
        unknown = [n for n in names if n not in params and n not in inputs]
        if unknown:
            raise SweepError(f"{', '.join(unknown)}: not parameters or inputs of "
                             f"{self.model.name!r}; parameters: "
                             f"{', '.join(sorted(params)) or 'none'}; inputs: "
                             f"{', '.join(sorted(inputs)) or 'none'}")

    def run(self, point: Mapping[str, float]):
        from lgraph.numerics import simulate

        params = {k: v for k, v in point.items() if k in self.model.parameter_names}
        inputs = {**self.inputs, **{k: v for k, v in point.items() if k in self.model.inputs}}
        return simulate(self.model, self.t_span, inputs=inputs, parameters=params or None,
                        **self.options)

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        res = self.run(point)
        return {k: f(res) for k, f in self.metrics.items()}


class ClosedLoopTarget(ModelTarget):
    """Simulate a :class:`~lgraph.blocks.ClosedLoopModel` at each point (its parameters
    swapped without recompiling, or its external inputs set to constants)."""

    @property
    def description(self) -> str:
        return f"closed loop {self.model.name!r}"

    def _content(self) -> str:
        from lgraph.sweeps.fingerprint import describe, digest, model_content

        shell = self.model.closed_loop.assembly.shell  # discrete and Python blocks
        blocks = [describe(sb.block, 3) for sb in shell]
        return digest(repr((model_content(self.model.model), blocks)))

    def _values(self) -> dict[str, float]:
        return dict(self.model.values)

    def check(self, names) -> None:
        params = set(self.model.closed_loop.parameters)
        inputs = set(self.model.closed_loop.external_inputs)
        unknown = [n for n in names if n not in params and n not in inputs]
        if unknown:
            raise SweepError(f"{', '.join(unknown)}: not parameters or external inputs of the "
                             f"closed loop {self.model.name!r}; parameters: "
                             f"{', '.join(sorted(params)) or 'none'}; inputs: "
                             f"{', '.join(sorted(inputs)) or 'none'}")

    def run(self, point: Mapping[str, float]):
        ext = set(self.model.closed_loop.external_inputs)
        params = {k: v for k, v in point.items() if k not in ext}
        inputs = {**self.inputs, **{k: v for k, v in point.items() if k in ext}}
        model = self.model.with_parameters(params) if params else self.model
        return model.simulate(self.t_span, inputs=inputs or None, **self.options)


class CallableTarget:
    """A user function called with one point's parameters as keyword arguments; it returns
    a mapping of metric names to numbers."""

    def __init__(self, fn: Callable[..., Mapping[str, float]]):
        self.fn = fn

    @property
    def description(self) -> str:
        fn = self.fn
        name = getattr(fn, "__qualname__", None) or type(fn).__qualname__
        return f"function {getattr(fn, '__module__', '?')}.{name}"

    def fingerprint_fields(self, swept=()) -> dict[str, Any]:
        """The function's qualified name and a digest of its code (not the values it reads
        from elsewhere: globals, closures, attributes of a callable object)."""
        from lgraph.sweeps.fingerprint import code_digest

        return {"target": self.description, "model": code_digest(self.fn)}

    def check(self, names) -> None:
        return None

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        out = self.fn(**point)
        if not isinstance(out, Mapping):
            raise SweepError(f"{self.description} returned {type(out).__name__}, not a mapping "
                             "of metric names to numbers")
        return dict(out)


def make_target(target, *, metrics, t_span, inputs, options):
    """The target object for :func:`lgraph.sweep`'s ``target`` argument."""
    from lgraph.blocks import ClosedLoopModel
    from lgraph.numerics import NumericModel
    from lgraph.sweeps.metrics import metric_table

    if isinstance(target, (NumericModel, ClosedLoopModel)):
        kind = "a closed loop" if isinstance(target, ClosedLoopModel) else "a compiled model"
        if t_span is None:
            raise SweepError(f"sweeping {kind} needs t_span= (the simulated time, e.g. 2.0 or "
                             "(0, 2.0))")
        table = metric_table(metrics)
        cls = ClosedLoopTarget if isinstance(target, ClosedLoopModel) else ModelTarget
        return cls(target, table, t_span, inputs, options)
    if isinstance(target, (ModelTarget, CallableTarget)):
        return target
    if callable(target) and not isinstance(target, type):
        given = [k for k, v in (("metrics", metrics), ("t_span", t_span), ("inputs", inputs),
                                ("simulate", options)) if v]
        if given:
            raise SweepError(f"{', '.join(given)}: only for a compiled model or closed loop; a "
                             "function target computes and returns its own metrics")
        return CallableTarget(target)
    raise SweepError(f"sweep target: a NumericModel (lgraph.compile), a ClosedLoopModel "
                     f"(ClosedLoop.compile) or a function of the parameters, got "
                     f"{type(target).__name__}")


# ------------------------------------------------------------------------------- workers
def evaluate(target, point: Mapping[str, float]) -> tuple[str, str, dict[str, float], float]:
    """Run one point: ``(status, error, metrics, wall time)``; a failure is recorded, not
    raised (``KeyboardInterrupt`` and ``SystemExit`` still stop the study)."""
    start = time.perf_counter()
    try:
        values = target(point)
        out, bad = {}, []
        for k, v in values.items():
            try:
                x = float(v)
            except (TypeError, ValueError):
                bad.append(f"{k} = {v!r}")
                continue
            out[str(k)] = x if math.isfinite(x) else math.nan
        if bad:
            raise SweepError(f"metrics are not numbers: {', '.join(bad)}")
        return "ok", "", out, time.perf_counter() - start
    except Exception as exc:
        return "failed", f"{type(exc).__name__}: {exc}", {}, time.perf_counter() - start


def pack(target) -> tuple[str, bytes]:
    """``(token, bytes)`` of a target for worker processes (pickle; cloudpickle for what
    pickle refuses, such as a lambda, when it is installed)."""
    try:
        blob = pickle.dumps(target, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        try:
            import cloudpickle
        except ImportError:
            cloudpickle = None
        if cloudpickle is None:
            raise SweepError(f"the sweep target ({target.description}) cannot be sent to "
                             f"worker processes: {exc}. Define functions and metrics at module "
                             "level, or run in this process with executor='serial'") from exc
        blob = cloudpickle.dumps(target)
    return hashlib.sha256(blob).hexdigest(), blob


_TARGETS: dict[str, Any] = {}


def install(token: str, blob: bytes) -> None:
    """Process-pool initializer: unpickle the target once per worker."""
    if token not in _TARGETS:
        _TARGETS.clear()  # one study per worker at a time
        _TARGETS[token] = pickle.loads(blob)


#: Seconds between a pool worker's checks that the sweep that started it is still alive.
PARENT_POLL = 0.2


def install_worker(token: str, blob: bytes) -> None:
    """Initializer of the sweep's own process pool: :func:`install`, and make the worker
    belong to the sweep. It ignores Ctrl-C (the sweep itself stops it: a Ctrl-C reaches
    every process of the terminal's group), and it exits as soon as the process that
    started it is gone (killed, even by SIGKILL), so no worker outlives its sweep."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="lgraph-sweep-parent").start()
    install(token, blob)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(1)  # the sweep is gone: nobody reads this worker's results


def run_chunk(token: str, blob: bytes | None, names: tuple[str, ...],
              items: list[tuple[int, tuple[float, ...]]]) -> list[tuple]:
    """Worker side: run points ``[(index, values)]``; ``blob`` only when the worker may not
    have the target yet (an executor without an initializer)."""
    if token not in _TARGETS:
        if blob is None:
            raise SweepError("worker has no sweep target (the pool was not initialised)")
        install(token, blob)
    target = _TARGETS[token]
    return [(i, *evaluate(target, dict(zip(names, values, strict=True))))
            for i, values in items]
