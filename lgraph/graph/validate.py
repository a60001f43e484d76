"""Topology checks of a linear graph; every problem found is reported, with a fix."""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Iterable
from typing import TYPE_CHECKING

from lgraph.domains import REFERENCE
from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["edge_multigraph", "topology_problems"]


def _show(node: str) -> str:
    if node.startswith(REFERENCE + "@"):
        return f"'{REFERENCE}' ({node.split('@')[1]})"
    return repr(node)


def edge_multigraph(graph: LinearGraph, *, skip_kinds: tuple[Kind, ...] = ()) -> nx.MultiGraph:
    """An undirected multigraph of the graph's edges (keys are edge ids)."""
    import networkx as nx

    g = nx.MultiGraph()
    for e in graph.edges:
        g.add_node(e.a)
        g.add_node(e.b)
        if e.kind not in skip_kinds:
            g.add_edge(e.a, e.b, key=e.id)
    return g


def topology_problems(graph: LinearGraph, *, pending: Iterable[str] = ()) -> list[str]:
    """All topology problems of ``graph`` as messages (empty if it is well posed).

    ``pending`` are nodes of elements that could not be built (their own errors are reported
    elsewhere): problems that such an element could have resolved (a dangling node, a part
    without ground, a cutset of through sources touching it) are not reported.
    """
    import networkx as nx

    problems: list[str] = []
    edges = graph.edges
    pending = {str(n) for n in pending}
    if not edges and pending:
        return []
    if not edges:
        return [f"graph {graph.name!r} has no elements; add elements before formulating"]

    # a node belongs to one domain
    domains: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    terminals: dict[str, list[str]] = defaultdict(list)
    for e in edges:
        for n in (e.a, e.b):
            domains[n][e.domain.name].append(e.element)
            terminals[n].append(e.element)
    for n, by in domains.items():
        if len(by) > 1:
            desc = "; ".join(f"{d} (by {', '.join(sorted(set(els)))})" for d, els in by.items())
            problems.append(
                f"node {n!r} is used in several domains: {desc}. A node belongs to one domain; "
                "join domains with a transformer or gyrator and give each side its own node"
            )

    # dangling nodes
    for n, els in terminals.items():
        if not n.startswith(REFERENCE + "@") and len(els) < 2 and n not in pending:
            problems.append(
                f"node {n!r} is connected only to element {els[0]!r} (a dangling node); "
                "connect it to another element or to 'ground', or remove the element"
            )

    full = edge_multigraph(graph)
    for comp in nx.connected_components(full):
        if not any(n.startswith(REFERENCE + "@") for n in comp) and not comp & pending:
            els = sorted({e.element for e in edges if e.a in comp})
            problems.append(
                f"nodes {sorted(comp)} (elements {', '.join(els)}) are not connected to "
                "'ground': a ground object is missing; connect one element of this part to "
                "'ground' (the domain's reference node)"
            )

    problems += _across_source_loops(graph)
    problems += _through_source_cutsets(graph, full, pending)

    for d in graph.displacements:
        for n in (d.a, d.b):
            if n not in domains:
                problems.append(f"displacement {d.name!r}: node {_show(n)} is not a node of "
                                "the graph; use nodes of existing elements")
            elif d.domain not in domains[n]:
                problems.append(f"displacement {d.name!r}: node {n!r} is not in domain "
                                f"{d.domain!r}")
    return problems


def _across_source_loops(graph: LinearGraph) -> list[str]:
    import networkx as nx

    forest = nx.Graph()
    problems = []
    for e in graph.edges:
        if e.kind is not Kind.ACROSS_SOURCE:
            continue
        if forest.has_node(e.a) and forest.has_node(e.b) and nx.has_path(forest, e.a, e.b):
            path = nx.shortest_path(forest, e.a, e.b)
            loop = [forest.edges[u, v]["element"] for u, v in itertools.pairwise(path)]
            loop.append(e.element)
            problems.append(
                f"across sources {', '.join(loop)} form a loop (they fix the same across "
                "variable twice); remove one or put an impedance (a resistor) in the loop"
            )
            continue
        forest.add_edge(e.a, e.b, element=e.element)
    return problems


def _through_source_cutsets(graph: LinearGraph, full: nx.MultiGraph,
                            pending: set[str]) -> list[str]:
    import networkx as nx

    sources = [e for e in graph.edges if e.kind is Kind.THROUGH_SOURCE]
    if not sources:
        return []
    rest = edge_multigraph(graph, skip_kinds=(Kind.THROUGH_SOURCE,))
    problems = []
    part = {n: i for i, comp in enumerate(nx.connected_components(rest)) for n in comp}
    crossing: dict[frozenset, list[str]] = defaultdict(list)
    for e in sources:
        if part[e.a] != part[e.b]:
            crossing[frozenset((part[e.a], part[e.b]))].append(e.element)
    comps = {i: c for i, c in enumerate(nx.connected_components(rest))}
    for pair, els in crossing.items():
        side = min((comps[i] for i in pair), key=len)
        if any(comps[i] & pending for i in pair):
            continue
        problems.append(
            f"through sources {', '.join(sorted(set(els)))} form a cutset: they alone connect "
            f"nodes {sorted(side)} to the rest, so their sum is forced to zero; add an element "
            "(e.g. a resistor or capacitor) in parallel with one of them"
        )
    return problems
