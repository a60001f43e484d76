"""Pictures of a linear graph (matplotlib, the optional ``plot`` extra).

Every domain has one ``ground`` node (a grey triangle), so the loops closed through ground are
seen as loops, and each domain is drawn inside its own labelled box. Every edge is an arrow
``a -> b`` (the element's orientation: across = v_a - v_b, through flows a -> b) labelled by
its element and coloured by element kind; normal-tree branches are drawn bold and solid, links
thin and dashed; elements in parallel between the same two nodes are separate arcs. The two
ports of a transformer or gyrator are joined by a dotted line through the element's label (a
coupled pair). The legend has an entry for every line style and marker used.

Positions come from Graphviz ``dot`` when the ``dot`` program is installed (the tree then
hangs from each domain's ground, links drawn around it), else from networkx
(:mod:`lgraph.display.layouts`). Labels are placed so that no two overlap
(:mod:`lgraph.display.labels`): a label that finds no free place spreads the picture and the
labels are placed again.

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

from lgraph.display import dot
from lgraph.display.labels import Placer, box_at
from lgraph.display.layouts import LAYOUTS, LIMITS, DrawError, check_size, engine, positions
from lgraph.display.scene import Scene, is_ground, node_label, scene
from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["KIND_COLOURS", "LAYOUTS", "LIMITS", "DrawError", "draw", "save", "svg"]

#: Colour of each element kind.
KIND_COLOURS = {Kind(k): v for k, v in dot.COLOURS.items()}
_LEGEND = {Kind.A: "A-type (C, mass, inertia)", Kind.T: "T-type (L, inertance, spring)",
           Kind.D: "D-type (resistance, orifice, damper)", Kind.ACROSS_SOURCE: "across source",
           Kind.THROUGH_SOURCE: "through source", Kind.TRANSFORMER: "transformer",
           Kind.GYRATOR: "gyrator"}
_FONT = 9          # points, every label
_NODE_OFFSET = 0.05  # inches between a node's dot and its name
_MAX_INCHES = 40.0   # the picture is not spread beyond this (a huge graph's labels may meet)
_PAD = 0.03          # inches of white around a label's text
_SPREADS = 5         # times the picture is spread by a quarter to make room for its labels


def _matplotlib():
    try:
        import matplotlib  # noqa: F401
        from matplotlib.figure import Figure
    except ImportError:
        raise DrawError("drawing needs matplotlib, which is not installed: "
                        "pip install 'lgraph-dynamics[plot]'") from None
    return Figure


class _Sizes:
    """Text sizes in inches, measured once with matplotlib's Agg renderer."""

    def __init__(self) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(dpi=100)
        self.renderer = FigureCanvasAgg(self.fig).get_renderer()
        self.cache: dict[tuple[str, str, float], tuple[float, float]] = {}

    def __call__(self, text: str, weight: str = "normal", size: float = _FONT
                 ) -> tuple[float, float]:
        key = (text, weight, size)
        if key not in self.cache:
            t = self.fig.text(0, 0, text, fontsize=size, fontweight=weight)
            b = t.get_window_extent(self.renderer)
            t.remove()
            self.cache[key] = (b.width / 100 + 2 * _PAD, b.height / 100 + 2 * _PAD)
        return self.cache[key]


def _bezier(points, t: float) -> tuple[float, float]:
    """Point at ``t`` in [0, 1] of a Graphviz spline (cubic pieces, the tip dropped)."""
    pts = points[:-1] if (len(points) - 1) % 3 else points
    pieces = max((len(pts) - 1) // 3, 1)
    k = min(int(t * pieces), pieces - 1)
    u = t * pieces - k
    p0, p1, p2, p3 = (pts[min(3 * k + i, len(pts) - 1)] for i in range(4))
    a, b, c, d = (1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u * u * (1 - u), u ** 3
    return (a * p0[0] + b * p1[0] + c * p2[0] + d * p3[0],
            a * p0[1] + b * p1[1] + c * p2[1] + d * p3[1])


def _arc(pa, pb, rad: float, t: float) -> tuple[float, float]:
    """Point at ``t`` of matplotlib's ``arc3`` curve from ``pa`` to ``pb``."""
    (x1, y1), (x2, y2) = pa, pb
    cx, cy = (x1 + x2) / 2 + rad * (y2 - y1), (y1 + y2) / 2 - rad * (x2 - x1)
    a, b, c = (1 - t) ** 2, 2 * t * (1 - t), t * t
    return a * x1 + b * cx + c * x2, a * y1 + b * cy + c * y2


_ALONG = (0.5, 0.42, 0.58, 0.34, 0.66, 0.27, 0.73, 0.2, 0.8)
_AROUND = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1), (-1, -1))


def _ring(centre, size, *, rings: int = 3):
    """Places around ``centre`` for a box of ``size``, ring after ring (the last resort of a
    label whose own places are all taken, e.g. the two ports of a two-port on one pair of
    nodes)."""
    (x, y), (w, h) = centre, size
    return [(x + dx * k * (w + 0.04), y + dy * k * (h + 0.04))
            for k in range(1, rings + 1) for dx, dy in _AROUND]
_FINE = tuple(sorted((k / 20 for k in range(2, 19)), key=lambda t: abs(t - 0.5)))


class _Plan:
    """Where everything goes, in inches, for one spread of the layout."""

    def __init__(self, s: Scene, pos, paths, hints, node_hints, sizes: _Sizes) -> None:
        self.s, self.pos, self.paths, self.sizes = s, pos, paths, sizes
        self.rads: dict[str, float] = {}
        self.curve: dict[str, Any] = {}
        count: dict[frozenset, int] = defaultdict(int)
        for e in s.edges:
            if paths is not None:
                pts = paths[e.id]
                self.curve[e.id] = lambda t, pts=pts: _bezier(pts, t)
                continue
            pair = frozenset((e.a, e.b))
            k = count[pair]
            count[pair] += 1
            rad = 0.0 if k == 0 else (0.3 * ((k + 1) // 2)) * (1 if k % 2 else -1)
            if e.a > e.b:
                rad = -rad  # the same bend side whatever the orientation
            self.rads[e.id] = rad
            pa, pb = pos[e.a], pos[e.b]
            self.curve[e.id] = lambda t, pa=pa, pb=pb, rad=rad: _arc(pa, pb, rad, t)
        p = self.placer = Placer()
        for key, (x, y) in pos.items():  # the node marks
            p.add(box_at((x, y), (0.16, 0.16) if is_ground(key) else (0.09, 0.09)))
        self.nodes = {key: self._node(key, node_hints.get(key)) for key in pos}
        self.labels: dict[str, tuple[float, float]] = {}
        for e in s.edges:
            cands = ([hints[e.id]] if e.id in hints else []) + [self.curve[e.id](t)
                                                                 for t in _ALONG]
            size = sizes(e.label)
            self.labels[e.id] = p.place(cands + _ring(cands[0], size), size)
        self.couplings = {c.element: self._coupling(c) for c in s.couplings}
        self.boxes: dict[str, tuple[float, float, float, float]] = {}
        self.titles: dict[str, tuple[float, float]] = {}
        for domain in s.domains:
            self.boxes[domain] = b = self._domain_box(domain)
            w, h = sizes(domain, "bold")
            cands = [(b[0] + w / 2 + 0.05, b[3] + h / 2), (b[2] - w / 2 - 0.05, b[3] + h / 2),
                     (b[0] + w / 2 + 0.05, b[1] - h / 2), (b[2] - w / 2 - 0.05, b[1] - h / 2)]
            self.titles[domain] = p.place(cands, (w, h))
        self.collisions = p.collisions

    def _node(self, key: str, hint):
        """A node's name: (centre, text, (where it is drawn, its vertical alignment))."""
        (x, y), text = self.pos[key], node_label(key)
        w, h = self.sizes(text)
        if is_ground(key):
            cands = [(x, y - 0.1 - h / 2), (x + 0.1 + w / 2, y), (x - 0.1 - w / 2, y),
                     (x, y + 0.1 + h / 2)]
        else:
            o = _NODE_OFFSET
            cands = [(x + dx * (o + w / 2), y + dy * (o + h / 2))
                     for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1),
                                    (-1, -1))]
        if hint is not None:  # Graphviz's place, second choice
            cands.insert(1, hint)
        xy = self.placer.place(cands, (w, h))
        if xy == cands[0] and not is_ground(key):
            # the name just above its dot is anchored at its bottom, _NODE_OFFSET over the dot
            return xy, text, ((x, y + _NODE_OFFSET), "bottom")
        return xy, text, (xy, "center")

    def _coupling(self, c):
        """A two-port's label on the dotted line between its ports' labels: (centre, text)."""
        (x1, y1), (x2, y2) = (self.labels[k] for k in c.edges)
        text = f"{c.element} ({c.kind})"
        size = self.sizes(text, "bold")
        cands = [(x1 + t * (x2 - x1), y1 + t * (y2 - y1) + dy)
                 for dy in (0, size[1], -size[1]) for t in _FINE]
        return self.placer.place(cands + _ring(cands[0], size), size), text

    def _domain_box(self, domain: str):
        xs, ys = [], []
        for key, d in self.s.nodes.items():
            if d == domain:
                xs.append(self.pos[key][0])
                ys.append(self.pos[key][1])
                (cx, cy), text, _ = self.nodes[key]
                w, h = self.sizes(text)
                xs += [cx - w / 2, cx + w / 2]
                ys += [cy - h / 2, cy + h / 2]
        for e in self.s.edges:
            if e.domain == domain:
                for t in (0.25, 0.5, 0.75):
                    x, y = self.curve[e.id](t)
                    xs.append(x)
                    ys.append(y)
                (cx, cy), (w, h) = self.labels[e.id], self.sizes(e.label)
                xs += [cx - w / 2, cx + w / 2]
                ys += [cy - h / 2, cy + h / 2]
        m = 0.12
        return (min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m)

    def extent(self):
        """The box around everything placed (an empty graph: a unit square)."""
        boxes = self.placer.boxes + list(self.boxes.values())
        if not boxes:
            return 0.0, 0.0, 1.0, 1.0
        xs = [v for b in boxes for v in (b[0], b[2])]
        ys = [v for b in boxes for v in (b[1], b[3])]
        return min(xs) - 0.15, min(ys) - 0.15, max(xs) + 0.15, max(ys) + 0.15


def _spread(pos, paths, hints, node_hints, f: float):
    def sc(p):
        return (p[0] * f, p[1] * f)

    return ({k: sc(v) for k, v in pos.items()},
            None if paths is None else {k: [sc(p) for p in v] for k, v in paths.items()},
            {k: sc(v) for k, v in hints.items()}, {k: sc(v) for k, v in node_hints.items()})


def _plan(s: Scene, layout: str, seed: int) -> _Plan:
    how = engine(s, layout)
    check_size(s, how)
    if how in dot.ENGINES:
        try:
            gl = dot.layout(s, engine=how)
        except dot.GraphvizError as exc:
            raise DrawError(str(exc)) from None
        state = (gl.nodes, gl.paths, gl.labels, gl.node_labels)
    else:
        state = (positions(s, how, seed=seed), None, {}, {})
    sizes = _Sizes()
    plan = _Plan(s, *state, sizes)
    for _ in range(_SPREADS):
        if not plan.collisions:
            break
        x0, y0, x1, y1 = plan.extent()
        if max(x1 - x0, y1 - y0) * 1.25 > _MAX_INCHES:
            break
        state = _spread(*state, 1.25)
        plan = _Plan(s, *state, sizes)
    return plan


def _legend_handles(s: Scene):
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyBboxPatch

    kinds = list(dict.fromkeys(Kind(e.kind) for e in s.edges))
    handles = [Line2D([], [], color=KIND_COLOURS[k], lw=2.5, label=_LEGEND[k]) for k in kinds]
    if any(e.branch is not None for e in s.edges):
        handles += [Line2D([], [], color="0.3", lw=2.8, label="tree branch"),
                    Line2D([], [], color="0.3", lw=1.3, ls=(0, (5, 3)), label="link")]
    if s.couplings:
        handles.append(Line2D([], [], color="0.3", lw=1.5, ls=":",
                              label="two-port coupling (its two ports)"))
    if s.grounds:
        handles.append(Line2D([], [], ls="none", marker="v", ms=9, color="0.35",
                              label="ground (one per domain)"))
    if any(not is_ground(k) for k in s.nodes):
        handles.append(Line2D([], [], ls="none", marker="o", ms=6, color="black", label="node"))
    if s.domains:
        handles.append(FancyBboxPatch((0, 0), 1, 1, boxstyle="round,pad=0.1", fc="0.97",
                                      ec="0.6", label="domain"))
    return handles


def draw(graph: LinearGraph, ax: Any = None, *, layout: str = "auto", seed: int = 1,
         title: str | None = None):
    """Draw ``graph`` (see the module docstring for what is shown).

    Parameters
    ----------
    graph : LinearGraph
    ax : matplotlib Axes, optional
        Draw there; default: a new figure, sized to the graph, that pyplot does not manage
        (shown once in Jupyter).
    layout : {"auto", "dot", "neato", "kamada_kawai", "spring", "planar", "spectral"}
        ``auto``: Graphviz ``dot`` when it is installed, else networkx's Kamada-Kawai.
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
        If matplotlib (or, for ``dot``/``neato``, Graphviz) is missing, the layout is unknown,
        or the graph is larger than :data:`LIMITS` allows.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("R")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "ground"), "R")
    >>> sorted(t.get_text() for t in draw(g, layout="spring").axes[0].texts)
    ['R', 'Vs', 'a', 'electrical', 'ground']
    """
    Figure = _matplotlib()
    s = scene(graph)
    plan = _plan(s, layout, seed)
    x0, y0, x1, y1 = plan.extent()
    heading = title or (s.name + (f"\n{s.why}" if s.why else ""))
    title_w, title_h = plan.sizes(heading, size=10)
    w, h = max(x1 - x0, 2.5, title_w + 0.2), max(y1 - y0, 1.5)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    handles = _legend_handles(s)
    head = title_h + 0.2
    own = ax is None
    if own:
        legend_w = 2.9
        fig = Figure(figsize=(w + legend_w, max(h + head, 0.25 * len(handles) + head)))
        fw, fh = fig.get_size_inches()
        ax = fig.add_axes((0, (fh - head - h) / fh, w / fw, h / fh))
        fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(w / fw, 1 - head / fh),
                   fontsize=8, frameon=False)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    else:
        fig = ax.figure
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8,
                  frameon=False)
    ax.set_axis_off()
    _paint(ax, s, plan)
    ax.set_title(heading, fontsize=10)
    if not own:
        ax.autoscale_view()
    return fig


def _text(ax, xy, text, **kw):
    ax.text(xy[0], xy[1], text, fontsize=_FONT, ha="center", va="center", **kw)


def _paint(ax, s: Scene, plan: _Plan) -> None:
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch
    from matplotlib.path import Path

    white = dict(boxstyle=f"square,pad={_PAD * 72 / _FONT:.3f}", fc="white", ec="none",
                 alpha=0.9)
    for domain, (bx0, by0, bx1, by1) in plan.boxes.items():
        ax.add_patch(FancyBboxPatch((bx0, by0), bx1 - bx0, by1 - by0,
                                    boxstyle="round,pad=0,rounding_size=0.12", fc="0.97",
                                    ec="0.6", lw=0.8, zorder=0))
        _text(ax, plan.titles[domain], domain, color="0.35", fontweight="bold", zorder=5)
    for e in s.edges:
        colour = KIND_COLOURS[Kind(e.kind)]
        style = dict(arrowstyle="-|>", mutation_scale=14, color=colour, zorder=2,
                     lw=1.3 if e.branch is False else 2.8,
                     linestyle=(0, (5, 3)) if e.branch is False else "-")
        if plan.paths is not None:
            pts = plan.paths[e.id]
            codes = [Path.MOVETO] + [Path.CURVE4] * (len(pts) - 2) + [Path.LINETO]
            if (len(pts) - 2) % 3:  # no tip point: the spline ends at the node
                codes = [Path.MOVETO] + [Path.CURVE4] * (len(pts) - 1)
            ax.add_patch(FancyArrowPatch(path=Path(pts, codes), **style))
        else:
            ax.add_patch(FancyArrowPatch(plan.pos[e.a], plan.pos[e.b], shrinkA=7, shrinkB=7,
                                         connectionstyle=f"arc3,rad={plan.rads[e.id]}",
                                         **style))
        _text(ax, plan.labels[e.id], e.label, color=colour, zorder=4, bbox=white,
              gid=f"edge-{e.id}")
    for c in s.couplings:
        (x1, y1), (x2, y2) = (plan.labels[k] for k in c.edges)
        colour = KIND_COLOURS[Kind(c.kind)]
        ax.plot([x1, x2], [y1, y2], ls=":", lw=1.5, color=colour, zorder=1)
        xy, text = plan.couplings[c.element]
        _text(ax, xy, text, color=colour, fontweight="bold", zorder=4,
              bbox=dict(white, ec=colour, lw=0.8), gid=f"twoport-{c.element}")
    for key, (x, y) in plan.pos.items():
        _, text, (xy, va) = plan.nodes[key]
        if is_ground(key):
            ax.plot([x], [y], marker="v", ms=11, color="0.35", zorder=6)
            _text(ax, xy, text, color="0.35", zorder=5, bbox=white)
        else:
            ax.plot([x], [y], marker="o", ms=7, color="black", zorder=6)
            ax.text(xy[0], xy[1], text, fontsize=_FONT, ha="center", va=va, zorder=5,
                    bbox=white)


def save(graph: LinearGraph, path, *, layout: str = "auto", seed: int = 1,
         format: str | None = None) -> None:
    """Draw ``graph`` into a file at 150 dpi; the format is ``format`` or follows the suffix
    (``.svg``, ``.png``, ``.pdf``). SVG keeps text as text (searchable, selectable).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("R")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "ground"), "R")
    >>> save(g, "r.svg")  # doctest: +SKIP
    """
    fig = draw(graph, layout=layout, seed=seed)
    import matplotlib

    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path, dpi=150, format=format)


def svg(graph: LinearGraph, *, layout: str = "auto", seed: int = 1) -> str:
    """The picture as SVG text (labels kept as ``<text>``)."""
    fig = draw(graph, layout=layout, seed=seed)
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(buf, format="svg")
    return buf.getvalue()
