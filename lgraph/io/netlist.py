"""Netlist files: a circuit written in TOML (format in ``docs/netlist.md``).

Examples
--------
>>> from lgraph import netlist
>>> nl = netlist.loads('''
... name = "tank"
... [parameters]
... R1 = 5.0e8
... [[element]]
... name = "Ps"
... kind = "across_source"
... domain = "hydraulic"
... nodes = ["s", "ground"]
... value = "P_s"
... [[element]]
... name = "Rout"
... kind = "D"
... domain = "hydraulic"
... nodes = ["s", "ground"]
... value = "R1"
... ''')
>>> nl.graph.formulate().inputs
(P_s,)
"""

from __future__ import annotations

import html
import math
import numbers
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import sympy as sp

from lgraph.constraints import violations
from lgraph.errors import ElementError, LGraphError, NetlistError, ValidationError, raise_collected
from lgraph.expressions.parser import ValueProblem, parse_number
from lgraph.graph.elements import KINDS
from lgraph.graph.linear_graph import LinearGraph, name_clashes
from lgraph.io.netlist_write import FORMAT_VERSION, dump, dumps
from lgraph.io.subsystems import expand

__all__ = ["FORMAT_VERSION", "LIMITS", "Netlist", "component_kinds", "dump", "dumps", "load",
           "loads", "parse"]

TOP_KEYS = {"format_version", "name", "description", "inputs", "parameters", "element",
            "displacement", "names", "definition", "keep", "prefer_tree", "prefer_link",
            "subsystem"}
DEFINITION_KEYS = {"name", "value", "unit", "description"}
ELEMENT_KEYS = {"name", "kind", "domain", "nodes", "value", "law", "admittance", "description"}
DISPLACEMENT_KEYS = {"name", "domain", "nodes", "description"}
COMPONENT_GROUP = "lgraph.components"
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
#: Bounds on the work a netlist may cause (formulation time grows with the element count:
#: about 20 s for 3000 elements).
LIMITS = {"elements": 10_000, "characters": 20_000_000,
          "expression_nodes": 100_000}  # all element expressions after expansion, in total


@dataclass
class Netlist:
    """A netlist read into a graph.

    Attributes
    ----------
    name : str
    graph : LinearGraph
    parameters : dict
        Numeric parameter values by name (from ``[parameters]``), in SI.
    description : str
    units : dict
        SI unit of each parameter that is used whole as an element's value or a component's
        parameter (where a value with a unit, ``"70 bar"``, is accepted for it).
    """

    name: str
    graph: LinearGraph
    parameters: dict[str, float] = field(default_factory=dict)
    description: str = ""
    units: dict[str, str] = field(default_factory=dict)

    def dumps(self) -> str:
        """This netlist as TOML text (:func:`lgraph.io.netlist.dumps`)."""
        return dumps(self)

    def formulate(self, *, symbolic: bool = False):
        """State equations with the ``[parameters]`` values substituted, or kept as symbols.

        Parameters
        ----------
        symbolic : bool
            Keep every ``[parameters]`` entry as the symbol of its name (``R1``, not
            ``5e8``): printing, LaTeX and the derivation report then show the symbols, and a
            ``[[definition]]`` that uses a parameter shows it as itself. Numbers written
            literally in an element (``k = 0.05``) have no name and stay numbers.

        Examples
        --------
        >>> from lgraph import netlist
        >>> nl = netlist.loads(
        ...     'name = "drain"\\n[parameters]\\nR1 = 5.0e8\\n'
        ...     '[[element]]\\nname = "Ps"\\nkind = "across_source"\\ndomain = "hydraulic"\\n'
        ...     'nodes = ["s", "ground"]\\nvalue = "P_s"\\n'
        ...     '[[element]]\\nname = "Rout"\\nkind = "D"\\ndomain = "hydraulic"\\n'
        ...     'nodes = ["s", "ground"]\\nvalue = "R1"\\n')
        >>> nl.formulate(symbolic=True).parameters
        (R1,)
        >>> nl.formulate().parameters
        ()
        """
        eqs, values = self.parametric()
        return eqs if symbolic else eqs.subs(values)

    def parameter_rows(self, changed: frozenset[str] | set[str] = frozenset()
                       ) -> list[dict[str, Any]]:
        """One row per ``[parameters]`` value: ``name``, ``value`` (SI), ``unit`` (SI, empty
        when not known), ``description``, ``source`` (``"--set"`` for names in ``changed``)."""
        return [{"name": k, "value": float(v), "unit": self.units.get(k, ""),
                 "description": "",
                 "source": "--set" if k in changed else f"netlist {self.name!r}"}
                for k, v in self.parameters.items()]

    def parameter_table(self, *, units: Any = None):
        """The parameters as a table (Jupyter shows it; ``.text()``, ``.markdown()``,
        ``.csv()``), in display units (``units="bar,L/min"``, see
        :func:`lgraph.expressions.display_units.display_units`; default SI).

        Examples
        --------
        >>> from lgraph.io import gallery, netlist
        >>> import tempfile
        >>> nl = netlist.load(gallery.write("line_tank", tempfile.mkdtemp()))
        >>> "<td>C_tank</td>" in nl.parameter_table()._repr_html_()
        True
        """
        from lgraph.display.tables import parameter_table

        return parameter_table(self.parameter_rows(), units=units,
                               title=f"parameters of {self.name!r}")

    def _repr_html_(self) -> str:
        return (f"<p>netlist {html.escape(repr(self.name))}: "
                f"{len(self.graph.elements)} elements</p>"
                + self.parameter_table()._repr_html_())

    def parametric(self):
        """State equations with the ``[parameters]`` kept as symbols, and the values of those
        the equations use: what :func:`lgraph.compile` takes, so that the values are a runtime
        vector (a sweep or ``--set`` changes them without deriving or compiling again)."""
        eqs = self.graph.formulate(parameters=self.parameters)
        used = {p.name for p in eqs.parameters}
        return eqs, {k: v for k, v in self.parameters.items() if k in used}


def component_kinds() -> dict[str, Any]:
    """Component kinds registered under the ``lgraph.components`` entry-point group."""
    return {ep.name: ep for ep in entry_points(group=COMPONENT_GROUP)}


def load(path: str | Path) -> Netlist:
    """Read a netlist file.

    Raises
    ------
    NetlistError
        If the file is missing or not valid TOML (with the line and column).
    ValidationError
        Listing every element and topology problem.
    """
    p = Path(path)
    most = LIMITS["characters"]
    try:
        with p.open("rb") as f:  # a bounded read: /dev/zero or a huge file is not read whole
            raw = f.read(most + 1)
    except OSError as exc:
        raise NetlistError(f"cannot read netlist {str(p)!r}: {exc.strerror}") from None
    if len(raw) > most:
        raise NetlistError(f"{p!s}: the netlist is larger than {most} bytes; the limit is "
                           f"{most} characters (lgraph.io.netlist.LIMITS['characters'])")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise NetlistError(f"{p!s}: line {line}: not UTF-8 text (byte "
                           f"0x{raw[exc.start]:02x}); save the netlist as UTF-8") from None
    return loads(text, source=str(p))


def loads(text: str, *, source: str = "<string>") -> Netlist:
    """Read a netlist from TOML text (see :func:`load`)."""
    if len(text) > LIMITS["characters"]:
        raise NetlistError(f"{source}: the netlist has {len(text)} characters; the limit is "
                           f"{LIMITS['characters']} (lgraph.io.netlist.LIMITS['characters'])")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise NetlistError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise NetlistError(f"{source}: not valid TOML: arrays or tables nested too "
                           "deeply") from None
    try:
        return parse(data, source=source)
    except RecursionError:
        raise NetlistError(f"{source}: values nested too deeply") from None


def parse(data: Mapping[str, Any], *, source: str = "<netlist>") -> Netlist:
    """Build a :class:`Netlist` from a mapping shaped like the TOML file.

    Every problem (unknown keys, bad elements, bad parameters, topology) is collected and
    raised once. Stages: the header (keys, version, inputs, the element list), the expansion
    of subsystems with its bounds, the elements, the displacements, the formulation options
    and names, then the parameters against what the elements use.
    """
    if not isinstance(data, Mapping):
        raise NetlistError(f"{source}: a netlist is a table, got {type(data).__name__}")
    r = _Reading(source)
    name, inputs, elements = _header(data, r)
    graph = r.graph = LinearGraph(name)
    params, quantities = _parameters(data.get("parameters", {}), r.bad)
    limit = LIMITS["elements"]
    try:
        elements, sub_disps, r.origin, r.pending = expand(data, elements, r.bad,
                                                          r.registered, limit)
    except NetlistError as exc:
        raise NetlistError(f"{source}: {exc}") from None
    if elements is None:  # a subsystem uses itself: nothing can be built
        raise_collected(r.problems)
    if len(elements) > limit:  # a bound on the work: refused before anything is built
        raise NetlistError(f"{source}: {len(elements)} [[element]] entries; the limit is "
                           f"{limit} (lgraph.io.netlist.LIMITS['elements'])")
    _bound_expressions(elements, source)
    for i, spec in enumerate(elements):
        _element(r, i, spec, limit)
    _displacements(r, data, sub_disps)
    graph.declare_inputs(*[n for n in inputs if n not in r.maybe_used])
    _formulation_options(graph, data, r.bad, r.problems, source)
    _names(r, data.get("names", {}))
    units = _parameter_units(elements, params.keys() | quantities.keys(), r.kinds, r.bad)
    _check_parameters(r, params, quantities, units)
    r.problems += [(cls, f"{source}: {p}") for cls, p in graph.problems(pending=r.pending)]
    raise_collected(r.problems)
    return Netlist(name, graph, params, str(data.get("description", "")), units)


@dataclass
class _Reading:
    """What the stages of :func:`parse` share: the problems found so far, the graph being
    built, the component kinds (looked up once, when first needed) and the elements that
    could not be built (their nodes and names cause no follow-up errors)."""

    source: str
    problems: list[tuple[type[ValidationError], str]] = field(default_factory=list)
    graph: Any = None
    kinds: dict[str, Any] | None = None
    origin: dict[str, str] = field(default_factory=dict)
    pending: set[str] = field(default_factory=set)
    maybe_used: set[str] = field(default_factory=set)  # names in the fields of those

    def bad(self, msg: str, cls: type[ValidationError] = NetlistError) -> None:
        self.problems.append((cls, f"{self.source}: {msg}"))

    def registered(self) -> dict[str, Any]:
        if self.kinds is None:
            self.kinds = component_kinds()
        return self.kinds

    def add(self, exc: LGraphError, inside: str = "") -> None:
        self.problems.extend((type(exc), f"{self.source}: {inside}{p}") for p in exc.problems)


def _header(data: Mapping[str, Any], r: _Reading) -> tuple[str, list[str], list[Any]]:
    """The netlist's name, inputs and element list, with the top-level keys checked."""
    for k in sorted(set(data) - TOP_KEYS):
        r.bad(f"unknown top-level key {k!r}; allowed: {', '.join(sorted(TOP_KEYS))}")
    version = data.get("format_version", FORMAT_VERSION)
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise NetlistError(f"{r.source}: format_version = {version!r} is not supported; this "
                           f"lgraph reads format_version = {FORMAT_VERSION} (write that, or omit "
                           "the key)")
    name = str(data.get("name", Path(r.source).stem))
    inputs = data.get("inputs", [])
    if not isinstance(inputs, list) or not all(isinstance(i, str) for i in inputs):
        r.bad(f"inputs must be a list of names, got {inputs!r}")
        inputs = []
    elements = data.get("element", [])
    if not isinstance(elements, list):
        r.bad("[[element]] must be an array of tables")
        elements = []
    if not elements:
        r.bad("no [[element]] entries; a netlist needs at least one element")
    return name, inputs, elements


def _element(r: _Reading, i: int, spec: Any, limit: int) -> None:
    """Add one (expanded) element to the graph, or note what is wrong with it."""
    where = f"element #{i + 1}"
    if not isinstance(spec, Mapping):
        r.bad(f"{where} must be a table")
        return
    before = len(r.problems)
    if len(r.graph.elements) > limit:
        raise NetlistError(f"{r.source}: the elements up to {where} expand to "
                           f"{len(r.graph.elements)} graph elements; the limit is {limit} "
                           "(lgraph.io.netlist.LIMITS['elements'])")
    label = f"element {spec.get('name', where)!r}"
    if spec.get("name") in r.origin:
        label = f"{r.origin[spec['name']]} ({label})"
    kind = spec.get("kind")
    if isinstance(kind, str) and "." in kind:
        _add_component(r.graph, spec, kind, r.registered(), label, r.bad)
    elif _plain_element_problem(r, spec, kind, label):
        pass
    else:
        try:
            r.graph.add_element(spec["name"], kind, spec["domain"], spec["nodes"],
                                spec.get("value"), law=spec.get("law"),
                                admittance=spec.get("admittance"),
                                info={"description": str(spec["description"])}
                                if "description" in spec else None)
        except LGraphError as exc:
            r.add(exc, f"{r.origin[spec['name']]}: " if spec["name"] in r.origin else "")
    if len(r.problems) > before:
        _remember(spec, r.pending, r.maybe_used)


def _plain_element_problem(r: _Reading, spec: Mapping[str, Any], kind: Any, label: str) -> bool:
    """Report the unknown keys, missing fields and unknown kind of a plain element; True if
    it cannot be built."""
    for k in sorted(set(spec) - ELEMENT_KEYS):
        r.bad(f"{label}: unknown key {k!r}; allowed: {', '.join(sorted(ELEMENT_KEYS))}",
              NetlistError)
    missing = [k for k in ("name", "kind", "domain", "nodes") if k not in spec]
    if missing:
        r.bad(f"{label}: missing {', '.join(missing)}")
        return True
    if kind not in KINDS:
        r.bad(f"{label}: unknown kind {kind!r}; use one of {', '.join(KINDS)} or a "
              "component kind such as 'hydraulic.Orifice'", ElementError)
        return True
    return False


def _displacements(r: _Reading, data: Mapping[str, Any], sub_disps: list[Any]) -> None:
    """``[[displacement]]`` entries, the netlist's own and those of its subsystems."""
    disps = data.get("displacement", [])
    disps = [*disps, *sub_disps] if isinstance(disps, list) else disps
    for i, spec in enumerate(disps if isinstance(disps, list) else []):
        label = f"displacement {spec.get('name', i + 1)!r}" if isinstance(spec, Mapping) else ""
        if not isinstance(spec, Mapping) or not {"name", "domain", "nodes"} <= set(spec):
            r.bad(f"displacement #{i + 1} needs name, domain and nodes")
            continue
        for k in sorted(set(spec) - DISPLACEMENT_KEYS):
            r.bad(f"{label}: unknown key {k!r}")
        try:
            r.graph.add_displacement(spec["name"], spec["domain"], spec["nodes"])
        except LGraphError as exc:
            r.add(exc)


def _names(r: _Reading, names: Any) -> None:
    """``[names]``: the user's names for derived variables."""
    if not isinstance(names, Mapping) or not all(isinstance(v, str) for v in names.values()):
        r.bad(f"[names] must be a table of derived name = \"new name\", got {names!r}")
        return
    try:
        r.graph.name_variables(names)
    except LGraphError as exc:
        r.add(exc)


def _check_parameters(r: _Reading, params: dict[str, Any], quantities: Mapping[str, str],
                      units: Mapping[str, str]) -> None:
    """Read the parameters given with units (now that the units the elements expect are
    known), then refuse names that clash and parameters no element uses."""
    for k, text in quantities.items():
        try:
            params[k] = parse_number(text, unit=units.get(k))
        except ValueProblem as exc:
            r.bad(f"parameter {k!r}: {exc}", ElementError)
    used = {s.name for s in r.graph.symbols()}
    clashes = {p: name_clashes(r.graph, [p], "parameter") for p in params}
    for p in params:
        for msg in clashes[p]:
            r.bad(msg, ElementError)
        if p not in used and p not in r.maybe_used and not clashes[p]:
            r.bad(f"parameter {p!r} is not used by any element; remove it or fix its name")
    for msg in violations(r.graph.constraints, params):
        r.bad(msg, ElementError)


def _formulation_options(graph, data, bad, problems, source) -> None:
    """``[[definition]]`` (named intermediates), ``keep``, ``prefer_tree``, ``prefer_link``."""
    defs = data.get("definition", [])
    if not isinstance(defs, list):
        bad("[[definition]] must be an array of tables")
        defs = []
    for i, spec in enumerate(defs):
        if not isinstance(spec, Mapping) or not {"name", "value"} <= set(spec):
            bad(f"definition #{i + 1} needs a name and a value")
            continue
        for k in sorted(set(spec) - DEFINITION_KEYS):
            bad(f"definition {spec['name']!r}: unknown key {k!r}; allowed: "
                f"{', '.join(sorted(DEFINITION_KEYS))}")
        try:
            graph.define(spec["name"], spec["value"], unit=str(spec.get("unit", "")),
                         description=str(spec.get("description", "")))
        except LGraphError as exc:
            problems.extend((type(exc), f"{source}: {p}") for p in exc.problems)
    for key, method in (("keep", graph.keep), ("prefer_tree", graph.prefer_in_tree),
                        ("prefer_link", graph.prefer_as_link)):
        names = data.get(key, [])
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            bad(f"{key} must be a list of names, got {names!r}")
            continue
        try:
            method(*names)
        except LGraphError as exc:
            problems.extend((type(exc), f"{source}: {p}") for p in exc.problems)


def _bound_expressions(elements: list[Any], source: str) -> None:
    """Refuse a netlist whose element expressions, after subsystems are expanded, exceed
    ``LIMITS["expression_nodes"]`` in total (before any of them is built into the graph)."""
    from lgraph.expressions.builder import HYPERBOLIC_NODES, measure_parts, parse_text, weight
    from lgraph.expressions.builder import LIMITS as LIMITS_EXPR
    from lgraph.expressions.quantities import Quantity

    memo: dict = {}
    heavy = {}  # expression -> its weighted size

    def size(v: Any) -> int:
        if isinstance(v, Mapping):
            return sum(size(x) for x in v.values())
        if isinstance(v, list | tuple):
            return sum(size(x) for x in v)
        if isinstance(v, str):
            try:
                v = parse_text(v.strip())
            except Quantity:
                return 1  # a number, converted where the element is built
            except ValueProblem:  # refused where the element is built; reading it was work
                return min(len(v), LIMITS_EXPR["characters"])
        if not isinstance(v, sp.Basic):
            return 1
        if v not in heavy:
            heavy[v] = weight([measure_parts(v, {}, memo, memo)])
        return heavy[v]

    total, largest = 0, (0, "")
    for spec in elements:
        if not isinstance(spec, Mapping):
            continue
        n = sum(size(v) for k, v in spec.items()
                if k not in ("name", "kind", "domain", "nodes", "description", "subsystem"))
        total += n
        largest = max(largest, (n, str(spec.get("name"))))
        if total > LIMITS["expression_nodes"]:
            break  # refused: the rest need not be read
    if total > LIMITS["expression_nodes"]:
        raise NetlistError(f"{source}: the element values and laws total more than "
                           f"{LIMITS['expression_nodes']} expression nodes after expansion "
                           f"({total} up to element {spec.get('name')!r}; the largest, element "
                           f"{largest[1]!r}, has "
                           f"{largest[0]}; each sinh, cosh or tanh counts {HYPERBOLIC_NODES[0]}, "
                           f"or {HYPERBOLIC_NODES[1]} if it holds another) "
                           "(lgraph.io.netlist.LIMITS['expression_nodes']): name an expression "
                           "used by many elements once with a [[definition]] and use its name")


def _parameters(raw, bad) -> tuple[dict[str, float], dict[str, str]]:
    """Numbers by name, and the texts (``"70 bar"``, ``"2*pi"``) read once their units are
    known."""
    if not isinstance(raw, Mapping):
        bad("[parameters] must be a table of name = number")
        return {}, {}
    out, texts = {}, {}
    for k, v in raw.items():
        if not _IDENT.fullmatch(str(k)):
            bad(f"parameter name {k!r} is not a name (ASCII letters, digits and '_', starting "
                "with a letter)")
        elif isinstance(v, str):
            texts[str(k)] = v
        elif isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            bad(f"parameter {k!r} must be a finite number or a quantity such as \"70 bar\", "
                f"got {v!r}")
        else:
            out[str(k)] = float(v)
    return out, texts


def _parameter_units(elements, names, kinds, bad) -> dict[str, str]:
    """The SI unit of each parameter used whole as an element's value or as a component
    parameter; two uses that disagree in dimension are reported."""
    from lgraph.expressions.units import UnitProblem, element_value_unit, parse_unit

    seen: dict[str, tuple[str, str]] = {}

    def use(name, unit, where):
        if not isinstance(name, str) or name.strip() not in names or not unit:
            return
        name = name.strip()
        try:
            dim = parse_unit(unit).dimension
        except UnitProblem:  # a unit that is not fixed ("unit of u"): no unit accepted
            return
        if name in seen and parse_unit(seen[name][0]).dimension != dim:
            bad(f"parameter {name!r} is used as {seen[name][1]} [{seen[name][0]}] and as "
                f"{where} [{unit}]; these differ in dimension, use two parameters",
                ElementError)
        seen.setdefault(name, (unit, where))

    for i, spec in enumerate(elements if isinstance(elements, list) else []):
        if not isinstance(spec, Mapping):
            continue
        label = f"element {spec.get('name', f'#{i + 1}')!r}"
        kind = spec.get("kind")
        if isinstance(kind, str) and "." in kind:
            cls = _component_class(kind, kinds)
            for p in getattr(cls, "parameters", ()):
                use(spec.get(p.name), p.unit, f"{label} parameter {p.name!r}")
        elif isinstance(spec.get("domain"), str):
            use(spec.get("value"), element_value_unit(kind, spec["domain"]), f"{label} value")
    return {k: u for k, (u, _) in seen.items()}


def _component_class(kind, kinds):
    ep = (kinds or {}).get(kind)
    try:
        return ep.load() if ep is not None else None
    except Exception:  # reported when the element is built
        return None


def _remember(spec, pending: set[str], maybe_used: set[str]) -> None:
    """Note the nodes and the names in the fields of an element that could not be built, so
    that its absence does not cause follow-up errors (dangling nodes, unused parameters)."""
    def leaves(v):
        if isinstance(v, Mapping):
            for x in v.values():
                yield from leaves(x)
        elif isinstance(v, list | tuple):
            for x in v:
                yield from leaves(x)
        elif isinstance(v, str | int | sp.Basic) and not isinstance(v, bool):
            yield str(v)

    if isinstance(spec, Mapping):
        pending.update(leaves(spec.get("nodes", [])))
        for k, v in spec.items():
            if k not in ("name", "kind", "domain", "nodes", "description"):
                for text in leaves(v):
                    maybe_used.update(_IDENT.findall(text))


def _add_component(graph, spec, kind, kinds, label, bad) -> None:
    ep = kinds.get(kind)
    if ep is None:
        known = ", ".join(sorted(kinds)) or "none installed"
        bad(f"{label}: unknown component kind {kind!r}; registered component kinds: {known}")
        return
    try:
        cls = ep.load()
        cls.from_netlist(graph, spec)
    except LGraphError as exc:
        for p in exc.problems:
            bad(f"{label}: {p}" if not p.startswith(label) else p, type(exc))
    except Exception as exc:  # a broken third-party component must not give a traceback
        bad(f"{label}: component {kind!r} failed: {type(exc).__name__}: {exc}")

