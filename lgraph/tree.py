"""The normal tree of a linear graph, its fundamental loops and cutsets.

Rules (Rowell & Wormley): every across source is a branch; then as many A-types as possible;
one edge of every transformer and both or neither edge of every gyrator; then as many D-types,
then T-types; through sources are always links. Among D-types, those whose law is only an
impedance (across = g(through)) are preferred as branches and those given only as an admittance
(through = h(across)) as links, so that each law is used where it is explicit.

The tree is a minimum spanning forest (networkx Kruskal with forced inclusion and exclusion,
``EdgePartition``) over kind weights; two-port rules are enforced by re-running it with edges
forced in or out until every transformer has one branch and every gyrator zero or two.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import networkx as nx
from networkx.algorithms.tree.mst import EdgePartition, kruskal_mst_edges
from networkx.utils import UnionFind

from .domains import REFERENCE
from .elements import Edge, Element
from .errors import FormulationError

if TYPE_CHECKING:  # pragma: no cover
    from .graph import LinearGraph

__all__ = ["NormalTree", "normal_tree"]


def _weight(el: Element) -> float:
    if el.kind == "across_source":
        return 0.0
    if el.kind == "A":
        return 1.0
    if el.is_two_port:
        return 1.5
    if el.kind == "D":
        if el.value is not None or (el.law is not None and el.admittance is not None):
            return 2.5
        return 2.0 if el.law is not None else 3.0
    if el.kind == "T":
        return 4.0
    return 9.0  # through source (always excluded)


@dataclass(frozen=True)
class NormalTree:
    """A normal tree: branches, links, fundamental loops and cutsets.

    Attributes
    ----------
    branches, links : tuple of str
        Edge ids in the tree and outside it.
    edges : dict
        Edge id -> :class:`lgraph.elements.Edge`.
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
        coeffs: dict[str, int] = {}
        da, db = self._depth[a], self._depth[b]
        while a != b:
            if da >= db:
                parent, eid, s = self._parent[a]  # type: ignore[misc]
                coeffs[eid] = coeffs.get(eid, 0) + s
                a, da = parent, da - 1
            else:
                parent, eid, s = self._parent[b]  # type: ignore[misc]
                coeffs[eid] = coeffs.get(eid, 0) - s
                b, db = parent, db - 1
        return {k: v for k, v in coeffs.items() if v}

    def __str__(self) -> str:
        return f"branches: {', '.join(self.branches)}\nlinks: {', '.join(self.links)}"


def normal_tree(graph: LinearGraph) -> NormalTree:
    """Compute the normal tree of a validated graph.

    Raises
    ------
    FormulationError
        If the two-port rules cannot be met (names the two-ports).
    """
    elements = graph.elements
    edges = {e.id: e for e in graph.edges}
    weight = {e.id: _weight(el) for el in elements for e in el.edges}
    forced_in = {e.id for e in edges.values() if e.kind == "across_source"}
    forced_out = {e.id for e in edges.values() if e.kind == "through_source"}
    two_ports = [el for el in elements if el.is_two_port]
    tried_neither: set[str] = set()
    nodes = list(dict.fromkeys(n for e in edges.values() for n in (e.a, e.b)))  # ordered

    for _ in range(4 * len(two_ports) + 2):
        tree = _kruskal(nodes, edges, weight, forced_in, forced_out)
        changed = False
        for el in two_ports:
            e1, e2 = (e.id for e in el.edges)
            inside = [x for x in (e1, e2) if x in tree]
            if el.kind == "transformer" and len(inside) == 2:
                forced_out.add(e2 if e2 not in forced_in else e1)
                changed = True
            elif el.kind == "transformer" and not inside:
                pick = _forceable(el, edges, forced_in)
                if pick is None:
                    raise FormulationError(
                        f"transformer {el.name!r}: neither port can enter the normal tree "
                        "(each is closed by a loop of across sources); remove a source or add "
                        "an impedance"
                    )
                forced_in.add(pick)
                forced_out.discard(pick)
                changed = True
            elif el.kind == "gyrator" and len(inside) == 1:
                if el.name not in tried_neither and inside[0] not in forced_in:
                    tried_neither.add(el.name)
                    forced_out.add(inside[0])
                else:
                    forced_out.difference_update((e1, e2))
                    forced_in.update((e1, e2))
                changed = True
        if not changed and _spans(nodes, edges, tree):
            break
        if not changed:
            # an exclusion broke spanning: give up excluding gyrator edges
            for el in two_ports:
                if el.kind == "gyrator":
                    ids = {e.id for e in el.edges}
                    if ids & forced_out:
                        forced_out -= ids
                        forced_in |= ids
                        changed = True
            if not changed:
                break
    else:
        raise FormulationError(
            "no normal tree satisfies the two-port rules (one edge of each transformer, both "
            "or neither of each gyrator) for "
            + ", ".join(el.name for el in two_ports)
        )
    bad = _two_port_violations(two_ports, tree)
    if bad:
        raise FormulationError(bad)
    return _build(graph, edges, tree)


def _kruskal(nodes, edges, weight, forced_in, forced_out) -> set[str]:
    g = nx.MultiGraph()
    g.add_nodes_from(nodes)
    for eid, e in edges.items():
        part = (EdgePartition.INCLUDED if eid in forced_in
                else EdgePartition.EXCLUDED if eid in forced_out else EdgePartition.OPEN)
        g.add_edge(e.a, e.b, key=eid, weight=weight[eid], partition=part)
    return {k for _, _, k in kruskal_mst_edges(g, True, weight="weight", keys=True, data=False,
                                                partition="partition")}


def _spans(nodes, edges, tree) -> bool:
    g = nx.MultiGraph()
    g.add_nodes_from(nodes)
    g.add_edges_from((e.a, e.b) for e in edges.values() if e.kind != "through_source")
    return len(tree) == len(nodes) - nx.number_connected_components(g)


def _forceable(el: Element, edges, forced_in) -> str | None:
    uf = UnionFind()
    for eid in forced_in:
        uf.union(edges[eid].a, edges[eid].b)
    for e in el.edges:
        if uf[e.a] != uf[e.b]:
            return e.id
    return None


def _two_port_violations(two_ports, tree) -> list[str]:
    out = []
    for el in two_ports:
        n = sum(e.id in tree for e in el.edges)
        if el.kind == "transformer" and n != 1:
            out.append(f"transformer {el.name!r} has {n} edges in the normal tree (needs 1)")
        if el.kind == "gyrator" and n == 1:
            out.append(f"gyrator {el.name!r} has 1 edge in the normal tree (needs 0 or 2)")
    return out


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
    nt = NormalTree(branches, links, dict(edges), {}, {}, parent, depth)
    loops: dict[str, dict[str, int]] = {}
    cutsets: dict[str, dict[str, int]] = {b: {} for b in branches}
    for lid in links:
        e = edges[lid]
        loops[lid] = nt.potential(e.a, e.b)
        for bid, c in loops[lid].items():
            cutsets[bid][lid] = -c
    object.__setattr__(nt, "loops", loops)
    object.__setattr__(nt, "cutsets", cutsets)
    return nt
