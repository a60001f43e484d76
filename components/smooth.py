"""Smooth (or exact piecewise) switching functions used by component laws.

With a width ``eps`` the functions are analytic (``tanh`` based), so that Jacobians exist
everywhere; with ``eps=None`` they are the exact piecewise functions (``Max``/``Min``/
``Heaviside``) for symbolic work.

``ramp(x, eps)``
    ``max(x, 0)``; smooth form ``x (1 + tanh(x/eps))/2``: zero and slope 1/2 at ``x = 0``,
    relative error below ``exp(-2|x|/eps)`` away from zero.
``clip(x, lo, hi, eps)``
    ``min(max(x, lo), hi)``; smooth form ``x - ramp(x - hi) + ramp(lo - x)``.
``step(x, eps)``
    ``Heaviside(x)``; smooth form ``(1 + tanh(x/eps))/2``.
``opening(x, start, span)``
    A smooth valve opening fraction that rises from 2 % at ``x = start`` to 98 % at
    ``x = start + span``: ``(1 + tanh(4 (x - start)/span - 2))/2``.

Examples
--------
>>> import sympy as sp

from lgraph import parse_value
>>> x = sp.Symbol("x")
>>> ramp(x)
Max(0, x)
>>> float(ramp(1.0, 0.01))
1.0
>>> round(float(opening(10.0, 0.0, 10.0)), 3)
0.982
"""

from __future__ import annotations

import sympy as sp

from lgraph import parse_value

__all__ = ["clip", "opening", "ramp", "step"]


def ramp(x, eps=None) -> sp.Expr:
    """``max(x, 0)``, smooth when ``eps`` is given (see the module docstring)."""
    x = parse_value(x)
    if eps is None:
        return sp.Max(x, 0)
    return x * (1 + sp.tanh(x / eps)) / 2


def clip(x, lo, hi, eps=None) -> sp.Expr:
    """``min(max(x, lo), hi)``, smooth when ``eps`` is given."""
    x = parse_value(x)
    if eps is None:
        return sp.Min(sp.Max(x, lo), hi)
    return x - ramp(x - hi, eps) + ramp(lo - x, eps)


def step(x, eps=None) -> sp.Expr:
    """``Heaviside(x)`` (1/2 at 0), smooth when ``eps`` is given."""
    x = parse_value(x)
    if eps is None:
        return sp.Heaviside(x, sp.S.Half)
    return (1 + sp.tanh(x / eps)) / 2


def opening(x, start, span) -> sp.Expr:
    """Smooth opening fraction: 2 % at ``start``, 50 % at ``start + span/2``, 98 % at
    ``start + span``."""
    x = parse_value(x)
    return (1 + sp.tanh(4 * (x - start) / span - 2)) / 2
