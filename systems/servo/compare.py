"""Hold the paper's printed equations against the derived model, by code.

Each printed line ``left = right`` (:mod:`lgraph.systems.servo.printed`) is read with the safe
expression parser, every printed symbol is replaced by what it means in the derived model
(:data:`~lgraph.systems.servo.printed.NOMENCLATURE`), time derivatives ``d(X)`` are taken along the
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

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from lgraph import parse_value
from lgraph.equations.assume import AssumptionError, parse_assumptions
from lgraph.progress import logger
from lgraph.systems.servo.modelview import ModelView
from lgraph.systems.servo.printed import NOMENCLATURE, PRINTED, PrintedEquation
from lgraph.systems.servo.reading import (
    NotComparable,
    Printed,
    UnknownSymbol,
    displayed,
    read_printed,
    show,
)
from lgraph.systems.servo.repair import explain, unit_check, unknown_name
from lgraph.systems.servo.resolve import (
    K_SV,
    Context,
    close_gain,
    compact,
    meaning_expr,
    resolve,
    simplified,
    size,
    to_model,
    vanishes,
)
from lgraph.systems.servo.terms import term_by_term

__all__ = ["Finding", "ModelView", "compare", "compare_equation", "findings_to_json"]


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


def _line(left_text: str, right_text: str, eq: PrintedEquation, ctx: Context,
          seed: int) -> dict[str, Any]:
    left, right = read_printed(left_text), read_printed(right_text)
    units = unit_check(left, right)
    out = {"printed": f"{left_text} = {right_text}", "units": units}
    ctx.notes.clear()
    try:
        lm, rm = resolve(left, ctx), resolve(right, ctx)
        if K_SV in (lm - rm).free_symbols:
            lm, rm = close_gain(lm - rm, ctx) + rm, rm
    except UnknownSymbol as exc:
        return {**out, **unknown_name(exc.name, left, right, ctx, seed)}
    except NotComparable as exc:
        return {**out, "status": "not comparable", "derived": "", "difference": "",
                "reason": str(exc)}
    notes = list(ctx.notes)
    diff = simplified(lm - rm)
    derived = simplified(compact(rm if lm.is_Symbol else lm, ctx))
    holds = diff == 0 or vanishes(lm - rm, size(lm) + size(rm), ctx, seed)
    if ctx.region and not lm.is_Symbol:  # term by term, the derived side as their sum
        out["terms"], derived = term_by_term(compact(rm, ctx), derived, ctx, seed)
    out.update(derived=f"{show(left)} = {derived}", difference="0" if holds else str(diff),
               derived_expr=(displayed(left), derived))
    if holds:
        problems = [*units, *notes]
        out.update(status="differs" if problems else "agrees",
                   reason="" if not problems else "the values agree, but "
                   + "; ".join(problems))
        return out
    out.update(status="differs", reason="; ".join([*notes, explain(left, right, ctx, seed,
                                                                      units)]))
    return out


def _context(eq: PrintedEquation, views: Mapping[str, ModelView],
             definition: Printed | None) -> Context:
    subs: dict[sp.Symbol, sp.Expr] = {}
    branch = None
    identities = []
    region = []
    for a in eq.assumptions:
        current = re.fullmatch(r"\s*i_sv\s*([<>])\s*0\s*", a)
        if current:
            i_n = next(iter(views.values())).values["i_N"]
            branch = (0.0, i_n) if current.group(1) == ">" else (-i_n, 0.0)
            continue
        if ">" in a or "<" in a:  # the operating region: inequalities on model variables
            eqs0 = next(iter(views.values())).equations
            known = {*eqs0.state_symbols, *eqs0.inputs, *eqs0.parameters}
            try:
                region += parse_assumptions([a], symbols=known)
            except AssumptionError as exc:
                raise NotComparable(str(exc)) from None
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
        ctx = Context(view, subs, branch, definition, region=tuple(region))
        try:
            if all(vanishes(meaning_expr(n, ctx) - to_model(parse_value(v), ctx),
                             sp.S.One, ctx, 1) for n, v in identities):
                chosen = ctx
                break
        except (UnknownSymbol, NotComparable):
            continue
    if chosen is None:
        raise NotComparable("no model variant satisfies the paper's assumptions "
                             + ", ".join(f"{n} = {v}" for n, v in identities))
    return chosen


def compare_equation(eq: PrintedEquation, views: Mapping[str, ModelView], *,
                     definition: PrintedEquation | None = None, seed: int = 0) -> Finding:
    """Compare one printed equation (see the module docstring)."""
    d_side = read_printed(definition.lines[0][1]) if definition is not None else None
    try:
        ctx = _context(eq, views, d_side)
    except NotComparable as exc:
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


def _mirrored(eq: PrintedEquation, views, definition, ctx: Context,
              seed: int) -> list[dict[str, Any]]:
    """The equation on the other branch of the current with the symbols the paper says are
    exchanged there."""
    def swap(text: str) -> str:
        for a, b in eq.mirror:
            text = re.sub(rf"\b{a}\b", "\0", text)
            text = re.sub(rf"\b{b}\b", a, text).replace("\0", b)
        return text

    lo, hi = ctx.branch
    other = Context(ctx.view, ctx.substitutions, (-hi, -lo), ctx.definition,
                    region=ctx.region)
    tag = "i_sv < 0" if hi > 0 else "i_sv > 0"
    out = []
    for k, (left, right) in enumerate(eq.lines):
        ln = _line(swap(left), swap(right), eq, other, seed + 100 + k)
        names = ", ".join(f"{a} <-> {b}" for a, b in eq.mirror)
        ln["printed"] = f"[{tag}, {names}] {ln['printed']}"
        out.append(ln)
    return out


def _defining_line(left: str, right: str, ctx: Context, seed: int) -> dict[str, Any]:
    """Eq. (19) defines ``K_sv i + K_svo``: its right side must be the part of the derived
    ``dF_p/dt`` that the valve drives, ``dF_p/dt + A_p v_p`` (Eq. 18)."""
    rp = read_printed(right)
    lp = read_printed("d(F_p) + A_p*v_p")
    units = unit_check(read_printed(left), rp)
    out = {"printed": f"{left} = {right}", "units": units}
    try:
        lm, rm = resolve(lp, ctx), resolve(rp, ctx)
    except (UnknownSymbol, NotComparable) as exc:
        return {**out, "status": "not comparable", "derived": "", "difference": "",
                "reason": str(exc)}
    diff = simplified(lm - rm)
    holds = diff == 0 or vanishes(lm - rm, size(lm) + size(rm), ctx, seed)
    out["derived"] = f"d(F_p) + A_p*v_p = {simplified(lm)}"
    out["derived_expr"] = (displayed(lp), simplified(lm))
    out["difference"] = "0" if holds else str(diff)
    if holds and not units:
        return {**out, "status": "agrees", "reason": ""}
    why = [] if holds else [explain(lp, rp, ctx, seed, units)]
    return {**out, "status": "differs", "reason": "; ".join([*units, *why])}


def _printed_text(eq: PrintedEquation) -> str:
    return "; ".join(f"{a} = {b}" for a, b in eq.lines)


def compare(views: Mapping[str, ModelView], *,
            equations: Sequence[PrintedEquation] = PRINTED, seed: int = 0) -> list[Finding]:
    """Compare every printed equation with the derived model.

    Parameters
    ----------
    views : mapping
        ``{"full": ModelView, "ideal": ModelView}`` (see :func:`lgraph.systems.servo.model_views`).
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
    out = []
    for k, e in enumerate(equations):
        logger.info("compare-paper: Eq. (%s), %d of %d", e.number, k + 1, len(equations))
        out.append(compare_equation(e, views, definition=definition, seed=seed + 17 * k))
    return out


def findings_to_json(system: str, findings: Sequence[Finding]) -> dict[str, Any]:
    """The ``lgraph compare-paper --format json`` document."""
    return {"system": system, "findings": [f.to_dict() for f in findings]}
