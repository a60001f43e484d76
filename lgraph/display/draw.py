"""Pictures of a linear graph (matplotlib, the optional ``plot`` extra; layouts from networkx).

Nodes are dots labelled by name; each reference node (``ground``) is drawn as a small triangle
next to every element that touches it, so the picture is not a star around one hub. Every edge
is an arrow ``a -> b`` (the element's orientation: across = v_a - v_b, through flows a -> b)
labelled by its element and coloured by element kind; normal-tree branches are drawn bold and
solid, links thin and dashed. The two ports of a transformer or gyrator are joined by a dotted
line through the element's label (a coupled pair).

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> fig = g.draw()
>>> "R" in [t.get_text() for t in fig.axes[0].texts]
True
"""

from __future__ import annotations

import io
from collections import defaultdict
from typing import TYPE_CHECKING, Any

import networkx as nx

from lgraph.domains import REFERENCE
from lgraph.errors import LGraphError
from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["KIND_COLOURS", "LAYOUTS", "LIMITS", "draw", "save", "svg"]

#: Colour of each element kind.
KIND_COLOURS = {
    Kind.A: "#1f77b4",               # capacitance, mass, inertia
    Kind.T: "#2ca02c",               # inertance, inductance, spring
    Kind.D: "#d62728",               # resistance, orifice, damper
    Kind.ACROSS_SOURCE: "#9467bd",
    Kind.THROUGH_SOURCE: "#8c564b",
    Kind.TRANSFORMER: "#ff7f0e",
    Kind.GYRATOR: "#e377c2",
}
_LEGEND = {Kind.A: "A-type (C, mass, inertia)", Kind.T: "T-type (L, inertance, spring)",
           Kind.D: "D-type (resistance, orifice, damper)", Kind.ACROSS_SOURCE: "across source",
           Kind.THROUGH_SOURCE: "through source", Kind.TRANSFORMER: "transformer",
           Kind.GYRATOR: "gyrator"}
LAYOUTS = ("kamada_kawai", "spring", "planar", "spectral")

#: Bounds on the work of one picture (measured on an RC chain, 2 cores): ``elements`` for
#: every layout (matplotlib's drawing and writing: about 10 s at 1,000 elements, 30 s at
#: 2,000; the labels overlap long before); ``kamada_kawai`` in layout nodes of one connected
#: part (its time grows with the cube: 7 s at 200, 44 s at 400, minutes at 1,000) and
#: ``spring`` in layout nodes (7 s at 1,000, 15 s at 1,400). ``planar`` and ``spectral``
#: take about a second at 1,000 nodes.
LIMITS = {"elements": 1_200, "kamada_kawai": 200, "spring": 1_200}
_FAST_LAYOUTS = "use layout='planar' or 'spectral' (lgraph draw --layout planar)"


class DrawError(LGraphError):
    """The graph cannot be drawn as asked (unknown layout, matplotlib missing)."""


def _matplotlib():
    try:
        import matplotlib  # noqa: F401
        from matplotlib.figure import Figure
    except ImportError:
        raise DrawError("drawing needs matplotlib, which is not installed: "
                        "pip install 'lgraph-dynamics[plot]'") from None
    return Figure


def _tree(graph: LinearGraph):
    try:
        return graph.normal_tree(), ""
    except LGraphError as exc:
        return None, f"no normal tree ({exc.problems[0] if exc.problems else exc})"


def _layout_graph(graph: LinearGraph):
    """Layout nodes: real nodes, plus one reference node per edge end that touches ground."""
    lg = nx.Graph()
    ends: dict[tuple[str, str], tuple[str, str]] = {}
    grounds = {}
    for el in graph.elements:
        for e in el.edges:
            keys = []
            for node in (e.a, e.b):
                if node.startswith(f"{REFERENCE}@"):
                    key = f"{node}#{e.id}"
                    grounds[key] = node.split("@", 1)[1]
                else:
                    key = node
                keys.append(key)
                lg.add_node(key)
            ends[(e.id, "ab")] = (keys[0], keys[1])
            lg.add_edge(keys[0], keys[1])
        if el.is_two_port:  # keep the two domains of a transducer side by side
            (a1, b1), (a2, b2) = ends[(el.edges[0].id, "ab")], ends[(el.edges[1].id, "ab")]
            lg.add_edge(a1, a2)
            lg.add_edge(b1, b2)
    for d in graph.displacements:
        for n in (d.a, d.b):
            if not n.startswith(f"{REFERENCE}@"):
                lg.add_node(n)
    return lg, ends, grounds


def _positions(lg, layout: str, seed: int):
    if layout not in LAYOUTS:
        raise DrawError(f"unknown layout {layout!r}; use one of {', '.join(LAYOUTS)}")
    if lg.number_of_nodes() == 0:
        return {}
    _check_layout_size(lg, layout)
    if layout == "spring":
        return nx.spring_layout(lg, seed=seed)
    if layout == "spectral" and lg.number_of_nodes() > 2:
        return nx.spectral_layout(lg)
    if layout == "planar":
        ok, _ = nx.check_planarity(lg)
        if not ok:
            raise DrawError("the graph is not planar; use layout='kamada_kawai' or 'spring'")
        return nx.planar_layout(lg)
    # Kamada-Kawai per connected part, parts side by side
    pos, x0 = {}, 0.0
    for part in sorted(nx.connected_components(lg), key=len, reverse=True):
        sub = lg.subgraph(part)
        p = (nx.kamada_kawai_layout(sub) if len(part) > 2
             else nx.spring_layout(sub, seed=seed))
        xs = [v[0] for v in p.values()]
        width = (max(xs) - min(xs)) or 0.5
        for k, v in p.items():
            pos[k] = (v[0] - min(xs) + x0, v[1])
        x0 += width + 0.6
    return pos


def _check_layout_size(lg, layout: str) -> None:
    """Refuse a layout whose time grows too fast for the size of ``lg`` (``LIMITS``)."""
    if layout == "kamada_kawai":
        size = max(len(part) for part in nx.connected_components(lg))
        what = "a connected part of the graph has"
    elif layout == "spring":
        size, what = lg.number_of_nodes(), "the graph has"
    else:
        return
    limit = LIMITS[layout]
    if size > limit:
        raise DrawError(f"the {layout} layout is limited to {limit:,} layout nodes and {what} "
                        f"{size:,} (its nodes, plus one ground mark per grounded element "
                        f"end): it would take minutes; {_FAST_LAYOUTS}, which take seconds "
                        f"up to {LIMITS['elements']:,} elements, or draw a subsystem")


def _check_size(graph: LinearGraph) -> None:
    """Refuse a graph with more elements than a picture can show (``LIMITS["elements"]``)."""
    n, limit = len(graph.elements), LIMITS["elements"]
    if n > limit:
        raise DrawError(f"cannot draw {graph.name!r}: it has {n:,} elements, more than the "
                        f"{limit:,} one picture is limited to (drawing would take minutes and "
                        "the labels would overlap); draw a subsystem instead (a netlist of one "
                        "part of the model)")


def draw(graph: LinearGraph, ax: Any = None, *, layout: str = "kamada_kawai", seed: int = 1,
         title: str | None = None):
    """Draw ``graph`` (see the module docstring for what is shown).

    Parameters
    ----------
    graph : LinearGraph
    ax : matplotlib Axes, optional
        Draw there; default: a new figure that pyplot does not manage (shown once in Jupyter).
    layout : {"kamada_kawai", "spring", "planar", "spectral"}
        networkx layout of the nodes.
    seed : int
        Seed of the spring layout (reproducible pictures).
    title : str, optional
        Default: the graph's name (and why there is no normal tree, for an invalid graph).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    DrawError
        If matplotlib is missing, the layout is unknown, or the graph is larger than
        :data:`LIMITS` allows (for every layout, or for the chosen one).
    """
    Figure = _matplotlib()
    _check_size(graph)
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch

    lg, ends, grounds = _layout_graph(graph)
    pos = _positions(lg, layout, seed)
    tree, why = _tree(graph)
    if ax is None:
        n = max(lg.number_of_nodes(), 4)
        size = min(4.0 + 0.45 * n, 16.0)
        fig = Figure(figsize=(size, size * 0.75), layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    ax.set_axis_off()
    ax.set_aspect("equal", adjustable="datalim")

    count: dict[frozenset, int] = defaultdict(int)
    label_at: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for el in graph.elements:
        colour = KIND_COLOURS[el.kind]
        for e in el.edges:
            ka, kb = ends[(e.id, "ab")]
            (xa, ya), (xb, yb) = pos[ka], pos[kb]
            pair = frozenset((ka, kb))
            k = count[pair]
            count[pair] += 1
            rad = 0.0 if k == 0 else (0.25 * ((k + 1) // 2)) * (1 if k % 2 else -1)
            if ka > kb:
                rad = -rad  # same bend side whatever the orientation
            branch = tree is not None and tree.is_branch(e.id)
            ax.add_patch(FancyArrowPatch(
                (xa, ya), (xb, yb), arrowstyle="-|>", mutation_scale=14,
                connectionstyle=f"arc3,rad={rad}", shrinkA=7, shrinkB=7, color=colour,
                lw=2.8 if branch or tree is None else 1.3,
                linestyle="-" if branch or tree is None else (0, (5, 3)), zorder=2))
            mx, my = (xa + xb) / 2, (ya + yb) / 2
            dx, dy = xb - xa, yb - ya
            mx, my = mx - rad * dy / 2 * 1.0, my + rad * dx / 2 * 1.0
            label = e.id if el.is_two_port else el.name
            ax.text(mx, my, label, color=colour, fontsize=9, ha="center", va="center",
                    zorder=4, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none",
                                        alpha=0.85), gid=f"edge-{e.id}")
            label_at[el.name].append((mx, my))
        if el.is_two_port:
            (x1, y1), (x2, y2) = label_at[el.name]
            ax.plot([x1, x2], [y1, y2], ls=":", lw=1.5, color=colour, zorder=1)
            ax.text((x1 + x2) / 2, (y1 + y2) / 2, f"{el.name} ({el.kind})", color=colour,
                    fontsize=9, fontweight="bold", ha="center", va="center", zorder=4,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=colour, lw=0.8),
                    gid=f"twoport-{el.name}")
    for key, (x, y) in pos.items():
        if key in grounds:
            ax.plot([x], [y], marker="v", ms=9, color="0.35", zorder=3)
            ax.text(x, y - 0.06, "ground", fontsize=7, color="0.35", ha="center", va="top")
        else:
            ax.plot([x], [y], marker="o", ms=7, color="black", zorder=3)
            ax.text(x, y + 0.05, key, fontsize=9, ha="center", va="bottom", zorder=5)
    kinds = list(dict.fromkeys(el.kind for el in graph.elements))
    handles = [Line2D([], [], color=KIND_COLOURS[k], lw=2.5, label=_LEGEND[k]) for k in kinds]
    if tree is not None:
        handles += [Line2D([], [], color="0.3", lw=2.8, label="tree branch"),
                    Line2D([], [], color="0.3", lw=1.3, ls=(0, (5, 3)), label="link")]
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8,
                  frameon=False)
    ax.set_title(title or (graph.name + (f"\n{why}" if why else "")), fontsize=10)
    ax.autoscale_view()
    return fig


def save(graph: LinearGraph, path, *, layout: str = "kamada_kawai", seed: int = 1) -> None:
    """Draw ``graph`` into a file; the format follows the suffix (``.svg``, ``.png``, ``.pdf``).
    SVG keeps text as text (searchable, selectable)."""
    fig = draw(graph, layout=layout, seed=seed)
    import matplotlib

    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path)


def svg(graph: LinearGraph, *, layout: str = "kamada_kawai", seed: int = 1) -> str:
    """The picture as SVG text (labels kept as ``<text>``)."""
    fig = draw(graph, layout=layout, seed=seed)
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(buf, format="svg")
    return buf.getvalue()
