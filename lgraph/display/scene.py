"""What a picture of a linear graph shows, independent of how it is laid out or drawn.

A :class:`Scene` holds the nodes (each domain's reference node ``ground`` is one node of that
domain, so loops closed through ground stay loops), the oriented edges with their element,
kind, domain and place in the normal tree, and the two-port couplings (the two edges of a
transformer or gyrator). :mod:`lgraph.display.dot` writes a scene as Graphviz DOT and lays it
out with Graphviz; :mod:`lgraph.display.draw` draws it with matplotlib.

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> s = scene(g)
>>> sorted(s.nodes), s.grounds
(['a', 'b', 'ground@electrical'], ('ground@electrical',))
>>> [(e.label, e.branch) for e in s.edges]
[('Vs', True), ('R', False), ('C', True)]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from lgraph.domains import REFERENCE
from lgraph.errors import LGraphError

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["Coupling", "Scene", "SceneEdge", "node_label", "scene"]


@dataclass(frozen=True)
class SceneEdge:
    """One oriented edge ``a -> b`` of the picture.

    Attributes
    ----------
    id : str
        The edge's id (the element's name, ``NAME.1`` / ``NAME.2`` for a two-port's ports).
    element, kind, domain : str
    a, b : str
        Node keys (a reference node is ``ground@DOMAIN``).
    port : int or None
    branch : bool or None
        In the normal tree (True), a link (False), or no normal tree (None).
    """

    id: str
    element: str
    kind: str
    domain: str
    a: str
    b: str
    port: int | None
    branch: bool | None

    @property
    def label(self) -> str:
        """The text drawn on the edge: the element's name, or the port's id."""
        return self.id if self.port is not None else self.element


@dataclass(frozen=True)
class Coupling:
    """The two edges of a two-port (transformer or gyrator), drawn joined."""

    element: str
    kind: str
    edges: tuple[str, str]


@dataclass(frozen=True)
class Scene:
    """Nodes, edges and couplings of a graph's picture (see the module docstring).

    Attributes
    ----------
    name : str
    nodes : dict
        Node key -> domain name, in the order the elements first touch them.
    edges : tuple of SceneEdge
        In the graph's element order.
    couplings : tuple of Coupling
    domains : tuple of str
        Domains in an order that puts coupled domains side by side.
    why : str
        Why there is no normal tree (empty when there is one).
    """

    name: str
    nodes: dict[str, str]
    edges: tuple[SceneEdge, ...]
    couplings: tuple[Coupling, ...]
    domains: tuple[str, ...]
    why: str

    @property
    def grounds(self) -> tuple[str, ...]:
        """The reference nodes, one per domain that has one."""
        return tuple(k for k in self.nodes if is_ground(k))


def is_ground(key: str) -> bool:
    """True for a reference node's key (``ground@hydraulic``)."""
    return key.startswith(f"{REFERENCE}@")


def node_label(key: str) -> str:
    """The text drawn at a node: its name (``ground`` for a reference node)."""
    return key.split("@", 1)[0]


def _domain_order(domains: list[str], couplings: list[tuple[str, str]]) -> tuple[str, ...]:
    """Domains in first-seen order, each coupled domain placed right after its partner."""
    out: list[str] = []
    for start in domains:
        if start in out:
            continue
        stack = [start]
        while stack:
            d = stack.pop(0)
            if d in out:
                continue
            out.append(d)
            stack += [b if a == d else a for a, b in couplings if d in (a, b)]
    return tuple(out)


def scene(graph: LinearGraph) -> Scene:
    """The scene of ``graph``: one ground node per domain, every edge once, couplings.

    Parameters
    ----------
    graph : LinearGraph

    Returns
    -------
    Scene
    """
    try:
        tree, why = graph.normal_tree(), ""
    except LGraphError as exc:
        tree, why = None, f"no normal tree ({exc.problems[0] if exc.problems else exc})"
    nodes: dict[str, str] = {}
    edges, couplings, pairs = [], [], []
    for el in graph.elements:
        for e in el.edges:
            for n in (e.a, e.b):
                nodes.setdefault(n, e.domain.name)
            edges.append(SceneEdge(e.id, el.name, str(el.kind), e.domain.name, e.a, e.b, e.port,
                                   None if tree is None else tree.is_branch(e.id)))
        if el.is_two_port:
            first, second = el.edges
            couplings.append(Coupling(el.name, str(el.kind), (first.id, second.id)))
            pairs.append((first.domain.name, second.domain.name))
    for d in graph.displacements:
        for n in (d.a, d.b):
            nodes.setdefault(n, d.domain)
    order = _domain_order(list(dict.fromkeys(nodes.values())), pairs)
    return Scene(graph.name, nodes, tuple(edges), tuple(couplings), order, why)
