"""`LinearGraph`: the mutable builder of a system's linear graph."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp

from lgraph.collector import collector_paused
from lgraph.constraints import Constraint
from lgraph.domains import DOMAINS, REFERENCE
from lgraph.errors import ElementError, TopologyError, raise_collected
from lgraph.expressions.parser import parse_value
from lgraph.graph.elements import Edge, Element, make_element
from lgraph.graph.options import FormulationOptions
from lgraph.graph.validate import topology_problems
from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.equations.state_equations import StateEquations
    from lgraph.formulation.tree import NormalTree

__all__ = ["Displacement", "LinearGraph", "name_clashes"]


@dataclass(frozen=True)
class Displacement:
    """A displacement state ``d(name)/dt = v_a - v_b`` (position, angle, volume, flux linkage).

    Attributes
    ----------
    name : str
        The state's symbol name, e.g. ``"x_p"``.
    domain : str
    a, b : str
        Internal node keys.
    """

    name: str
    domain: str
    a: str
    b: str

    @property
    def symbol(self) -> sp.Symbol:
        """The state symbol."""
        return sp.Symbol(self.name)


class LinearGraph(FormulationOptions):
    """A linear graph of physical elements, built element by element.

    Parameters
    ----------
    name : str
        A label used in reports and errors.

    Examples
    --------
    A pressure source feeding a tank through a line resistance:

    >>> g = LinearGraph("tank")
    >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    >>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
    >>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
    >>> g.formulate().derivative("P_C1")
    (-P_C1 + P_s)/(C*R)
    """

    def __init__(self, name: str = "graph"):
        self.name = str(name)
        self._elements: dict[str, Element] = {}
        self._displacements: dict[str, Displacement] = {}
        self._inputs: list[str] = []
        self._input_units: dict[str, set[str]] = {}
        self._names: dict[str, str] = {}
        self._preference: dict[str, bool] = {}
        self._definitions: dict = {}  # name -> lgraph.equations.intermediates.Definition
        self._keep: list[str] = []
        self._constraints: list[Constraint] = []
        self._variable_index: dict[str, str] | None = None  # built by _variables()

    # ------------------------------------------------------------ building
    def add_element(
        self,
        name: str,
        kind: Kind | str,
        domain: str | Iterable[str],
        nodes: Iterable,
        value: object = None,
        *,
        law: object = None,
        admittance: object = None,
        info: dict | None = None,
    ) -> Element:
        """Add an element of any kind.

        Parameters
        ----------
        name : str
            Unique name (letters, digits, ``_``; starts with a letter).
        kind : Kind or str
            A :class:`~lgraph.kinds.Kind` or its string: ``"A"``, ``"T"``, ``"D"``,
            ``"across_source"``, ``"through_source"``, ``"transformer"`` or ``"gyrator"``.
        domain : str or pair of str
            ``"hydraulic"``, ``"translational"``, ``"rotational"`` or ``"electrical"``; a
            two-port takes one domain for both ports or a pair.
        nodes : pair, or pair of pairs for a two-port
            ``(a, b)``: across = v_a - v_b, through flows a -> b. ``"ground"`` is the domain's
            reference node.
        value : number, str or sympy.Expr, optional
            C, L, R, source value, transformer ratio N or gyrator modulus G.
        law, admittance : str or sympy.Expr, optional
            Nonlinear D-type law ``across = law(through)`` and/or ``through = admittance(across)``.
        info : dict, optional
            Provenance stored on the element (component class, parameters).

        Returns
        -------
        Element

        Raises
        ------
        ElementError
            Listing every problem of this element (name, kind, domain, nodes, values).
        """
        el, problems = make_element(name, kind, domain, nodes, value, law=law,
                                    admittance=admittance, info=info)
        if isinstance(name, str) and (name in self._elements or name in self._displacements
                                      or name in self._definitions):
            problems.append(f"element {name!r}: the name is already used; names must be unique")
        elif el is not None:
            problems += self._variable_clashes(el)
        if problems:
            raise ElementError(problems)
        assert el is not None
        self._elements[el.name] = el
        if self._variable_index is not None and not self._displacements:
            self._variable_index.update(_element_variables(el))  # kept up to date: O(1)
        else:
            self._variable_index = None
        return el

    def _variables(self) -> dict[str, str]:
        """Every variable name of the graph -> what it is (for clash messages); built once
        and kept up to date as elements are added (a graph of thousands of elements is built
        in linear time), rebuilt after a removal or a displacement."""
        if self._variable_index is None:
            out: dict[str, str] = {}
            for el in self._elements.values():
                out.update(_element_variables(el))
            for d in self._displacements.values():
                out[d.name] = f"displacement {d.name!r}"
            self._variable_index = out
        return self._variable_index

    def _variable_clashes(self, el: Element) -> list[str]:
        taken = self._variables()
        out = []
        for e in el.edges:
            for var, role in ((e.across, "across"), (e.through, "through")):
                if var.name in taken:
                    out.append(f"element {el.name!r}: its {role} variable {var} is also "
                               f"{taken[var.name]}; rename one of the elements")
        return out

    def add_constraint(self, expr: object, kind: str, what: str, *, owner: str,
                       hint: str = "") -> None:
        """Declare that ``expr`` must satisfy ``kind`` (``"positive"``, ``"nonnegative"``,
        ``"nonzero"``, ``"fraction"``) once its symbols have numbers.

        Components declare their parameters' ranges this way, so a value given later (netlist
        ``[parameters]``, ``subs``, ``compile``/``simulate``) is checked as a literal would be.

        Parameters
        ----------
        expr : number, str or sympy.Expr
            The quantity.
        kind : str
            A key of :data:`lgraph.constraints.CONSTRAINTS`.
        what : str
            Start of the error message, naming who asks (``"element 'L1': length"``).
        owner : str
            The element the constraint belongs to (it is dropped with it).
        hint : str
            How to fix a violation (appended to the message).

        Examples
        --------
        >>> g = LinearGraph()
        >>> _ = g.add_D("R1", "electrical", ("a", "ground"), "R1_a + R1_b")
        >>> g.add_constraint("R1_a", "nonnegative", "part a of R1", owner="R1")
        >>> [c.what for c in g.constraints]
        ['part a of R1', "element 'R1': resistance R1_a + R1_b"]
        """
        self._constraints.append(Constraint(parse_value(expr), kind, str(what), str(owner),
                                            str(hint)))

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """Range constraints declared with :meth:`add_constraint` (of elements still in the
        graph), then those of the elements' symbolic values."""
        out = [c for c in self._constraints if c.owner in self._elements]
        out += [c for el in self._elements.values() for c in el.constraints]
        return tuple(out)

    def add_A(self, name: str, domain: str, nodes: Iterable, C: object) -> Element:
        """Add an A-type (capacitance, mass, inertia): through = C d(across)/dt."""
        return self.add_element(name, Kind.A, domain, nodes, C)

    def add_T(self, name: str, domain: str, nodes: Iterable, L: object) -> Element:
        """Add a T-type (inductance, fluid inertance, spring compliance 1/K):
        across = L d(through)/dt."""
        return self.add_element(name, Kind.T, domain, nodes, L)

    def add_D(
        self,
        name: str,
        domain: str,
        nodes: Iterable,
        R: object = None,
        *,
        law: object = None,
        admittance: object = None,
    ) -> Element:
        """Add a D-type: across = R through, or a nonlinear ``law`` / ``admittance``.

        Give the law in the form(s) you have: ``law`` (across as a function of ``through``)
        and/or ``admittance`` (through as a function of ``across``). When both are given they
        must be inverses of each other; the normal tree uses whichever is explicit.
        """
        return self.add_element(name, Kind.D, domain, nodes, R, law=law, admittance=admittance)

    def add_across_source(self, name: str, domain: str, nodes: Iterable, value: object) -> Element:
        """Add an across source (pressure, velocity, speed, voltage): across = value."""
        return self.add_element(name, Kind.ACROSS_SOURCE, domain, nodes, value)

    def add_through_source(self, name: str, domain: str, nodes: Iterable, value: object) -> Element:
        """Add a through source (flow, force, torque, current): through = value."""
        return self.add_element(name, Kind.THROUGH_SOURCE, domain, nodes, value)

    def add_transformer(self, name: str, domains: str | Iterable[str], nodes: Iterable,
                        ratio: object) -> Element:
        """Add a transformer: across2 = N across1, through2 = -through1/N."""
        return self.add_element(name, Kind.TRANSFORMER, _two(domains), nodes, ratio)

    def add_gyrator(self, name: str, domains: str | Iterable[str], nodes: Iterable,
                    modulus: object) -> Element:
        """Add a gyrator: through2 = -G across1, across2 = through1/G (piston: F = A P, v = Q/A)."""
        return self.add_element(name, Kind.GYRATOR, _two(domains), nodes, modulus)

    def add_displacement(self, name: str, domain: str, nodes: Iterable) -> Displacement:
        """Declare a displacement state ``d(name)/dt = v_a - v_b`` between two nodes.

        Use it for positions (translational), angles (rotational), volumes (hydraulic) or flux
        linkages (electrical); element values may then depend on ``name``.
        """
        problems = []
        nodes = tuple(nodes)
        if not isinstance(name, str) or not name.isidentifier():
            problems.append(f"displacement {name!r}: the name must be an identifier")
        if name in self._elements or name in self._displacements or name in self._definitions:
            problems.append(f"displacement {name!r}: the name is already used")
        elif name in self._variables():
            problems.append(f"displacement {name!r}: the name is already "
                            f"{self._variables()[name]}; choose another name")
        elif name in ("t", "pi", "across", "through"):
            problems.append(f"displacement {name!r}: the name is reserved ('t' is time, 'pi' "
                            "the constant, 'across'/'through' an element's own variables)")
        if domain not in DOMAINS:
            problems.append(f"displacement {name!r}: unknown domain {domain!r}")
        if len(nodes) != 2:
            problems.append(f"displacement {name!r}: nodes must be a pair (a, b)")
        elif any("@" in str(n) for n in nodes):
            problems.append(f"displacement {name!r}: node names have no '@' ('ground' is the "
                            "reference node)")
        if problems:
            raise ElementError(problems)
        key = [f"{REFERENCE}@{domain}" if str(n) == REFERENCE else str(n) for n in nodes]
        d = Displacement(name, domain, key[0], key[1])
        self._displacements[name] = d
        self._variable_index = None
        return d

    def declare_inputs(self, *names: str, units: Mapping[str, str] | None = None) -> None:
        """Declare symbols that are model inputs although no source value is exactly them
        (a valve current modulating an orifice, a time-varying set-point in an expression);
        ``units`` gives the SI unit of any of them (``{"i_sv": "A"}``), shown in results."""
        for n in names:
            if n not in self._inputs:
                self._inputs.append(str(n))
        for n, u in (units or {}).items():
            if str(n) not in self._inputs:
                raise ElementError([f"unit for {n!r}: not a declared input; declare it in "
                                    "the same call"])
            self._input_units.setdefault(str(n), set()).add(str(u))

    def input_units(self, parameters: Mapping[str, object] | None = None) -> dict[str, str]:
        """SI unit of each model input where the graph knows it: the unit of the variable a
        source sets (across or through unit of its domain), or the unit declared with
        :meth:`declare_inputs`. An input that sets variables of different units has none.

        Examples
        --------
        >>> g = LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> g.input_units()
        {'V_s': 'V'}
        """
        names = {s.name for s in self.inputs(parameters)}
        found: dict[str, set[str]] = {}
        for el in self._elements.values():
            if el.kind.is_source and isinstance(el.value, sp.Symbol) and el.value.name in names:
                dom = el.edge.domain
                unit = dom.across_unit if el.kind is Kind.ACROSS_SOURCE else dom.through_unit
                found.setdefault(el.value.name, set()).add(unit)
        for n, us in self._input_units.items():
            if n in names:
                found.setdefault(n, set()).update(us)
        return {n: next(iter(us)) for n, us in found.items() if len(us) == 1}

    def remove(self, name: str) -> None:
        """Remove an element, a displacement or a definition by name (and any tree
        preference for it)."""
        self._preference.pop(name, None)
        self._variable_index = None
        if name in self._definitions:
            del self._definitions[name]
        elif name in self._elements:
            del self._elements[name]
        elif name in self._displacements:
            del self._displacements[name]
        else:
            raise KeyError(f"no element or displacement named {name!r}")

    # ------------------------------------------------------------- queries
    @property
    def elements(self) -> tuple[Element, ...]:
        """Elements in insertion order."""
        return tuple(self._elements.values())

    @property
    def displacements(self) -> tuple[Displacement, ...]:
        """Declared displacement states."""
        return tuple(self._displacements.values())

    @property
    def edges(self) -> tuple[Edge, ...]:
        """All edges (two per two-port) in insertion order."""
        return tuple(e for el in self._elements.values() for e in el.edges)

    @property
    def declared_inputs(self) -> tuple[str, ...]:
        """Names declared with :meth:`declare_inputs`."""
        return tuple(self._inputs)

    def element(self, name: str) -> Element:
        """The element called ``name``."""
        try:
            return self._elements[name]
        except KeyError:
            raise KeyError(f"no element {name!r} in graph {self.name!r}") from None

    def inputs(self, parameters: Mapping[str, object] | None = None) -> tuple[sp.Symbol, ...]:
        """Model inputs: source values that are bare symbols (not in ``parameters``) and
        declared inputs, in insertion order."""
        params = set(parameters or ()) | set(self._variables()) | set(self._definitions)
        out: list[sp.Symbol] = []
        for el in self._elements.values():
            if el.kind.is_source and isinstance(el.value, sp.Symbol):
                if el.value.name not in params and el.value not in out and el.value.name != "t":
                    out.append(el.value)
        for n in self._inputs:
            s = sp.Symbol(n)
            if s not in out:
                out.append(s)
        return tuple(out)

    def __repr__(self) -> str:
        return (f"<LinearGraph {self.name!r}: {len(self._elements)} elements, "
                f"{len(self._displacements)} displacements>")

    def table(self) -> str:
        """The elements as a Markdown table (kind, domain, nodes, value or law, component).

        Returns
        -------
        lgraph.display.render.Report
            A ``str`` that Jupyter renders as Markdown.
        """
        from lgraph.display.render import Report, graph_markdown

        return Report(graph_markdown(self))

    def draw(self, ax=None, *, layout: str = "auto", seed: int = 1,
             title: str | None = None):
        """Draw the graph: one ground per domain, domains boxed, oriented edges labelled by
        element, coloured by kind, normal tree bold, links dashed, two-ports as coupled pairs
        (needs matplotlib, ``lgraph-dynamics[plot]``; laid out by Graphviz when installed).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there; default: a new figure outside pyplot (shown once in Jupyter).
        layout : {"auto", "dot", "neato", "kamada_kawai", "spring", "planar", "spectral"}
            ``auto``: Graphviz ``dot`` when installed, else Kamada-Kawai
            (:mod:`lgraph.display.draw`).
        seed : int
            Seed of the spring layout.
        title : str, optional

        Returns
        -------
        matplotlib.figure.Figure

        Examples
        --------
        >>> g = LinearGraph("tank")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
        >>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
        >>> g.draw().savefig("tank.svg")  # doctest: +SKIP
        """
        from lgraph.display.draw import draw

        return draw(self, ax, layout=layout, seed=seed, title=title)

    def _repr_svg_(self) -> str | None:
        """Jupyter shows the picture of the graph (when matplotlib is installed)."""
        from lgraph.display.draw import DrawError, svg

        try:
            return svg(self)
        except DrawError:
            return None

    def _repr_markdown_(self) -> str | None:
        """The element table, for Jupyter without matplotlib (else the picture is shown;
        :meth:`table` always gives the table)."""
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return self.table()
        return None

    def to_netlist(self, *, parameters: Mapping[str, float] | None = None,
                   description: str | None = None) -> str:
        """The graph as netlist TOML text (``docs/netlist.md``), read back by
        :func:`lgraph.io.netlist.loads` into a graph with the same equations.

        Parameters
        ----------
        parameters : mapping, optional
            Numeric values written to the ``[parameters]`` table.
        description : str, optional

        Examples
        --------
        >>> g = LinearGraph("tank")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("R1", "hydraulic", ("s", "ground"), "R")
        >>> print(g.to_netlist(parameters={"R": 5e8}))  # doctest: +NORMALIZE_WHITESPACE
        format_version = 1
        name = "tank"
        <BLANKLINE>
        [parameters]
        R = 500000000.0
        <BLANKLINE>
        [[element]]
        name = "Ps"
        kind = "across_source"
        domain = "hydraulic"
        nodes = ["s", "ground"]
        value = "P_s"
        <BLANKLINE>
        [[element]]
        name = "R1"
        kind = "D"
        domain = "hydraulic"
        nodes = ["s", "ground"]
        value = "R"
        <BLANKLINE>
        """
        from lgraph.io.netlist_write import dumps

        return dumps(self, parameters=parameters, description=description)

    # ------------------------------------------------------------ pipeline
    def validate(self) -> None:
        """Check the graph; raise once with every problem found.

        Raises
        ------
        TopologyError
            Loops of across sources, cutsets of through sources, nodes in two domains,
            dangling nodes, parts without a reference node.
        ValidationError
            Problems of several families at once.
        """
        raise_collected(self.problems())

    def problems(self, *, pending: Iterable[str] = ()) -> list[tuple[type, str]]:
        """Every graph-level problem as ``(error family, message)`` (empty if well posed).

        ``pending``: nodes of elements that could not be built (see
        :func:`lgraph.graph.validate.topology_problems`)."""
        found: list[tuple[type, str]] = [(TopologyError, p)
                                         for p in topology_problems(self, pending=pending)]
        used = self.symbols()
        found += [(ElementError, f"input {n!r} is declared but no element value or law uses "
                                 "it; remove the declaration or use the symbol")
                  for n in self._inputs if sp.Symbol(n) not in used]
        found += [(ElementError, p) for p in self._option_problems()]
        found += [(ElementError, p) for p in name_clashes(self, self._inputs, "input")]
        return found

    def symbols(self) -> set[sp.Symbol]:
        """Every symbol used in the elements' values and laws and in the definitions."""
        used: set[sp.Symbol] = set()
        for el in self._elements.values():
            for e in (el.value, el.law, el.admittance):
                if e is not None:
                    used |= e.free_symbols
        for d in self._definitions.values():
            used |= d.expr.free_symbols
        return used

    def normal_tree(self) -> NormalTree:
        """Validate and return the normal tree (see :class:`lgraph.formulation.tree.NormalTree`)."""
        from lgraph.formulation.tree import normal_tree

        return normal_tree(self)  # validates

    def formulate(self, *, parameters: Mapping[str, object] | None = None) -> StateEquations:
        """Validate, build the normal tree and derive the state equations.

        Parameters
        ----------
        parameters : mapping, optional
            Names that are parameters even where a source value is exactly that symbol (they
            are then not inputs). Values are not substituted: use ``StateEquations.subs``.

        Returns
        -------
        StateEquations
        """
        from lgraph.formulation.formulate import derive

        # one pause over both: re-enabled in between, the collector would make a full pass
        # over everything the tree allocated at the derivation's first allocations
        with collector_paused():
            return derive(self, self.normal_tree(), parameters=parameters)


#: Names with a fixed meaning in expressions, refused as inputs or parameters.
_RESERVED = {
    "t": "'t' is time in expressions; rename the symbol",
    "pi": "'pi' is the constant 3.14159...; rename the symbol",
    "across": "'across' means an element's own across variable; rename the symbol",
    "through": "'through' means an element's own through variable; rename the symbol",
}


def name_clashes(graph: LinearGraph, names: Iterable[str], what: str) -> list[str]:
    """Problems of user ``names`` (parameters, inputs) that would silently mean something
    else: a graph variable (a state), time, ``pi``, ``across``/``through``, a function."""
    from lgraph.expressions.builder import known_functions

    taken = graph._variables()
    funcs = known_functions()
    out = []
    for n in names:
        if n in taken:
            out.append(f"{what} {n!r} is {taken[n]}; a {what} cannot have that name, "
                       "rename it")
        elif n in _RESERVED:
            out.append(f"{what} {n!r}: {_RESERVED[n]}")
        elif n in funcs:
            out.append(f"{what} {n!r} is the name of a function; rename it")
    return out


def _element_variables(el: Element) -> dict[str, str]:
    """An element's variable names -> what they are (for clash messages)."""
    out = {}
    for e in el.edges:
        out[e.across.name] = f"the across variable of element {el.name!r}"
        out[e.through.name] = f"the through variable of element {el.name!r}"
    return out


def _two(domains: str | Iterable[str]) -> str | list[str]:
    return domains if isinstance(domains, str) else list(domains)

