"""Pictures of linear graphs: every element label, the tree/link styles, two-ports as coupled
pairs, the SVG in Jupyter and the `lgraph draw` command."""

import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

import matplotlib
from matplotlib.patches import FancyArrowPatch

import lgraph
from lgraph.cli.main import main
from lgraph.display import draw
from lgraph.io import netlist

matplotlib.use("Agg")
ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "line_tank.toml"


@pytest.fixture(scope="module")
def rig():
    from test_components_netlist import RIG

    return netlist.loads(RIG).graph


def _arrows(fig):
    return [p for p in fig.axes[0].patches if isinstance(p, FancyArrowPatch)]


def test_every_edge_is_an_arrow_with_its_label_colour_and_tree_style(rig):
    fig = rig.draw()
    texts = {t.get_gid(): t for t in fig.axes[0].texts if t.get_gid()}
    tree = rig.normal_tree()
    arrows = _arrows(fig)
    assert len(arrows) == len(rig.edges)
    # the colour tells the kind: no two kinds of the drawing share one
    kinds = {e.kind for e in rig.edges}
    assert len(kinds) >= 3
    assert len({matplotlib.colors.to_hex(draw.KIND_COLOURS[k]) for k in kinds}) == len(kinds)
    for e, arrow in zip(rig.edges, arrows, strict=True):
        label = texts[f"edge-{e.id}"]
        assert label.get_text() == (e.id if e.port else e.element)
        assert matplotlib.colors.same_color(arrow.get_edgecolor(), draw.KIND_COLOURS[e.kind])
        assert matplotlib.colors.same_color(label.get_color(), draw.KIND_COLOURS[e.kind])
        if tree.is_branch(e.id):
            assert arrow.get_linewidth() > 2 and arrow.get_linestyle() == "-"
        else:
            assert arrow.get_linewidth() < 2 and arrow.get_linestyle() != "-"
    two = [el for el in rig.elements if el.is_two_port]
    assert two and all(f"twoport-{el.name}" in texts for el in two)
    assert texts["twoport-cyl_A1"].get_text() == "cyl_A1 (gyrator)"


def test_arrows_point_from_a_to_b():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    fig = g.draw(layout="spring")
    ax = fig.axes[0]
    nodes = {t.get_text(): t.get_position() for t in ax.texts if t.get_text() in ("a", "b")}
    (r,) = [p for p, e in zip(_arrows(fig), g.edges, strict=True) if e.element == "R"]
    start, end = r._posA_posB  # data coordinates of the arrow's tail and head
    offset = 0.05  # node labels sit just above their dot

    def dist(p, n):
        return (p[0] - nodes[n][0]) ** 2 + (p[1] - nodes[n][1] + offset) ** 2

    assert dist(start, "a") < 1e-12 and dist(end, "b") < 1e-12


def test_svg_keeps_every_label_as_text(rig):
    text = rig._repr_svg_()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    words = set(re.findall(r"<text[^>]*>([^<]*)</text>", text))
    for el in rig.elements:
        if el.is_two_port:
            assert {f"{el.name}.1", f"{el.name}.2", f"{el.name} ({el.kind})"} <= words
        else:
            assert el.name in words
    assert "tree branch" in words and "link" in words


def test_invalid_graph_still_draws_and_says_why():
    g = lgraph.LinearGraph("broken")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("R", "hydraulic", ("a", "b"), "R")  # b dangles
    fig = g.draw()
    assert "no normal tree" in fig.axes[0].get_title()
    assert {t.get_text() for t in fig.axes[0].texts} >= {"C", "R"}


def test_unknown_layout_and_non_planar():
    g = netlist.load(EXAMPLE).graph
    with pytest.raises(draw.DrawError, match="unknown layout"):
        g.draw(layout="circle")
    # K5 (ground and four nodes, every pair joined by a resistor) has no planar drawing
    k5 = lgraph.LinearGraph("k5")
    nodes = ["ground", "a", "b", "c", "d"]
    k5.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    for i, p in enumerate(nodes):
        for q in nodes[i + 1:]:
            k5.add_D(f"R_{p}{q}", "electrical", (p, q), "R")
    with pytest.raises(draw.DrawError, match="not planar"):
        k5.draw(layout="planar")


def test_table_and_markdown_fallback(monkeypatch):
    g = netlist.load(EXAMPLE).graph
    assert g._repr_markdown_() is None  # with matplotlib, Jupyter shows the picture
    assert "| Rline | D | hydraulic |" in g.table()
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert g._repr_svg_() is None and g._repr_markdown_() == g.table()


@pytest.mark.parametrize("suffix, magic", [(".svg", b"<?xml"), (".png", b"\x89PNG")])
def test_draw_command(tmp_path, capsys, suffix, magic):
    out = tmp_path / f"graph{suffix}"
    assert main(["draw", str(EXAMPLE), "--out", str(out)]) == 0
    assert out.read_bytes().startswith(magic)
    if suffix == ".svg":
        for name in ("Ps", "Rline", "Iline", "Ctank", "Drain"):
            assert f">{name}</text>" in out.read_text()


def test_draw_command_errors(tmp_path, capsys, monkeypatch):
    assert main(["draw", str(EXAMPLE), "--out", str(tmp_path / "no" / "g.svg")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["draw", str(EXAMPLE), "--out", str(tmp_path / "g.xyz")]) == 2
    assert "cannot write" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["draw", str(EXAMPLE), "--out", str(tmp_path / "g.svg")]) == 2
    assert "lgraph-dynamics[plot]" in capsys.readouterr().err


def _rc_chain(sections: int) -> lgraph.LinearGraph:
    """A source and ``sections`` R-C sections: ``2 * sections + 1`` elements in one part."""
    g = lgraph.LinearGraph(f"rc chain {sections}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), "V_s")
    for k in range(1, sections + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"n{k}"), "R")
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), "C")
    return g


def test_a_large_graph_is_refused_by_kamada_kawai_and_drawn_planar_in_seconds(tmp_path, capsys):
    """1,001 elements: the default layout (which took 106 s) refuses at once, naming the size
    (501 nodes and one ground), its limit and the layouts that scale; ``--layout planar``
    draws it within a guard."""
    import subprocess
    import time

    path = tmp_path / "chain.toml"
    path.write_text(_rc_chain(500).to_netlist(parameters={"R": 1.0, "C": 1e-3}),
                    encoding="utf-8")
    out = tmp_path / "chain.svg"
    start = time.perf_counter()
    assert main(["draw", str(path), "--out", str(out)]) == 2
    assert time.perf_counter() - start < 10
    err = capsys.readouterr().err
    assert "kamada_kawai layout is limited to 200 layout nodes" in err
    assert "has 502 " in err and "--layout planar" in err and "subsystem" in err
    assert not out.exists()
    run = subprocess.run([sys.executable, "-m", "lgraph", "draw", str(path), "--out", str(out),
                          "--layout", "planar"], cwd=ROOT, capture_output=True, text=True,
                         timeout=60, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    assert out.read_text(encoding="utf-8").count(">R500<") == 1


def test_more_elements_than_a_picture_holds_are_refused_for_every_layout():
    g = _rc_chain(draw.LIMITS["elements"] // 2)  # one element over the limit
    assert len(g.elements) == draw.LIMITS["elements"] + 1
    for layout in draw.LAYOUTS:
        with pytest.raises(draw.DrawError, match=r"it has 1,201 elements, more than the "
                           r"1,200 .*draw a subsystem"):
            draw.draw(g, layout=layout)


def test_spring_layout_bounded_in_nodes(monkeypatch):
    monkeypatch.setitem(draw.LIMITS, "spring", 30)
    with pytest.raises(draw.DrawError, match=r"spring layout is limited to 30 layout nodes "
                       r"and the graph has 31 .*layout='planar'"):
        draw.draw(_rc_chain(29), layout="spring")  # 30 nodes and one ground
    assert draw.draw(_rc_chain(28), layout="spring") is not None
