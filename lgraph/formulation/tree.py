"""The normal tree of a linear graph, its fundamental loops and cutsets.

Rules (Rowell & Wormley): every across source is a branch; then as many A-types as possible;
one edge of every transformer and both or neither edge of every gyrator; then as many D-types,
then T-types; through sources are always links. Among D-types, those whose law is only an
impedance (across = g(through)) are preferred as branches and those given only as an admittance
(through = h(across)) as links, so that each law is used where it is explicit.

The tree is a minimum spanning forest (networkx Kruskal with forced inclusion and exclusion,
``EdgePartition``) over kind weights; the two-port rules are met by forcing each two-port's
ports in or out, trying the admissible placements and keeping the best feasible tree.

Ties (two equivalent resistors, two capacitors in parallel) are broken by element name, never
by build order, so the same elements give the same tree whatever order they were added in.
A user's preference (:meth:`LinearGraph.prefer_in_tree`, :meth:`LinearGraph.prefer_as_link`)
moves an element to the front (or back) of its kind: it decides among elements the rules treat
alike, and never overrides a rule (sources, as many A-types as possible, the two-port rules,
then D-types before T-types). A preference that the rules make impossible is an error that
names the element and the branches that already join its nodes.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from lgraph.collector import collector_paused
from lgraph.domains import REFERENCE
from lgraph.errors import FormulationError
from lgraph.graph.elements import Edge, Element
from lgraph.graph.twoport_loops import check_two_port_loops
from lgraph.kinds import PREFERABLE_KINDS, Kind

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["PREFERABLE_KINDS", "NormalTree", "normal_tree"]


#: Offset of a D-type's weight by the forms of its law: a law known only as an impedance
#: (across = g(through)) is explicit in the tree, one known only as an admittance as a link.
_D_FORM_OFFSET = {"impedance": -0.5, "both": 0.0, "admittance": 0.5}


def _weight(el: Element) -> float:
    """Kruskal weight band of an element: its kind's band, a D-type's moved by its law form."""
    w = el.kind.tree.weight
    return w + _D_FORM_OFFSET[el.law_form] if el.kind is Kind.D else w


def _preferred_weight(el: Element, in_tree: bool) -> float:
    """Weight of an element the user prefers in the tree (first of its kind) or as a link
    (last of its kind)."""
    rule = el.kind.tree
    return rule.first if in_tree else rule.last


def _weights(elements, edges, preference: Mapping[str, bool]) -> dict[str, float]:
    """Kruskal weight of every edge: the kind's band (or the preferred band), plus a tie-break
    below 0.01 by edge id, so that the order of construction never decides."""
    rank = {eid: k for k, eid in enumerate(sorted(edges))}
    scale = 0.01 / (len(rank) + 1)
    out = {}
    for el in elements:
        pref = preference.get(el.name)
        band = _weight(el) if pref is None else _preferred_weight(el, pref)
        for e in el.edges:
            out[e.id] = band + scale * rank[e.id]
    return out


@dataclass(frozen=True)
class NormalTree:
    """A normal tree: branches, links, fundamental loops and cutsets.

    Attributes
    ----------
    branches, links : tuple of str
        Edge ids in the tree and outside it.
    edges : dict
        Edge id -> :class:`lgraph.graph.elements.Edge`.
    loops : dict
        Link id -> {branch id: +-1}: compatibility ``across_link = sum(c * across_branch)``.
    cutsets : dict
        Branch id -> {link id: +-1}: continuity ``through_branch = sum(c * through_link)``.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph()
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), 10)
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), 1e-3)
    >>> g.normal_tree().branches
    ('Vs', 'C')
    """

    branches: tuple[str, ...]
    links: tuple[str, ...]
    edges: Mapping[str, Edge]
    loops: Mapping[str, Mapping[str, int]]
    cutsets: Mapping[str, Mapping[str, int]]
    _parent: Mapping[str, tuple[str, str, int] | None] = field(repr=False, default_factory=dict)
    _depth: Mapping[str, int] = field(repr=False, default_factory=dict)

    def is_branch(self, edge_id: str) -> bool:
        """True if the edge is in the tree."""
        return edge_id in self.cutsets

    def potential(self, a: str, b: str) -> dict[str, int]:
        """Coefficients of branch across variables in ``v_a - v_b`` (nodes by internal key)."""
        return _path(self._parent, self._depth, a, b)

    def __str__(self) -> str:
        return f"branches: {', '.join(self.branches)}\nlinks: {', '.join(self.links)}"

    def _repr_markdown_(self) -> str:
        from lgraph.display.render import tree_markdown

        return tree_markdown(self)


def normal_tree(graph: LinearGraph) -> NormalTree:
    """Validate ``graph`` and compute its normal tree (the same as ``graph.normal_tree()``).

    Raises
    ------
    ValidationError
        The error ``graph.validate()`` raises on an ill-posed graph (e.g. a
        :class:`~lgraph.errors.TopologyError` for a loop of across sources), with every
        problem found.
    FormulationError
        If two-ports close a loop whose laws are singular (:mod:`lgraph.graph.twoport_loops`), or
        no placement of the two-ports gives a spanning tree (names the two-ports).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> lgraph.normal_tree(g).branches
    ('Vs', 'C')
    """
    with collector_paused():  # validation and the tree allocate as much as a derivation
        graph.validate()
        check_two_port_loops(graph)
        return _normal_tree(graph)


def _normal_tree(graph: LinearGraph) -> NormalTree:
    """Compute the normal tree of a validated graph.

    Each two-port has two admissible placements (a transformer: port 1 or port 2 in the tree;
    a gyrator: both ports in or both out). Every combination (or, beyond
    ``2**_EXHAUSTIVE`` combinations, a greedy choice one two-port at a time) is tried with
    Kruskal's algorithm, and the feasible tree with the most A-types, then the fewest T-types,
    then the best-placed D-types is kept.

    Raises
    ------
    FormulationError
        If two-ports close a loop whose laws are singular (:mod:`lgraph.graph.twoport_loops`), or
        no placement of the two-ports gives a spanning tree (names the two-ports).
    """
    elements = graph.elements
    preference = graph.tree_preferences
    edges = {e.id: e for e in graph.edges}
    weight = _weights(elements, edges, preference)
    nodes = sorted({n for e in edges.values() for n in (e.a, e.b)})
    base_in = {e.id for e in edges.values() if e.kind.tree.placement == "branch"}
    base_out = {e.id for e in edges.values() if e.kind.tree.placement == "link"}
    two_ports = sorted((el for el in elements if el.is_two_port), key=lambda el: el.name)
    target = _tree_size(nodes, edges, base_out)

    def options(el):
        e1, e2 = (e.id for e in el.edges)
        if el.kind is Kind.TRANSFORMER:
            return [({e1}, {e2}), ({e2}, {e1})]
        return [({e1, e2}, set()), (set(), {e1, e2})]

    def attempt(choice):
        f_in, f_out = set(base_in), set(base_out)
        for inc, exc in choice:
            f_in |= inc
            f_out |= exc
        if not _acyclic(f_in, edges):
            return None
        tree = _kruskal(nodes, edges, weight, f_in, f_out)
        return tree if len(tree) == target else None

    best, best_cost = None, None
    if len(two_ports) <= _EXHAUSTIVE:
        for choice in itertools.product(*(options(el) for el in two_ports)):
            tree = attempt(choice)
            if tree is not None:
                cost = _cost(tree, edges, elements, preference)
                if best_cost is None or cost < best_cost:
                    best, best_cost = tree, cost
    else:  # greedy: fix one two-port at a time, the others free (two-port weight 1.5)
        chosen: list = []
        for k, el in enumerate(two_ports):
            scored = []
            for opt in options(el):
                f_in, f_out = set(base_in), set(base_out)
                for inc, exc in [*chosen, opt]:
                    f_in |= inc
                    f_out |= exc
                if not _acyclic(f_in, edges):
                    continue
                tree = _kruskal(nodes, edges, weight, f_in, f_out)
                if len(tree) == target:
                    scored.append((_cost(tree, edges, elements, preference), k, opt))
            if not scored:
                break
            chosen.append(min(scored, key=lambda c: c[0])[2])
        best = attempt(chosen) if len(chosen) == len(two_ports) else None
    if best is None:
        raise FormulationError(
            "no normal tree satisfies the two-port rules (one port of each transformer in the "
            "tree, both or neither port of each gyrator) for "
            + ", ".join(el.name for el in two_ports)
            + ": the two-ports close a loop or a cutset among themselves and the sources; "
            "add an impedance (e.g. a resistor) between them"
        )
    _check_preferences(graph, edges, best, preference)
    return _build(graph, edges, best)


_EXHAUSTIVE = 10


def _check_preferences(graph, edges, tree: set[str], preference: Mapping[str, bool]) -> None:
    """Raise if a stated preference could not be met, naming the element and why."""
    if not preference:
        return
    problems = []
    uf_parent: dict[str, list[tuple[str, str]]] = {}
    for eid in tree:
        e = edges[eid]
        uf_parent.setdefault(e.a, []).append((e.b, eid))
        uf_parent.setdefault(e.b, []).append((e.a, eid))

    def path(a, b):  # branches joining a and b in the tree (breadth first)
        prev = {a: None}
        queue = deque([a])
        while queue:
            n = queue.popleft()
            if n == b:
                break
            for m, eid in uf_parent.get(n, ()):
                if m not in prev:
                    prev[m] = (n, eid)
                    queue.append(m)
        out = []
        while b in prev and prev[b] is not None:
            b, eid = prev[b]
            out.append(eid)
        return sorted(out)

    for name, in_tree in sorted(preference.items()):
        el = graph.element(name)
        e = el.edge
        if in_tree and e.id not in tree:
            problems.append(
                f"element {name!r} is preferred in the tree but cannot be a branch: its nodes "
                f"are already joined by the branches {', '.join(path(e.a, e.b))}, which the "
                "normal-tree rules (across sources, A-types, two-ports) or other preferences "
                "place first; prefer another element of that loop, or drop the preference")
        elif not in_tree and e.id in tree:
            problems.append(
                f"element {name!r} is preferred as a link but must be a branch: without it the "
                "tree cannot span its nodes by elements the rules rank before it; prefer "
                "another element, or drop the preference")
    if problems:
        raise FormulationError(problems)


def _tree_size(nodes, edges, excluded) -> int:
    import networkx as nx  # in the functions that use it: unpickling a tree needs no networkx

    g = nx.MultiGraph()
    g.add_nodes_from(nodes)
    g.add_edges_from((e.a, e.b) for e in edges.values() if e.id not in excluded)
    return len(nodes) - nx.number_connected_components(g)


def _acyclic(ids, edges) -> bool:
    from networkx.utils import UnionFind

    uf = UnionFind()
    for eid in sorted(ids):
        e = edges[eid]
        if uf[e.a] == uf[e.b]:
            return False
        uf.union(e.a, e.b)
    return True


def _cost(tree, edges, elements, preference: Mapping[str, bool] | None = None) -> tuple:
    """Lexicographic tree quality: most A-types, fewest T-types, most preferences met, D laws
    best placed, then the branch names (a deterministic tie-break)."""
    by_name = {el.name: el for el in elements}
    preference = preference or {}
    n_a = n_t = d_pref = 0
    for eid in tree:
        el = by_name[edges[eid].element]
        if el.kind is Kind.A:
            n_a += 1
        elif el.kind is Kind.T:
            n_t += 1
        elif el.kind is Kind.D:
            d_pref += _D_FORM_COST[el.law_form]
    missed = sum(1 for name, in_tree in preference.items()
                 if (by_name[name].edge.id in tree) != in_tree)
    return (-n_a, n_t, missed, d_pref, tuple(sorted(tree)))


#: A D-type branch is better placed with only an impedance law, worse with only an admittance.
_D_FORM_COST = {"impedance": -1, "both": 0, "admittance": 1}


def _kruskal(nodes, edges, weight, forced_in, forced_out) -> set[str]:
    import networkx as nx
    from networkx.algorithms.tree.mst import EdgePartition, kruskal_mst_edges

    g = nx.MultiGraph()
    g.add_nodes_from(nodes)
    for eid, e in sorted(edges.items()):
        part = (EdgePartition.INCLUDED if eid in forced_in
                else EdgePartition.EXCLUDED if eid in forced_out else EdgePartition.OPEN)
        g.add_edge(e.a, e.b, key=eid, weight=weight[eid], partition=part)
    return {k for _, _, k in kruskal_mst_edges(g, True, weight="weight", keys=True, data=False,
                                                partition="partition")}


def _path(parent, depth, a: str, b: str) -> dict[str, int]:
    """Coefficients of branch across variables in ``v_a - v_b``, walking up to the common
    ancestor (``parent[n] = (parent node, edge id, s)`` with ``v_n = v_parent + s across``)."""
    coeffs: dict[str, int] = {}
    da, db = depth[a], depth[b]
    while a != b:
        if da >= db:
            up, eid, s = parent[a]
            coeffs[eid] = coeffs.get(eid, 0) + s
            a, da = up, da - 1
        else:
            up, eid, s = parent[b]
            coeffs[eid] = coeffs.get(eid, 0) - s
            b, db = up, db - 1
    return {k: v for k, v in coeffs.items() if v}


def _build(graph: LinearGraph, edges: Mapping[str, Edge], tree: set[str]) -> NormalTree:
    adj: dict[str, list[tuple[str, str]]] = {}
    for eid in tree:
        e = edges[eid]
        adj.setdefault(e.a, []).append((e.b, eid))
        adj.setdefault(e.b, []).append((e.a, eid))
    parent: dict[str, tuple[str, str, int] | None] = {}
    depth: dict[str, int] = {}
    roots = sorted({n for e in edges.values() for n in (e.a, e.b) if n.startswith(REFERENCE + "@")})
    for r in roots:
        parent[r], depth[r] = None, 0
        queue = deque([r])
        while queue:
            n = queue.popleft()
            for m, eid in adj.get(n, ()):
                if m in depth:
                    continue
                # v_m = v_n + s * across_e, with s = +1 when the edge points from m to n
                s = 1 if edges[eid].a == m else -1
                parent[m], depth[m] = (n, eid, s), depth[n] + 1
                queue.append(m)
    order = list(edges)
    branches = tuple(eid for eid in order if eid in tree)
    links = tuple(eid for eid in order if eid not in tree)
    loops: dict[str, dict[str, int]] = {}
    cutsets: dict[str, dict[str, int]] = {b: {} for b in branches}
    for lid in links:
        loops[lid] = _path(parent, depth, edges[lid].a, edges[lid].b)
        for bid, c in loops[lid].items():
            cutsets[bid][lid] = -c  # continuity is the transpose of compatibility, negated
    return NormalTree(branches, links, dict(edges), loops, cutsets, parent, depth)
