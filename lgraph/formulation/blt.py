"""Block lower triangular solution of the algebraic part of a formulation.

Equations and unknowns form a bipartite graph; a maximum matching (Hopcroft-Karp) pairs each
equation with an unknown, and the strongly connected components of the resulting dependency
graph, in topological order, are the smallest blocks that must be solved together (the
Dulmage-Mendelsohn fine decomposition, unique whatever the matching). Each block is then

- *explicit*: one unknown that enters its equation linearly, solved by division;
- *linear*: a small linear system, solved symbolically (LU of the block only);
- *nonlinear*: torn. Unknowns that enter some equation of the block linearly are eliminated
  one by one; the rest (tear variables, across variables preferred, state derivatives never)
  stay as algebraic unknowns ``z`` with residuals ``0 = g(z, ...)``. Where an equation comes
  from a D-type whose law is known in both forms, the residual uses the admittance form, so
  that a valve node gives its flow balance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from lgraph.errors import FormulationError
from lgraph.formulation.canonical import replace

__all__ = ["Block", "Equation", "Solution", "solve_blocks"]


@dataclass
class Equation:
    """A law ``residual = 0`` contributed by an element, explicit in its owner where possible.

    Attributes
    ----------
    element : str
    owner : sympy.Symbol or None
        The unknown this equation defines in the normal-tree reading.
    role : str
        What kind of law it is (for the derivation record).
    rhs : sympy.Expr or None
        When given, the law is ``owner = rhs`` (``owner`` not in ``rhs``).
    residual : sympy.Expr or None
        The law as ``residual = 0`` when it is not explicit (computed from ``rhs`` otherwise).
    alt : sympy.Expr, callable or None
        The same law in its other form (admittance for an impedance and vice versa), or a
        function of no arguments that builds it (only a torn block needs it: thousands of
        explicit laws never build theirs).
    """

    element: str
    owner: sp.Symbol | None
    role: str
    rhs: sp.Expr | None = None
    residual: sp.Expr | None = None
    alt: sp.Expr | None = None

    @property
    def expr(self) -> sp.Expr:
        """The law as a residual."""
        if self.residual is None:
            self.residual = self.owner - self.rhs
        return self.residual

    @property
    def alternative(self) -> sp.Expr | None:
        """:attr:`alt`, built if it was given as a function."""
        if callable(self.alt) and not isinstance(self.alt, sp.Basic):
            self.alt = self.alt()
        return self.alt

    @property
    def symbols(self) -> set:
        """Free symbols of the law."""
        if self.rhs is not None:
            return self.rhs.free_symbols | {self.owner}
        return self.expr.free_symbols


@dataclass
class Block:
    """An implicit block: unknowns kept as ``z`` and their residuals."""

    unknowns: list[sp.Symbol]
    residuals: list[sp.Expr]
    elements: list[str]


@dataclass
class Solution:
    """Result of :func:`solve_blocks`."""

    values: dict[sp.Symbol, sp.Expr] = field(default_factory=dict)
    implicit: list[Block] = field(default_factory=list)
    steps: list[tuple[str, list[sp.Symbol], list[str]]] = field(default_factory=list)
    #: Kept unknowns -> their value, in solving order (``values`` maps them to themselves,
    #: so that later expressions use them by name).
    kept: dict[sp.Symbol, sp.Expr] = field(default_factory=dict)
    keep: frozenset = frozenset()
    #: ``xreplace(values)`` of the explicit blocks' subexpressions (their unknowns were all
    #: solved when they were substituted, so the entries hold for the final ``values``).
    memo: dict = field(default_factory=dict)

    def assign(self, var: sp.Symbol, value: sp.Expr) -> None:
        """Record ``var = value`` (by name for a kept unknown)."""
        if var in self.keep:
            self.kept[var] = value
            self.values[var] = var
        else:
            self.values[var] = value


def _linear_solution(expr: sp.Expr, v: sp.Symbol) -> sp.Expr | None:
    """``v`` from ``expr = 0`` if ``expr`` is linear in ``v``, else ``None``."""
    c = sp.diff(expr, v)
    if c == 0 or v in c.free_symbols:
        return None
    return -expr.xreplace({v: sp.S.Zero}) / c


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Cancel nested fractions of a modest expression; leave big ones alone."""
    if sp.count_ops(expr) > 200:
        return expr
    return sp.factor_terms(sp.cancel(sp.together(expr)))


def solve_blocks(equations: list[Equation], unknowns: list[sp.Symbol], *,
                 never_tear: set[sp.Symbol], prefer_tear: set[sp.Symbol],
                 keep: frozenset = frozenset()) -> Solution:
    """Sort ``equations`` into blocks and solve them in order (see module docstring).

    Unknowns in ``keep`` that are solved explicitly are recorded in ``Solution.kept`` and
    used by name in everything solved after them (named intermediates).

    Raises
    ------
    FormulationError
        If the system is structurally singular; names the elements involved.
    """
    import networkx as nx  # here, not at the top: loading a remembered derivation needs none

    uset = set(unknowns)
    rank = {u: k for k, u in enumerate(unknowns)}
    if len(equations) != len(unknowns):
        raise FormulationError(
            f"internal: {len(equations)} equations for {len(unknowns)} unknowns"
        )
    inc = [e.symbols & uset for e in equations]
    bip = nx.Graph()
    eq_nodes = [("e", i) for i in range(len(equations))]
    bip.add_nodes_from(eq_nodes)
    bip.add_nodes_from(("u", u) for u in unknowns)
    for i, vs in enumerate(inc):
        owner = equations[i].owner
        if owner in vs:  # the owner first: Hopcroft-Karp then tends to keep it
            bip.add_edge(("e", i), ("u", owner))
        bip.add_edges_from((("e", i), ("u", v)) for v in sorted(vs, key=rank.__getitem__)
                           if v != owner)  # a fixed order: results never depend on hashing
    matching = nx.bipartite.hopcroft_karp_matching(bip, top_nodes=eq_nodes)
    unmatched = [i for i in range(len(equations)) if ("e", i) not in matching]
    if unmatched:
        free = [u for u in unknowns if ("u", u) not in matching]
        els = sorted({equations[i].element for i in unmatched})
        raise FormulationError(
            "the equations are structurally singular: the laws of "
            f"{', '.join(els)} over-determine some variables while "
            f"{', '.join(sorted(map(str, free)))} stay undetermined. Typical causes: two "
            "transformers or gyrators closing a loop, an element shorted by an across source; "
            "check those elements' connections"
        )
    var_of = {i: matching[("e", i)][1] for i in range(len(equations))}
    eq_of = {v: i for i, v in var_of.items()}
    dep = nx.DiGraph()
    dep.add_nodes_from(range(len(equations)))
    for i, vs in enumerate(inc):
        for v in sorted(vs, key=rank.__getitem__):
            if v != var_of[i]:
                dep.add_edge(eq_of[v], i)
    cond = nx.condensation(dep)
    sol = Solution(keep=frozenset(keep))
    values = sol.values
    for c in nx.topological_sort(cond):
        members = sorted(cond.nodes[c]["members"])
        _solve_block([equations[i] for i in members], [var_of[i] for i in members],
                     values, sol, never_tear, prefer_tear)
    return sol


def _solve_block(eqs, vars_, values, sol, never_tear, prefer_tear) -> None:
    if len(eqs) == 1 and eqs[0].rhs is not None and eqs[0].owner == vars_[0]:
        sol.assign(vars_[0], replace(eqs[0].rhs, values, sol.memo))
        sol.steps.append(("explicit", list(vars_), [eqs[0].element]))
        return
    exprs = [e.expr.xreplace(values) for e in eqs]
    els = sorted({e.element for e in eqs})
    if len(eqs) == 1:
        s = _linear_solution(exprs[0], vars_[0])
        if s is not None:
            sol.assign(vars_[0], s)
            sol.steps.append(("explicit", list(vars_), els))
            return
    alts = [a.xreplace(values) if (a := e.alternative) is not None else None for e in eqs]
    local, tears, residuals = _tear(eqs, exprs, alts, vars_, never_tear, prefer_tear, els)
    linear = all(
        v not in sp.diff(r, w).free_symbols for r in residuals for w in tears for v in tears
    )
    if tears and linear:
        a, b = sp.linear_eq_to_matrix(residuals, tears)
        try:
            x = a.LUsolve(b)
        except (ValueError, ZeroDivisionError):
            raise FormulationError(
                f"the laws of {', '.join(els)} are linear but singular in "
                f"{', '.join(map(str, vars_))}; check for redundant or contradictory elements"
            ) from None
        rep = dict(zip(tears, x, strict=True))
        block = {**rep, **{v: ex.xreplace(rep) for v, ex in local.items()}}
        if len(vars_) <= 6:  # small coupled blocks (dependent storage): tidy nested fractions
            block = {v: _tidy(ex) for v, ex in block.items()}
        for v, ex in block.items():
            sol.assign(v, ex)
        sol.steps.append(("linear block", list(vars_), els))
        return
    for v, ex in local.items():
        sol.assign(v, ex)
    sol.implicit.append(Block(tears, residuals, els))
    if local:
        sol.steps.append(("explicit in tear variables", list(local), els))
    sol.steps.append(("implicit (algebraic unknowns)", list(tears), els))


def _cascade(v, unsolved, remaining, exprs) -> int:
    """Number of unknowns made explicit, one after the other, if ``v`` becomes known."""
    known = {v}
    left = [u for u in unsolved if u != v]
    rows = list(remaining)
    count, progress = 0, True
    while progress:
        progress = False
        for i in rows:
            present = [u for u in left if u in exprs[i].free_symbols]
            if len(present) == 1 and _linear_solution(exprs[i], present[0]) is not None:
                known.add(present[0])
                left.remove(present[0])
                rows.remove(i)
                count += 1
                progress = True
                break
    return count


def _tear(eqs, exprs, alts, vars_, never_tear, prefer_tear, els):
    """Eliminate what is explicit; return (assignments, tear variables, residuals)."""
    owners = [e.owner for e in eqs]
    remaining = list(range(len(eqs)))
    unsolved = list(vars_)
    tears: list[sp.Symbol] = []
    local: dict[sp.Symbol, sp.Expr] = {}
    while unsolved:
        progress = False
        for i in remaining:
            present = [v for v in unsolved if v in exprs[i].free_symbols]
            if len(present) != 1:
                continue
            v = present[0]
            s = _linear_solution(exprs[i], v)
            if s is None:
                continue
            local[v] = s
            rep = {v: s}
            exprs = [ex.xreplace(rep) for ex in exprs]
            alts = [a.xreplace(rep) if a is not None else None for a in alts]
            remaining.remove(i)
            unsolved.remove(v)
            progress = True
            break
        if progress:
            continue
        candidates = [v for v in unsolved if v not in never_tear]
        if not candidates:
            raise FormulationError(
                f"state derivatives {', '.join(map(str, unsolved))} enter the nonlinear laws of "
                f"{', '.join(els)} implicitly; this is not supported"
            )

        # tear the unknown that makes the most others explicit (greedy look-ahead)
        v = max(candidates, key=lambda c: (_cascade(c, unsolved, remaining, exprs),
                                           c in prefer_tear, -vars_.index(c)))
        tears.append(v)
        unsolved.remove(v)
    residuals = []
    for i in remaining:
        use_alt = alts[i] is not None and owners[i] in tears and owners[i] in prefer_tear
        residuals.append(alts[i] if use_alt else exprs[i])
    return local, tears, residuals
