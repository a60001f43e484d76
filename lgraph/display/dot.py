"""A linear graph as Graphviz DOT, and its layout by Graphviz (the ``dot`` program).

:func:`to_dot` writes a :class:`~lgraph.display.scene.Scene` as a DOT ``digraph`` for other
tools: one cluster per domain holding that domain's nodes and its one ``ground`` node, every
edge once, oriented ``a -> b`` as the element is, with the attributes ``id`` (the edge id),
``element``, ``kind``, ``domain``, ``tree`` (``branch``, ``link`` or ``none``) and, for a
two-port's port, ``port`` and ``coupled`` (the other port's id). Tree branches are drawn bold
and solid, links dashed; only the branches set the ranks, so ``dot`` draws the normal tree as a
tree hanging from each domain's ground.

:func:`layout` runs Graphviz (``dot`` or ``neato``) on the same graph and returns positions in
inches: nodes, edge splines (cubic Bezier control points ending at the arrow's tip) and the
places Graphviz chose for the labels. Graphviz is an optional program, not a Python package:
``apt-get install graphviz``, ``brew install graphviz`` or ``conda install graphviz``;
:func:`available` says whether it is there.

Examples
--------
>>> import lgraph
>>> from lgraph.display.scene import scene
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> text = to_dot(scene(g))
>>> text.splitlines()[0]
'digraph "RC" {'
>>> '"a" -> "b" [id="R", label="R", element="R", kind="D"' in text
True
"""

from __future__ import annotations

import json
import shutil
import subprocess
from dataclasses import dataclass

from lgraph.display.scene import Scene, is_ground, node_label, scene
from lgraph.errors import LGraphError

__all__ = ["COLOURS", "ENGINES", "GraphvizError", "Layout", "available", "graph_dot", "layout",
           "to_dot"]

#: Colour of each element kind (also the picture's, :mod:`lgraph.display.draw`).
COLOURS = {
    "A": "#1f77b4",               # capacitance, mass, inertia
    "T": "#2ca02c",               # inertance, inductance, spring
    "D": "#d62728",               # resistance, orifice, damper
    "across_source": "#9467bd",
    "through_source": "#8c564b",
    "transformer": "#ff7f0e",
    "gyrator": "#e377c2",
}
#: The Graphviz layout programs lgraph uses.
ENGINES = ("dot", "neato")
#: Seconds one Graphviz run may take.
TIMEOUT = 60.0
_FONT = "DejaVu Sans"  # matplotlib's default font, so Graphviz sizes the labels as drawn


class GraphvizError(LGraphError):
    """Graphviz is missing, or failed on a graph."""


def _q(text: str) -> str:
    """A DOT double-quoted ID."""
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _attrs(pairs) -> str:
    return "[" + ", ".join(f"{k}={_q(v) if isinstance(v, str) else v}" for k, v in pairs) + "]"


def _tree_parents(s: Scene) -> dict[str, str]:
    """Edge id -> the node nearer the ground along the tree branches (``a`` or ``b``): the
    breadth-first tree from each ground (then from any node not reached)."""
    import networkx as nx

    g = nx.Graph()
    pair = {}
    for e in s.edges:
        if e.branch:
            g.add_edge(e.a, e.b)
            pair[frozenset((e.a, e.b))] = e.id
    parent: dict[str, str] = {}
    seen: set[str] = set()
    for root in [*s.grounds, *s.nodes]:
        if root in seen or root not in g:
            continue
        seen.add(root)
        for u, v in nx.bfs_edges(g, root):
            parent[pair[frozenset((u, v))]] = u
            seen.add(v)
    return parent


def to_dot(s: Scene, *, for_layout: bool = False, engine: str = "dot") -> str:
    """The scene as DOT text (see the module docstring).

    Parameters
    ----------
    s : Scene
    for_layout : bool
        Write the graph Graphviz lays out for lgraph's picture: tree branches written from
        the node nearer the ground (``dir=back`` keeps the arrow ``a -> b``), so every
        domain's tree hangs from its ground, and the ports of a two-port tied together.
    engine : {"dot", "neato"}
        The layout program the text is meant for (``neato`` gets its overlap options).

    Returns
    -------
    str
    """
    out = [f"digraph {_q(s.name)} {{",
           f"  graph {_attrs([('label', s.name), ('fontname', _FONT), ('fontsize', 11), ('labelloc', 't'), ('newrank', 'true'), ('rankdir', 'BT'), ('nodesep', 0.3), ('ranksep', 0.5)])};",  # noqa: E501
           f"  node {_attrs([('fontname', _FONT), ('fontsize', 9)])};",
           f"  edge {_attrs([('fontname', _FONT), ('fontsize', 9)])};"]
    if engine == "neato":
        out.append("  graph [overlap=false, splines=true, sep=\"+12\", esep=\"+6\"];")
    for domain in s.domains:
        out += [f"  subgraph {_q('cluster_' + domain)} {{",
                f"    graph {_attrs([('label', domain), ('style', 'rounded'), ('color', 'grey70')])};"]  # noqa: E501
        for key, d in s.nodes.items():
            if d != domain:
                continue
            if is_ground(key):
                attrs = [("label", ""), ("xlabel", "ground"), ("shape", "invtriangle"),
                         ("width", 0.2), ("height", 0.16), ("fixedsize", "true"),
                         ("style", "filled"), ("color", "grey35"), ("ground", "true"),
                         ("domain", domain)]
            else:
                attrs = [("label", ""), ("xlabel", node_label(key)), ("shape", "circle"),
                         ("width", 0.09), ("fixedsize", "true"), ("style", "filled"),
                         ("color", "black"), ("domain", domain)]
            out.append(f"    {_q(key)} {_attrs(attrs)};")
        out.append("  }")
    parents = _tree_parents(s) if for_layout else {}
    partner = {}
    for c in s.couplings:
        partner[c.edges[0]], partner[c.edges[1]] = c.edges[1], c.edges[0]
    for e in s.edges:
        tree = "none" if e.branch is None else ("branch" if e.branch else "link")
        attrs = [("id", e.id), ("label", e.label), ("element", e.element), ("kind", e.kind),
                 ("domain", e.domain), ("tree", tree), ("color", COLOURS.get(e.kind, "black")),
                 ("fontcolor", COLOURS.get(e.kind, "black")),
                 ("style", "dashed" if e.branch is False else "bold")]
        if e.port is not None:
            attrs += [("port", e.port), ("coupled", partner[e.id])]
        tail, head = e.a, e.b
        if for_layout:
            if e.branch:
                if parents.get(e.id) == e.b:
                    tail, head = e.b, e.a
                    attrs.append(("dir", "back"))
                attrs.append(("weight", 4))
            elif e.branch is False:  # without a normal tree every edge sets the ranks
                attrs.append(("constraint", "false"))
        out.append(f"  {_q(tail)} -> {_q(head)} {_attrs(attrs)};")
    if for_layout:
        ports = {e.id: e for e in s.edges}
        for c in s.couplings:
            one, two = (ports[k] for k in c.edges)
            a = one.a if not is_ground(one.a) else one.b
            b = two.a if not is_ground(two.a) else two.b
            out.append(f"  {_q(a)} -> {_q(b)} [style=invis, constraint=false, weight=2];")
    out.append("}")
    return "\n".join(out) + "\n"


def graph_dot(graph) -> str:
    """The DOT text of a :class:`~lgraph.LinearGraph` (what ``lgraph draw --format dot``
    writes): :func:`to_dot` of its :func:`~lgraph.display.scene.scene`.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("R")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "ground"), "R")
    >>> graph_dot(g).count("ground@electrical")
    3
    """
    return to_dot(scene(graph))


def available() -> bool:
    """True if the Graphviz ``dot`` program is on the ``PATH``."""
    return shutil.which("dot") is not None


@dataclass(frozen=True)
class Layout:
    """Where Graphviz put things, in inches (y up).

    Attributes
    ----------
    nodes : dict
        Node key -> (x, y).
    node_labels : dict
        Node key -> (x, y) of its name (Graphviz's ``xlabel`` place).
    paths : dict
        Edge id -> list of (x, y): cubic Bezier control points ``p0 c1 c2 p1 c1 c2 p2 ...``
        from ``a`` to ``b``, then the arrow's tip at ``b``.
    labels : dict
        Edge id -> (x, y) of its label.
    """

    nodes: dict[str, tuple[float, float]]
    node_labels: dict[str, tuple[float, float]]
    paths: dict[str, list[tuple[float, float]]]
    labels: dict[str, tuple[float, float]]


def _point(text: str) -> tuple[float, float]:
    x, y = text.split(",")[:2]
    return float(x) / 72.0, float(y) / 72.0


def _spline(pos: str) -> tuple[list, tuple | None, tuple | None]:
    """Graphviz's ``pos`` of an edge: control points, and the arrow tips at the end/start."""
    end = start = None
    points = []
    for item in pos.split(";")[0].split():
        if item.startswith("e,"):
            end = _point(item[2:])
        elif item.startswith("s,"):
            start = _point(item[2:])
        else:
            points.append(_point(item))
    return points, end, start


def layout(s: Scene, *, engine: str = "dot") -> Layout:
    """Lay out ``s`` with Graphviz.

    Parameters
    ----------
    s : Scene
    engine : {"dot", "neato"}

    Returns
    -------
    Layout

    Raises
    ------
    GraphvizError
        If the program is missing, fails or takes longer than :data:`TIMEOUT` seconds.
    """
    if engine not in ENGINES:
        raise GraphvizError(f"unknown Graphviz engine {engine!r}; use one of "
                            f"{', '.join(ENGINES)}")
    program = shutil.which("dot")
    if program is None:
        raise GraphvizError(f"the {engine} layout needs Graphviz's dot program, which is not "
                            "installed (apt-get install graphviz, brew install graphviz or "
                            "conda install graphviz); or use layout='kamada_kawai'")
    text = to_dot(s, for_layout=True, engine=engine)
    try:
        run = subprocess.run([program, f"-K{engine}", "-Tjson"], input=text,
                             capture_output=True, text=True, timeout=TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        raise GraphvizError(f"Graphviz {engine} took more than {TIMEOUT:g} s on "
                            f"{s.name!r}; use layout='planar' or 'spectral'") from None
    if run.returncode != 0:
        raise GraphvizError(f"Graphviz {engine} failed on {s.name!r}: "
                            f"{run.stderr.strip()[-500:]}")
    data = json.loads(run.stdout)
    nodes, node_labels, paths, labels = {}, {}, {}, {}
    for obj in data.get("objects", []):
        if "pos" in obj:  # a node (clusters have a bounding box instead)
            nodes[obj["name"]] = _point(obj["pos"])
            if "xlp" in obj:
                node_labels[obj["name"]] = _point(obj["xlp"])
    ids = {e.id: e for e in s.edges}
    for edge in data.get("edges", []):
        key = edge.get("id")
        if key not in ids:  # the ties between the ports of a two-port
            continue
        points, end, start = _spline(edge["pos"])
        if edge.get("dir") == "back":  # written b -> a for the layout: the tip is at the start
            points = points[::-1]
            end = start
        if end is not None:
            points.append(end)
        paths[key] = points
        if "lp" in edge:
            labels[key] = _point(edge["lp"])
    return Layout(nodes, node_labels, paths, labels)
