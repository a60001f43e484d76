"""Hold the paper's printed equations against the derived model, by code.

Each printed line ``left = right`` (:mod:`systems.servo.printed`) is read with the safe
expression parser, every printed symbol is replaced by what it means in the derived model
(:data:`~systems.servo.printed.NOMENCLATURE`), time derivatives ``d(X)`` are taken along the
derived state equations, and the difference is tested: symbolically (simplified) and at random
points of the model (states, current and parameters drawn at random, the algebraic bridge
unknowns solved there). Every term is also checked for units.

A line that does not hold is searched for the smallest change that makes it hold, each tried
on its own and kept only when the difference then vanishes: a symbol used where its inverse
belongs (which also repairs a unit mismatch), one term's sign, one symbol in place of another
of the same unit, a left-hand side that names a variable the model does not have. What is found
is reported as the reason; nothing in this module knows which equations are misprinted.

The paper's stated assumptions are applied as it states them: a parameter set to a value is
substituted (``R_in = oo``: no cross-port leakage); a pressure identity (``P_p = P_s``) selects
the model variant in which it holds (the controller's view: ideal supply, no lines); a sign
condition on the current (``i_sv > 0``) restricts the random points to that branch and resolves
the valve's ``Max``/``Min`` there. ``K_sv`` and ``K_svo`` are defined by Eq. (19); where they
appear elsewhere, ``K_svo`` is replaced by its definition and ``K_sv`` by the derivative of that
definition with respect to the current on the branch (the derivation of Eq. 21 by code).
"""

from __future__ import annotations

import random
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from lgraph import parse_value
from lgraph.dimensions import DimensionError, dimension_problems, format_dimension
from lgraph.dimensions import dimension_of as _dim
from lgraph.expressions import FUNCTIONS

from .printed import NOMENCLATURE, PRINTED, PrintedEquation

__all__ = ["Finding", "ModelView", "compare", "findings_to_json"]

_KNOWN_FUNCTIONS = {*FUNCTIONS, "signed_sqrt", "reg_signed_sqrt", "signed_square"}
_APP = re.compile(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(")
_TIME_DERIVATIVE = "d"


@dataclass(frozen=True)
class Finding:
    """The outcome for one printed equation.

    Attributes
    ----------
    equation : str
        The paper's number.
    status : str
        ``"agrees"``, ``"differs"`` or ``"not comparable"``.
    printed, derived, difference, reason : str
        The printed lines, the derived counterpart, the simplified difference (printed minus
        derived) and, for a difference, what was found to explain it.
    lines : tuple of dict
        Per printed line: ``printed``, ``derived``, ``difference``, ``status``, ``reason``,
        ``units`` (problems found by the units check).
    """

    equation: str
    status: str
    printed: str
    derived: str
    difference: str
    reason: str
    lines: tuple[dict[str, Any], ...] = field(default=(), compare=False)

    def to_dict(self) -> dict[str, str]:
        """The JSON entry of ``lgraph compare-paper``."""
        return {"equation": self.equation, "status": self.status, "printed": self.printed,
                "derived": self.derived, "difference": self.difference, "reason": self.reason}


@dataclass
class ModelView:
    """A derived model as the comparison sees it.

    Attributes
    ----------
    name : str
        ``"full"`` or ``"ideal"`` (supply and return ideal, lines removed).
    equations : lgraph.StateEquations
        Symbolic, with the paper's names.
    extra : mapping
        Model quantities that are not element variables: land conductances ``G_R1`` ...
        ``G_R4``, ``G_PA``, ``G_PB`` as functions of ``i_sv``, node pressures ``P_p``, ``P_T``.
    values : mapping
        A numeric value for every parameter (random points scatter around them).
    ranges : mapping
        Name -> (low, high) for the random states and inputs.
    """

    name: str
    equations: Any
    extra: Mapping[str, sp.Expr]
    values: Mapping[str, float]
    ranges: Mapping[str, tuple[float, float]]
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ symbols
    def symbols(self) -> dict[str, sp.Expr]:
        """Model name -> expression in states, algebraic unknowns, inputs and parameters."""
        if "symbols" not in self._cache:
            eqs = self.equations
            out: dict[str, sp.Expr] = {o.symbol.name: o.expr for o in eqs.outputs}
            for s in (*eqs.state_symbols, *eqs.algebraic_symbols, *eqs.inputs, *eqs.parameters):
                out[s.name] = s
            out.update(self.extra)
            self._cache["symbols"] = out
        return self._cache["symbols"]

    def derivative(self, expr: sp.Expr) -> sp.Expr:
        """Time derivative along the state equations (``expr`` free of algebraic unknowns)."""
        eqs = self.equations
        z = set(eqs.algebraic_symbols)
        if expr.free_symbols & z:
            raise _NotComparable(f"{expr} depends on algebraic unknowns; its derivative is not "
                                 "a state equation")
        return sum((sp.diff(expr, s) * f for s, f in zip(eqs.state_symbols, eqs.rhs,
                                                          strict=True)), sp.S.Zero)

    # ------------------------------------------------------------------ points
    def points(self, n: int, *, branch: tuple[float, float] | None, seed: int,
               keep: Mapping[str, float] = ()) -> list[dict[sp.Symbol, float]]:
        """``n`` random points: states, inputs, parameters, with algebraic unknowns solved."""
        from scipy.optimize import brentq, fsolve

        key = ("points", n, branch, seed, tuple(sorted(keep.items())))
        if key in self._cache:
            return self._cache[key]
        rng = random.Random(seed)
        eqs = self.equations
        pts = []
        while len(pts) < n:
            p: dict[sp.Symbol, float] = {}
            for s in eqs.parameters:
                v = self.values[s.name]
                p[s] = keep.get(s.name, v * rng.uniform(0.7, 1.3) if v else
                                rng.uniform(0.5, 1.5) * self.ranges.get(s.name, (0, 1))[1])
            for s in (*eqs.state_symbols, *eqs.inputs):
                lo, hi = self.ranges[s.name]
                if s.name == "i_sv" and branch is not None:
                    lo, hi = branch
                p[s] = rng.uniform(lo, hi)
            ok = True
            for b, (args, fn) in zip(eqs.algebraic, self._residuals(), strict=True):
                known = [p[a] for a in args]
                if len(b.unknowns) == 1:
                    def f(z, known=known, fn=fn):
                        return fn(z, *known)[0]
                    lo, hi = -1.0, 1.0
                    for _ in range(80):
                        if np.sign(f(lo)) != np.sign(f(hi)):
                            break
                        lo, hi = 2 * lo, 2 * hi
                    else:
                        ok = False
                        break
                    p[b.unknowns[0]] = brentq(f, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=500)
                else:  # pragma: no cover - the servo's blocks are scalar
                    sol = fsolve(lambda v, known=known, fn=fn: fn(*v, *known), [0.0] * b.size)
                    p.update(dict(zip(b.unknowns, sol, strict=True)))
            if ok:
                pts.append(p)
        self._cache[key] = pts
        return pts


    def _residuals(self):
        """Per algebraic block: (other symbols, ``f(unknowns..., others...)``), made once."""
        if "residuals" not in self._cache:
            out = []
            for b in self.equations.algebraic:
                others = sorted(set().union(*(r.free_symbols for r in b.residuals))
                                - set(b.unknowns), key=lambda x: x.name)
                out.append((others, sp.lambdify([*b.unknowns, *others], list(b.residuals),
                                                "numpy")))
            self._cache["residuals"] = out
        return self._cache["residuals"]


class _NotComparable(Exception):
    pass


class _Unknown(Exception):
    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


# ----------------------------------------------------------------------- reading
@dataclass
class _Printed:
    """A printed side read into a sympy expression of printed symbols and applications."""

    expr: sp.Expr
    apps: dict[sp.Symbol, tuple[str, tuple[Any, ...]]]


def _read(text: str) -> _Printed:
    """Parse printed text; ``NAME(args)`` of a printed symbol becomes a placeholder."""
    apps: dict[sp.Symbol, tuple[str, tuple[Any, ...]]] = {}
    out, i = [], 0
    for literal in sorted((k for k in NOMENCLATURE if "(" in k), key=len, reverse=True):
        if literal in text:
            ph = sp.Symbol(f"APP{len(apps)}")
            apps[ph] = (literal, ())
            text = text.replace(literal, ph.name)
    while True:
        m = _APP.search(text, i)
        if m is None:
            out.append(text[i:])
            break
        name = m.group(1)
        if name in _KNOWN_FUNCTIONS:
            out.append(text[i:m.end()])
            i = m.end()
            continue
        depth, j = 1, m.end()
        while depth and j < len(text):
            depth += {"(": 1, ")": -1}.get(text[j], 0)
            j += 1
        args = _split_args(text[m.end():j - 1])
        ph = sp.Symbol(f"APP{len(apps)}")
        apps[ph] = (name, tuple(_read(a) for a in args))
        out.append(text[i:m.start()] + ph.name)
        i = j
    return _Printed(parse_value("".join(out)), apps)


def _split_args(text: str) -> list[str]:
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        depth += {"(": 1, ")": -1}.get(ch, 0)
        cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts if p.strip()]


def _show(p: _Printed) -> str:
    rep = {}
    for ph, (name, args) in p.apps.items():
        if not args:
            rep[ph] = sp.Symbol(name)
        else:
            rep[ph] = sp.Function(name)(*(a.expr.xreplace(_names(a)) for a in args))
    return str(p.expr.xreplace(rep))


def _names(p: _Printed) -> dict:
    return {ph: sp.Symbol(name if not args else f"{name}(...)")
            for ph, (name, args) in p.apps.items()}


# --------------------------------------------------------------------- resolving
@dataclass
class _Context:
    view: ModelView
    substitutions: dict[sp.Symbol, sp.Expr]
    branch: tuple[float, float] | None
    definition: _Printed | None  # Eq. (19)'s right side, defining K_sv i + K_svo
    notes: list[str] = field(default_factory=list)


def _meaning_expr(name: str, ctx: _Context) -> sp.Expr:
    meaning = NOMENCLATURE.get(name)
    if meaning is None:
        raise _Unknown(name)
    if not meaning.model:
        raise _NotComparable(f"{name} is defined by a printed equation")
    return _model(parse_value(meaning.model), ctx)


def _model(expr: sp.Expr, ctx: _Context) -> sp.Expr:
    """Replace model names (outputs, extra quantities) by their expressions."""
    table = ctx.view.symbols()
    for _ in range(6):
        rep = {}
        for s in expr.free_symbols:
            if s.name not in table:
                raise _NotComparable(f"the model has no quantity {s.name!r}")
            if table[s.name] != s:
                rep[s] = table[s.name]
        if not rep:
            break
        expr = expr.xreplace(rep)
    return expr.xreplace(ctx.substitutions)


def _resolve(p: _Printed, ctx: _Context) -> sp.Expr:
    rep: dict[sp.Symbol, sp.Expr] = {}
    for s in p.expr.free_symbols:
        if s in p.apps:
            rep[s] = _application(p.apps[s], ctx)
        elif s.name in ("K_sv", "K_svo"):
            rep[s] = _gain(s.name, ctx)
        else:
            rep[s] = _meaning_expr(s.name, ctx)
    return _on_branch(p.expr.xreplace(rep), ctx)


def _application(app: tuple[str, tuple[Any, ...]], ctx: _Context) -> sp.Expr:
    name, args = app
    if not args:
        return _meaning_expr(name, ctx)
    if name == _TIME_DERIVATIVE:
        if len(args) != 1:
            raise _NotComparable("d() takes one argument")
        return ctx.view.derivative(_resolve(args[0], ctx)).xreplace(ctx.substitutions)
    if name in ("K_sv", "K_svo"):
        value = _gain(name, ctx)
        _check_arguments(name, args, value, ctx)
        return value
    base = _meaning_expr(name, ctx)
    i = sp.Symbol("i_sv")
    if len(args) != 1 or i not in base.free_symbols:
        raise _NotComparable(f"{name}(...) is not a function of the current in the model")
    return base.xreplace({i: _resolve(args[0], ctx)})


_K_SV = sp.Symbol("K_sv__gain")


def _gain(name: str, ctx: _Context) -> sp.Expr:
    """``K_svo`` from the definition (19), ``K_sv i + K_svo = y``: ``y - K_sv i``, with
    ``K_sv`` kept as a symbol (:func:`_close_gain` replaces what does not cancel)."""
    if ctx.definition is None:
        raise _NotComparable("K_sv, K_svo need the defining Eq. (19)")
    if name == "K_sv":
        return _K_SV
    return _resolve(ctx.definition, ctx) - _K_SV * sp.Symbol("i_sv")


def _close_gain(expr: sp.Expr, ctx: _Context) -> sp.Expr:
    """Replace a ``K_sv`` that did not cancel by the slope of the definition (19) in the
    current on the branch; refuse where the definition is not affine in the current."""
    if _K_SV not in expr.free_symbols:
        return expr
    if sp.simplify(sp.diff(expr, _K_SV)) == 0:
        return expr.xreplace({_K_SV: 0})
    if ctx.branch is None:
        raise _NotComparable("K_sv is a constant gain only on one branch of the current "
                             "(the paper's i_sv > 0 or < 0)")
    i = sp.Symbol("i_sv")
    y = _resolve(ctx.definition, ctx)
    slope = sp.diff(y, i)
    if sp.simplify(sp.diff(slope, i)) != 0:
        raise _NotComparable("the defining Eq. (19) is not affine in the current here")
    return expr.xreplace({_K_SV: sp.simplify(slope)})


def _check_arguments(name: str, args, value: sp.Expr, ctx: _Context) -> None:
    """A printed argument list ``K(a, b, ...)`` must name model variables, and all the state
    variables the derived quantity depends on."""
    named, unknown = set(), []
    for a in args:
        try:
            named |= _resolve(a, ctx).free_symbols
        except (_Unknown, _NotComparable):
            unknown.append(_show(a))
    y = _close_gain(value, ctx) if ctx.branch is not None else value
    states = set(ctx.view.equations.state_symbols)
    missing = sorted(s.name for s in (y.free_symbols & states) - named)
    words = []
    if unknown:
        words.append(f"its argument list names {', '.join(unknown)}, not a variable of the model")
    if missing:
        words.append(f"the derived {name} also depends on {', '.join(missing)}")
    if words:
        ctx.notes.append(f"{name}({', '.join(_show(a) for a in args)}): " + "; ".join(words))


def _on_branch(expr: sp.Expr, ctx: _Context) -> sp.Expr:
    """Resolve ``Min``/``Max`` of the current on the branch (affine pieces: sign tested at
    sample currents of the branch with the nominal parameters)."""
    if ctx.branch is None or not expr.has(sp.Min, sp.Max):
        return expr
    i = sp.Symbol("i_sv")
    lo, hi = ctx.branch
    probes = [lo + (hi - lo) * f for f in (0.01, 0.3, 0.7, 0.99)]
    vals = {sp.Symbol(k): sp.Float(v) for k, v in ctx.view.values.items()}

    def pick(e):
        if not isinstance(e, (sp.Min, sp.Max)) or e.free_symbols - {i} - set(vals):
            return None
        args = list(e.args)
        for a in args:
            others = [b for b in args if b is not a]
            ok = True
            for x in probes:
                va = float(a.xreplace(vals).xreplace({i: x}))
                for b in others:
                    vb = float(b.xreplace(vals).xreplace({i: x}))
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


# ------------------------------------------------------------------- comparing
def _vanishes(diff: sp.Expr, scale: sp.Expr, ctx: _Context, seed: int) -> bool:
    """Numerically zero at random points of the model (relative to ``scale``)."""
    if diff == 0:
        return True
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


def _simplified(e: sp.Expr) -> sp.Expr:
    """A readable form: ``simplify`` for small expressions, common factors pulled out of
    the combined fraction otherwise (``simplify`` takes minutes on the bridge terms)."""
    if e == 0:
        return e
    n = sp.count_ops(e)
    if n <= 60:
        return sp.simplify(e)
    if n <= 300:
        e = sp.cancel(sp.together(e))
    return sp.factor_terms(e)


def _units(p: _Printed) -> dict[str, str]:
    out = {}
    for s in p.expr.free_symbols:
        if s in p.apps:
            name, args = p.apps[s]
            if name == _TIME_DERIVATIVE:
                inner = args[0]
                try:
                    out[s.name] = f"({_unit_text(_dim(inner.expr, _units(inner)))})/s"
                except DimensionError:
                    continue
            else:
                out[s.name] = NOMENCLATURE[name].unit if name in NOMENCLATURE else "1"
        elif s.name in NOMENCLATURE:
            out[s.name] = NOMENCLATURE[s.name].unit
    return out


def _unit_text(dim) -> str:
    names = {"mass": "kg", "length": "m", "time": "s", "current": "A"}
    return "*".join(f"{names[n]}**({v})" for n, v in dim) or "1"


def _unit_check(left: _Printed, right: _Printed) -> list[str]:
    lu, ru = _units(left), _units(right)
    problems = []
    try:
        dl, dr = _dim(left.expr, lu), _dim(right.expr, ru)
        problems += [_rename_apps(t, left) for t in dimension_problems(left.expr, lu)]
        problems += [_rename_apps(t, right) for t in dimension_problems(right.expr, ru)]
        if dl != dr:
            problems.append(f"left side is {format_dimension(dl)}, right side "
                            f"{format_dimension(dr)}")
    except DimensionError as exc:
        problems.append(str(exc))
    return problems


def _rename_apps(text: str, p: _Printed) -> str:
    for ph, (name, args) in p.apps.items():
        shown = name if not args else f"{name}({', '.join(_show(a) for a in args)})"
        text = re.sub(rf"\b{ph.name}\b", shown, text)
    return text


def _line(left_text: str, right_text: str, eq: PrintedEquation, ctx: _Context,
          seed: int) -> dict[str, Any]:
    left, right = _read(left_text), _read(right_text)
    units = _unit_check(left, right)
    out = {"printed": f"{left_text} = {right_text}", "units": units}
    ctx.notes.clear()
    try:
        lm, rm = _resolve(left, ctx), _resolve(right, ctx)
        if _K_SV in (lm - rm).free_symbols:
            lm, rm = _close_gain(lm - rm, ctx) + rm, rm
    except _Unknown as exc:
        return {**out, **_unknown_name(exc.name, left, right, ctx, seed)}
    except _NotComparable as exc:
        return {**out, "status": "not comparable", "derived": "", "difference": "",
                "reason": str(exc)}
    notes = list(ctx.notes)
    diff = _simplified(lm - rm)
    derived = _simplified(rm if lm.is_Symbol else lm)
    holds = diff == 0 or _vanishes(lm - rm, abs(lm) + abs(rm), ctx, seed)
    out.update(derived=f"{_show(left)} = {derived}", difference="0" if holds else str(diff))
    if holds:
        problems = [*units, *notes]
        out.update(status="differs" if problems else "agrees",
                   reason="" if not problems else "the values agree, but "
                   + "; ".join(problems))
        return out
    out.update(status="differs", reason="; ".join([*notes, _explain(left, right, ctx, seed,
                                                                      units)]))
    return out


def _unknown_name(name: str, left: _Printed, right: _Printed, ctx: _Context,
                  seed: int) -> dict[str, Any]:
    """A printed symbol the nomenclature does not define: if it is the left side's
    derivative variable, find the state whose derived equation the right side is."""
    eqs = ctx.view.equations
    try:
        rm = _resolve(right, ctx)
    except (_Unknown, _NotComparable):
        rm = None
    lhs_apps = [a for n, a in left.apps.values() if n == _TIME_DERIVATIVE]
    if rm is not None and lhs_apps and _show(lhs_apps[0][0]) == name:
        for s, f in zip(eqs.state_symbols, eqs.rhs, strict=True):
            if _vanishes(rm - f, abs(rm) + abs(f), ctx, seed):
                return {"status": "differs", "derived": f"d({s.name}) = {_simplified(f)}",
                        "difference": f"left side names {name}, the derived equation {s.name}",
                        "reason": f"wrong variable on the left: {name} is not a variable of "
                                  f"the model (nor of Table I); the right side is exactly the "
                                  f"derived d{s.name}/dt"}
    return {"status": "not comparable", "derived": "", "difference": "",
            "reason": f"{name} is not defined in the nomenclature or the text"}


def _explain(left: _Printed, right: _Printed, ctx: _Context, seed: int,
             units: list[str]) -> str:
    """The smallest repair that makes the line hold, as words."""
    found = []
    lm = _resolve(left, ctx)

    def holds(r: _Printed) -> bool:
        try:
            rm = _resolve(r, ctx)
            d = _close_gain(lm - rm, ctx)
        except (_Unknown, _NotComparable):
            return False
        return _vanishes(d, abs(d + rm) + abs(rm), ctx, seed)

    base = right
    if units:  # a unit repair first: a symbol in place of its inverse
        for s in sorted(right.expr.free_symbols - set(right.apps), key=lambda x: x.name):
            cand = _Printed(right.expr.xreplace({s: 1 / s}), right.apps)
            if not _unit_check(left, cand):
                found.append(f"unit mismatch ({'; '.join(units)}): {s} stands where its "
                             f"inverse belongs (the equation is consistent with 1/{s})")
                base = cand
                break
        if holds(base):
            return "; ".join(found)
    for add in [n for n in sp.preorder_traversal(base.expr) if n.is_Add]:
        for term in add.args:
            new = sp.Add(*[-a if a == term else a for a in add.args])
            cand = _Printed(base.expr.xreplace({add: new}), base.apps)
            if holds(cand):
                return "; ".join([*found, f"sign of the term {_rename_apps(str(term), base)}: "
                                          f"the derived equation has {_rename_apps(str(-term), base)}"])
    symbols = sorted(base.expr.free_symbols, key=lambda x: x.name)
    for s in symbols:
        name = base.apps[s][0] if s in base.apps else s.name
        if name not in NOMENCLATURE:
            continue
        unit = NOMENCLATURE[name].unit
        for other in sorted(NOMENCLATURE):
            if other == name or NOMENCLATURE[other].unit != unit or "(" in other:
                continue
            if s in base.apps:
                apps = dict(base.apps)
                apps[s] = (other, base.apps[s][1])
                cand = _Printed(base.expr, apps)
                shown = f"{other}({', '.join(_show(a) for a in base.apps[s][1])})"
                was = _rename_apps(s.name, base)
            else:
                cand = _Printed(base.expr.xreplace({s: sp.Symbol(other)}), base.apps)
                shown, was = other, name
            if holds(cand):
                alts = [o for o in sorted(NOMENCLATURE) if o not in (name, other)
                        and NOMENCLATURE[o].unit == unit and "(" not in o
                        and holds(_swap(base, s, o))]
                more = f" (or {', '.join(alts)})" if alts else ""
                return "; ".join([*found, f"wrong variable: {was} where the derived equation "
                                          f"has {shown}{more}"])
    if holds(_Printed(-base.expr, base.apps)):
        return "; ".join([*found, "sign of the whole right side"])
    found.append("no single change of a sign, a variable or an inverse explains the difference")
    return "; ".join(found)


def _swap(p: _Printed, s: sp.Symbol, other: str) -> _Printed:
    if s in p.apps:
        apps = dict(p.apps)
        apps[s] = (other, p.apps[s][1])
        return _Printed(p.expr, apps)
    return _Printed(p.expr.xreplace({s: sp.Symbol(other)}), p.apps)


# ------------------------------------------------------------------- equations
def _context(eq: PrintedEquation, views: Mapping[str, ModelView],
             definition: _Printed | None) -> _Context:
    subs: dict[sp.Symbol, sp.Expr] = {}
    branch = None
    identities = []
    for a in eq.assumptions:
        if ">" in a or "<" in a:
            name, op, value = re.match(r"\s*(\w+)\s*([<>])\s*(\S+)", a).groups()
            i_n = next(iter(views.values())).values["i_N"]
            branch = (0.0, i_n) if op == ">" else (-i_n, 0.0)
            continue
        name, value = (x.strip() for x in a.split("="))
        model = parse_value(NOMENCLATURE[name].model)
        target = sp.oo if value == "oo" else parse_value(value)
        syms = list(model.free_symbols)
        views0 = next(iter(views.values()))
        if len(syms) == 1 and syms[0] in views0.equations.parameters:
            eqn = sp.Eq(1 / model, 0) if target is sp.oo else sp.Eq(model, target)
            sol = sp.solve(eqn, syms[0])
            if sol:
                subs[syms[0]] = sol[0]
                continue
        identities.append((name, value))
    chosen = None
    for view in views.values():
        ctx = _Context(view, subs, branch, definition)
        try:
            if all(_vanishes(_meaning_expr(n, ctx) - _model(parse_value(v), ctx),
                             sp.S.One, ctx, 1) for n, v in identities):
                chosen = ctx
                break
        except (_Unknown, _NotComparable):
            continue
    if chosen is None:
        raise _NotComparable("no model variant satisfies the paper's assumptions "
                             + ", ".join(f"{n} = {v}" for n, v in identities))
    return chosen


def compare_equation(eq: PrintedEquation, views: Mapping[str, ModelView], *,
                     definition: PrintedEquation | None = None, seed: int = 0) -> Finding:
    """Compare one printed equation (see the module docstring)."""
    d_side = _read(definition.lines[0][1]) if definition is not None else None
    try:
        ctx = _context(eq, views, d_side)
    except _NotComparable as exc:
        return Finding(eq.number, "not comparable", _printed_text(eq), "", "", str(exc))
    lines = []
    for k, (left, right) in enumerate(eq.lines):
        if definition is not None and eq.number == definition.number:
            lines.append(_defining_line(left, right, ctx, seed + k))
        else:
            lines.append(_line(left, right, eq, ctx, seed + k))
    _blame_chain(eq, lines)
    if eq.mirror and ctx.branch is not None:
        lines += _mirrored(eq, views, definition, ctx, seed)
    order = {"differs": 0, "not comparable": 1, "agrees": 2}
    status = min((ln["status"] for ln in lines), key=order.get)
    bad = [ln for ln in lines if ln["status"] != "agrees"]
    reason = "; ".join(f"{ln['printed']}: {ln['reason']}" if len(lines) > 1 else ln["reason"]
                       for ln in bad)
    return Finding(eq.number, status, _printed_text(eq),
                   "; ".join(ln["derived"] for ln in lines if ln["derived"]),
                   "; ".join(ln["difference"] for ln in bad if ln["difference"]) or
                   ("0" if status == "agrees" else ""),
                   reason, tuple(lines))


def _blame_chain(eq: PrintedEquation, lines: list[dict[str, Any]]) -> None:
    """In a chain ``a = b = c``, two failing neighbours that share a member blame that
    member once (the repair found for the first line)."""
    for k in range(len(lines) - 1):
        first, second = lines[k], lines[k + 1]
        shared = eq.lines[k][1] == eq.lines[k + 1][0]
        if shared and first["status"] == second["status"] == "differs":
            second["reason"] = (f"follows from {eq.lines[k][1]} above (with the repair found "
                                "there, this link holds)")


def _mirrored(eq: PrintedEquation, views, definition, ctx: _Context,
              seed: int) -> list[dict[str, Any]]:
    """The equation on the other branch of the current with the symbols the paper says are
    exchanged there."""
    def swap(text: str) -> str:
        for a, b in eq.mirror:
            text = re.sub(rf"\b{a}\b", "\0", text)
            text = re.sub(rf"\b{b}\b", a, text).replace("\0", b)
        return text

    lo, hi = ctx.branch
    other = _Context(ctx.view, ctx.substitutions, (-hi, -lo), ctx.definition)
    tag = "i_sv < 0" if hi > 0 else "i_sv > 0"
    out = []
    for k, (left, right) in enumerate(eq.lines):
        ln = _line(swap(left), swap(right), eq, other, seed + 100 + k)
        names = ", ".join(f"{a} <-> {b}" for a, b in eq.mirror)
        ln["printed"] = f"[{tag}, {names}] {ln['printed']}"
        out.append(ln)
    return out


def _defining_line(left: str, right: str, ctx: _Context, seed: int) -> dict[str, Any]:
    """Eq. (19) defines ``K_sv i + K_svo``: its right side must be the part of the derived
    ``dF_p/dt`` that the valve drives, ``dF_p/dt + A_p v_p`` (Eq. 18)."""
    rp = _read(right)
    lp = _read("d(F_p) + A_p*v_p")
    units = _unit_check(_read(left), rp)
    out = {"printed": f"{left} = {right}", "units": units}
    try:
        lm, rm = _resolve(lp, ctx), _resolve(rp, ctx)
    except (_Unknown, _NotComparable) as exc:
        return {**out, "status": "not comparable", "derived": "", "difference": "",
                "reason": str(exc)}
    diff = _simplified(lm - rm)
    holds = diff == 0 or _vanishes(lm - rm, abs(lm) + abs(rm), ctx, seed)
    out["derived"] = f"d(F_p) + A_p*v_p = {_simplified(lm)}"
    out["difference"] = "0" if holds else str(diff)
    if holds and not units:
        return {**out, "status": "agrees", "reason": ""}
    why = [] if holds else [_explain(lp, rp, ctx, seed, units)]
    return {**out, "status": "differs", "reason": "; ".join([*units, *why])}


def _printed_text(eq: PrintedEquation) -> str:
    return "; ".join(f"{a} = {b}" for a, b in eq.lines)


def compare(views: Mapping[str, ModelView], *,
            equations: Sequence[PrintedEquation] = PRINTED, seed: int = 0) -> list[Finding]:
    """Compare every printed equation with the derived model.

    Parameters
    ----------
    views : mapping
        ``{"full": ModelView, "ideal": ModelView}`` (see :func:`systems.servo.model_views`).
    equations : sequence of PrintedEquation
        Default: the paper's Eqs. (5)-(21); tests pass altered copies.
    seed : int
        Seed of the random points (the outcome does not depend on it).

    Returns
    -------
    list of Finding
        One per printed equation, in order.
    """
    definition = next((e for e in equations if e.number == "19"), None)
    return [compare_equation(e, views, definition=definition, seed=seed + 17 * k)
            for k, e in enumerate(equations)]


def findings_to_json(system: str, findings: Sequence[Finding]) -> dict[str, Any]:
    """The ``lgraph compare-paper --format json`` document."""
    return {"system": system, "findings": [f.to_dict() for f in findings]}


