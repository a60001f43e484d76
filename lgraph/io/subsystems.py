"""Subsystems in netlists: a named group of elements defined once and instantiated many times.

A ``[[subsystem]]`` table defines ``name``, ``ports`` (its external nodes), ``parameters``
(name = default, in order), ``required`` (parameters without a default), its ``[[element]]``
tables (primitive elements, component kinds, or instances of other subsystems) and its
``[[displacement]]`` tables. An ``[[element]]`` table with a ``subsystem`` key is an instance:
``name``, ``subsystem``, ``nodes`` (the port connections, a table ``port = node`` or a list in
the order of ``ports``) and the parameters as fields. :func:`expand` flattens every instance
into primitive element tables before the graph is built (format in ``docs/netlist.md``):

- element ``R`` of instance ``sec1`` becomes ``sec1_R`` (names stay identifiers, as element
  names must: they name the derived symbols), internal node ``m`` becomes ``sec1.m``, a
  displacement ``x`` becomes ``sec1_x``; nested instances chain (``drive_chA_C``,
  ``drive.chA.m``);
- inside a subsystem, an expression may use only the subsystem's parameters, its
  displacements, ``t`` and the element's own ``across``/``through``; every other name is refused
  (pass it in as a parameter). Arguments are expressions of the enclosing scope (the netlist, or
  the enclosing subsystem); a default may use earlier parameters of its subsystem and names of
  the netlist;
- expressions are read by the safe parser (:mod:`lgraph.expressions.parser`) and the arguments are
  substituted into the sympy expressions; a field that is a parameter's name alone receives the
  argument as written, so ``"70 bar"`` is checked against that field's unit;
- a subsystem that uses itself (directly or through others) is refused, and the element count
  of the expansion is bounded before anything is expanded.

Examples
--------
>>> from lgraph import netlist
>>> nl = netlist.loads('''
... [[subsystem]]
... name = "rc"
... ports = ["a", "b"]
... parameters = {R = 1000.0, C = 1e-6}
... [[subsystem.element]]
... name = "R"
... kind = "D"
... domain = "electrical"
... nodes = ["a", "b"]
... value = "R"
... [[subsystem.element]]
... name = "C"
... kind = "A"
... domain = "electrical"
... nodes = ["b", "ground"]
... value = "C"
... [[element]]
... name = "Vs"
... kind = "across_source"
... domain = "electrical"
... nodes = ["in", "ground"]
... value = "V_s"
... [[element]]
... name = "s1"
... subsystem = "rc"
... nodes = {a = "in", b = "mid"}
... [[element]]
... name = "s2"
... subsystem = "rc"
... nodes = ["mid", "out"]
... R = "2*R_2"
... ''')
>>> [el.name for el in nl.graph.elements]
['Vs', 's1_R', 's1_C', 's2_R', 's2_C']
>>> nl.graph.element("s2_R").value
2*R_2
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import sympy as sp

from lgraph.domains import REFERENCE
from lgraph.errors import ElementError, NetlistError
from lgraph.expressions.parser import (
    ACROSS,
    THROUGH,
    TIME,
    ValueProblem,
    parse_number,
    parse_value,
    unit_of,
)

__all__ = ["INSTANCE_KEYS", "SUBSYSTEM_KEYS", "Subsystem", "expand"]

from lgraph.io.subsystem_defs import (
    _DISPLACEMENT_KEYS,
    _IDENT,
    _NOT_PARAMETERS,
    INSTANCE_KEYS,
    SUBSYSTEM_KEYS,
    Bad,
    Subsystem,
    _cycles,
    _leaves,
    _read,
    _sizes,
)


class _Scope:
    """Names of one instance: parameter -> argument (as written, in netlist terms), and the
    renamed displacements; expressions of the subsystem are rewritten into netlist terms."""

    def __init__(self, where: str, raw: dict[str, Any], displacements: dict[str, str],
                 units: dict[str, str]):
        self.where, self.raw, self.units = where, raw, units
        self.renamed = {sp.Symbol(k): sp.Symbol(v) for k, v in displacements.items()}
        self._exprs: dict[str, sp.Expr] = {}

    def expr(self, name: str) -> sp.Expr:
        if name not in self._exprs:
            v = self.raw[name]
            if isinstance(v, str) and unit_of(v) is not None:
                unit = self.units.get(name)
                if unit is None:
                    raise ValueProblem(f"{self.where}: parameter {name!r} = {v!r} has a unit, "
                                       "but it is not used alone as a value whose unit is "
                                       "known; give it in SI")
                v = parse_number(v, unit=unit)
            self._exprs[name] = parse_value(v)
        return self._exprs[name]

    def field(self, value: Any, what: str) -> Any:
        """``value`` (a field of an element of the subsystem) in netlist terms."""
        if isinstance(value, list):
            return [self.field(v, what) for v in value]
        if isinstance(value, Mapping):
            return {k: self.field(v, what) for k, v in value.items()}
        if isinstance(value, str) and value.strip() in self.raw:
            return self.raw[value.strip()]  # a parameter alone: the argument as written
        if not isinstance(value, str | sp.Basic) or (isinstance(value, str)
                                                      and unit_of(value) is not None):
            return value  # numbers and quantities use no names
        try:
            e = parse_value(value)
        except ValueProblem as exc:
            raise ValueProblem(f"{what}: {exc}") from None
        names = {s.name for s in e.free_symbols}
        unknown = sorted(names - set(self.raw) - {s.name for s in self.renamed}
                         - {ACROSS.name, THROUGH.name, TIME.name})
        if unknown:
            raise ValueProblem(f"{what} uses {', '.join(map(repr, unknown))}, which "
                               f"{'is' if len(unknown) == 1 else 'are'} neither a parameter nor "
                               "a displacement of the subsystem; declare it in the subsystem's "
                               "parameters (an instance then passes the netlist's name)")
        sub = {sp.Symbol(n): self.expr(n) for n in names if n in self.raw}
        if not sub and not any(s in self.renamed for s in e.free_symbols):
            return value
        _check_substitution(e, sub, what)
        return e.xreplace({**sub, **self.renamed})


class _Expander:
    def __init__(self, subs: dict[str, Subsystem], bad: Bad, kinds: Callable[[], Any]):
        self.subs, self.bad, self.kinds = subs, bad, kinds
        self.origin: dict[str, str] = {}  # flattened element name -> its origin, for messages
        self.internal: dict[str, str] = {}  # flattened internal node -> instance path
        self.displacements: list[dict[str, Any]] = []
        self.pending: set[str] = set()  # nodes of instances that could not be expanded
        self.taken: dict[str, str] = {}  # element names in the netlist -> what they are
        self._units: dict[str, dict[str, str]] = {}

    def units(self, sub: Subsystem) -> dict[str, str]:
        """SI unit of each parameter used alone as a value with a known unit."""
        if sub.name not in self._units:
            from lgraph.io.netlist import _parameter_units

            own = [e for e in sub.elements if isinstance(e, Mapping) and "subsystem" not in e]
            uses_components = any("." in str(e.get("kind", "")) for e in own)
            self._units[sub.name] = _parameter_units(
                own, set(sub.order), self.kinds() if uses_components else None,
                lambda msg, cls=None: self.bad(f"subsystem {sub.name!r}: {msg}", ElementError))
        return self._units[sub.name]

    def instance(self, spec: Mapping[str, Any], *, path: str, prefix: str,
                 resolve: Callable[[Any, str], Any], nodes_of: Callable[[Any], Any]
                 ) -> list[dict[str, Any]]:
        """The flattened element tables of one instance (problems reported, not raised)."""
        name = spec.get("name")
        label = f"instance {path + str(name)!r}"
        if not isinstance(name, str) or not _IDENT.fullmatch(name):
            self.bad(f"instance {name!r}: the name must be letters, digits and '_', starting "
                     "with a letter")
            return []
        sub = self.subs.get(spec["subsystem"]) if isinstance(spec["subsystem"], str) else None
        if sub is None:
            self.pending |= {nodes_of(n) for n in _leaves(spec.get("nodes"))}
            self.bad(f"{label}: unknown subsystem {spec['subsystem']!r}; defined subsystems: "
                     f"{', '.join(sorted(self.subs)) or 'none'}")
            return []
        label = f"{label} (subsystem {sub.name!r})"
        problems: list[str] = []
        args = {k: v for k, v in spec.items() if k not in INSTANCE_KEYS}
        for k in sorted(set(args) - set(sub.order)):
            problems.append(f"{label}: unknown parameter {k!r}; the parameters of "
                            f"{sub.name!r} are {', '.join(sub.order) or 'none'}")
        connected = {p: nodes_of(n)  # in the enclosing scope's terms
                     for p, n in self._ports(spec.get("nodes"), sub, label, problems).items()}
        raw = self._arguments(sub, args, label, resolve, problems)
        for msg in problems:
            self.bad(msg, ElementError)
        if problems:
            self.pending |= {nodes_of(n) for n in _leaves(spec.get("nodes"))}
            return []
        here = f"{path}{name}."
        disps = self._displacements(sub, prefix + name, here, label, connected)
        scope = _Scope(label, raw, disps, self.units(sub))

        def node(n: Any) -> Any:
            if isinstance(n, list):
                return [node(x) for x in n]
            if isinstance(n, Mapping):
                return {k: node(v) for k, v in n.items()}
            n = str(n)
            if n == REFERENCE:
                return n
            if n in connected:
                return connected[n]
            self.internal[here + n] = label
            return here + n

        out: list[dict[str, Any]] = []
        for i, el in enumerate(sub.elements):
            ename = el.get("name", f"#{i + 1}") if isinstance(el, Mapping) else f"#{i + 1}"
            what = f"{label}, element {ename!r}"
            if not isinstance(el, Mapping) or not isinstance(el.get("name"), str) or \
                    not _IDENT.fullmatch(el["name"]):
                self.bad(f"{what}: an element is a table with a name (letters, digits and '_', "
                         "starting with a letter)")
            elif "subsystem" in el:
                out += self.instance(
                    el, path=here, prefix=f"{prefix}{name}_",
                    resolve=lambda v, w, s=scope: s.field(v, w), nodes_of=node)
            else:
                flat = self._element(el, what, sub, scope, node, path=path, prefix=prefix,
                                     name=name)
                if flat is not None:
                    out.append(flat)
        return out

    def _arguments(self, sub: Subsystem, args: Mapping[str, Any], label: str,
                   resolve: Callable[[Any, str], Any], problems: list[str]) -> dict[str, Any]:
        """Every parameter's value: the instance's argument (read in the enclosing scope) or
        the subsystem's default (which may use earlier parameters and netlist names)."""
        raw: dict[str, Any] = {}
        for p in sub.order:
            v = args.get(p, sub.defaults.get(p))
            if v is None:
                problems.append(f"{label}: parameter {p!r} has no default; give it "
                                f"({p} = ...)")
                continue
            if isinstance(v, bool) or not isinstance(v, str | numbers.Real) or (
                    isinstance(v, float) and not math.isfinite(v)):
                problems.append(f"{label}: parameter {p!r} must be a finite number or an "
                                f"expression, got {v!r}")
                continue
            try:
                if p in args:  # an argument is in the enclosing scope
                    raw[p] = resolve(v, f"{label}: parameter {p!r}")
                else:  # a default may use earlier parameters and netlist names
                    raw[p] = self._default(v, p, sub, raw, label)
            except ValueProblem as exc:
                problems.append(str(exc))
        return raw

    def _element(self, el: Mapping[str, Any], what: str, sub: Subsystem, scope: _Scope,
                 node: Callable[[Any], Any], *, path: str, prefix: str,
                 name: str) -> dict[str, Any] | None:
        """One element of an instance, flattened: its nodes mapped, its fields read in the
        instance's scope, its name made unique; None (reported) if it cannot be."""
        flat = {}
        try:
            for k, v in el.items():
                if k == "nodes":
                    flat[k] = node(v)
                elif k in _NOT_PARAMETERS:
                    flat[k] = v
                else:
                    flat[k] = scope.field(v, f"{what}, {k}")
        except ValueProblem as exc:
            self.bad(str(exc), ElementError)
            self.pending |= _leaves(node(el.get("nodes", [])))
            return None
        flat["name"] = fn = f"{prefix}{name}_{el['name']}"
        mine = f"element {el['name']!r} of instance {path + name!r}"
        if fn in self.taken:
            self.bad(f"{what}: its name in the netlist, {fn!r}, is also {self.taken[fn]}; "
                     "rename one of them", ElementError)
            return None
        self.taken[fn] = mine
        if "kind" in el and "." not in str(el["kind"]):
            flat.setdefault("description", f"{mine} (subsystem {sub.name!r})")
        self.origin[fn] = what
        return flat

    def _ports(self, nodes: Any, sub: Subsystem, label: str, problems: list[str]
               ) -> dict[str, str]:
        if isinstance(nodes, list):
            if len(nodes) != len(sub.ports):
                problems.append(f"{label}: nodes lists {len(nodes)} nodes, but the subsystem "
                                f"has {len(sub.ports)} ports ({', '.join(sub.ports)})")
                return {}
            nodes = dict(zip(sub.ports, nodes, strict=True))
        if not isinstance(nodes, Mapping):
            problems.append(f"{label}: nodes must be a table port = node (ports: "
                            f"{', '.join(sub.ports) or 'none'}) or a list in that order")
            return {}
        for k in sorted(set(nodes) - set(sub.ports)):
            problems.append(f"{label}: {k!r} is not a port of {sub.name!r}; its ports are "
                            f"{', '.join(sub.ports) or 'none'}")
        for p in sub.ports:
            if p not in nodes:
                problems.append(f"{label}: port {p!r} is not connected; give nodes.{p}")
            elif not isinstance(nodes[p], str) or "@" in nodes[p]:
                problems.append(f"{label}: port {p!r} is connected to {nodes[p]!r}; a node is "
                                "a name without '@'")
        return {p: str(nodes[p]) for p in sub.ports if p in nodes}

    def _default(self, v: Any, p: str, sub: Subsystem, raw: dict[str, Any], label: str) -> Any:
        if not isinstance(v, str) or unit_of(v) is not None:
            return v
        e = parse_value(v)
        later = sorted(s.name for s in e.free_symbols
                       if s.name in sub.order[sub.order.index(p):] and s.name != p)
        if later:
            raise ValueProblem(f"{label}: the default of {p!r} ({v!r}) uses the later "
                               f"parameter(s) {', '.join(later)}; parameters are read in order, "
                               "so put those first")
        sub_ = {sp.Symbol(k): _Scope(label, raw, {}, self.units(sub)).expr(k)
                for k in raw if sp.Symbol(k) in e.free_symbols}
        if sub_:
            _check_substitution(e, sub_, f"{label}: the default of {p!r}")
        return e.xreplace(sub_) if sub_ else v

    def _displacements(self, sub: Subsystem, flat_prefix: str, here: str, label: str,
                       connected: dict[str, str]) -> dict[str, str]:
        renamed = {}
        for i, d in enumerate(sub.displacements):
            if not isinstance(d, Mapping) or not {"name", "domain", "nodes"} <= set(d) or \
                    not isinstance(d["nodes"], list):
                self.bad(f"{label}: displacement #{i + 1} needs name, domain and nodes")
                continue
            for k in sorted(set(d) - _DISPLACEMENT_KEYS):
                self.bad(f"{label}: displacement {d['name']!r}: unknown key {k!r}")
            renamed[str(d["name"])] = f"{flat_prefix}_{d['name']}"
            nodes = [n if n == REFERENCE else connected.get(n, here + str(n))
                     for n in map(str, d["nodes"])]
            self.displacements.append({"name": renamed[str(d["name"])], "domain": d["domain"],
                                       "nodes": nodes})
        return renamed


def expand(data: Mapping[str, Any], elements: list[Any], bad: Bad, kinds: Callable[[], Any],
           limit: int) -> tuple[list[Any] | None, list[dict[str, Any]], dict[str, str], set[str]]:
    """Flatten the instances among ``elements``.

    Parameters
    ----------
    data : mapping
        The netlist (its ``subsystem`` array is read).
    elements : list
        The netlist's ``[[element]]`` tables.
    bad : callable
        ``bad(message, cls)`` collects a problem.
    kinds : callable
        Returns the registered component kinds (loaded only if needed).
    limit : int
        Most elements the expansion may produce (refused before expanding).

    Returns
    -------
    elements, displacements, origin, pending
        The element tables with every instance replaced by its elements (in place, in
        order; ``None`` if a subsystem uses itself: nothing can be built), the displacements
        of the instances, for each flattened element name the instance and element it comes
        from, and the nodes of instances that could not be expanded.

    Raises
    ------
    NetlistError
        If the expansion would exceed ``limit`` elements.
    """
    subs = _read(data.get("subsystem", []), bad)
    if "subsystem" not in data and not any(isinstance(e, Mapping) and "subsystem" in e
                                           for e in elements):
        return elements, [], {}, set()
    if _cycles(subs, bad):
        return None, [], {}, set()
    sizes = _sizes(subs)
    total = sum(sizes.get(str(e.get("subsystem")), 0)
                if isinstance(e, Mapping) and "subsystem" in e else 1 for e in elements)
    if total > limit:
        raise NetlistError(f"the subsystem instances expand to {total} elements; the limit is "
                           f"{limit} (lgraph.io.netlist.LIMITS['elements'])")
    ex = _Expander(subs, bad, kinds)
    ex.taken = {e["name"]: f"the netlist's element {e['name']!r}" for e in elements
                if isinstance(e, Mapping) and "subsystem" not in e
                and isinstance(e.get("name"), str)}
    out: list[Any] = []
    for e in elements:
        if isinstance(e, Mapping) and "subsystem" in e:
            out += ex.instance(e, path="", prefix="", resolve=lambda v, w: v,
                               nodes_of=lambda n: n)
        else:
            out.append(e)
    top_nodes = set()
    for e in elements:
        if isinstance(e, Mapping):
            top_nodes |= _leaves(e.get("nodes"))
    for n in sorted(top_nodes & set(ex.internal)):
        bad(f"node {n!r} is used outside {ex.internal[n]}, where it is an internal node; "
            "rename the node (internal nodes of an instance are written 'instance.node')")
    return out, ex.displacements, ex.origin, ex.pending


def _check_substitution(e: sp.Expr, sub: dict, what: str) -> None:
    """Refuse ``e.xreplace(sub)`` before building it if the result exceeds the expression
    limits (an argument used twice per level doubles the tree at every level of nesting)."""
    from lgraph.expressions.builder import HYPERBOLIC_NODES, LIMITS, measure_parts, weight

    m = measure_parts(e, sub)
    size, hyperbolic, arguments = weight([m]), m[1], m[2]
    if size > LIMITS["size"]:
        raise ValueProblem(f"{what}: with the arguments substituted the expression has {size} "
                           f"nodes (each sinh, cosh or tanh counts {HYPERBOLIC_NODES[0]}, or "
                           f"{HYPERBOLIC_NODES[1]} if it holds another); the "
                           f"limit is {LIMITS['size']} "
                           "(lgraph.expressions.LIMITS['size']); pass a shorter argument, or "
                           "name the repeated part with a [[definition]] and pass its name")
    if hyperbolic > LIMITS["hyperbolic"]:
        raise ValueProblem(f"{what}: with the arguments substituted, sinh, cosh or tanh are "
                           f"nested {hyperbolic} deep; the limit is {LIMITS['hyperbolic']} "
                           "(lgraph.expressions.LIMITS['hyperbolic']; sympy's work doubles with "
                           "each level): write the inner one with exp")
    if arguments > LIMITS["arguments"]:
        raise ValueProblem(f"{what}: with the arguments substituted, a Min or Max has "
                           f"{arguments} arguments (nested ones merged); the limit is "
                           f"{LIMITS['arguments']} (lgraph.expressions.LIMITS['arguments'])")
