"""Error reports of a compiled model at one point: what is non-finite, the states, inputs
and last algebraic solution there, and what to check.

The functions take the model (``self``) and use its public names only; the generated code
calls :func:`nonfinite_rhs` and :func:`nonfinite_jac` (bound to the model) with the run's warm
starts ``W``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from lgraph.numerics.errors import NonFiniteError

__all__ = ["math_error", "nonfinite_jac", "nonfinite_rhs", "point_report"]


def _fmt(names: Sequence[str], values: Sequence[float], limit: int = 24) -> str:
    items = [f"{n} = {v:.6g}" for n, v in zip(names, values, strict=False)]
    if len(items) > limit:
        items = [*items[:limit], f"... ({len(items) - limit} more)"]
    return ", ".join(items)


def point_report(self, t, x, u, warm=None) -> list[str]:
    lines = ["states: " + _fmt(self.states, x)]
    names = [*self.inputs, *self.input_derivatives]
    if names:
        lines.append("inputs: " + _fmt(names, u))
    nz = len(self.algebraic)
    if warm is None or not nz:
        return lines
    try:
        flat = [float(v) for v in warm[:nz]]
        lines.append("algebraic (last solve): " + _fmt(self.algebraic, flat))
        with np.errstate(all="ignore"):
            y = self.outputs_on_grid(np.array([t]), np.array([x]), np.array([u]),
                                     np.array([flat]))
        bad = {k: float(v[0]) for k, v in y.items() if not np.isfinite(v[0])}
        if bad:
            lines.append("non-finite element variables: " + _fmt(list(bad), list(bad.values())))
    except Exception:
        pass
    return lines

def nonfinite_rhs(self, t, x, u, vals, W=None):
    bad = [(f"d{n}/dt", v) for n, v in zip(self.states, vals, strict=True)
           if not math.isfinite(v)]
    badx = [(n, v) for n, v in zip(self.states, x, strict=True) if not math.isfinite(v)]
    lines = [
        f"non-finite right-hand side of {self.name!r} at t = {t:.9g}: "
        + ", ".join(f"{n} = {v}" for n, v in bad)
    ]
    if badx:
        lines.append("non-finite states: " + ", ".join(n for n, _ in badx))
    lines += point_report(self, t, x, u, W)
    lines.append(
        "check parameter values (a zero capacitance or inertance divides by zero) and "
        "inputs; an exact square-root law (regularize=False) has an infinite slope at zero"
    )
    raise NonFiniteError(lines, time=t, variables=dict(bad + badx))

def nonfinite_jac(self, t, x, u, vals, W=None):
    lines = [
        f"non-finite Jacobian of {self.name!r} at t = {t:.9g}",
        *point_report(self, t, x, u, W),
        "an exact square-root law (compile(..., regularize=False)) has an infinite "
        "derivative where its argument is zero: keep the default regularisation",
    ]
    raise NonFiniteError(lines, time=t, variables=dict(zip(self.states, x, strict=True)))

def math_error(self, exc: Exception, t, x, u, where: str, warm=None) -> NonFiniteError:
    """Turn a math exception of generated code into a :class:`NonFiniteError` naming the
    point (and, given a run's warm starts ``warm``, the last algebraic solution)."""
    kind = {
        ZeroDivisionError: "division by zero",
        OverflowError: "overflow",
    }.get(type(exc), str(exc))
    if "math domain error" in str(exc):
        kind = "math domain error (square root, log or power of a negative number)"
    lines = [f"{kind} in {where} of {self.name!r} at t = {float(t):.9g}"]
    lines += point_report(self, float(t), list(x), list(u), warm)
    hint = "check parameters and states that divide (a zero capacitance, volume or mass)"
    if self.regularized:
        lines.append(hint)
    else:
        lines.append(hint + "; exact square-root laws (compile(..., regularize=False)) have "
                     "an infinite slope at zero: keep the default regularisation")
    return NonFiniteError(lines, time=float(t), variables=dict(zip(self.states, x,
                                                                   strict=False)))
