"""Numbers computed from one simulation of a study: standard metrics and user callables.

A metric is a callable ``f(result) -> float`` on a :class:`~lgraph.numerics.SimulationResult`
(any picklable callable: a module-level function or an instance of the classes below, so it
reaches worker processes). The standard ones, by name (:func:`parse_metric` reads them from
text, as ``lgraph sweep --metric`` does):

``rms_error:SIGNAL[:REFERENCE]``
    root mean square of ``SIGNAL - REFERENCE`` over the run, time-weighted (trapezoidal
    integral over the run's duration, so it does not depend on the spacing of the output
    times); ``REFERENCE`` is another signal's name or a number (default 0).
``peak:SIGNAL``
    the largest absolute value of the signal.
``settling_time:SIGNAL``
    time from the start after which the signal stays within 2 % of its total change
    (final minus initial value) around its final value; 0 if it never leaves that band.
``final:SIGNAL``
    the value at the last output time.

Signals are any name a result knows (states, inputs, element variables, block outputs).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lgraph.sweeps.design import SweepError

__all__ = ["KINDS", "Final", "Peak", "RmsError", "SettlingTime", "metric_table", "parse_metric"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.:]*$")


def _signal(result, name: str) -> np.ndarray:
    try:
        return np.asarray(result[name], dtype=float)
    except KeyError:
        raise SweepError(f"metric: the result has no signal {name!r}; it has "
                         f"{', '.join(result.names()[:30])}") from None


@dataclass(frozen=True)
class RmsError:
    """Time-weighted root mean square of ``signal - reference`` (a signal name or a number).

    Examples
    --------
    >>> RmsError("x_p", "x_ref").name
    'rms_error(x_p-x_ref)'
    """

    signal: str
    reference: str | float = 0.0

    @property
    def name(self) -> str:
        ref = self.reference
        if isinstance(ref, str):
            return f"rms_error({self.signal}-{ref})"
        return f"rms_error({self.signal})" if ref == 0 else f"rms_error({self.signal}-{ref:g})"

    def __call__(self, result) -> float:
        e = _signal(result, self.signal)
        ref = self.reference
        e = e - (_signal(result, ref) if isinstance(ref, str) else float(ref))
        t = np.asarray(result.t, dtype=float)
        if len(t) < 2 or t[-1] == t[0]:
            return float(np.sqrt(np.mean(e * e)))
        return float(math.sqrt(np.trapezoid(e * e, t) / (t[-1] - t[0])))


@dataclass(frozen=True)
class Peak:
    """Largest absolute value of a signal."""

    signal: str

    @property
    def name(self) -> str:
        return f"peak({self.signal})"

    def __call__(self, result) -> float:
        return float(np.max(np.abs(_signal(result, self.signal))))


@dataclass(frozen=True)
class SettlingTime:
    """Time (from the start of the run) after which a signal stays within ``band`` times its
    total change around its final value; 0 if it never leaves the band."""

    signal: str
    band: float = 0.02

    @property
    def name(self) -> str:
        return f"settling_time({self.signal})"

    def __call__(self, result) -> float:
        y = _signal(result, self.signal)
        t = np.asarray(result.t, dtype=float)
        final, change = y[-1], abs(y[-1] - y[0])
        tol = self.band * (change if change > 0 else max(abs(final), 1e-300))
        outside = np.nonzero(np.abs(y - final) > tol)[0]
        if outside.size == 0:
            return 0.0
        k = outside[-1]
        return float(t[min(k + 1, len(t) - 1)] - t[0])


@dataclass(frozen=True)
class Final:
    """Value of a signal at the last output time."""

    signal: str

    @property
    def name(self) -> str:
        return f"final({self.signal})"

    def __call__(self, result) -> float:
        return float(_signal(result, self.signal)[-1])


#: Standard metrics by name.
KINDS: dict[str, type] = {"rms_error": RmsError, "peak": Peak, "settling_time": SettlingTime,
                          "final": Final}


def parse_metric(text: str) -> Any:
    """``"KIND:SIGNAL[:REFERENCE]"`` -> the standard metric (see the module docstring).

    Examples
    --------
    >>> parse_metric("rms_error:x_p:0.1")
    RmsError(signal='x_p', reference=0.1)
    >>> parse_metric("peak:P_A").name
    'peak(P_A)'
    """
    kind, _, rest = str(text).strip().partition(":")
    kind = kind.strip().replace(" ", "_").replace("-", "_")
    if kind not in KINDS:
        raise SweepError(f"metric {text!r}: unknown kind {kind!r}; use one of "
                         f"{', '.join(KINDS)}, written KIND:SIGNAL (rms_error:SIGNAL[:REFERENCE])")
    parts = [p.strip() for p in rest.split(":")] if rest else []
    if not parts or not parts[0] or not _NAME.match(parts[0]):
        raise SweepError(f"metric {text!r}: name the signal, e.g. {kind}:x_p")
    if kind == "rms_error" and len(parts) == 2:
        ref: str | float = parts[1]
        try:
            ref = float(parts[1])
        except ValueError:
            if not _NAME.match(parts[1]):
                raise SweepError(f"metric {text!r}: the reference {parts[1]!r} is neither a "
                                 "number nor a signal name") from None
        return RmsError(parts[0], ref)
    if len(parts) != 1:
        raise SweepError(f"metric {text!r}: {kind} takes one signal (KIND:SIGNAL)")
    return KINDS[kind](parts[0])


def metric_table(metrics: Any) -> dict[str, Callable[[Any], float]]:
    """Metrics as ``{column name: callable}`` from a mapping, a sequence of callables or
    names, or one of them. Duplicate names are refused."""
    if metrics is None:
        raise SweepError("metrics: give at least one metric for a model target, e.g. "
                         "metrics=['rms_error:x_p:x_ref'] or {'error': my_function}")
    if isinstance(metrics, Mapping):
        items = [(str(k), parse_metric(v) if isinstance(v, str) else v)
                 for k, v in metrics.items()]
    else:
        seq: Sequence[Any] = [metrics] if isinstance(metrics, str) or callable(metrics) \
            else list(metrics)
        items = []
        for m in seq:
            f = parse_metric(m) if isinstance(m, str) else m
            items.append((str(getattr(f, "name", None) or getattr(f, "__name__", repr(f))), f))
    out: dict[str, Callable[[Any], float]] = {}
    problems = []
    for name, f in items:
        if not callable(f):
            problems.append(f"metric {name!r}: {f!r} is neither a callable nor a metric name")
        elif name in out:
            problems.append(f"metric {name!r} is given twice")
        else:
            out[name] = f
    if not out and not problems:
        problems.append("metrics: give at least one metric")
    if problems:
        raise SweepError(problems)
    return out
