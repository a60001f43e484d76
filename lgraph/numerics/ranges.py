"""Range constraints checked along a run (a chamber volume that must stay positive)."""

from __future__ import annotations

from collections.abc import Set
from typing import Any

__all__ = ["constraint_functions"]


def constraint_functions(spec, parameters: Set[str]) -> tuple[Any, ...]:
    """Constraints of ``spec``'s equations that depend on the run (states, inputs, time), each
    as ``(constraint, variable names, numpy function of them)``; built once per spec."""
    hit = spec.cache.get("constraints")
    if hit is None:
        import sympy as sp

        out = []
        for c in spec.equations.constraints:
            names = sorted(s.name for s in c.expr.free_symbols)
            if not names or set(names) <= parameters:
                continue  # constant: checked when the parameters were given
            args = [sp.Symbol(n) for n in names]
            out.append((c, names, sp.lambdify(args, c.expr.xreplace(
                {s: sp.Symbol(s.name) for s in c.expr.free_symbols}), "numpy")))
        hit = spec.cache.setdefault("constraints", tuple(out))
    return hit
