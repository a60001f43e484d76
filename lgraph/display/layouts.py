"""Node positions of a graph's picture: Graphviz when it is installed, networkx otherwise.

``auto`` (the default) takes Graphviz ``dot`` (:mod:`lgraph.display.dot`) when the ``dot``
program is installed and the graph has at most ``LIMITS["dot"]`` layout nodes, and networkx's
Kamada-Kawai layout otherwise. The networkx layouts place each domain apart (its nodes and its
one ground), coupled domains side by side, each connected part scaled so that its median edge
is :data:`EDGE` inches long.

Examples
--------
>>> import lgraph
>>> from lgraph.display.scene import scene
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> sorted(positions(scene(g), "kamada_kawai"))
['a', 'b', 'ground@electrical']
"""

from __future__ import annotations

import statistics

import networkx as nx

from lgraph.display import dot
from lgraph.display.scene import Scene
from lgraph.errors import LGraphError

__all__ = ["EDGE", "LAYOUTS", "LIMITS", "DrawError", "check_size", "engine", "positions"]

LAYOUTS = ("auto", "dot", "neato", "kamada_kawai", "spring", "planar", "spectral")
#: Median edge length of a networkx layout, in inches.
EDGE = 1.7
#: Bounds on the work of one picture (measured on an RC chain, 2 cores): ``elements`` for
#: every layout (matplotlib's drawing and writing: about 10 s at 1,000 elements, 30 s at
#: 2,000; the labels overlap long before); ``kamada_kawai`` in layout nodes of one connected
#: part (its time grows with the cube: 7 s at 200, 44 s at 400, minutes at 1,000) and
#: ``spring`` in layout nodes (7 s at 1,000, 15 s at 1,400). ``planar`` and ``spectral``
#: take about a second at 1,000 nodes. ``dot`` is the largest graph (in layout nodes) that
#: ``auto`` gives to Graphviz: the same as ``kamada_kawai``'s, so that ``auto`` takes the same
#: graphs whether Graphviz is installed or not (Graphviz itself is not the bound: it laid out
#: a 200-node RC ladder in 0.17 s and the whole picture took 3.7 s against Kamada-Kawai's
#: 22 s, on a loaded 2-core machine, ``python benchmarks/draw_layouts.py --repeat 1``).
LIMITS = {"elements": 1_200, "kamada_kawai": 200, "spring": 1_200, "dot": 200}
_FAST_LAYOUTS = "use layout='planar' or 'spectral' (lgraph draw --layout planar)"


class DrawError(LGraphError):
    """The graph cannot be drawn as asked (unknown layout, matplotlib or Graphviz missing)."""


def _graph(s: Scene, domain: str | None = None) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(k for k, d in s.nodes.items() if domain in (None, d))
    g.add_edges_from((e.a, e.b) for e in s.edges if domain in (None, e.domain))
    return g


def check_size(s: Scene, layout: str) -> None:
    """Refuse a picture whose work grows too fast for its size (:data:`LIMITS`).

    Raises
    ------
    DrawError
        If ``s`` has more edges than ``LIMITS["elements"]`` elements allow, or more layout
        nodes than the chosen networkx layout is limited to.
    """
    elements = len(dict.fromkeys(e.element for e in s.edges))
    limit = LIMITS["elements"]
    if elements > limit:
        raise DrawError(f"cannot draw {s.name!r}: it has {elements:,} elements, more than the "
                        f"{limit:,} one picture is limited to (drawing would take minutes and "
                        "the labels would overlap); draw a subsystem instead (a netlist of one "
                        "part of the model)")
    g = _graph(s)
    if layout == "kamada_kawai":
        size = max((len(p) for p in nx.connected_components(g)), default=0)
        what = "a connected part of the graph has"
    elif layout == "spring":
        size, what = g.number_of_nodes(), "the graph has"
    else:
        return
    limit = LIMITS[layout]
    if size > limit:
        raise DrawError(f"the {layout} layout is limited to {limit:,} layout nodes and {what} "
                        f"{size:,} (its nodes and one ground per domain): it would take "
                        f"minutes; {_FAST_LAYOUTS}, which take seconds up to "
                        f"{LIMITS['elements']:,} elements, or draw a subsystem")


def engine(s: Scene, layout: str) -> str:
    """The layout that ``layout`` means for ``s`` (``auto`` resolved)."""
    if layout not in LAYOUTS:
        raise DrawError(f"unknown layout {layout!r}; use one of {', '.join(LAYOUTS)}")
    if layout == "auto":
        return "dot" if dot.available() and len(s.nodes) <= LIMITS["dot"] else "kamada_kawai"
    return layout


def _part(sub: nx.Graph, layout: str, seed: int) -> dict:
    n = sub.number_of_nodes()
    if n == 1:
        return {next(iter(sub)): (0.0, 0.0)}
    if layout == "spring" or n == 2:
        return nx.spring_layout(sub, seed=seed)
    if layout == "spectral":
        return nx.spectral_layout(sub)
    if layout == "planar":
        ok, _ = nx.check_planarity(sub)
        if not ok:
            raise DrawError("the graph is not planar; use layout='kamada_kawai' or 'spring'")
        return nx.planar_layout(sub)
    return nx.kamada_kawai_layout(sub)


def positions(s: Scene, layout: str, *, seed: int = 1) -> dict[str, tuple[float, float]]:
    """Node positions in inches from a networkx layout (see the module docstring).

    Parameters
    ----------
    s : Scene
    layout : {"kamada_kawai", "spring", "planar", "spectral"}
    seed : int
        Seed of the spring layout.

    Returns
    -------
    dict
        Node key -> (x, y).
    """
    check_size(s, layout)
    pos: dict[str, tuple[float, float]] = {}
    x0 = 0.0
    for domain in s.domains:
        g = _graph(s, domain)
        for part in sorted(nx.connected_components(g), key=lambda p: (-len(p), sorted(p))):
            sub = g.subgraph(part)
            p = {k: (float(v[0]), float(v[1])) for k, v in _part(sub, layout, seed).items()}
            lengths = [((p[a][0] - p[b][0]) ** 2 + (p[a][1] - p[b][1]) ** 2) ** 0.5
                       for a, b in sub.edges if a != b]
            median = statistics.median(lengths) if lengths else 0.0
            scale = EDGE / median if median > 1e-12 else 1.0
            xs = [v[0] * scale for v in p.values()]
            ys = [v[1] * scale for v in p.values()]
            for k, (x, y) in p.items():
                pos[k] = (x * scale - min(xs) + x0, y * scale - (max(ys) + min(ys)) / 2)
            x0 += (max(xs) - min(xs)) + EDGE
    return pos
