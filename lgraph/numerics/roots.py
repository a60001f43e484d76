"""Closed-form root of a node balance with two signed square-root laws.

A node joined by two orifices (a servovalve bridge node, two orifices in series) gives the
scalar block residual

    r(z) = c0 + a1 phi(s1 z + b1) + a2 phi(s2 z + b2),    phi(y) = sign(y) sqrt(|y|),

with ``a1, a2, b1, b2, c0, s1, s2`` independent of the unknown ``z`` (``s1, s2`` nonzero). When
both laws push the same way (``a1 s1`` and ``a2 s2`` of one sign) ``r`` is strictly monotone
and has one root. Where the signs ``g_k`` of ``y_k`` are fixed, ``w_k = sqrt(g_k y_k)`` obey
one linear and one quadratic relation, so ``w1`` is the root of a quadratic, taken in the
cancellation-free form. The signs come from the warm start and are checked; if they do not fit,
``r`` at the two kinks ``y_k = 0`` decides them.

:func:`two_root_form` recognises such a residual symbolically; the generated right-hand side
then starts its Newton iteration from :func:`two_root`, and the iteration usually ends at its
first residual test: the start is the root to rounding for the exact law and for a regularised
law outside its laminar band (about 1e-9 relative when one conductance is 1e-7 of the other,
where the quadratic is nearly a double root); inside the band Newton finishes from there.
"""

from __future__ import annotations

import math

import sympy as sp

from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt

__all__ = ["two_root", "two_root_form"]

_sqrt = math.sqrt


def two_root_form(residual: sp.Expr, z: sp.Symbol) -> list[sp.Expr] | None:
    """``[c0, a1, s1, b1, a2, s2, b2]`` if ``residual`` has the two-root form in ``z``.

    Examples
    --------
    >>> import sympy as sp
    >>> from lgraph.expressions.functions import signed_sqrt
    >>> z, q, p, g = sp.symbols("z q p g")
    >>> c0, *laws = two_root_form(q - g*signed_sqrt(z) - 2*signed_sqrt(p - z), z)
    >>> c0, sorted([tuple(laws[:3]), tuple(laws[3:])], key=str)
    (q, [(-2, -1, p), (-g, 1, 0)])
    """
    c0: list[sp.Expr] = []
    laws: dict[sp.Expr, list[sp.Expr]] = {}  # root function -> coefficients (in order)
    pending = list(sp.Add.make_args(residual))
    expanded = False
    while pending:
        term = pending.pop(0)
        if z not in term.free_symbols:
            c0.append(term)
            continue
        roots = [f for f in sp.Mul.make_args(term) if isinstance(f, signed_sqrt | reg_signed_sqrt)]
        coeff = term / roots[0] if len(roots) == 1 else None
        if coeff is None or z in coeff.free_symbols:
            if expanded or not term.is_Mul:
                return None
            pending = list(sp.Add.make_args(sp.expand_mul(term))) + pending
            expanded = True
            continue
        laws.setdefault(roots[0], []).append(coeff)
    if len(laws) != 2:
        return None
    out: list[sp.Expr] = [sp.Add(*c0)]
    for root, coeffs in laws.items():
        arg = root.args[0]
        slope = sp.diff(arg, z)
        rest = sp.expand(arg - slope * z)
        if z in slope.free_symbols or z in rest.free_symbols or slope.is_zero:
            return None
        out += [sp.Add(*coeffs), slope, rest]
    return out


def _phi(y: float) -> float:
    return _sqrt(y) if y >= 0.0 else -_sqrt(-y)


def two_root(c0: float, a1: float, s1: float, b1: float, a2: float, s2: float, b2: float,
             z_warm: float) -> float:
    """The root of ``c0 + a1 phi(s1 z + b1) + a2 phi(s2 z + b2)``, or ``z_warm`` when the
    closed form does not apply (not monotone, non-finite data, no consistent root).

    Examples
    --------
    Two equal orifices in series from 4 to 0: the middle node sits at 2.

    >>> round(two_root(0.0, 1.0, -1.0, 4.0, -1.0, 1.0, 0.0, 0.0), 12)
    2.0
    """
    m1, m2 = a1 * s1, a2 * s2
    if not m1 * m2 > 0.0:  # a law is off (or the data are not finite)
        return _one_law(c0, a1, s1, b1, a2, s2, b2, z_warm)
    # sign pattern of (y1, y2) at the warm start, then (if it does not fit) from the kinks
    g1 = 1.0 if s1 * z_warm + b1 >= 0.0 else -1.0
    g2 = 1.0 if s2 * z_warm + b2 >= 0.0 else -1.0
    k = s2 / s1
    for attempt in (0, 1):
        A1, A2 = a1 * g1, a2 * g2
        qa = A1 * A1 - g1 * g2 * k * A2 * A2
        qb = 2.0 * c0 * A1
        qc = c0 * c0 - g2 * (b2 - k * b1) * A2 * A2
        d = qb * qb - 4.0 * qa * qc
        if d >= 0.0:
            q = -0.5 * (qb + _sqrt(d)) if qb >= 0.0 else -0.5 * (qb - _sqrt(d))
            for w in (qc / q if q != 0.0 else -1.0, q / qa if qa != 0.0 else -1.0):
                if w >= 0.0 and -(c0 + A1 * w) / A2 >= 0.0:
                    z = (g1 * w * w - b1) / s1
                    if g1 * (s1 * z + b1) >= 0.0 and g2 * (s2 * z + b2) >= 0.0:
                        return z
        if attempt:
            break
        kind, g1, g2 = _kink_signs(c0, a1, s1, b1, a2, s2, b2, m1)
        if kind == 0:
            return z_warm
        if kind == 1:
            return g1
    return z_warm


def _kink_signs(c0, a1, s1, b1, a2, s2, b2, m1):
    """``(2, g1, g2)``: the signs from the residual at the kinks ``y_k = 0`` (``r`` rises with
    ``z`` if ``m1 > 0``; the root lies above a kink where ``r`` has the sign opposite to the
    slope); ``(1, z, z)`` if a kink is the root; ``(0, nan, nan)`` for non-finite values."""
    p1, p2 = -b1 / s1, -b2 / s2
    r1 = c0 + a2 * _phi(s2 * p1 + b2)
    r2 = c0 + a1 * _phi(s1 * p2 + b1)
    if not (math.isfinite(r1) and math.isfinite(r2)):
        return 0, math.nan, math.nan
    if r1 == 0.0:
        return 1, p1, p1
    if r2 == 0.0:
        return 1, p2, p2
    up = m1 > 0.0
    return (2, math.copysign(1.0, s1) * (1.0 if (r1 < 0.0) == up else -1.0),
            math.copysign(1.0, s2) * (1.0 if (r2 < 0.0) == up else -1.0))


def _one_law(c0, a1, s1, b1, a2, s2, b2, z_warm):
    """Invert the one law that depends on ``z`` (a closed valve land, or a law whose slope
    ``s`` is zero and which is then a constant), else keep ``z_warm``."""
    on1, on2 = a1 * s1 != 0.0, a2 * s2 != 0.0
    if on1 == on2:
        return z_warm
    c = c0 + (a1 * _phi(b1) if s1 == 0.0 else 0.0) + (a2 * _phi(b2) if s2 == 0.0 else 0.0)
    a, s, b = (a1, s1, b1) if on1 else (a2, s2, b2)
    v = -c / a
    z = (v * abs(v) - b) / s
    return z if math.isfinite(z) else z_warm
