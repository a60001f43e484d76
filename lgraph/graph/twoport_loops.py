"""Loops of two-ports whose laws are singular, refused before a normal tree is built.

Ideal transformers and gyrators store no energy: their laws are algebraic. Where their ports
close a loop, those laws together can be singular. Two transformers of equal ratio in parallel
are the classic case: the across laws say the same thing twice, and how the through divides
between the two is left open (a through can circulate around the loop without anything else
noticing). The model then has no unique solution, and the formulation would divide by zero.

The test looks for a *mode confined to the two-ports*: port across and through variables, not
all zero, that satisfy every two-port law, continuity at every node and compatibility around
every loop while every other element carries nothing. With the sources set to zero, an
across source is a short (zero across, any through), a through source an open (zero through,
any across), and an A-, T- or D-type carries zero across and zero through. Such a mode solves
the linearised equations ``(s E - A) w = 0`` for every ``s``, so the model's pencil is singular.
Loops that only *force* a variable (two transformers of different ratios in parallel force the
across variable of both sides to zero) are regular and are formulated.

Ratios and moduli may be symbols. The rank is then taken at two random values of every
symbol, which gives the rank for generic values: a loop whose gain is 1 for every value
(ratios ``n`` and ``n``, or ``n`` and ``1/n`` around the loop) is refused, a loop that is
singular only for particular values (ratios ``n_1`` and ``n_2`` in parallel, singular where
``n_1 = n_2``) is accepted; substituting such values into its equations later divides by zero.
Numeric ratios are tested in floating point, after scaling, with a relative tolerance of
``1e-9``: a loop gain of ``1 + 1e-12`` is refused as singular.
"""

from __future__ import annotations

import numbers
import random
from typing import TYPE_CHECKING

import sympy as sp

from lgraph.domains import REFERENCE
from lgraph.errors import FormulationError
from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["check_two_port_loops", "two_port_loop_problems"]

#: Relative size, after scaling, below which a singular value counts as zero.
TOLERANCE = 1e-9


def check_two_port_loops(graph: LinearGraph) -> None:
    """Raise :class:`~lgraph.errors.FormulationError` listing every singular loop of
    two-ports in ``graph`` (see the module docstring); do nothing if there is none.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("equal transformers in parallel")
    >>> _ = g.add_T("L", "hydraulic", ("ground", "h"), 0.2)
    >>> _ = g.add_A("M", "translational", ("m", "ground"), 2.0)
    >>> for name in ("TF1", "TF2"):
    ...     _ = g.add_transformer(name, ("hydraulic", "translational"),
    ...                           (("ground", "h"), ("ground", "m")), 0.5)
    >>> check_two_port_loops(g)
    Traceback (most recent call last):
    ...
    lgraph.errors.FormulationError: transformers TF1, TF2 close a loop whose laws are singular...
    """
    problems = two_port_loop_problems(graph)
    if problems:
        raise FormulationError(problems)


def two_port_loop_problems(graph: LinearGraph) -> list[str]:
    """One message per singular loop of two-ports in ``graph`` (empty if there is none)."""
    ports = [el for el in graph.elements if el.is_two_port]
    if not ports:
        return []
    from networkx.utils import UnionFind  # here: importing the module needs no networkx

    potential, kcl = UnionFind(), UnionFind()  # equal potentials; one through balance
    for e in graph.edges:
        if e.kind.is_two_port or e.kind is Kind.THROUGH_SOURCE:
            continue
        potential.union(e.a, e.b)  # zero across in a mode
        if e.kind is Kind.ACROSS_SOURCE:
            kcl.union(e.a, e.b)  # a short: carries whatever through balances its nodes
    nodes = {n for e in graph.edges for n in (e.a, e.b)}
    grounded = {potential[n] for n in nodes if n.startswith(REFERENCE + "@")}

    # columns: a potential per ungrounded group a port touches, a through per port edge
    columns: dict[tuple[str, object], int] = {}

    def col(key) -> int:
        return columns.setdefault(key, len(columns))

    edges = [e for el in ports for e in el.edges]
    for e in edges:
        col(("through", e.id))

    def across(e) -> dict[int, int]:
        out: dict[int, int] = {}
        for n, sign in ((e.a, 1), (e.b, -1)):
            g = potential[n]
            if g not in grounded:
                c = col(("potential", g))
                out[c] = out.get(c, 0) + sign
        return {c: s for c, s in out.items() if s}

    rows: list[dict[int, sp.Expr]] = []
    balance: dict[str, dict[int, int]] = {}
    for e in edges:
        for n, sign in ((e.a, 1), (e.b, -1)):  # through leaves node a, enters node b
            row = balance.setdefault(kcl[n], {})
            c = columns[("through", e.id)]
            row[c] = row.get(c, 0) + sign
    rows += [r for r in ({c: s for c, s in row.items() if s} for row in balance.values()) if r]
    ratio = {el.name: sp.Dummy(f"{el.name}_value") for el in ports}
    for el in ports:
        e1, e2 = el.edges
        m = ratio[el.name]
        f1, f2 = columns[("through", e1.id)], columns[("through", e2.id)]
        a1, a2 = across(e1), across(e2)
        if el.kind is Kind.TRANSFORMER:  # across2 = m across1; m through2 + through1 = 0
            laws = [_combine((a2, 1), (a1, -m)), {f2: m, f1: 1}]
        else:  # gyrator: through2 + m across1 = 0; m across2 - through1 = 0
            laws = [_combine(({f2: 1}, 1), (a1, m)), _combine((a2, m), ({f1: 1}, -1))]
        rows += [law for law in laws if law]  # an across law of grounded ports says 0 = 0

    problems = []
    for rows_k, cols_k in _components(rows, len(columns)):
        sub = [rows[i] for i in rows_k]
        null = _generic_null_space(sub, cols_k, {ratio[el.name]: el.value for el in ports})
        if null.shape[1]:
            structural = _generic_null_space(sub, cols_k, {}).shape[1] > 0
            problems.append(_message(graph, ports, edges, columns, (potential, kcl, grounded),
                                     cols_k, null, structural))
    return problems


def _combine(*parts) -> dict[int, sp.Expr]:
    out: dict[int, sp.Expr] = {}
    for coeffs, factor in parts:
        for c, v in coeffs.items():
            out[c] = out.get(c, 0) + factor * v
    return {c: v for c, v in out.items() if v != 0}


def _components(rows, ncols):
    """Rows and columns split into independent subsystems (connected components)."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(("c", j) for j in range(ncols))
    for i, row in enumerate(rows):
        g.add_node(("r", i))
        g.add_edges_from((("r", i), ("c", j)) for j in row)
    for comp in nx.connected_components(g):
        yield (sorted(k for t, k in comp if t == "r"), sorted(k for t, k in comp if t == "c"))


def _expr(v) -> sp.Expr:
    """A law coefficient or a two-port's value (a number or a sympy expression, never text)
    as a sympy expression."""
    if isinstance(v, sp.Basic):
        return v
    if isinstance(v, numbers.Integral):
        return sp.Integer(int(v))
    if isinstance(v, numbers.Real):
        return sp.Float(float(v))
    raise TypeError(f"a two-port law coefficient must be a number or a sympy expression, "
                    f"not {type(v).__name__}")


def _generic_null_space(rows, cols, values) -> np.ndarray:
    """Null space of the rows with the two-ports' ``values`` put in (a two-port not in
    ``values`` gets a random one), every remaining symbol at random: the smaller of two
    random points, i.e. the null space for generic values of the symbols."""
    import numpy as np

    index = {c: j for j, c in enumerate(cols)}
    entries = {s for row in rows for v in row.values() for s in _expr(v).free_symbols}
    nulls = []
    for seed in (1, 2):
        rnd = random.Random(seed)
        env = {}
        for d in sorted(entries, key=str):
            v = values.get(d)
            env[d] = v if v is not None else sp.Float(rnd.uniform(0.5, 2.0))
        rest = sorted({s for v in env.values() for s in _expr(v).free_symbols}, key=str)
        draw = {s: sp.Float(rnd.uniform(0.5, 2.0)) for s in rest}
        env = {d: _expr(v).xreplace(draw) for d, v in env.items()}
        a = np.zeros((len(rows), len(cols)))
        for i, row in enumerate(rows):
            for c, v in row.items():
                a[i, index[c]] = float(_expr(v).xreplace(env))
        nulls.append(_null_space(a))
        if not rest and entries <= values.keys():  # nothing random: one point is enough
            break
    return min(nulls, key=lambda n: n.shape[1])


def _null_space(a: np.ndarray) -> np.ndarray:
    """Basis of the null space of ``a`` (as columns), after scaling rows and columns."""
    import numpy as np

    if a.shape[0] == 0:
        return np.eye(a.shape[1])
    col = np.abs(a).max(axis=0)
    col[col == 0] = 1.0
    b = a / col
    row = np.abs(b).max(axis=1)
    row[row == 0] = 1.0
    b = b / row[:, None]
    _, s, vt = np.linalg.svd(b)
    rank = int(np.sum(s > TOLERANCE * s[0])) if s.size else 0
    null = vt[rank:].T / col[:, None]  # back to the unscaled columns
    return null / np.abs(null).max(axis=0) if null.size else null


def _message(graph, ports, edges, columns, groups, cols, null, structural) -> str:
    import numpy as np

    potential, kcl, grounded = groups
    index = {c: j for j, c in enumerate(cols)}

    def mode(key_signs) -> float:
        v = np.zeros(null.shape[1])
        for key, sign in key_signs:
            c = columns.get(key)
            if c is not None and c in index:
                v = v + sign * null[index[c]]
        return float(np.abs(v).max())

    free_across, free_through, names = [], [], set()
    for e in edges:
        pot = [(("potential", potential[n]), s) for n, s in ((e.a, 1), (e.b, -1))
               if potential[n] not in grounded]
        if mode(pot) > 1e-6:
            free_across.append(str(e.across))
            names.add(e.element)
        if mode([(("through", e.id), 1)]) > 1e-6:
            free_through.append(str(e.through))
            names.add(e.element)
    kinds = {el.name: el.kind for el in ports}
    names = sorted(names)
    carried = {kcl[n] for e in edges if str(e.through) in free_through for n in (e.a, e.b)}
    shorts = sorted({e.element for e in graph.edges if e.kind is Kind.ACROSS_SOURCE
                     and kcl[e.a] in carried})
    found = {kinds[n] for n in names}
    what = ("transformer" if found == {Kind.TRANSFORMER} else
            "gyrator" if found == {Kind.GYRATOR} else "two-port")
    many = len(names) > 1
    what += "s" if many else ""
    if free_through and not free_across:
        how = " (a through can circulate among them at zero across)"
    elif free_across and not free_through:
        how = " (an across variable is left free at zero through)"
    else:
        how = ""
    values = ("ratios" if found == {Kind.TRANSFORMER} else
              "moduli" if found == {Kind.GYRATOR} else "ratios and moduli")
    if not many:
        values = "ratio" if found == {Kind.TRANSFORMER} else "modulus"
    why = (f"whatever the {values}" if structural else
           f"with these {values}: the gain around the loop is 1")
    change = ("" if structural else
              f", give {'them ' + values if many else 'it a ' + values} for which the loop's "
              "gain is not 1")
    with_ = f" with across sources {', '.join(shorts)}" if shorts else ""
    return (
        f"{what} {', '.join(names)}{with_} close{'' if many or shorts else 's'} a loop whose "
        f"laws are singular ({why}): {'they leave' if many or shorts else 'it leaves'} "
        f"{', '.join(free_across + free_through)} undetermined{how}; remove "
        f"{'one of them' if many or shorts else 'it'}{change}, or put an element with a law "
        "of its own (a resistance, a capacitance or a compliance) into the loop"
    )
