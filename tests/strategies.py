"""Hypothesis strategies for random, well-posed linear networks as netlist mappings.

A network is generated *well-posed by construction*: for every domain a random spanning tree
``F`` over its nodes and its ``"ground"`` is drawn first and every edge is then labelled as a tree
slot or a link slot. Across sources only ever go on tree slots and through sources only on link
slots, so across sources never close a loop and through sources never form a cutset. A
transformer takes one tree slot and one link slot, a gyrator two tree slots or two link slots.
``F`` is then a valid normal-tree candidate (all across sources in, all through sources out, one
transformer edge, both or neither gyrator edges), which makes the tableau pencil regular for
generic element values; the oracle still checks regularity exactly and the test discards the rare
singular example (a transformer ratio of exactly 1 closing a loop, say).

Other guarantees: every domain is connected and contains its ``"ground"`` (each domain has its own
reference node); every node, ground included, has at least two element terminals; there is at
least one energy-storage element. Dependent energy storage is drawn on purpose with good
probability: parallel capacitors, a capacitor across an across source, two inductors in series
(a node joining only them) and an inductor in series with a through source; further dependent
storage arises at random (capacitor links, inductor tree branches, two-ports reflecting storage).

Values are drawn from ``{0.20, 0.21, ..., 5.00}`` (readable reproducers, well-conditioned
eigenvalues). Element values are sometimes inline numbers and sometimes names bound in
``[parameters]``; source values are always input names (``u_<source>``). The element list is
shuffled, so the order of a netlist is random too.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

from hypothesis import strategies as st

__all__ = ["DOMAINS", "MOTIFS", "networks", "values"]

DOMAINS = ("hydraulic", "translational", "rotational", "electrical")
_PREFIX = {"hydraulic": "h", "translational": "m", "rotational": "r", "electrical": "e"}
_NAME = {
    "A": "C",
    "T": "L",
    "D": "R",
    "across_source": "Sa",
    "through_source": "St",
    "transformer": "TF",
    "gyrator": "GY",
}
#: One-port kinds for tree slots and link slots (repetition = weight).
_TREE_KINDS = ("A", "A", "A", "D", "D", "D", "T", "T", "across_source")
_LINK_KINDS = ("A", "A", "T", "T", "T", "D", "D", "D", "through_source")
#: Dependent-storage motifs drawn on purpose.
MOTIFS = ("parallel_A", "A_across_source", "series_T", "T_series_through_source")

#: Positive element values in [0.2, 5] on a 0.01 grid.
values = st.integers(20, 500).map(lambda k: k / 100)


@dataclass
class _Slot:
    domain: str
    a: str
    b: str
    tree: bool
    kind: str | None = None  # one-port kind, or None while free
    port_of: str | None = None  # owning two-port


class _Net:
    """Mutable scratch state of one drawn network."""

    def __init__(self, draw) -> None:
        self.draw = draw
        self.nodes: dict[str, list[str]] = {}
        self.slots: list[_Slot] = []
        self.counter: dict[str, int] = {}

    def new_node(self, domain: str) -> str:
        node = f"{_PREFIX[domain]}{len(self.nodes[domain])}"  # nodes[0] is ground
        self.nodes[domain].append(node)
        return node

    def slot(self, domain: str, a: str, b: str, *, tree: bool, kind: str | None = None) -> _Slot:
        if self.draw(st.booleans()):
            a, b = b, a
        s = _Slot(domain, a, b, tree, kind)
        self.slots.append(s)
        return s

    def other_node(self, domain: str, node: str) -> str:
        return self.draw(st.sampled_from([n for n in self.nodes[domain] if n != node]))

    def pair(self, domain: str) -> tuple[str, str]:
        a = self.draw(st.sampled_from(self.nodes[domain]))
        return a, self.other_node(domain, a)

    def degree(self, domain: str, node: str) -> int:
        return sum(s.domain == domain and node in (s.a, s.b) for s in self.slots)

    def free(self, domain: str, *, tree: bool) -> list[_Slot]:
        return [
            s
            for s in self.slots
            if s.domain == domain and s.tree == tree and s.kind is None and s.port_of is None
        ]

    def name(self, kind: str) -> str:
        self.counter[kind] = self.counter.get(kind, 0) + 1
        return f"{_NAME[kind]}{self.counter[kind]}"

    # ---------------------------------------------------------------- building blocks
    def domain_graph(self, domain: str, n_nodes: int, extra_links: int, *, budget: int) -> None:
        self.nodes[domain] = ["ground"]
        for _ in range(n_nodes):
            parent = self.draw(st.sampled_from(self.nodes[domain]))
            self.slot(domain, self.new_node(domain), parent, tree=True)
        for _ in range(extra_links):
            if len(self.slots) < budget:
                self.slot(domain, *self.pair(domain), tree=False)
        for node in self.nodes[domain]:  # at least two terminals everywhere, ground included
            while self.degree(domain, node) < 2:
                self.slot(domain, node, self.other_node(domain, node), tree=False)

    def pendant(self, domain: str, tree_kind: str | None, link_kind: str | None) -> _Slot:
        """A new node ``m``: tree slot ``x - m`` and link slot ``m - y``; return the tree slot."""
        x = self.draw(st.sampled_from(self.nodes[domain]))
        m = self.new_node(domain)
        branch = self.slot(domain, x, m, tree=True, kind=tree_kind)
        self.slot(domain, m, self.other_node(domain, m), tree=False, kind=link_kind)
        return branch

    def motif(self, domain: str, motif: str) -> None:
        if motif in ("parallel_A", "A_across_source"):
            free = self.free(domain, tree=True)
            if free and self.draw(st.booleans()):
                branch = self.draw(st.sampled_from(free))
            else:
                branch = self.pendant(domain, None, None)
            branch.kind = "A" if motif == "parallel_A" else "across_source"
            self.slot(domain, branch.a, branch.b, tree=False, kind="A")
        elif motif == "series_T":
            self.pendant(domain, "T", "T")
        else:
            self.pendant(domain, "T", "through_source")

    def port(self, domain: str, *, tree: bool, owner: str) -> _Slot:
        free = self.free(domain, tree=tree)
        if free and self.draw(st.booleans()):
            s = self.draw(st.sampled_from(free))
        elif tree:
            s = self.pendant(domain, None, None)
        else:
            s = self.slot(domain, *self.pair(domain), tree=False)
        s.port_of = owner
        return s


@st.composite
def networks(
    draw,
    *,
    max_domains: int = 3,
    max_nodes: int = 3,
    max_extra_links: int = 2,
    max_extra_two_ports: int = 2,
    max_motifs: int = 2,
    max_edges: int = 12,
) -> dict[str, Any]:
    """Draw a random well-posed linear network as a netlist mapping.

    Parameters
    ----------
    max_domains : int
        At most this many domains (1 to 4); consecutive domains are always joined by a
        transformer or a gyrator, so a multi-domain network is one connected system.
    max_nodes : int
        Non-reference nodes per domain before motifs and two-ports add their own.
    max_extra_links : int
        Extra random link slots per domain (beyond those needed for two terminals per node).
    max_extra_two_ports : int
        Extra two-ports between random domains, or within one domain.
    max_motifs : int
        At most this many dependent-storage motifs (:data:`MOTIFS`) per domain.
    max_edges : int
        Soft budget on the number of edges (two-port ports count one each): extra links,
        motifs and extra two-ports are skipped once it is reached (formulation time grows
        quickly with size; the spanning trees, the two terminals per node and the two-ports
        joining the domains are always built).

    Returns
    -------
    dict
        ``{"name", "parameters", "element": [...]}`` shaped like lgraph's TOML netlist.
    """
    net = _Net(draw)
    domains = draw(st.lists(st.sampled_from(DOMAINS), min_size=1, max_size=max_domains,
                            unique=True))
    for d in domains:
        net.domain_graph(d, draw(st.integers(1, max_nodes)), draw(st.integers(0, max_extra_links)),
                         budget=max_edges)
    for d in domains:
        for motif in draw(st.lists(st.sampled_from(MOTIFS), max_size=max_motifs)):
            if len(net.slots) + 2 <= max_edges:
                net.motif(d, motif)

    two_ports: list[tuple[str, str, _Slot, _Slot]] = []
    pairs = list(itertools.pairwise(domains))
    for _ in range(draw(st.integers(0, max_extra_two_ports))):
        if len(net.slots) + 2 > max_edges:
            break
        pairs.append((draw(st.sampled_from(domains)), draw(st.sampled_from(domains))))
    for d1, d2 in pairs:
        kind = draw(st.sampled_from(("transformer", "gyrator")))
        name = net.name(kind)
        if kind == "transformer":
            first_in_tree = draw(st.booleans())
            trees = (first_in_tree, not first_in_tree)
        else:
            both = draw(st.booleans())
            trees = (both, both)
        p1 = net.port(d1, tree=trees[0], owner=name)
        p2 = net.port(d2, tree=trees[1], owner=name)
        two_ports.append((kind, name, p1, p2))

    one_ports = [s for s in net.slots if s.port_of is None]
    for s in one_ports:
        if s.kind is None:
            s.kind = draw(st.sampled_from(_TREE_KINDS if s.tree else _LINK_KINDS))
    if not any(s.kind in ("A", "T") for s in one_ports):
        d = domains[0]
        net.slot(d, net.nodes[d][1], "ground", tree=False, kind="A")
        one_ports = [s for s in net.slots if s.port_of is None]

    parameters: dict[str, float] = {}

    def value(name: str, *, ratio: bool = False) -> float | str:
        # a transformer ratio of exactly 1 can make a same-domain loop degenerate for that
        # value only (the structure is regular for every other ratio); lgraph then raises a
        # FormulationError naming the elements, a documented limit, so 1.00 is not drawn
        v = draw(values.filter(lambda x: x != 1.0) if ratio else values)
        if draw(st.booleans()):
            return v
        parameters[f"k_{name}"] = v
        return f"k_{name}"

    elements: list[dict[str, Any]] = []
    for s in one_ports:
        name = net.name(s.kind)
        el = {"name": name, "kind": s.kind, "domain": s.domain, "nodes": [s.a, s.b]}
        el["value"] = f"u_{name}" if s.kind.endswith("source") else value(name)
        elements.append(el)
    for kind, name, p1, p2 in two_ports:
        elements.append({
            "name": name,
            "kind": kind,
            "domain": [p1.domain, p2.domain],
            "nodes": [[p1.a, p1.b], [p2.a, p2.b]],
            "value": value(name, ratio=kind == "transformer"),
        })
    elements = draw(st.permutations(elements))
    return {"name": "random network", "parameters": parameters, "element": list(elements)}
