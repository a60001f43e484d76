"""Printed symbols to model expressions; equality at random points of the model."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp
from sympy.functions.elementary.hyperbolic import HyperbolicFunction
from sympy.functions.elementary.trigonometric import TrigonometricFunction

from lgraph import parse_value
from lgraph.equations.assume import Region, under
from lgraph.systems.servo.modelview import ModelView
from lgraph.systems.servo.printed import NOMENCLATURE
from lgraph.systems.servo.reading import (
    TIME_DERIVATIVE,
    NotComparable,
    Printed,
    UnknownSymbol,
    show,
)


@dataclass
class Context:
    view: ModelView
    substitutions: dict[sp.Symbol, sp.Expr]
    branch: tuple[float, float] | None
    definition: Printed | None  # Eq. (19)'s right side, defining K_sv i + K_svo
    notes: list[str] = field(default_factory=list)
    #: The operating region the paper states (``0 < P_1 < P_s``), as sympy inequalities; the
    #: derived expressions are shown under it together with the branch's sign of the current
    region: tuple = ()
    _region: Any = field(default=None, repr=False)


def operating_region(ctx: Context) -> Region | None:
    """The stated region with the branch's sign of the current (None without a stated
    region)."""
    if not ctx.region:
        return None
    if ctx._region is None:
        i = sp.Symbol("i_sv")
        sign = [] if ctx.branch is None else [i > 0 if ctx.branch[1] > 0 else i < 0]
        ctx._region = Region([*ctx.region, *sign])
    return ctx._region


def compact(expr: sp.Expr, ctx: Context) -> sp.Expr:
    """``expr`` in the form that holds in the operating region (``sign(P_1 - P_s)
    sqrt(|P_1 - P_s|)`` becomes ``-sqrt(P_s - P_1)``: :func:`lgraph.equations.assume.under`);
    unchanged without a stated region."""
    region = operating_region(ctx)
    return expr if region is None else under(expr, region)


def meaning_expr(name: str, ctx: Context) -> sp.Expr:
    meaning = NOMENCLATURE.get(name)
    if meaning is None:
        raise UnknownSymbol(name)
    if not meaning.model:
        raise NotComparable(f"{name} is defined by a printed equation")
    return to_model(parse_value(meaning.model), ctx)


def to_model(expr: sp.Expr, ctx: Context) -> sp.Expr:
    """Replace model names (outputs, extra quantities) by their expressions."""
    table = ctx.view.symbols()
    for _ in range(6):
        rep = {}
        for s in expr.free_symbols:
            if s.name not in table:
                raise NotComparable(f"the model has no quantity {s.name!r}")
            if table[s.name] != s:
                rep[s] = table[s.name]
        if not rep:
            break
        expr = expr.xreplace(rep)
    return expr.xreplace(ctx.substitutions)


def resolve(p: Printed, ctx: Context) -> sp.Expr:
    rep: dict[sp.Symbol, sp.Expr] = {}
    for s in p.expr.free_symbols:
        if s in p.apps:
            rep[s] = _application(p.apps[s], ctx)
        elif s.name in ("K_sv", "K_svo"):
            rep[s] = _gain(s.name, ctx)
        else:
            rep[s] = meaning_expr(s.name, ctx)
    return _on_branch(p.expr.xreplace(rep), ctx)


def _application(app: tuple[str, tuple[Any, ...]], ctx: Context) -> sp.Expr:
    name, args = app
    if not args:
        return meaning_expr(name, ctx)
    if name == TIME_DERIVATIVE:
        if len(args) != 1:
            raise NotComparable("d() takes one argument")
        return ctx.view.derivative(resolve(args[0], ctx)).xreplace(ctx.substitutions)
    if name in ("K_sv", "K_svo"):
        value = _gain(name, ctx)
        _check_arguments(name, args, value, ctx)
        return value
    base = meaning_expr(name, ctx)
    i = sp.Symbol("i_sv")
    if len(args) != 1 or i not in base.free_symbols:
        raise NotComparable(f"{name}(...) is not a function of the current in the model")
    return base.xreplace({i: resolve(args[0], ctx)})


K_SV = sp.Symbol("K_sv__gain")


def _gain(name: str, ctx: Context) -> sp.Expr:
    """``K_svo`` from the definition (19), ``K_sv i + K_svo = y``: ``y - K_sv i``, with
    ``K_sv`` kept as a symbol (:func:`close_gain` replaces what does not cancel)."""
    if ctx.definition is None:
        raise NotComparable("K_sv, K_svo need the defining Eq. (19)")
    if name == "K_sv":
        return K_SV
    return resolve(ctx.definition, ctx) - K_SV * sp.Symbol("i_sv")


def close_gain(expr: sp.Expr, ctx: Context) -> sp.Expr:
    """Replace a ``K_sv`` that did not cancel by the slope of the definition (19) in the
    current on the branch; refuse where the definition is not affine in the current."""
    if K_SV not in expr.free_symbols:
        return expr
    if sp.expand(sp.diff(expr, K_SV)) == 0:
        return expr.xreplace({K_SV: 0})
    if ctx.branch is None:
        raise NotComparable("K_sv is a constant gain only on one branch of the current "
                             "(the paper's i_sv > 0 or < 0)")
    i = sp.Symbol("i_sv")
    y = resolve(ctx.definition, ctx)
    slope = sp.diff(y, i)
    if sp.expand(sp.diff(slope, i)) != 0:
        raise NotComparable("the defining Eq. (19) is not affine in the current here")
    return expr.xreplace({K_SV: sp.factor_terms(slope)})


def _check_arguments(name: str, args, value: sp.Expr, ctx: Context) -> None:
    """A printed argument list ``K(a, b, ...)`` must name model variables, and all the state
    variables the derived quantity depends on."""
    named, unknown = set(), []
    for a in args:
        try:
            named |= resolve(a, ctx).free_symbols
        except (UnknownSymbol, NotComparable):
            unknown.append(show(a))
    y = close_gain(value, ctx) if ctx.branch is not None else value
    states = set(ctx.view.equations.state_symbols)
    missing = sorted(s.name for s in (y.free_symbols & states) - named)
    words = []
    if unknown:
        words.append(f"its argument list names {', '.join(unknown)}, not a variable of the model")
    if missing:
        words.append(f"the derived {name} also depends on {', '.join(missing)}")
    if words:
        ctx.notes.append(f"{name}({', '.join(show(a) for a in args)}): " + "; ".join(words))


def _on_branch(expr: sp.Expr, ctx: Context) -> sp.Expr:
    """Resolve ``Min``/``Max`` of the current on the branch (affine pieces: sign tested at
    sample currents of the branch with the nominal parameters)."""
    if ctx.branch is None or not expr.has(sp.Min, sp.Max):
        return expr
    i = sp.Symbol("i_sv")
    lo, hi = ctx.branch
    probes = [lo + (hi - lo) * f for f in (0.01, 0.3, 0.7, 0.99)]
    vals = {sp.Symbol(k): sp.Float(v) for k, v in ctx.view.values.items()}

    known = {i, *vals}
    seen: dict[tuple[sp.Expr, float], float] = {}

    def value(a: sp.Expr, x: float) -> float:
        """``a`` at the current ``x`` (each piece and probe evaluated once: the traversal below
        meets the same pieces again after every replacement)."""
        if (a, x) not in seen:
            seen[a, x] = float(a.xreplace(vals).xreplace({i: x}))
        return seen[a, x]

    def pick(e):
        if not isinstance(e, (sp.Min, sp.Max)) or e.free_symbols - known:
            return None
        args = list(e.args)
        for a in args:
            others = [b for b in args if b is not a]
            ok = True
            for x in probes:
                va = value(a, x)
                for b in others:
                    vb = value(b, x)
                    if (isinstance(e, sp.Min) and va > vb) or (isinstance(e, sp.Max) and va < vb):
                        ok = False
            if ok:
                return a
        return None

    for _ in range(10):
        changed = False
        for node in sp.preorder_traversal(expr):
            choice = pick(node)
            if choice is not None:
                expr = expr.xreplace({node: choice})
                changed = True
                break
        if not changed:
            break
    return expr


def magnitude(e: sp.Expr) -> sp.Expr:
    """The size of the terms that cancel in ``e``: every sum replaced by the sum of the
    absolute values of its terms (the scale of the rounding error of evaluating ``e``)."""
    return e.replace(lambda x: x.is_Add, lambda x: sp.Add(*[size(a) for a in x.args]))


def size(e: sp.Expr) -> sp.Expr:
    """``|e|`` for a numerical scale, left unevaluated: sympy's ``Abs`` otherwise tries to
    settle the sign of the whole expression, about a second of a ``compare-paper`` run for a
    value the scale does not need."""
    return sp.Abs(e, evaluate=False)


def vanishes(diff: sp.Expr, scale: sp.Expr, ctx: Context, seed: int) -> bool:
    """Numerically zero at random points of the model, relative to ``scale`` and to the
    terms that cancel in ``diff``."""
    if diff == 0:
        return True
    scale = scale + magnitude(diff)
    syms = sorted(diff.free_symbols | scale.free_symbols, key=lambda s: s.name)
    f = sp.lambdify(syms, [diff, scale], "numpy")
    keep = {k.name: float(v) for k, v in ctx.substitutions.items() if v.is_number}
    for p in ctx.view.points(6, branch=ctx.branch, seed=seed, keep=keep):
        try:
            with np.errstate(all="ignore"):
                d, s = f(*(p.get(x, ctx.view.values.get(x.name, 1.0)) for x in syms))
        except (ValueError, ZeroDivisionError, KeyError):
            return False
        if not (np.isfinite(d) and np.isfinite(s)):
            return False
        if abs(d) > 1e-9 * max(abs(s), 1e-300):
            return False
    return True


def simplified(e: sp.Expr) -> sp.Expr:
    """A readable form: ``simplify`` for small expressions, common factors pulled out of the
    combined fraction otherwise (``simplify`` takes minutes on the bridge terms)."""
    if e == 0:
        return e
    n = sp.count_ops(e)
    if n <= 25:
        return simplify_opaque(e)
    if n <= 60:
        e = sp.cancel(sp.together(e))
    return sp.factor_terms(e)


def simplify_opaque(e: sp.Expr) -> sp.Expr:
    """``sympy.simplify`` with every trigonometric, hyperbolic, ``Min`` and ``Max`` call
    (``tanh(v_p/v_s)``, ``sin(theta)``, the valve's clipped opening) held as an opaque function
    of the same name, put back afterwards.

    ``simplify``'s ``trigsimp`` is what costs on these terms (Eq. (12)'s ``tanh`` term took
    8 s in a factorisation over the Gaussian rationals), and rebuilding nested ``Min``/``Max``
    while it walks the expression compares their arguments pairwise; the printed equations want
    no identity between two such calls. The stand-in is an undefined function of the same name
    and sort key, so it counts and sorts as the call it stands for and every other step of
    ``simplify`` (argument simplification, sign choices, length comparisons) takes the same
    path. The result is the same expression; its printed form can differ where ``trigsimp``'s
    factorisation would have pulled a sign out (Eq. (12)'s derived line: ``(A_1*P_1 - ...)/M_p``
    instead of ``-(-A_1*P_1 + ...)/M_p``).
    """
    kinds = {type(c) for c in e.atoms(TrigonometricFunction, HyperbolicFunction, sp.Min, sp.Max)}
    if not kinds:
        return sp.simplify(e)
    hold = {k: sp.Function(k.__name__, class_key=_class_key(k)) for k in kinds}
    back = {v: k for k, v in hold.items()}
    held = e.replace(lambda x: type(x) in hold, lambda x: hold[type(x)](*x.args))
    out = sp.simplify(held)
    return out.replace(lambda x: type(x) in back, lambda x: back[type(x)](*x.args))


@functools.cache
def _class_key(kind: type) -> classmethod:
    """The sort key of ``kind``, for a stand-in class (one object per kind, so sympy's cache of
    undefined functions returns the same stand-in each time)."""
    key = kind.class_key()
    return classmethod(lambda cls: key)
