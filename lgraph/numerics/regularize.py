"""Regularise square-root laws for numerics.

An orifice ``Q = G sign(dp) sqrt(|dp|)`` has ``dQ/d dp = G/(2 sqrt(|dp|))``, infinite when the
flow reverses: stiff solvers then see an infinite Jacobian entry and Newton on a bridge node
oscillates around the root. :func:`regularize` replaces every

- ``signed_sqrt(a)`` and
- the literal product ``sign(a) * sqrt(Abs(a))`` (in either sign of ``a``)

by ``reg_signed_sqrt(a, delta)`` (see :mod:`lgraph.expressions.functions`): exact for ``|a| >=
delta``,
a C2 odd quintic below, strictly monotone, with finite slope ``45/(32 sqrt(delta))`` at zero.

Default transition ``delta = 1e3`` Pa (10 mbar). Reasons: it is below 0.1 % of any working
pressure of fluid power (1 to 35 MPa) and below the resolution of industrial pressure sensors
(0.1 % of a 10 MPa range is 1e4 Pa), so results above the band are exact and results in it
differ from the exact law by less than ``0.18 G sqrt(delta)`` (for the G761 valve at full
opening 5e-6 m^3/s, 1.7 % of its rated flow, and only while a land sees less than 10 mbar);
and the laminar conductance it introduces, ``1.41 G/sqrt(delta)``, gives chamber eigenvalues
of about -6e4 1/s for that valve on a 0.13 nl/Pa chamber, inside the band the stiff solver handles
anyway (a 1 Pa transition would put them near -2e6 1/s). The argument of the square root is
whatever the law says; for non-hydraulic uses pass a ``transition`` in the argument's units.

Constant factors are taken out of the argument first, with the exact identity
``signed_sqrt(c*a) = sign(c) sqrt(|c|) signed_sqrt(a)`` for ``c`` made of parameters and numbers:
the core writes an inverted pipe law ``dp = C_R Q|Q|`` as ``Q = signed_sqrt(dp/C_R)``, and the
transition must apply to the pressure drop ``dp``, not to ``dp/C_R``.
"""

from __future__ import annotations

import sympy as sp

from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt
from lgraph.expressions.parser import ValueProblem, parse_value

__all__ = ["DEFAULT_TRANSITION", "regularize"]

#: Default transition of the regularised square root, in the units of its argument (Pa).
DEFAULT_TRANSITION = 1.0e3


def _same_or_negated(a: sp.Expr, b: sp.Expr) -> int:
    """+1 if ``a == b``, -1 if ``a == -b``, 0 otherwise."""
    if a == b:
        return 1
    if a == -b or sp.expand(a + b) == 0:
        return -1
    return 0


def _reg(a: sp.Expr, delta, constants: frozenset) -> sp.Expr:
    """``reg_signed_sqrt`` of ``a`` with constant factors taken out exactly."""
    if constants and a.is_Mul:
        c = sp.Mul(*(f for f in a.args if f.free_symbols <= constants))
        if c != 1:
            rest = sp.Mul(*(f for f in a.args if not f.free_symbols <= constants))
            if rest.free_symbols:
                return sp.sign(c) * sp.sqrt(sp.Abs(c)) * reg_signed_sqrt(rest, delta)
    return reg_signed_sqrt(a, delta)


def _regularize_mul(e: sp.Mul, delta, constants: frozenset = frozenset()) -> sp.Expr:
    args = list(e.args)
    signs = [i for i, a in enumerate(args) if isinstance(a, sp.sign)]
    if not signs:
        return e
    changed = False
    for i in signs:
        a = args[i].args[0]
        for j, f in enumerate(args):
            if j == i or f is None or not f.is_Pow or f.exp != sp.S.Half:
                continue
            if not isinstance(f.base, sp.Abs):
                continue
            s = _same_or_negated(a, f.base.args[0])
            if s:
                args[i] = _reg(a, delta, constants)
                args[j] = None
                changed = True
                break
    if not changed:
        return e
    return sp.Mul(*(a for a in args if a is not None))


def regularize(
    expr: sp.Expr,
    transition: float | sp.Expr = DEFAULT_TRANSITION,
    constants=(),
) -> sp.Expr:
    """Replace exact signed square roots in ``expr`` by :class:`reg_signed_sqrt`.

    Parameters
    ----------
    expr : sympy.Expr
    transition : float or sympy.Expr
        ``delta``, the half-width of the laminar band, in the units of the root's argument
        (after constant factors are taken out).
    constants : iterable of sympy.Symbol
        Symbols that are constants (parameters): factors made of them are taken out of the
        argument before the transition applies.

    Examples
    --------
    >>> import sympy as sp
    >>> G, p = sp.symbols("G p")
    >>> regularize(G*sp.sign(p)*sp.sqrt(sp.Abs(p)), 100)
    G*reg_signed_sqrt(p, 100)
    """
    try:
        delta = parse_value(transition)
    except ValueProblem as exc:
        raise ValueError(f"the regularisation transition: {exc}") from None
    if delta.is_number and not delta.is_positive:
        raise ValueError(f"the regularisation transition must be > 0, got {transition}")
    memo: dict[sp.Basic, sp.Basic] = {}
    consts = frozenset(constants)

    def walk(e):
        if e.is_Atom:
            return e
        hit = memo.get(e)
        if hit is not None:
            return hit
        args = [walk(a) for a in e.args]
        new = e.func(*args) if any(a is not b for a, b in zip(args, e.args, strict=True)) else e
        if isinstance(new, signed_sqrt):
            new = _reg(new.args[0], delta, consts)
        elif new.is_Mul:
            new = _regularize_mul(new, delta, consts)
        memo[e] = new
        return new

    return walk(parse_value(expr))
