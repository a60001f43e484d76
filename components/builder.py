"""Collecting what a component adds to a graph, and writing TOML values."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from lgraph import parse_value

if TYPE_CHECKING:  # pragma: no cover
    from lgraph import Kind, LinearGraph
    from lgraph.components.base import Component

__all__ = ["Builder", "toml_value"]


class Builder:
    """Collects what a component adds, so that ``add_to`` is all-or-nothing.

    A component's ``build(b)`` adds the components it is made of with :meth:`add` (a
    macro's parts, so that each law is written once, in its leaf component) and elements
    whose law no leaf component states with :meth:`element`; :meth:`displacement`,
    :meth:`define`, :meth:`keep` and :meth:`constraint` declare the rest. ``add_to`` then
    checks the names against the graph, tries everything on a scratch graph and only then
    applies it. Elements carry ``info = {"component": kind, "instance": name}`` of the
    component the user added and, for an element that comes from a part, ``info["part"]``:
    the kind of the leaf component that states its law.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.base import Macro, Port
    >>> from lgraph.components.hydraulic import Capacitance, Orifice
    >>> class TwoVolumes(Macro):
    ...     "Two volumes joined by an orifice (Q = C dP/dt each, Q = G sqrt(dp))."
    ...     kind = "doc.TwoVolumes"
    ...     ports = (Port("a", "hydraulic"), Port("b", "hydraulic"))
    ...     def build(self, b):
    ...         a, z = self.node("a"), self.node("b")
    ...         for local, n in (("Ca", a), ("Cb", z)):
    ...             b.add(Capacitance(self.internal(local), (n, "ground"), C=1e-12))
    ...         b.add(Orifice(self.internal("R"), (a, z), C_R=3.5e13))
    >>> g = lgraph.LinearGraph()
    >>> _ = TwoVolumes("V2", ["a", "b"]).add_to(g)
    >>> [(el.name, el.kind, el.info["part"]) for el in g.elements]  # doctest: +NORMALIZE_WHITESPACE
    [('V2_Ca', 'A', 'hydraulic.Capacitance'), ('V2_Cb', 'A', 'hydraulic.Capacitance'),
     ('V2_R', 'D', 'hydraulic.Orifice')]
    """

    def __init__(self, component: Component):
        self.component = component
        #: ``(name, kind, domain, nodes, values, part kind or None)`` per element.
        self.elements: list[tuple[str, Any, Any, Any, dict, str | None]] = []
        self.displacements: list[tuple[str, str, tuple[str, str]]] = []
        self.inputs: list[str] = []
        self.input_units: dict[str, str] = {}
        self.constraints: list[tuple[str, Any, str, str, str]] = []
        self.definitions: list[tuple[str, Any, str, str]] = []
        self.kept: list[str] = []
        #: The parts added with :meth:`add` (and their own parts), in order.
        self.parts: list[Component] = []

    def element(self, local: str | None, kind: Kind | str, domain, nodes, value=None, *,
                law=None, admittance=None) -> str:
        """Add an element named ``<component>_<local>`` (``local=None``: the component's own
        name); arguments as :meth:`lgraph.LinearGraph.add_element`. Returns the name.

        In a macro, use it only for a law that no leaf component states; add the leaf
        components themselves with :meth:`add`."""
        name = self.component.name if local is None else self.component.internal(local)
        law_args = {"law": law, "admittance": admittance}
        self.elements.append((name, kind, domain, nodes, {"value": value, **law_args}, None))
        return name

    def add(self, part: Component) -> Component:
        """Add the component ``part`` as a part of this one; returns ``part``.

        Everything ``part`` builds joins this component: its elements (named as ``part``
        names them: give it the name ``self.internal(local)``, so that its element is
        ``<macro>_<local>``), displacements, definitions, kept variables, constraints and
        declared inputs, and its bare-symbol input parameters are declared as inputs. Its
        elements record ``part``'s kind (``info["part"]``; for a macro inside a macro, the
        innermost part) and belong to this component (``info["component"]``,
        ``info["instance"]``).

        The ranges of ``part``'s own parameters are not declared again: a part's values are
        this component's parameters or expressions of them, whose ranges this component
        declares under the names the user gave. The elements' own constraints (a
        capacitance must be positive) and those ``part`` declares in its ``build`` stay.
        """
        sub = Builder(part)
        part.build(sub)
        for name, kind, domain, nodes, vals, inner in sub.elements:
            self.elements.append((name, kind, domain, nodes, vals, inner or part.kind))
        self.displacements += sub.displacements
        for n in sub.inputs:
            self.declare_input(n, sub.input_units.get(n, ""))
        self.constraints += sub.constraints
        self.definitions += sub.definitions
        self.keep(*sub.kept)
        self.parts += [part, *sub.parts]
        return part

    def displacement(self, name: str, domain: str, nodes: tuple[str, str]) -> str:
        """Declare a displacement state ``d(name)/dt = v_a - v_b``; returns ``name``."""
        self.displacements.append((name, domain, tuple(nodes)))
        return name

    def constraint(self, local: str | None, expr, kind: str, what: str, *,
                   hint: str = "") -> None:
        """Declare that ``expr`` must satisfy ``kind`` (see :mod:`lgraph.constraints`); it
        belongs to element ``local`` and is checked wherever values enter, and along a
        simulation when it depends on states (a chamber volume that must stay positive).

        A constraint of the same element, expression and kind declared before (by a part)
        is replaced in place: the component that knows more (a cylinder, about its chamber)
        says what a violation means and how to fix it."""
        name = self.component.name if local is None else self.component.internal(local)
        entry = (name, expr, kind, f"{self.component.label}: {what}", hint)
        key = _constraint_key(name, expr, kind)
        for k, c in enumerate(self.constraints):
            if _constraint_key(*c[:3]) == key:
                self.constraints[k] = entry
                return
        self.constraints.append(entry)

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

    def declare_input(self, name: str, unit: str = "") -> None:
        """Declare ``name`` a model input of the graph (of SI ``unit``, when known)."""
        if name not in self.inputs:
            self.inputs.append(name)
        if unit:
            self.input_units[name] = unit

    def apply(self, graph: LinearGraph) -> None:
        """Add everything collected to ``graph``."""
        info = {"component": self.component.kind, "instance": self.component.name}
        for name, expr, unit, description in self.definitions:
            graph.define(name, expr, unit=unit, description=description)
        for d in self.displacements:
            graph.add_displacement(*d)
        for name, kind, domain, nodes, vals, part in self.elements:
            graph.add_element(name, kind, domain, nodes, vals["value"], law=vals["law"],
                              admittance=vals["admittance"],
                              info={**info, "part": part} if part else info)
        graph.declare_inputs(*self.inputs, units=self.input_units)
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


def _constraint_key(name: str, expr, kind: str) -> tuple:
    return name, parse_value(expr), kind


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
