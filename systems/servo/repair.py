"""Units check of printed lines and the search for the change that makes a line hold."""

from __future__ import annotations

from typing import Any

import sympy as sp

from lgraph.expressions.dimensions import DimensionError, dimension_problems, format_dimension
from lgraph.expressions.dimensions import dimension_of as _dim
from lgraph.systems.servo.printed import NOMENCLATURE
from lgraph.systems.servo.reading import (
    TIME_DERIVATIVE,
    NotComparable,
    Printed,
    UnknownSymbol,
    rename_apps,
    show,
)
from lgraph.systems.servo.resolve import (
    Context,
    close_gain,
    resolve,
    simplified,
    size,
    vanishes,
)


def _units(p: Printed) -> dict[str, str]:
    out = {}
    for s in p.expr.free_symbols:
        if s in p.apps:
            name, args = p.apps[s]
            if name == TIME_DERIVATIVE:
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


def unit_check(left: Printed, right: Printed) -> list[str]:
    lu, ru = _units(left), _units(right)
    problems = []
    try:
        dl, dr = _dim(left.expr, lu), _dim(right.expr, ru)
        problems += [rename_apps(t, left) for t in dimension_problems(left.expr, lu)]
        problems += [rename_apps(t, right) for t in dimension_problems(right.expr, ru)]
        if dl != dr:
            problems.append(f"left side is {format_dimension(dl)}, right side "
                            f"{format_dimension(dr)}")
    except DimensionError as exc:
        problems.append(str(exc))
    return problems


def unknown_name(name: str, left: Printed, right: Printed, ctx: Context,
                  seed: int) -> dict[str, Any]:
    """A printed symbol the nomenclature does not define: if it is the left side's
    derivative variable, find the state whose derived equation the right side is."""
    eqs = ctx.view.equations
    try:
        rm = resolve(right, ctx)
    except (UnknownSymbol, NotComparable):
        rm = None
    lhs_apps = [a for n, a in left.apps.values() if n == TIME_DERIVATIVE]
    if rm is not None and lhs_apps and show(lhs_apps[0][0]) == name:
        for s, f in zip(eqs.state_symbols, eqs.rhs, strict=True):
            if vanishes(rm - f, size(rm) + size(f), ctx, seed):
                return {"status": "differs", "derived": f"d({s.name}) = {simplified(f)}",
                        "derived_expr": (sp.Derivative(s, sp.Symbol("t")), simplified(f)),
                        "difference": f"left side names {name}, the derived equation {s.name}",
                        "reason": f"wrong variable on the left: {name} is not a variable of "
                                  f"the model (nor of Table I); the right side is exactly the "
                                  f"derived d{s.name}/dt"}
    return {"status": "not comparable", "derived": "", "difference": "",
            "reason": f"{name} is not defined in the nomenclature or the text"}


def explain(left: Printed, right: Printed, ctx: Context, seed: int,
             units: list[str]) -> str:
    """The smallest repair that makes the line hold, as words."""
    found = []
    lm = resolve(left, ctx)

    def holds(r: Printed) -> bool:
        try:
            rm = resolve(r, ctx)
            d = close_gain(lm - rm, ctx)
        except (UnknownSymbol, NotComparable):
            return False
        return vanishes(d, size(d + rm) + size(rm), ctx, seed)

    base = right
    if units:  # a unit repair first: a symbol in place of its inverse
        for s in sorted(right.expr.free_symbols - set(right.apps), key=lambda x: x.name):
            cand = Printed(right.expr.xreplace({s: 1 / s}), right.apps)
            if not unit_check(left, cand):
                found.append(f"unit mismatch: {s} stands where its inverse belongs (the "
                             f"line is consistent in units with 1/{s}); units check: "
                             + "; ".join(units))
                base = cand
                break
        else:
            found.append("units check: " + "; ".join(units))
        if holds(base):
            return "; ".join(found)
    for add in [n for n in sp.preorder_traversal(base.expr) if n.is_Add]:
        for term in add.args:
            new = sp.Add(*[-a if a == term else a for a in add.args])
            cand = Printed(base.expr.xreplace({add: new}), base.apps)
            if holds(cand):
                was, now = rename_apps(str(term), base), rename_apps(str(-term), base)
                return "; ".join([*found, f"sign of the term {was}: the derived equation "
                                          f"has {now}"])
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
                cand = Printed(base.expr, apps)
                shown = f"{other}({', '.join(show(a) for a in base.apps[s][1])})"
                was = rename_apps(s.name, base)
            else:
                cand = Printed(base.expr.xreplace({s: sp.Symbol(other)}), base.apps)
                shown, was = other, name
            if holds(cand):
                alts = [o for o in sorted(NOMENCLATURE) if o not in (name, other)
                        and NOMENCLATURE[o].unit == unit and "(" not in o
                        and holds(_swap(base, s, o))]
                more = f" (or {', '.join(alts)})" if alts else ""
                return "; ".join([*found, f"wrong variable: {was} where the derived equation "
                                          f"has {shown}{more}"])
    if holds(Printed(-base.expr, base.apps)):
        return "; ".join([*found, "sign of the whole right side"])
    found.append("no single change of a sign, a variable or an inverse explains the difference")
    return "; ".join(found)


def _swap(p: Printed, s: sp.Symbol, other: str) -> Printed:
    if s in p.apps:
        apps = dict(p.apps)
        apps[s] = (other, p.apps[s][1])
        return Printed(p.expr, apps)
    return Printed(p.expr.xreplace({s: sp.Symbol(other)}), p.apps)
