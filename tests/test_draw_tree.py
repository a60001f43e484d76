"""The graph drawing shows the tree (issue 25): one ground per domain, the normal tree marked,
DOT for other tools (parsed by pydot, an independent DOT parser), no two labels overlapping in
the rendered PNG, a legend entry for every line style, the tree hanging from ground in the
Graphviz layout. Run on the servo and on every netlist of the gallery."""

import io

import pytest
import strategies
from hypothesis import HealthCheck, given, settings

pytest.importorskip("matplotlib")

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import same_color
from matplotlib.patches import FancyArrowPatch

from lgraph import gallery
from lgraph.cli.main import main
from lgraph.cli.target import Target
from lgraph.display import dot, draw
from lgraph.display.scene import scene

matplotlib.use("Agg")

#: The servo, every netlist of the gallery, and the water-hammer script's netlist (4 sections;
#: servo_modes.py draws on the servo).
TARGETS = (["servo", "water_hammer"]
           + [n for n in gallery.names() if gallery.filename(n).endswith(".toml")])
LAYOUTS = ["kamada_kawai", pytest.param("dot", marks=pytest.mark.skipif(
    not dot.available(), reason="needs Graphviz's dot program (apt-get install graphviz)"))]
needs_pydot = pytest.mark.needs_extra("pydot")


def water_hammer_netlist(sections: int = 4) -> str:
    from lgraph.examples import water_hammer as w

    return w.NETLIST.format(length=w.LENGTH, bore=w.BORE, rho=w.RHO, mu=w.MU, beta=w.BETA,
                            sections=sections)


def _graph(name):
    from lgraph.io import netlist

    if name == "servo":
        return Target.open("servo", {}).graph()
    if name == "water_hammer":
        return netlist.loads(water_hammer_netlist()).graph
    return netlist.loads(gallery.text(name)).graph


@pytest.fixture(scope="module", params=TARGETS)
def graph(request):
    return _graph(request.param)


def _domains(graph):
    return {e.domain.name for e in graph.edges}


@needs_pydot
def test_dot_parses_with_one_ground_per_domain_and_every_edge_once(graph):
    import pydot

    (parsed,) = pydot.graph_from_dot_data(dot.graph_dot(graph))
    nodes = {}
    for sub in parsed.get_subgraphs():
        assert sub.get_name().strip('"').startswith("cluster_")
        for n in sub.get_nodes():
            nodes[n.get_name().strip('"')] = n.get_attributes()
    grounds = [k for k, a in nodes.items() if a.get("ground", "").strip('"') == "true"]
    assert sorted(grounds) == sorted(f"ground@{d}" for d in _domains(graph))
    edges = {}
    for e in parsed.get_edges():
        key = e.get_attributes()["id"].strip('"')
        assert key not in edges, f"{key} written twice"
        edges[key] = e
    assert set(edges) == {e.id for e in graph.edges}
    tree = graph.normal_tree()
    for e in graph.edges:
        d = edges[e.id]
        attrs = {k: v.strip('"') for k, v in d.get_attributes().items()}
        # oriented as the element: across = v_a - v_b
        assert (d.get_source().strip('"'), d.get_destination().strip('"')) == (e.a, e.b)
        assert attrs["element"] == e.element and attrs["domain"] == e.domain.name
        assert attrs["tree"] == ("branch" if tree.is_branch(e.id) else "link")
        assert attrs["style"] == ("bold" if tree.is_branch(e.id) else "dashed")
        assert e.a in nodes and e.b in nodes
        assert nodes[e.a]["domain"].strip('"') == e.domain.name


@pytest.mark.parametrize("layout", LAYOUTS)
def test_png_has_no_overlapping_labels_and_one_ground_per_domain(graph, layout):
    fig = draw.draw(graph, layout=layout)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    assert buf.getvalue().startswith(b"\x89PNG")
    renderer = FigureCanvasAgg(fig).get_renderer()
    ax = fig.axes[0]
    texts = [t for t in ax.texts if t.get_text()]
    shown = {t.get_text() for t in texts}
    assert {e.id if e.port else e.element for e in graph.edges} <= shown
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in [*texts, ax.title]]
    fb = fig.bbox
    for i, (name, b) in enumerate(boxes):
        assert fb.x0 <= b.x0 and b.x1 <= fb.x1 and fb.y0 <= b.y0 and b.y1 <= fb.y1, name
        for other, c in boxes[:i]:
            w = min(b.x1, c.x1) - max(b.x0, c.x0)
            h = min(b.y1, c.y1) - max(b.y0, c.y0)
            assert not (w > 0 and h > 0), f"labels {name!r} and {other!r} overlap"
    grounds = [line for line in ax.lines if line.get_marker() == "v"]
    assert len(grounds) == len(_domains(graph))
    assert sum(t.get_text() == "ground" for t in texts) == len(_domains(graph))


@pytest.mark.parametrize("layout", LAYOUTS)
def test_legend_has_an_entry_for_every_line_style(graph, layout):
    fig = draw.draw(graph, layout=layout)
    ax = fig.axes[0]
    (legend,) = fig.legends
    handles = legend.legend_handles
    labels = [t.get_text() for t in legend.get_texts()]
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert len(arrows) == len(graph.edges)
    for arrow, e in zip(arrows, graph.edges, strict=True):
        colour = arrow.get_edgecolor()
        assert same_color(colour, draw.KIND_COLOURS[e.kind])
        assert any(hasattr(h, "get_color") and h.get_linestyle() == "-"
                   and same_color(h.get_color(), colour) for h in handles), e.kind
    styles = {"tree branch": any(a.get_linestyle() == "-" for a in arrows),
              "link": any(a.get_linestyle() != "-" for a in arrows)}
    for label, used in styles.items():
        assert (label in labels) == used, label
    dotted = [line for line in ax.lines if line.get_linestyle() == ":"]
    assert len(dotted) == sum(el.is_two_port for el in graph.elements)
    if dotted:
        i = labels.index("two-port coupling (its two ports)")
        assert handles[i].get_linestyle() == ":"
    assert "ground (one per domain)" in labels and "domain" in labels


@pytest.mark.skipif(not dot.available(), reason="needs Graphviz's dot program")
def test_the_tree_hangs_from_each_ground_in_the_dot_layout(graph):
    """Following the tree branches from a domain's ground, every step goes up a rank: the
    picture reads as a tree rooted at ground."""
    s = scene(graph)
    layout = dot.layout(s)
    parents = dot._tree_parents(s)
    ups = 0
    for e in s.edges:
        if not e.branch:
            continue
        parent = parents[e.id]
        child = e.b if parent == e.a else e.a
        assert layout.nodes[child][1] > layout.nodes[parent][1] + 0.1, e.id
        ups += 1
    assert ups == len(graph.normal_tree().branches)


def test_parallel_elements_are_separate_arcs():
    """The servo's rod node carries six elements to ground: six different curves, and each
    label on its own curve."""
    g = _graph("servo")
    s = scene(g)
    rod = [e for e in s.edges if {e.a, e.b} == {"r", "ground@translational"}]
    assert len(rod) == 6
    fig = draw.draw(g, layout="kamada_kawai")
    arrows = dict(zip([e.id for e in g.edges],
                      [p for p in fig.axes[0].patches if isinstance(p, FancyArrowPatch)],
                      strict=True))
    middles = set()
    for e in rod:  # the middle of each arc3 curve (matplotlib's control point, halfway)
        (x1, y1), (x2, y2) = arrows[e.id]._posA_posB
        rad = arrows[e.id].get_connectionstyle().rad
        cx, cy = (x1 + x2) / 2 + rad * (y2 - y1), (y1 + y2) / 2 - rad * (x2 - x1)
        middles.add((round((x1 + 2 * cx + x2) / 4, 6), round((y1 + 2 * cy + y2) / 4, 6)))
    assert len(middles) == 6


@needs_pydot
def test_draw_command_writes_dot(tmp_path, capsys):
    import pydot

    assert main(["draw", "servo", "--format", "dot"]) == 0
    (parsed,) = pydot.graph_from_dot_data(capsys.readouterr().out)
    assert len(parsed.get_edges()) == 26
    out = tmp_path / "servo.gv"
    assert main(["draw", "servo", "--out", str(out), "--set", "M_L=500"]) == 0
    assert out.read_text(encoding="utf-8").startswith('digraph "servo" {')
    assert main(["draw", "servo", "--format", "png"]) == 2
    assert "needs --out FILE" in capsys.readouterr().err
    png = tmp_path / "servo.png"
    assert main(["draw", "servo", "--out", str(png), "--layout", "kamada_kawai"]) == 0
    assert png.read_bytes().startswith(b"\x89PNG")


def test_dot_layout_without_graphviz_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(dot.shutil, "which", lambda name: None)
    g = _graph("line_tank")
    with pytest.raises(draw.DrawError, match=r"needs Graphviz's dot program.*apt-get install "
                       r"graphviz.*layout='kamada_kawai'"):
        draw.draw(g, layout="dot")
    # auto falls back to the networkx layout
    fig = draw.draw(g)
    assert {t.get_text() for t in fig.axes[0].texts} >= {"Ps", "Rline", "Iline", "Ctank"}


def test_draw_into_given_axes_keeps_its_figure():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5))
    ax = fig.add_subplot()
    g = _graph("quarter_car")
    assert draw.draw(g, ax, layout="kamada_kawai") is fig
    assert {t.get_text() for t in ax.texts} >= {e.element for e in g.edges}
    assert ax.get_legend() is not None and not fig.legends


def test_the_command_offers_every_layout_of_the_library():
    from lgraph.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.choices and "draw" in a.choices)
    (layout,) = [a for a in sub.choices["draw"]._actions if a.dest == "layout"]
    assert tuple(layout.choices) == draw.LAYOUTS and layout.default == "auto"


@needs_pydot
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck),
          derandomize=True)  # the same networks on every run
@given(strategies.networks(max_domains=3, max_edges=12))
def test_random_networks_write_dot_with_one_ground_per_domain_and_every_edge_once(mapping):
    import pydot

    from lgraph.io import netlist

    g = netlist.parse(mapping).graph
    tree = g.normal_tree()
    (parsed,) = pydot.graph_from_dot_data(dot.graph_dot(g))
    grounds = [n.get_name().strip('"') for sub in parsed.get_subgraphs()
               for n in sub.get_nodes() if n.get("ground") == '"true"']
    assert sorted(grounds) == sorted(f"ground@{d}" for d in _domains(g))
    edges = {e.get("id").strip('"'): e for e in parsed.get_edges()}
    assert len(edges) == len(parsed.get_edges()) == len(g.edges)
    for e in g.edges:
        assert edges[e.id].get("tree").strip('"') == ("branch" if tree.is_branch(e.id)
                                                      else "link")


@settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck),
          derandomize=True)
@given(strategies.networks(max_domains=2, max_edges=9))
def test_random_networks_draw_without_overlapping_labels(mapping):
    from lgraph.io import netlist

    g = netlist.parse(mapping).graph
    fig = draw.draw(g, layout="kamada_kawai")
    renderer = FigureCanvasAgg(fig).get_renderer()
    ax = fig.axes[0]
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in [*ax.texts, ax.title]]
    for i, (name, b) in enumerate(boxes):
        for other, c in boxes[:i]:
            w = min(b.x1, c.x1) - max(b.x0, c.x0)
            h = min(b.y1, c.y1) - max(b.y0, c.y0)
            assert not (w > 0 and h > 0), f"labels {name!r} and {other!r} overlap"
