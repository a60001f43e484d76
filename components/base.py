"""Base classes of the component library.

A component is a small class that declares its ports and
:class:`~lgraph.components.parameters.Parameter`
s and says how it adds element(s) to a :class:`lgraph.LinearGraph`. The base class does the rest,
the same way for every component:

- construction validates everything at once and raises one :class:`lgraph.ElementError` listing
  every missing, unknown or non-physical parameter and every bad node, each naming the component
  and the parameter;
- ``add_to(graph)`` adds the element(s) (all or nothing); ``from_netlist(graph, spec)`` is the
  hook of the netlist loader (``kind = "hydraulic.Orifice"``) and ``to_netlist()`` gives the
  spec back (round trip);
- parameter values are numbers, strings or sympy expressions (symbolic values are not
  range-checked); ``component.C_R`` reads a parameter's value as a sympy expression.

Partial bases: :class:`OnePort` (one element between nodes ``a`` and ``b``, the law a one-line
property, like Modelica's ``OnePort``), :class:`GroundedPort` (one terminal, the other end is the
domain's reference: masses, inertias), :class:`TwoPort` (transformer or gyrator), and
:class:`Macro` (a subgraph with named ports; internal names are prefixed by the macro's name).

Examples
--------
A new component is a few lines:

>>> import lgraph
>>> class Bleed(OnePort):
...     '''Laminar bleed: ``Q = G dp``.'''
...     kind = "doc.Bleed"
...     domain = "hydraulic"
...     element_kind = "D"
...     parameters = (Parameter("G", "bleed conductance", "m^3/(s Pa)", constraint="positive"),)
...     @property
...     def value(self):
...         return 1 / self.G
>>> g = lgraph.LinearGraph()
>>> _ = Bleed("B1", ("a", "ground"), G=1e-11).add_to(g)
>>> g.element("B1").value
100000000000.000
>>> Bleed("B2", ("a", "b"), G=-1)
Traceback (most recent call last):
...
lgraph.errors.ElementError: element 'B2' (doc.Bleed): parameter 'G' ... must be positive, got -1.0
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import sympy as sp

from lgraph import ElementError, Kind, LGraphError, LinearGraph
from lgraph.components.builder import Builder, toml_value
from lgraph.components.parameters import (
    Parameter,
    Port,
    describe_constraint,
    read_parameter,
    to_plain,
)

__all__ = ["REGISTRY", "Component", "GroundedPort", "Macro", "OnePort", "Parameter", "Port",
           "TwoPort", "params"]

#: Concrete component classes by kind, filled as classes are defined.
REGISTRY: dict[str, type[Component]] = {}

_SPEC_KEYS = ("name", "kind", "nodes", "description")


def params(**values: Any) -> Mapping[str, Any]:
    """A read-only mapping of parameter values (or port nodes), for class-level examples."""
    return MappingProxyType(values)
_PLAIN = (int, float, str)


class Component:
    """Base of every component: declared ports and parameters, validation, graph and netlist I/O.

    Parameters
    ----------
    name : str
        The element's name (a macro prefixes its internal elements and nodes with it).
    nodes : sequence or mapping
        Port nodes in the layout of the class (``["a", "b"]`` for a one-port,
        ``[["a1", "b1"], ["a2", "b2"]]`` for a two-port, ``["n"]`` for a grounded port, ports
        in declaration order for a macro), or a mapping port name -> node.
    **values
        Parameter values by name (see the class's parameter table). Unknown names are errors.

    Raises
    ------
    lgraph.ElementError
        Listing every problem: missing, unknown or non-physical parameters and bad nodes.
    """

    #: Netlist kind, ``"<domain>.<Class>"``; ``None`` for partial (abstract) bases.
    kind: ClassVar[str | None] = None
    #: Declared ports in order.
    ports: ClassVar[tuple[Port, ...]] = ()
    #: ``"pair"`` (``[a, b]``), ``"single"`` (``[n]``), ``"pairs"`` (``[[a1, b1], [a2, b2]]``)
    #: or ``"named"`` (a list in port order or a table port -> node).
    layout: ClassVar[str] = "named"
    #: Declared parameters.
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    #: Alternative parameter sets: each entry is a tuple of sets of which exactly one must be
    #: given completely, e.g. ``((("C_R",), ("C_d", "A", "rho")),)``.
    alternatives: ClassVar[tuple[tuple[tuple[str, ...], ...], ...]] = ()
    #: Nodes and parameter values of a typical instance (:meth:`example`).
    example_nodes: ClassVar[Any] = ()
    example_values: ClassVar[Mapping[str, Any]] = MappingProxyType({})

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "kind" in cls.__dict__ and cls.kind is not None:
            clash = [p.name for p in cls.parameters if hasattr(cls, p.name)]
            if clash:
                raise TypeError(f"{cls.__name__}: parameter name(s) {clash} shadow attributes "
                                "of the class; rename them")
            REGISTRY[cls.kind] = cls
            doc, ref = inspect.cleandoc(cls.__doc__ or ""), cls._reference()
            head, sep, tail = doc.partition("\nExamples\n--------\n")
            cls.__doc__ = (f"{head.rstrip()}\n\n{ref}\n{sep}{tail}" if sep
                           else f"{doc}\n\n{ref}")
            params = [inspect.Parameter("name", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                      inspect.Parameter("nodes", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
            params += [inspect.Parameter(p.name, inspect.Parameter.KEYWORD_ONLY,
                                         default=inspect.Parameter.empty if p.required
                                         else p.default) for p in cls.parameters]
            cls.__signature__ = inspect.Signature(params)

    # ----------------------------------------------------------- construction
    def __init__(self, name: str, nodes: Any, **values: Any):
        self.name = name
        self._raw = dict(values)
        self._values: dict[str, Any] = {}
        problems = [] if isinstance(name, str) and name.isidentifier() else [
            "the name must start with a letter and use only letters, digits and '_'"]
        self.nodes = self._read_nodes(nodes, problems)
        declared = {p.name: p for p in self.parameters}
        for k in values:
            if k not in declared:
                problems.append(f"unknown parameter {k!r}; {type(self)._allowed()}")
        for p in self.parameters:
            if p.name in values and values[p.name] is not None:
                v, errs = read_parameter(p, values[p.name])
                problems += [f"parameter {p.label} {e}" for e in errs]
            elif p.required:
                problems.append(f"missing parameter {p.label}")
                v = None
            elif p.default is None:
                v = None
            else:
                v, _ = read_parameter(p, p.default)
            self._values[p.name] = v
        problems += self._alternative_problems()
        if not problems:
            problems += self.check()
        if problems:
            raise ElementError([f"{self.label}: {m}" for m in problems])

    @property
    def label(self) -> str:
        """``element 'name' (kind)``, the prefix of every error message."""
        return f"element {self.name!r} ({self.kind})"

    @classmethod
    def _allowed(cls) -> str:
        return "allowed: " + (", ".join(p.name for p in cls.parameters) or "none")

    def _alternative_problems(self) -> list[str]:
        out = []
        for group in self.alternatives:
            given = [s for s in group if any(self._values.get(n) is not None for n in s)]
            phrase = " or ".join(", ".join(s) for s in group)
            if not given:
                out.append(f"give {phrase}")
            elif len(given) > 1:
                out.append(f"give only one of {phrase}; got {' and '.join(map(', '.join, given))}")
            else:
                missing = [n for n in given[0] if self._values.get(n) is None]
                if missing:
                    out.append(f"missing parameter {', '.join(map(repr, missing))} "
                               f"(needed with {', '.join(given[0])})")
        return out

    def check(self) -> list[str]:
        """Cross-parameter checks of numeric values (override); messages without prefix."""
        return []

    def _read_nodes(self, nodes: Any, problems: list[str]) -> dict[str, str]:
        names = [p.name for p in self.ports]
        shape = {"pair": '["a", "b"]', "single": '["n"]', "pairs": '[["a1", "b1"], ["a2", "b2"]]',
                 "named": "[" + ", ".join(f'"{n}"' for n in names) + "] or {port = node}"}
        flat: list[Any] | None
        if isinstance(nodes, Mapping):
            unknown = [k for k in nodes if k not in names]
            if unknown:
                problems.append(f"unknown port(s) {', '.join(map(repr, unknown))}; ports are "
                                f"{', '.join(names)}")
            flat = [nodes.get(n) for n in names]
        elif self.layout == "single" and isinstance(nodes, str):
            flat = [nodes]
        elif isinstance(nodes, list | tuple):
            flat = list(nodes)
            if self.layout == "pairs":
                ok = len(flat) == 2 and all(isinstance(q, list | tuple) and len(q) == 2
                                            for q in flat)
                flat = [n for q in flat for n in q] if ok else None
            elif self.layout == "single" and len(flat) == 2 and flat[1] == "ground":
                flat = flat[:1]
        else:
            flat = None
        if flat is not None and len(flat) < len(names):
            flat += [None] * (len(names) - len(flat))
        if flat is None or len(flat) != len(names):
            problems.append(f"nodes must be {shape[self.layout]}, got {nodes!r}")
            return {}
        out = {}
        for port, node in zip(self.ports, flat, strict=True):
            if node is None:
                node = port.default
            if node is None:
                problems.append(f"port {port.name!r} ({port.description or port.domain}) "
                                "is not connected; give its node")
            elif isinstance(node, bool) or not isinstance(node, str | int) or str(node) == "":
                problems.append(f"port {port.name!r}: a node is a name, got {node!r}")
            else:
                out[port.name] = str(node)
        if self.layout in ("pair", "pairs"):
            for i in range(0, len(names), 2):
                a, b = out.get(names[i]), out.get(names[i + 1])
                if a is not None and a == b:
                    problems.append(f"ports {names[i]!r} and {names[i + 1]!r} are both node "
                                    f"{a!r}; they must be different nodes")
        return out

    # ------------------------------------------------------------------ access
    def __getattr__(self, item: str) -> Any:
        if item.startswith("_"):
            raise AttributeError(item)
        values = self.__dict__.get("_values", {})
        if item in values:
            return values[item]
        raise AttributeError(f"{type(self).__name__} has no attribute or parameter {item!r}")

    @property
    def values(self) -> dict[str, Any]:
        """Parameter values (sympy expressions, ints, strings; ``None`` if absent)."""
        return dict(self._values)

    def given(self, name: str) -> bool:
        """True if parameter ``name`` has a value (given or by default)."""
        return self._values.get(name) is not None

    def active(self, name: str) -> bool:
        """True if parameter ``name`` is given and not numerically zero (a symbolic value
        counts as active): optional effects (friction, leakage, stops) are built only then."""
        v = self._values.get(name)
        return v is not None and not (isinstance(v, sp.Expr) and v.is_zero is True)

    def node(self, port: str) -> str:
        """The node connected to ``port``."""
        return self.nodes[port]

    def internal(self, local: str) -> str:
        """Name of an internal element or node: ``<name>_<local>``."""
        return f"{self.name}_{local}"

    def __repr__(self) -> str:
        vals = ", ".join(f"{k}={to_plain(v)!r}" for k, v in self._given().items())
        return f"{type(self).__name__}({self.name!r}, {self._nodes_spec()!r}, {vals})"

    # ------------------------------------------------------------------ graph
    def build(self, b: Builder) -> None:  # pragma: no cover - abstract
        """Add the element(s) through the builder ``b`` (override)."""
        raise NotImplementedError

    def add_to(self, graph: LinearGraph) -> Component:
        """Add this component's element(s) to ``graph`` (all or nothing) and return ``self``.

        Raises
        ------
        lgraph.ElementError
            If a name is already used in ``graph`` or an element cannot be made.
        """
        b = Builder(self)
        self.build(b)
        scratch = LinearGraph(graph.name)
        problems: list[str] = []
        existing = {el.name for el in graph.elements} | {d.name for d in graph.displacements}
        existing |= {d.name for d in graph.definitions}
        for name in ([e[0] for e in b.elements] + [d[0] for d in b.displacements]
                     + [d[0] for d in b.definitions]):
            if name in existing:
                problems.append(f"the name {name!r} is already used in graph {graph.name!r}; "
                                "choose another component name")
        known = {d.name for d in graph.displacements} | {d[0] for d in b.displacements}
        for comp in (self, *b.parts):
            for p in comp.parameters:
                v = comp._values.get(p.name)
                if p.type == "input" and isinstance(v, sp.Symbol) and v.name not in known:
                    b.declare_input(v.name, p.unit or "")
        try:
            b.apply(scratch)
        except LGraphError as exc:
            problems += exc.problems
        if problems:
            raise ElementError([f"{self.label}: {m}" for m in problems])
        b.apply(graph)
        return self

    def graph(self) -> LinearGraph:
        """A new graph holding only this component (for inspection)."""
        g = LinearGraph(self.name)
        self.add_to(g)
        return g

    # ---------------------------------------------------------------- netlist
    @classmethod
    def from_netlist(cls, graph: LinearGraph, spec: Mapping[str, Any]) -> Component:
        """Netlist hook: build from an element table and add to ``graph``.

        ``spec`` holds ``name``, ``kind``, ``nodes``, optionally ``description``, and the
        parameters as fields.

        Raises
        ------
        lgraph.ElementError
            Listing every bad, missing or unknown field.
        """
        spec = dict(spec)
        problems = []
        name = spec.get("name")
        if spec.get("kind", cls.kind) != cls.kind:
            problems.append(f"kind {spec.get('kind')!r} is not {cls.kind!r}")
        for k in ("name", "nodes"):
            if k not in spec:
                problems.append(f"missing field {k!r}")
        values = {k: v for k, v in spec.items() if k not in _SPEC_KEYS}
        try:
            comp = cls(name, spec.get("nodes"), **values)
        except ElementError as exc:
            if not problems:
                raise
            raise ElementError(
                [f"element {name!r} ({cls.kind}): {m}" for m in problems] + exc.problems
            ) from None
        if problems:
            raise ElementError([f"{comp.label}: {m}" for m in problems])
        return comp.add_to(graph)

    def _given(self) -> dict[str, Any]:
        out = {}
        for p in self.parameters:
            if p.name in self._raw and self._raw[p.name] is not None:
                raw = self._raw[p.name]
                plain = isinstance(raw, _PLAIN) and not isinstance(raw, bool)
                out[p.name] = raw if plain else to_plain(self._values[p.name])
        return out

    def _nodes_spec(self) -> Any:
        flat = [self.nodes[p.name] for p in self.ports]
        if self.layout == "pair":
            return flat
        if self.layout == "single":
            return flat[:1]
        if self.layout == "pairs":
            return [flat[:2], flat[2:]]
        return {p.name: self.nodes[p.name] for p in self.ports}

    def to_netlist(self) -> dict[str, Any]:
        """The netlist element table of this component (``from_netlist`` reads it back)."""
        return {"name": self.name, "kind": self.kind, "nodes": self._nodes_spec(),
                **self._given()}

    def to_toml(self) -> str:
        """The ``[[element]]`` table of this component as TOML text (for a netlist file)."""
        return "[[element]]\n" + "".join(f"{k} = {toml_value(v)}\n"
                                         for k, v in self.to_netlist().items())

    @classmethod
    def example(cls, name: str = "X1") -> Component:
        """A typical instance (used by the tests and the component reference)."""
        return cls(name, cls.example_nodes, **cls.example_values)

    # -------------------------------------------------------------- reference
    @classmethod
    def _reference(cls) -> str:
        lines = ["Ports", "-----"]
        for p in cls.ports:
            dflt = f", default {p.default!r}" if p.default is not None else ""
            lines += [f"{p.name} : {p.domain}{dflt}", f"    {p.description}"]
        lines += ["", "Parameters", "----------"]
        for p in cls.parameters:
            bits = [p.unit] if p.unit else []
            if describe_constraint(p):
                bits.append(describe_constraint(p))
            if p.type == "choice":
                bits.append("one of " + ", ".join(map(repr, p.choices)))
            if p.required:
                bits.append("required")
            elif p.default is None:
                bits.append("optional")
            else:
                bits.append(f"default {p.default!r}")
            lines += [f"{p.name} : {', '.join(bits)}", f"    {p.description[:1].upper()}"
                      f"{p.description[1:]}."]
        if cls.alternatives:
            for group in cls.alternatives:
                lines.append("Give " + " or ".join(", ".join(s) for s in group) + ".")
        return "\n".join(lines)


class OnePort(Component):
    """Partial base: one element between ports ``a`` and ``b`` of :attr:`domain`.

    Leaves set :attr:`kind`, :attr:`domain`, :attr:`element_kind`, the parameters, and
    override the properties :attr:`value`, :attr:`law` and/or :attr:`admittance`.
    ``across = v_a - v_b`` and ``through`` flows from ``a`` to ``b`` inside the element.
    """

    layout = "pair"
    domain: ClassVar[str] = "hydraulic"
    #: lgraph element kind: ``A``, ``T``, ``D``, ``across_source`` or ``through_source``.
    element_kind: ClassVar[Kind] = Kind.D
    example_nodes = ("a", "ground")

    def __init_subclass__(cls, **kwargs):
        if "ports" not in cls.__dict__:
            cls.ports = (Port("a", cls.domain, "first node (through enters here)"),
                         Port("b", cls.domain, "second node (through leaves here)"))
        super().__init_subclass__(**kwargs)

    @property
    def value(self) -> sp.Expr | None:
        """C, L, R or the source value."""
        return None

    @property
    def law(self) -> sp.Expr | None:
        """Nonlinear impedance: across as a function of ``lgraph.through``."""
        return None

    @property
    def admittance(self) -> sp.Expr | None:
        """Nonlinear admittance: through as a function of ``lgraph.across``."""
        return None

    def terminals(self) -> tuple[str, str]:
        """The element's node pair."""
        return self.node("a"), self.node("b")

    def build(self, b: Builder) -> None:
        b.element(None, self.element_kind, self.domain, self.terminals(), self.value,
                  law=self.law, admittance=self.admittance)


class GroundedPort(OnePort):
    """Partial base: a one-port from its single port ``n`` to the domain's reference node
    (masses and inertias are A-types to the inertial frame)."""

    layout = "single"
    example_nodes = ("n",)

    def __init_subclass__(cls, **kwargs):
        if "ports" not in cls.__dict__:
            cls.ports = (Port("n", cls.domain, "node (the other end is ground)"),)
        super().__init_subclass__(**kwargs)

    def terminals(self) -> tuple[str, str]:
        return self.node("n"), "ground"


class TwoPort(Component):
    """Partial base: a transformer or gyrator between port pairs ``(a1, b1)`` and ``(a2, b2)``.

    Each port's through variable enters at its first node: transformer
    ``across2 = N across1, through2 = -through1/N``; gyrator ``through2 = -G across1,
    across2 = through1/G``. Leaves override :attr:`value` (N or G).
    """

    layout = "pairs"
    domains: ClassVar[tuple[str, str]] = ("translational", "translational")
    element_kind: ClassVar[Kind] = Kind.TRANSFORMER
    example_nodes = (("a", "ground"), ("b", "ground"))

    def __init_subclass__(cls, **kwargs):
        if "ports" not in cls.__dict__:
            d1, d2 = cls.domains
            cls.ports = (Port("a1", d1, "port 1, first node"),
                         Port("b1", d1, "port 1, second node"),
                         Port("a2", d2, "port 2, first node"),
                         Port("b2", d2, "port 2, second node"))
        super().__init_subclass__(**kwargs)

    @property
    def value(self) -> sp.Expr:  # pragma: no cover - abstract
        """Transformer ratio N or gyrator modulus G."""
        raise NotImplementedError

    def build(self, b: Builder) -> None:
        n = self.nodes
        b.element(None, self.element_kind, list(self.domains),
                  ((n["a1"], n["b1"]), (n["a2"], n["b2"])), self.value)


class Macro(Component):
    """Partial base: a subgraph with named ports; internal elements and nodes are named
    ``<name>_<local>``. Leaves implement :meth:`build`: each part that a leaf component
    models is added as that component, ``b.add(Leaf(self.internal(local), nodes, ...))``, so
    that its law is written once; ``b.element(local, ...)`` is for a law of the macro's own
    (see :class:`~lgraph.components.builder.Builder`)."""

    layout = "named"
