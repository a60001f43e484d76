"""Collecting what a component adds to a graph, and writing TOML values."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from lgraph import LinearGraph

    from .base import Component

__all__ = ["Builder", "toml_value"]


class Builder:
    """Collects what a component adds, so that ``add_to`` is all-or-nothing.

    A component's ``build(b)`` calls :meth:`element` and :meth:`displacement`; ``add_to``
    then checks the names against the graph, tries everything on a scratch graph and only
    then applies it. Elements carry ``info = {"component": kind, "instance": name}``.
    """

    def __init__(self, component: Component):
        self.component = component
        self.elements: list[tuple[str, str, Any, Any, dict]] = []
        self.displacements: list[tuple[str, str, tuple[str, str]]] = []
        self.inputs: list[str] = []
        self.constraints: list[tuple[str, Any, str, str, str]] = []
        self.definitions: list[tuple[str, Any, str, str]] = []
        self.kept: list[str] = []

    def element(self, local: str | None, kind: str, domain, nodes, value=None, *,
                law=None, admittance=None) -> str:
        """Add an element named ``<component>_<local>`` (``local=None``: the component's own
        name); arguments as :meth:`lgraph.LinearGraph.add_element`. Returns the name."""
        name = self.component.name if local is None else self.component.internal(local)
        law_args = {"law": law, "admittance": admittance}
        self.elements.append((name, kind, domain, nodes, {"value": value, **law_args}))
        return name

    def displacement(self, name: str, domain: str, nodes: tuple[str, str]) -> str:
        """Declare a displacement state ``d(name)/dt = v_a - v_b``; returns ``name``."""
        self.displacements.append((name, domain, tuple(nodes)))
        return name

    def constraint(self, local: str | None, expr, kind: str, what: str, *,
                   hint: str = "") -> None:
        """Declare that ``expr`` must satisfy ``kind`` (see :mod:`lgraph.constraints`); it
        belongs to element ``local`` and is checked wherever values enter, and along a
        simulation when it depends on states (a chamber volume that must stay positive)."""
        name = self.component.name if local is None else self.component.internal(local)
        self.constraints.append((name, expr, kind, f"{self.component.label}: {what}", hint))

    def define(self, local: str, expr, *, unit: str = "", description: str = ""):
        """Declare a named intermediate ``<component>_<local> = expr`` (see
        :meth:`lgraph.LinearGraph.define`); returns its symbol for use in element values."""
        import sympy as sp

        name = self.component.internal(local)
        self.definitions.append((name, expr, unit, description))
        return sp.Symbol(name)

    def keep(self, *variables: str) -> None:
        """Keep element variables (full names) as named intermediates of the equations."""
        self.kept += [v for v in variables if v not in self.kept]

    def declare_input(self, name: str) -> None:
        """Declare ``name`` a model input of the graph."""
        if name not in self.inputs:
            self.inputs.append(name)

    def apply(self, graph: LinearGraph) -> None:
        """Add everything collected to ``graph``."""
        info = {"component": self.component.kind, "instance": self.component.name}
        for name, expr, unit, description in self.definitions:
            graph.define(name, expr, unit=unit, description=description)
        for d in self.displacements:
            graph.add_displacement(*d)
        for name, kind, domain, nodes, vals in self.elements:
            graph.add_element(name, kind, domain, nodes, vals["value"], law=vals["law"],
                              admittance=vals["admittance"], info=info)
        graph.declare_inputs(*self.inputs)
        for name, expr, kind, what, hint in self.constraints:
            graph.add_constraint(expr, kind, what, owner=name, hint=hint)
        graph.keep(*self.kept)
        owner = self.elements[0][0] if self.elements else None
        if owner is None:
            return
        comp = self.component
        for p in comp.parameters:
            v = comp.values.get(p.name)
            if p.constraint is None or p.type not in ("real", "vector") or v is None:
                continue
            for k, e in enumerate(v if isinstance(v, tuple) else (v,)):
                if getattr(e, "is_number", True):
                    continue  # numbers were checked when the component was made
                entry = f" entry {k}" if isinstance(v, tuple) else ""
                graph.add_constraint(e, p.constraint,
                                     f"{comp.label}: parameter {p.label}{entry} = {e}",
                                     owner=owner)


def toml_value(v: Any) -> str:
    """A TOML value: string, integer, float, array or inline table."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    return "[" + ", ".join(toml_value(x) for x in v) + "]"
