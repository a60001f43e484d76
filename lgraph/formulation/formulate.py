"""From a normal tree to state equations: elemental, compatibility and continuity laws.

Primary variables are the across variables of branches and the through variables of links;
compatibility (fundamental loops) gives each link's across variable, continuity (fundamental
cutsets) each branch's through variable, both as sums of primaries. Each element contributes its
law written in primaries:

- A-type branch (state ``x = across``): ``C x' = through``; T-type link (state ``x = through``):
  ``L x' = across``.
- Dependent storage (an A-type link, a T-type branch): ``through = C d(across)/dt`` with
  ``across`` the loop sum, differentiated in time through the defining laws of its terms; this
  brings state derivatives (a mass-matrix coupling, solved as a small linear block) and input
  derivatives ``u'`` (symbols ``<u>_dot``) into the equations.
- D-types: the impedance form in the tree, the admittance form as a link, when given.
- Sources fix their primary; two-ports contribute their two laws.

The unknowns (state derivatives and algebraic primaries) and equations are then sorted into
block lower triangular form (:mod:`lgraph.formulation.blt`) and solved block by block; nothing
global is
ever inverted.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from typing import TYPE_CHECKING

import sympy as sp

from lgraph.collector import collector_paused
from lgraph.equations.derivation import Derivation, deferred, record_laws
from lgraph.equations.intermediates import Definition, expansion
from lgraph.equations.state_equations import AlgebraicBlock, Output, State, StateEquations, t
from lgraph.errors import FormulationError
from lgraph.formulation.blt import Equation, solve_blocks
from lgraph.formulation.canonical import (
    add,
    free_symbols,
    insert_numbers,
    inverse,
    mul,
    non_finite,
    replace,
)
from lgraph.graph.elements import Edge, Element
from lgraph.graph.twoport_loops import check_two_port_loops
from lgraph.kinds import Kind
from lgraph.progress import slow

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.formulation.tree import NormalTree
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["formulate"]


_UNITS = (sp.S.Zero, sp.S.One, sp.S.NegativeOne)
_UNIT_MPF = {sp.Float(x)._mpf_ for x in (0.0, 1.0, -1.0)}


def _number_inserter(numbers: dict):
    """A function putting ``numbers`` in place of their placeholders (its own memo)."""
    memo: dict = {}

    def finish(expr):
        return insert_numbers(expr, numbers, memo) if numbers else expr

    return finish


def _signed_sum(terms) -> sp.Expr:
    """Sum of ``c * x`` for integer coefficients, without multiplying by +-1."""
    out = []
    for c, x in terms:
        out.append(x if c == 1 else -x if c == -1 else c * x)
    return add(out)


class _Formulation:
    def __init__(self, graph: LinearGraph, tree: NormalTree, parameters):
        self.graph = graph
        self.tree = tree
        self.inputs = graph.inputs(parameters)
        self.input_units = graph.input_units(parameters)
        self.input_set = set(self.inputs)
        self.input_dots: dict[sp.Symbol, sp.Symbol] = {}
        self.known: dict[sp.Symbol, sp.Expr] = {}
        self.states: list[State] = []
        self.xdot: dict[sp.Symbol, sp.Symbol] = {}
        self.xdot_set: set[sp.Symbol] = set()
        self._across: dict[str, sp.Expr] = {}
        self._through: dict[str, sp.Expr] = {}
        self.placeholders: dict[str, sp.Dummy] = {}
        self.numbers: dict[sp.Dummy, sp.Expr] = {}
        self.unknowns: list[sp.Symbol] = []
        self.equations: list[Equation] = []
        self.owner: dict[sp.Symbol, Equation] = {}
        self.dependent: list[str] = []
        self._deriv_memo: dict[sp.Symbol, sp.Expr] = {}
        self._derivs: set[sp.Symbol] = set()
        self._free: dict[sp.Dummy, tuple[sp.Symbol, str]] = {}
        self._edge_vars: set[sp.Symbol] | None = None
        self.branch_across = {tree.edges[b].across for b in tree.branches}
        self.defined = expansion(graph.definitions)  # user definitions, fully expanded
        self.keep = {sp.Symbol(n) for n in graph.kept}
        self._kept_eqs: set[sp.Symbol] = set()

    # --------------------------------------------------------- variables
    def primary(self, e: Edge) -> sp.Symbol:
        return e.across if self.tree.is_branch(e.id) else e.through

    def across(self, e: Edge) -> sp.Expr:
        """Across variable of ``e`` in primaries (compatibility for a link)."""
        if self.tree.is_branch(e.id):
            return self.known.get(e.across, e.across)
        if e.id not in self._across:
            edges = self.tree.edges
            self._across[e.id] = self._kept_secondary(e, e.across, _signed_sum(
                (c, self.across(edges[b])) for b, c in self.tree.loops[e.id].items()))
        return self._across[e.id]

    def through(self, e: Edge) -> sp.Expr:
        """Through variable of ``e`` in primaries (continuity for a branch)."""
        if not self.tree.is_branch(e.id):
            return self.known.get(e.through, e.through)
        if e.id not in self._through:
            edges = self.tree.edges
            self._through[e.id] = self._kept_secondary(e, e.through, _signed_sum(
                (c, self.through(edges[k])) for k, c in self.tree.cutsets[e.id].items()))
        return self._through[e.id]

    def _kept_secondary(self, e: Edge, sym: sp.Symbol, value: sp.Expr) -> sp.Expr:
        """A secondary variable the user keeps becomes an unknown of its own, defined by its
        compatibility or continuity law, so that the laws using it use it by name."""
        if sym not in self.keep or sym in self._kept_eqs:
            return value
        self._kept_eqs.add(sym)
        self.unknowns.append(sym)
        law = "compatibility" if sym == e.across else "continuity"
        self.add_eq(e.element, sym, f"kept {law}", rhs=value)
        return sym

    def add_state(self, sym: sp.Symbol, element: str, variable: str, domain, unit: str):
        self.states.append(State(sym, element, variable, domain, unit))
        self.xdot[sym] = sp.Dummy(f"d{sym.name}")
        self.xdot_set.add(self.xdot[sym])
        self.unknowns.append(self.xdot[sym])
        return self.xdot[sym]

    def add_eq(self, element, owner, role, *, rhs=None, residual=None, alt=None):
        if rhs is not None and owner in rhs.free_symbols:  # e.g. a two-port closing on itself
            rhs, residual = None, owner - rhs
        eq = Equation(element, owner, role, rhs=rhs, residual=residual, alt=alt)
        self.equations.append(eq)
        if owner is not None and owner not in self.xdot_set:
            self.owner[owner] = eq
        return eq

    # ------------------------------------------------------ derivatives
    def input_dot(self, u: sp.Symbol) -> sp.Symbol:
        if u not in self.input_dots:
            self.input_dots[u] = sp.Symbol(f"{u.name}_dot")
        return self.input_dots[u]

    def dt(self, expr: sp.Expr, why: str) -> sp.Expr:
        """Total time derivative of ``expr`` (in primaries, states, inputs, time)."""
        out = sp.diff(expr, t)
        for s in expr.free_symbols:
            if s == t:
                continue
            d = self.deriv(s, why)
            if d != 0:
                out += sp.diff(expr, s) * d
        return out

    def deriv(self, s: sp.Symbol, why: str) -> sp.Expr:
        """Time derivative of a variable: ``x'`` for a state, ``u_dot`` for an input, zero for
        a parameter, and for an algebraic variable a new unknown defined by the time
        derivative of the law that defines it (added to the system, so loops of two-ports
        and nonlinear laws are handled like any other block)."""
        if s in self.xdot:
            return self.xdot[s]
        if s in self.input_set:
            return self.input_dot(s)
        if s in self._deriv_memo:
            return self._deriv_memo[s]
        if s in self.xdot_set or s in self._derivs:
            raise FormulationError(
                f"{why}: needs a second time derivative; dependent storage driven through "
                "other dependent storage is not supported"
            )
        if s in self.defined:  # a named intermediate of parameters, inputs, displacements
            return self.dt(self.defined[s], why)
        eq = self.owner.get(s)
        if eq is None and s not in self.edge_variables():
            return sp.S.Zero  # a parameter
        if eq is None or eq.role.startswith("dependent"):
            # a dependent storage variable (its law written later, or already): its own
            # derivative would need a second one; kept as a symbol that must cancel
            return self._free_derivative(s, why)
        sd = sp.Dummy(f"d{s.name}")
        self._deriv_memo[s] = sd
        self._derivs.add(sd)
        self.unknowns.append(sd)
        if eq.rhs is not None:
            self.add_eq(eq.element, sd, f"d/dt of {eq.role}", rhs=self.dt(eq.rhs, why))
        else:
            self.add_eq(eq.element, sd, f"d/dt of {eq.role}", residual=self.dt(eq.expr, why))
        return sd

    def edge_variables(self) -> set[sp.Symbol]:
        if self._edge_vars is None:
            self._edge_vars = {v for e in self.graph.edges for v in (e.across, e.through)}
        return self._edge_vars

    def _free_derivative(self, s: sp.Symbol, why: str) -> sp.Dummy:
        """``ds/dt`` of a dependent storage variable as a symbol without a law of its own.

        It enters the differentiated laws that need it (which stay true as recorded), and
        must cancel from everything the formulation returns (a loop or cutset in which the
        variable's contributions sum to zero); :meth:`drop_free_derivatives` checks that."""
        sd = sp.Dummy(f"d{s.name}")
        self._deriv_memo[s] = sd
        self._derivs.add(sd)
        self._free[sd] = (s, why)
        return sd

    def drop_free_derivatives(self, solution) -> None:
        """Remove the free derivatives from the solution, or raise where one stays."""
        free = set(self._free)
        problems = {}

        def clean(expr):
            for d in free & expr.free_symbols:
                c = insert_numbers(sp.diff(expr, d), self.numbers, {})
                if c != 0 and sp.simplify(c) != 0:
                    problems.setdefault(d, None)
                    continue
                expr = expr.xreplace({d: sp.S.Zero})  # exact: expr does not depend on d
            return expr

        for var, value in solution.values.items():
            if var not in self._derivs:  # a derivative law may hold one; nothing else
                solution.values[var] = clean(value)
        for var, value in solution.kept.items():
            solution.kept[var] = clean(value)
        for b in solution.implicit:
            b.residuals = [clean(r) for r in b.residuals]
        if problems:
            raise FormulationError("; ".join(
                f"{self._free[d][1]}: needs the time derivative of {self._free[d][0]}, itself "
                f"a dependent storage variable of {self._owner_element(self._free[d][0])!r} "
                "(an index > 2 system); add a small resistance or capacitance to decouple "
                "them" for d in problems))

    def _owner_element(self, s: sp.Symbol) -> str:
        eq = self.owner.get(s)
        if eq is not None:
            return eq.element
        return next(e.element for e in self.graph.edges if s in (e.across, e.through))

    def value(self, el: Element) -> sp.Expr | None:
        """The element's value; a number is replaced by a placeholder until the end, since
        sympy arithmetic on numbers (distributing a coefficient over a sum, assumption queries)
        is ten times slower than on symbols. The numbers go in unevaluated at the end, so a
        capacitor reads ``(Q_1 - Q_2)/2.0e-13``."""
        v = el.value
        if v is None or not v.is_Number:
            return v
        if not (type(v) is sp.Float and v._mpf_ not in _UNIT_MPF) and v in _UNITS:
            return v  # 0, 1, -1 (a float other than 0.0, 1.0, -1.0 never equals them)
        if el.name not in self.placeholders:
            ph = sp.Dummy(f"{el.name}_value")
            self.placeholders[el.name] = ph
            self.numbers[ph] = v
        return self.placeholders[el.name]

    def element_laws(self, el: Element) -> None:
        kind = el.kind
        value = self.value(el)
        if el.is_two_port:
            return self.two_port(el)
        if kind.is_source:
            return None  # fixed their primary in run()
        e = el.edge
        a, f = e.across, e.through
        branch = self.tree.is_branch(e.id)
        own = {a: self.across(e), f: self.through(e)}
        dom = e.domain
        if kind is Kind.A:
            if branch:
                xd = self.add_state(a, el.name, "across", dom.name, dom.across_unit)
                self.add_eq(el.name, xd, "A-type branch", rhs=mul([own[f], inverse(value)]))
            else:
                why = f"A-type {el.name!r} (dependent storage: its across is fixed by a loop)"
                self.dependent.append(f"{el.name}: A-type forced into a link; "
                                      f"{a} = {own[a]} is not a state")
                self.unknowns.append(f)
                c = value.xreplace(own)
                self.add_eq(el.name, f, "dependent A-type", rhs=c * self.dt(own[a], why))
        elif kind is Kind.T:
            if not branch:
                xd = self.add_state(f, el.name, "through", dom.name, dom.through_unit)
                self.add_eq(el.name, xd, "T-type link", rhs=mul([own[a], inverse(value)]))
            else:
                why = f"T-type {el.name!r} (dependent storage: its through is fixed by a cutset)"
                self.dependent.append(f"{el.name}: T-type forced into the tree; "
                                      f"{f} = {own[f]} is not a state")
                self.unknowns.append(a)
                ll = value.xreplace(own)
                self.add_eq(el.name, a, "dependent T-type", rhs=ll * self.dt(own[f], why))
        elif kind is Kind.D:
            self.resistor(el, e, branch, own, value)
        else:  # pragma: no cover - kinds are validated
            raise FormulationError(f"element {el.name!r}: unknown kind {kind!r}")

    def resistor(self, el: Element, e: Edge, branch: bool, own, value) -> None:
        a, f = e.across, e.through
        # (impedance across = g(through), admittance through = h(across)), each built when
        # needed: the form for the placement now, the other only if a torn block asks for it
        if value is not None:
            forms = (lambda: mul([value, f]), lambda: mul([a, inverse(value)]))
        else:
            forms = (lambda: el.law, lambda: el.admittance)
        explicit, other = forms if branch else forms[::-1]
        prim = self.primary(e)
        self.unknowns.append(prim)
        role = "D-type " + ("branch" if branch else "link")
        exp_ = explicit()
        sec = own[f] if branch else own[a]  # the secondary variable
        if exp_ is not None:
            alt = None
            if value is not None or other() is not None:  # (a value gives both forms)
                alt = lambda: sec - other().xreplace(own)  # noqa: E731
            self.add_eq(el.name, prim, role, rhs=replace(exp_, own, {}), alt=alt)
        else:  # only the implicit form exists: the block solver keeps it implicit if needed
            self.add_eq(el.name, prim, role, residual=sec - other().xreplace(own))

    def two_port(self, el: Element) -> None:
        e1, e2 = el.edges
        m = self.value(el)
        a1, a2, f1, f2 = self.across(e1), self.across(e2), self.through(e1), self.through(e2)
        p1, p2 = self.primary(e1), self.primary(e2)
        self.unknowns += [p1, p2]
        across_owner = e1.across if self.tree.is_branch(e1.id) else e2.across
        if el.kind is Kind.TRANSFORMER:
            in1 = self.tree.is_branch(e1.id)
            # across2 = N across1; through2 = -through1/N, each solved for its primary
            self.add_eq(el.name, across_owner, "transformer across law",
                        rhs=a2 / m if in1 else m * a1)
            self.add_eq(el.name, e2.through if in1 else e1.through, "transformer through law",
                        rhs=-f1 / m if in1 else -m * f2)
        else:
            # through2 = -G across1; across2 = through1/G
            if self.tree.is_branch(e1.id):
                self.add_eq(el.name, e1.across, "gyrator law 1", rhs=-f2 / m)
                self.add_eq(el.name, e2.across, "gyrator law 2", rhs=f1 / m)
            else:
                self.add_eq(el.name, e2.through, "gyrator law 1", rhs=-m * a1)
                self.add_eq(el.name, e1.through, "gyrator law 2", rhs=m * a2)

    def displacement(self, d) -> None:
        from lgraph.domains import DOMAINS

        dom = DOMAINS[d.domain]
        sym = d.symbol
        xd = self.add_state(sym, d.name, "displacement", d.domain, dom.displacement_unit)
        edges = self.tree.edges
        v = sp.Add(*(c * self.across(edges[b]) for b, c in self.tree.potential(d.a, d.b).items()))
        self.add_eq(d.name, xd, "displacement", rhs=v)

    # ------------------------------------------------------------- run
    def run(self) -> StateEquations:
        elements = self.graph.elements
        # sources first, before any loop or cutset sum is formed (those sums are cached)
        sources = []
        for el in elements:
            if el.kind.is_source:
                sym = el.edge.across if el.kind is Kind.ACROSS_SOURCE else el.edge.through
                self.known[sym] = self.value(el)
                sources.append((el.name, el.kind.value.replace("_", " "), sym, self.known[sym]))
        # states next so that dependent storage can refer to them
        for el in elements:
            if el.kind.is_storage and self._is_independent(el):
                self.element_laws(el)
        for d in self.graph.displacements:
            self.displacement(d)
        for el in elements:
            if el.kind is Kind.D or el.kind.is_two_port:
                self.element_laws(el)
        for el in elements:
            if el.kind.is_storage and not self._is_independent(el):
                self.element_laws(el)

        state_syms = [s.symbol for s in self.states]
        solution = solve_blocks(
            self.equations, self.unknowns,
            never_tear=set(self.xdot.values()),
            prefer_tear=self.branch_across,
            keep=frozenset(self.keep),
        )
        memo = solution.memo  # the explicit blocks' substitutions, valid for the final values
        if self._free:
            self.drop_free_derivatives(solution)
            memo = {}  # some values changed
        sub = solution.values
        nums = self.numbers

        numbers_memo: dict = {}

        def fin(ex):
            return insert_numbers(ex, nums, numbers_memo) if nums else ex

        rhs = []
        finite: set = set()
        for s in self.states:
            xd = self.xdot[s.symbol]
            if xd not in sub:
                raise FormulationError(f"the derivative of state {s.name} could not be made "
                                       "explicit (it enters a nonlinear law)")
            rhs.append(fin(sub[xd]))
            if non_finite(rhs[-1], finite):  # rhs.has(zoo, nan, oo, -oo)
                by_ph = {v: k for k, v in self.placeholders.items()}
                els = sorted(by_ph[p] for p in sub[xd].free_symbols if p in by_ph)
                raise FormulationError(
                    f"d{s.name}/dt is infinite with the given element values (a division by "
                    f"zero): the values of {', '.join(els) or 'the elements'} make the graph "
                    "degenerate (e.g. a transformer of ratio 1 shorting a capacitor); change "
                    "them, or formulate with symbols and substitute values afterwards"
                )
        outputs = []
        for e in self.graph.edges:
            dom = e.domain
            for var, sym, expr, unit in (
                ("across", e.across, self.across(e), dom.across_unit),
                ("through", e.through, self.through(e), dom.through_unit),
            ):
                outputs.append(Output(sym, e.element, var, e.port, fin(replace(expr, sub, memo)),
                                      unit))
        blocks = tuple(AlgebraicBlock(tuple(b.unknowns), tuple(fin(r) for r in b.residuals),
                                     tuple(b.elements))
                       for b in solution.implicit)
        zs = {z for b in blocks for z in b.unknowns}
        definitions = self.definitions(solution, sub, fin)
        used = free_symbols((*rhs, *(o.expr for o in outputs),
                             *(r for b in blocks for r in b.residuals),
                             *(d.expr for d in definitions)))
        dots = {u: d for u, d in self.input_dots.items() if d in used}
        skip = set(state_syms) | self.input_set | set(dots.values()) | zs | {t}
        skip |= {d.symbol for d in definitions}
        params = tuple(sorted((s for s in used if s not in skip), key=lambda s: s.name))
        derivs = {**{v: k for k, v in self.xdot.items()},
                  **{v: k for k, v in self._deriv_memo.items()}}
        derivation = Derivation(
            tree=self.tree, elements=self.graph.elements,
            displacements=self.graph.displacements,
            compatibility=[(self.tree.edges[k].across, self.across(self.tree.edges[k]))
                           for k in self.tree.links],
            continuity=[(self.tree.edges[b].through, self.through(self.tree.edges[b]))
                        for b in self.tree.branches],
            dependent=list(self.dependent), steps=solution.steps, xdot=derivs,
            equations=deferred(partial(record_laws, sources, self.equations, derivs,
                                       _number_inserter(nums))),
        )
        return StateEquations(
            name=self.graph.name, states=tuple(self.states), rhs=tuple(rhs),
            inputs=self.inputs, input_derivatives=dots, parameters=params,
            algebraic=blocks, outputs=tuple(outputs), derivation=derivation,
            graph_symbols=frozenset(s.name for s in self.graph.symbols()),
            definitions=definitions,
            constraints=self.graph.constraints, input_units=self.input_units,
        )

    def definitions(self, solution, sub, fin) -> tuple[Definition, ...]:
        """The graph's definitions, then the kept element variables in solving order (states
        and algebraic unknowns are symbols already and need no definition)."""
        out = list(self.graph.definitions)
        edge_of = {}
        for e in self.graph.edges:
            dom = e.domain
            edge_of[e.across] = (e, dom.across_unit, "across")
            edge_of[e.through] = (e, dom.through_unit, "through")
        kept: list[Definition] = []
        for k, value in solution.kept.items():
            e, unit, var = edge_of[k]
            port = f" (port {e.port})" if e.port else ""
            expr = fin(value.xreplace(sub))
            for d in reversed(kept):  # a value solved inside a block: use earlier names
                if not d.expr.is_Atom and d.expr.free_symbols <= expr.free_symbols:
                    expr = expr.subs(d.expr, d.symbol)
            kept.append(Definition(k, expr, unit, f"{var} variable of {e.element}{port}",
                                   e.element))
        return (*out, *kept)

    def _is_independent(self, el: Element) -> bool:
        branch = self.tree.is_branch(el.edge.id)
        return branch == el.kind.independent_in_tree


def formulate(graph: LinearGraph, tree: NormalTree, *,
              parameters: Mapping[str, object] | None = None) -> StateEquations:
    """Derive the state equations of ``graph`` over its normal tree ``tree``.

    Parameters
    ----------
    graph : LinearGraph
        Validated first, as by ``graph.formulate()`` (the same errors).
    tree : NormalTree
        Its normal tree (``lgraph.normal_tree(graph)``).
    parameters : mapping, optional
        Names that are parameters, not inputs, even when a source value is that symbol.

    Returns
    -------
    StateEquations
        With the names given by ``graph.name_variables`` applied.

    Raises
    ------
    ValidationError
        The error ``graph.formulate()`` raises on an ill-posed graph, with every problem.
    FormulationError
        If ``tree`` is not a normal tree of ``graph`` (built for another graph, or before the
        graph last changed), or two-ports close a singular loop (as ``lgraph.normal_tree``).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> lgraph.formulation.formulate(g, lgraph.normal_tree(g)) == g.formulate()
    True
    """
    graph.validate()
    check_two_port_loops(graph)
    mine = {e.id for e in graph.edges}
    if set(tree.edges) != mine:
        other = sorted(set(tree.edges) ^ mine)
        raise FormulationError(
            f"the tree given to formulate() is not a normal tree of graph {graph.name!r} "
            f"(edges {', '.join(other)} are in one but not the other); build it with "
            "lgraph.normal_tree(graph) after the last change to the graph"
        )
    return derive(graph, tree, parameters=parameters)


#: CPU seconds per element of a formulation (measured on the fluid line with numbers, 10,000
#: states, 15,001 elements: 8.9 s on a loaded machine): the basis of the estimate a long
#: derivation logs.
SECONDS_PER_ELEMENT = 6e-4


def _describe(graph: LinearGraph, tree: NormalTree, **_) -> str:
    n = len(tree.edges)
    return (f"deriving the state equations of {graph.name!r} ({n} edges; expected about "
            f"{n * SECONDS_PER_ELEMENT:.0f} s of CPU)")


@slow(_describe)
def derive(graph: LinearGraph, tree: NormalTree, *,
           parameters: Mapping[str, object] | None = None) -> StateEquations:
    """:func:`formulate` without the checks (for a graph just validated and its tree)."""
    with collector_paused():
        eqs = _Formulation(graph, tree, parameters).run()
        names = graph.variable_names
        return eqs.rename(names) if names else eqs
