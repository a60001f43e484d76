"""Substitution that keeps ``Min``/``Max`` unevaluated (a controller's law inside a limit)."""

from __future__ import annotations

import sympy as sp

__all__ = ["substitute"]


def substitute(expr: sp.Expr, mapping: dict, memo: dict | None = None) -> sp.Expr:
    """``expr`` with ``mapping`` substituted, like ``xreplace``, but ``Min``/``Max`` are rebuilt
    without evaluation: sympy's ``Min``/``Max`` compare their arguments pairwise on
    construction (``factor_terms`` of every difference), which takes minutes when a
    controller's law lands inside a valve's ``Min(i_N, Max(-i_N, i))``. ``memo`` (optional)
    shares rebuilt subtrees between calls."""
    if not mapping:
        return expr
    memo = {} if memo is None else memo

    def rec(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e in mapping:
            out = mapping[e]
        elif not e.args or not isinstance(e, sp.Basic):
            out = e
        else:
            args = tuple(rec(a) for a in e.args)
            if all(a is b for a, b in zip(args, e.args, strict=True)):
                out = e
            elif isinstance(e, sp.Min | sp.Max):
                out = e.func(*args, evaluate=False)
            else:
                out = e.func(*args)
        memo[e] = out
        return out

    return rec(expr if isinstance(expr, sp.Basic) else sp.Number(expr))
