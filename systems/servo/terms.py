"""A printed line against the derived one term by term: the coefficient of each square root.

The paper's Eqs. (20)-(21) are sums of square-root terms (``sqrt(P_s - P_1)``,
``sqrt(P_1)``, ...), each with a coefficient. Once the derived expression is in the same form
(:func:`lgraph.systems.servo.resolve.compact`, under the stated operating region), both sides
are expanded and collected by the square roots of the region's variables; a term agrees when
its two coefficients are equal (their difference simplifies to zero, or vanishes at random
points of the model).
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from lgraph.systems.servo.resolve import (
    Context,
    operating_region,
    simplified,
    size,
    vanishes,
)

__all__ = ["term_by_term"]


def _roots(e: sp.Expr, names: set[sp.Symbol]) -> set[sp.Expr]:
    return {p for p in e.atoms(sp.Pow)
            if p.exp == sp.S.Half and p.base.free_symbols & names}


def _coefficients(e: sp.Expr, roots: list[sp.Expr]) -> dict[sp.Expr, sp.Expr]:
    out = sp.collect(sp.expand(e), roots, evaluate=False)
    return {k: v for k, v in out.items() if v != 0}


def term_by_term(printed: sp.Expr, derived: sp.Expr, ctx: Context,
                 seed: int) -> tuple[list[dict[str, Any]], sp.Expr]:
    """The terms and the derived expression written as their sum.

    Returns
    -------
    terms : list of dict
        Per square-root term of either side: ``term``, the ``printed`` and ``derived``
        coefficients (text) and ``agrees``; the terms without a root under ``term = "1"``.
        Empty without a stated operating region or without square roots of its variables.
    derived : sympy.Expr
        ``derived`` as the sum of its terms, each coefficient in lowest terms (``derived``
        itself when there are no terms).
    """
    region = operating_region(ctx)
    if region is None:
        return [], derived
    names = set(region.symbols)
    roots = sorted(_roots(printed, names) | _roots(derived, names), key=sp.default_sort_key)
    if not roots:
        return [], derived
    cp, cd = _coefficients(printed, roots), _coefficients(derived, roots)
    out, parts = [], []
    for term in [*roots, sp.S.One]:
        a, b = cp.get(term, sp.S.Zero), cd.get(term, sp.S.Zero)
        if a == 0 and b == 0:
            continue
        b = sp.factor(sp.cancel(sp.together(b)))
        diff = a - b
        same = (diff == 0 or sp.cancel(sp.together(diff)) == 0
                or vanishes(diff, size(a) + size(b), ctx, seed))
        out.append({"term": str(term), "printed": str(simplified(a)),
                    "derived": str(b), "agrees": bool(same)})
        parts.append(b * term)
    return out, sp.Add(*parts)
