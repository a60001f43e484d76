"""Inputs of a simulation: constants, callables of time, and :class:`Signal` objects.

A *signal* is anything with ``value(t)`` and ``derivative(t)`` methods (the signal blocks of
lgraph provide exact derivatives); it may also have ``breakpoints``, an iterable of times where
it is discontinuous, which the integrator then steps to exactly instead of stumbling over them.

Input derivatives are needed only when the equations contain ``<u>_dot`` symbols (dependent
energy storage driven by a source). For a plain callable the derivative is then the fourth-order
central difference ``(8 (f(t+h) - f(t-h)) - (f(t+2h) - f(t-2h))) / (12 h)`` with
``h = 2e-6 * max(1, |t|)`` s: truncation error ``(w h)^4 / 30`` for a component of angular
frequency ``w`` (below 1e-13 relative up to 1e3 rad/s) and rounding error about ``1e-10 |f|/|f'|``.
Give ``(value, derivative)`` callables or a :class:`Signal` to have exact derivatives (a step
has no derivative a difference can find).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from typing import Protocol, runtime_checkable

from lgraph.numerics.errors import InputError

__all__ = ["Constant", "FunctionSignal", "InputSet", "Signal", "as_signal", "symbolic_form"]

_H = 2e-6


@runtime_checkable
class Signal(Protocol):
    """Protocol of an input signal: its value and its time derivative at ``t``."""

    def value(self, t: float) -> float:  # pragma: no cover - protocol
        """Value at time ``t``."""
        ...

    def derivative(self, t: float) -> float:  # pragma: no cover - protocol
        """Time derivative at ``t``."""
        ...


class Constant:
    """A constant signal."""

    def __init__(self, value: float):
        self.constant = float(value)

    def value(self, t: float) -> float:
        return self.constant

    def derivative(self, t: float) -> float:
        return 0.0

    def __repr__(self) -> str:
        return f"Constant({self.constant!r})"


class FunctionSignal:
    """A signal from a callable ``f(t)``, with an exact or numerical derivative.

    Parameters
    ----------
    f : callable
        ``f(t) -> float``.
    derivative : callable, optional
        ``f'(t)``; if omitted, a central difference with step ``step``.
    step : float, optional
        Differentiation step; default ``2e-6 * max(1, |t|)`` (fourth-order differences).
    breakpoints : iterable of float, optional
        Times where ``f`` is discontinuous.
    """

    def __init__(
        self,
        f: Callable[[float], float],
        derivative: Callable[[float], float] | None = None,
        *,
        step: float | None = None,
        breakpoints: Iterable[float] = (),
    ):
        self.value = f
        self._derivative = derivative
        self.step = step
        self.breakpoints = tuple(float(b) for b in breakpoints)
        if derivative is not None:
            self.derivative = derivative

    def derivative(self, t: float) -> float:
        h = self.step if self.step is not None else _H * max(1.0, abs(t))
        f = self.value
        return (8.0 * (f(t + h) - f(t - h)) - (f(t + 2.0 * h) - f(t - 2.0 * h))) / (12.0 * h)

    def __repr__(self) -> str:
        return f"FunctionSignal({self.value!r})"


def as_signal(spec, name: str = "input") -> Signal:
    """Turn a number, a callable, a ``(value, derivative)`` pair or a Signal into a Signal."""
    if isinstance(spec, bool):
        raise InputError(f"input {name}: {spec!r} is a bool, not a value")
    if isinstance(spec, numbers.Real):
        return Constant(float(spec))
    if hasattr(spec, "is_number") and getattr(spec, "is_number", False):
        return Constant(float(spec))
    if callable(getattr(spec, "value", None)) and callable(getattr(spec, "derivative", None)):
        return spec
    if isinstance(spec, tuple) and len(spec) == 2 and all(callable(f) for f in spec):
        return FunctionSignal(spec[0], spec[1])
    if callable(spec):
        return FunctionSignal(spec)
    raise InputError(
        f"input {name}: cannot use {spec!r}; give a number, a callable of t, a pair "
        "(value(t), derivative(t)) or an object with value(t) and derivative(t) methods"
    )


def symbolic_form(signal):
    """The signal as a sympy expression of time ``t`` (of
    :mod:`lgraph.equations.state_equations`), or ``None`` where it has none (a Python
    callable): a :class:`Constant`, or an object with an ``expr`` attribute that is a sympy
    expression of ``t`` alone (the sources of :mod:`lgraph.blocks.sources`). What the compiled
    engine (:mod:`lgraph.numerics.compiled`) evaluates inside the compiled code.

    Examples
    --------
    >>> symbolic_form(Constant(2.0))
    2.00000000000000
    >>> symbolic_form(FunctionSignal(lambda t: t)) is None
    True
    """
    import sympy as sp

    from lgraph.equations.state_equations import t as T

    if isinstance(signal, Constant):
        return sp.Float(signal.constant)
    expr = getattr(signal, "expr", None)
    if isinstance(expr, sp.Expr) and expr.free_symbols <= {T}:
        return expr
    return None


class InputSet:
    """The inputs of one run, resolved against a model.

    Attributes
    ----------
    signals : list of Signal
        In the model's input order.
    constant : list of float or None
        The input vector if every input is constant.
    breakpoints : list of float
        Discontinuity times of all signals, sorted.
    """

    def __init__(self, model, inputs: Mapping | None):
        names = list(model.inputs)
        given = dict(inputs or {})
        given = {(k.name if hasattr(k, "name") and not isinstance(k, str) else str(k)): v
                 for k, v in given.items()}
        missing = [n for n in names if n not in given]
        unknown = sorted(set(given) - set(names))
        problems = []
        if missing:
            example = ", ".join(f"{n!r}: 0.0" for n in missing)
            problems.append(
                f"inputs without a value: {', '.join(missing)}; give them, e.g. "
                f"inputs={{{example}}} (numbers, callables of t, or signals)"
            )
        if unknown:
            problems.append(
                f"not inputs of {model.name!r}: {', '.join(unknown)} "
                f"(inputs are {', '.join(names) or 'none'})"
            )
        if problems:
            raise InputError(problems)
        self.names = names
        self.signals = [as_signal(given[n], n) for n in names]
        self.derivative_of = list(model.input_derivative_of)
        bps: set[float] = set()
        for s in self.signals:
            for b in getattr(s, "breakpoints", ()) or ():
                if math.isfinite(float(b)):
                    bps.add(float(b))
        self.breakpoints = sorted(bps)
        if all(isinstance(s, Constant) for s in self.signals):
            self.constant = [s.constant for s in self.signals] + [0.0] * len(self.derivative_of)
        else:
            self.constant = None
        fns = [s.value for s in self.signals] + [
            self.signals[i].derivative for i in self.derivative_of
        ]
        self._fns = fns
        if self.constant is not None:
            const = self.constant
            self.vector = lambda t: const  # type: ignore[method-assign]
        else:
            # one small closure per input layout: no loop, no method lookups per call
            env = {f"_f{i}": f for i, f in enumerate(fns)}
            src = "lambda t: [" + ", ".join(f"_f{i}(t)" for i in range(len(fns))) + "]"
            self.vector = eval(src, env)  # type: ignore[method-assign]

    def vector(self, t: float) -> list[float]:
        """Input values, then the needed derivatives, at ``t``."""
        if self.constant is not None:
            return self.constant
        return [float(f(t)) for f in self._fns]

    def values(self, t: float) -> dict[str, float]:
        """Input values by name at ``t``."""
        return {n: float(s.value(t)) for n, s in zip(self.names, self.signals, strict=True)}
