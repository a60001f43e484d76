"""Renaming the variables of derived state equations (the names of one's own model).

States, algebraic unknowns and element variables carry the names the formulation gives them
(``P_<element>``, ``Q_<element>``, ``v_<element>``, ``F_<element>``; macros prefix their
internal elements, so a cylinder chamber's pressure is ``P_cyl_C1``). :func:`rename_equations`
(``StateEquations.rename``) gives them the names of a user's model everywhere at once: states,
right-hand sides, algebraic unknowns and residuals, named intermediates, outputs, the derivation
record (normal tree, elemental, compatibility and continuity equations, eliminations), hence
``report()``, ``latex()``, ``to_dict()`` and everything compiled or simulated from the result.
Units and provenance (owning element, variable kind) go with the symbol.

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("tank")
>>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
>>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
>>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
>>> eqs = g.formulate().rename({"P_C1": "P_1"})
>>> eqs.derivative("P_1")
(-P_1 + P_s)/(C*R)
>>> eqs.rename({"P_1": "P_s"})
Traceback (most recent call last):
...
lgraph.equations.naming.NamingError: cannot rename P_1 to 'P_s': P_s is already an input of 'tank'
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING

import sympy as sp

from lgraph.errors import ValidationError

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.equations.derivation import Derivation
    from lgraph.equations.state_equations import StateEquations

__all__ = ["RESERVED_NAMES", "NamingError", "check_new_name", "rename_equations"]

#: Names a variable may not take: the time symbol and the time column of results.
RESERVED_NAMES = frozenset({"t", "time"})


class NamingError(ValidationError):
    """A renaming of variables is refused (unknown symbol, clash, invalid name)."""


def check_new_name(new: object) -> str | None:
    """The problem with ``new`` as a variable name, or ``None`` if it is usable.

    A name is a Python identifier (letters, digits, ``_``; not a keyword), so that it works in
    generated code, netlists and result columns alike; ``t`` and ``time`` are reserved.
    """
    if not isinstance(new, str) or not new.isidentifier() or keyword.iskeyword(new):
        return (f"{new!r} is not a valid name (use letters, digits and '_', starting with a "
                "letter, e.g. 'P_1')")
    if new in RESERVED_NAMES:
        return f"{new!r} is reserved for time"
    return None


def _kinds(eqs: StateEquations) -> dict[str, str]:
    """Every symbol name of the equations -> what it is (for messages and clash checks)."""
    out: dict[str, str] = {}
    for name in eqs.graph_symbols:
        out[name] = "a symbol of the graph's element values"
    for p in eqs.parameters:
        out[p.name] = "a parameter"
    for u in eqs.inputs:
        out[u.name] = "an input"
    for d in eqs.input_derivatives.values():
        out[d.name] = "an input derivative"
    for o in eqs.outputs:
        out[o.symbol.name] = f"the {o.variable} variable of element {o.element!r}"
    for d in eqs.definitions:
        out[d.symbol.name] = "a named intermediate"
    for z in eqs.algebraic_symbols:
        out[z.name] = "an algebraic unknown"
    for s in eqs.states:
        out[s.name] = "a state"
    out[eqs.time.name] = "the time"
    return out


def renameable(eqs: StateEquations) -> dict[str, sp.Symbol]:
    """Symbols :func:`rename_equations` may rename: states, algebraic unknowns, element
    variables (outputs) and named intermediates, by name."""
    out = {o.symbol.name: o.symbol for o in eqs.outputs}
    out.update({d.symbol.name: d.symbol for d in eqs.definitions})
    out.update({z.name: z for z in eqs.algebraic_symbols})
    out.update({s.name: s.symbol for s in eqs.states})
    return out


def _replacement(eqs: StateEquations, mapping: Mapping) -> dict[sp.Symbol, sp.Symbol]:
    if not isinstance(mapping, Mapping):
        raise NamingError(f"rename() takes a mapping old name -> new name, got "
                          f"{type(mapping).__name__}")
    allowed = renameable(eqs)
    kinds = _kinds(eqs)
    problems: list[str] = []
    rep: dict[sp.Symbol, sp.Symbol] = {}
    for old, new in mapping.items():
        key = old.name if isinstance(old, sp.Symbol) else str(old)
        if key not in allowed:
            if key in kinds:
                problems.append(
                    f"cannot rename {key}: it is {kinds[key]} of {eqs.name!r}; rename() renames "
                    "states, algebraic unknowns, element variables and named "
                    "intermediates (parameters and inputs keep the names given in the "
                    "element values)")
            else:
                problems.append(f"cannot rename {key}: no such variable in {eqs.name!r}; "
                                f"variables are {', '.join(sorted(allowed))}")
            continue
        bad = check_new_name(new)
        if bad is not None:
            problems.append(f"cannot rename {key} to {new!r}: {bad}")
            continue
        if new != key:
            rep[allowed[key]] = sp.Symbol(new, **allowed[key].assumptions0)
    sources = {s.name for s in rep}
    targets: dict[str, str] = {}
    for old, new in rep.items():
        if new.name in targets:
            problems.append(f"cannot rename both {targets[new.name]} and {old.name} to "
                            f"{new.name!r}")
        targets[new.name] = old.name
        if new.name in kinds and new.name not in sources:
            problems.append(f"cannot rename {old.name} to {new.name!r}: {new.name} is already "
                            f"{kinds[new.name]} of {eqs.name!r}")
    if problems:
        raise NamingError(problems)
    return rep


def _words(rep: Mapping[sp.Symbol, sp.Symbol]):
    """Rename whole words in free text (the dependent-storage notes)."""
    if not rep:
        return lambda s: s
    by_name = {k.name: v.name for k, v in rep.items()}
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, sorted(by_name, key=len,
                                                                   reverse=True))) + r")\b")
    return lambda s: pattern.sub(lambda m: by_name[m.group(1)], s)


def _swap(rep: Mapping[sp.Symbol, sp.Symbol]):
    """Symbol-for-symbol replacement that keeps each expression's form: nothing is
    re-evaluated (numbers are not distributed over sums), so renaming back gives the
    original expressions exactly."""

    def x(e):
        if e is None:
            return None
        with sp.evaluate(False):
            return e.xreplace(rep)

    return x


def rename_derivation(d: Derivation | None, rep: Mapping[sp.Symbol, sp.Symbol]):
    """The derivation record with symbols renamed (tree edges, elements, displacements,
    compatibility and continuity, dependent storage notes, elimination steps)."""
    from lgraph.equations.derivation import deferred

    if d is None:
        return None
    x = _swap(rep)

    def edge(e):
        return replace(e, across=x(e.across), through=x(e.through))

    tree = replace(d.tree, edges={k: edge(e) for k, e in d.tree.edges.items()})
    elements = tuple(replace(el, edges=tuple(edge(e) for e in el.edges), value=x(el.value),
                             law=x(el.law), admittance=x(el.admittance))
                     for el in d.elements)
    displacements = tuple(replace(p, name=rep[p.symbol].name) if p.symbol in rep else p
                          for p in d.displacements)
    words = _words(rep)
    return replace(
        d, tree=tree, elements=elements, displacements=displacements,
        compatibility=[(x(s), x(e)) for s, e in d.compatibility],
        continuity=[(x(s), x(e)) for s, e in d.continuity],
        dependent=[words(s) for s in d.dependent],
        steps=[(how, [x(u) for u in unknowns], els) for how, unknowns, els in d.steps],
        xdot={k: x(v) for k, v in d.xdot.items()},
        equations=deferred(lambda: (replace(q, lhs=x(q.lhs), rhs=x(q.rhs))
                                    for q in d.equations)),
    )


def rename_equations(eqs: StateEquations, mapping: Mapping) -> StateEquations:
    """Return ``eqs`` with variables renamed (see :meth:`StateEquations.rename`)."""
    rep = _replacement(eqs, mapping)
    if not rep:
        return eqs
    x = _swap(rep)

    names = {k.name: v.name for k, v in rep.items()}
    return replace(
        eqs.map(x, symbols=True),
        derivation=rename_derivation(eqs.derivation, rep),
        graph_symbols=frozenset(names.get(n, n) for n in eqs.graph_symbols),
    )
