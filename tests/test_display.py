"""Rich display in Jupyter: reports render as Markdown (and stay strings), every pipeline object
has a rich representation whose labels and numbers are the object's own, derivatives are written
with the dot on the base letter, and plots are not shown twice."""

import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.display.render import Report, dot_latex
from lgraph.io import netlist

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "line_tank.toml"


@pytest.fixture(scope="module")
def tank():
    nl = netlist.load(EXAMPLE)
    return nl, nl.formulate()


def test_report_is_a_string_that_renders_as_markdown(tank):
    _, eqs = tank
    r = eqs.report()
    assert isinstance(r, str) and isinstance(r, Report)
    assert r == eqs.derivation.report(eqs) and str(r).startswith("# Derivation of")
    assert r._repr_markdown_() == str(r) and r._repr_latex_() is None
    tex = eqs.report(fmt="latex")
    assert tex._repr_latex_() == str(tex) and tex._repr_markdown_() is None
    assert r.splitlines() == str(r).splitlines() and r + "x" == str(r) + "x"


@pytest.mark.parametrize("name, expected", [
    ("Q_Iline", r"\dot{Q}_{Iline}"), ("P_C1", r"\dot{P}_{C1}"), ("x", r"\dot{x}"),
    ("Omega_J", r"\dot{\Omega}_{J}"), ("x_p", r"\dot{x}_{p}"), ("P_SV_R1", r"\dot{P}_{SV R1}"),
])
def test_dot_on_the_base_letter(name, expected):
    assert dot_latex(sp.Symbol(name)) == expected


def test_equations_and_report_latex_use_the_right_dot(tank):
    _, eqs = tank
    for text in (eqs.latex(), eqs.report(), eqs.report(fmt="latex")):
        assert r"\dot{Q}_{Iline}" in text and r"\dot{P}_{Ctank}" in text
        assert r"\dot{Q_{Iline}}" not in text and "\\dot{P_{" not in text


def test_graph_tree_and_derivation_render(tank):
    nl, eqs = tank
    md = nl.graph.table()
    for el in nl.graph.elements:
        assert re.search(rf"^\| {el.name} \| {el.kind} \| hydraulic \|", md, re.M)
    assert r"$Q_{Drain} = " in md  # the drain is given by its admittance, shown so
    tree = nl.graph.normal_tree()
    tmd = tree._repr_markdown_()
    for b in tree.branches:
        assert f"| {b} |" in tmd and f"| {b} | {tree.edges[b].kind} | branch |" in tmd
    for k in tree.links:
        assert f"| {k} | {tree.edges[k].kind} | link |" in tmd
    dmd = eqs.derivation._repr_markdown_()
    assert "## 1. Normal tree" in dmd and "## 5. Continuity" in dmd


def _parse_md_table(md, title):
    """Rows of the Markdown table following ``*title*``: {row label: [floats]}."""
    block = md.split(f"*{title}*", 1)[1].split("\n\n", 2)[1]
    lines = block.splitlines()
    cols = [c.strip().strip("$") for c in lines[0].strip("|").split("|")[1:]]
    rows = {}
    for ln in lines[2:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        rows[cells[0].strip("$")] = [float(c) for c in cells[1:]]
    return cols, rows


def test_linear_model_and_matrices_render_their_own_numbers(tank):
    _, eqs = tank
    model = lgraph.compile(eqs, backend="python")
    op = lgraph.steady_state(model, {"P_s": 7e6})
    lin = lgraph.linearize(model, op, {"P_s": 7e6})
    for obj in (lin, lin.to_matrices()):
        md = obj._repr_markdown_()
        for k, rows, cols in (("A", lin.states, lin.states), ("C", lin.outputs, lin.states),
                              ("D", lin.outputs, lin.inputs)):
            got_cols, got = _parse_md_table(md, k)
            assert got_cols == [sp.latex(sp.Symbol(c)) for c in cols]
            assert list(got) == [sp.latex(sp.Symbol(r)) for r in rows]
            np.testing.assert_allclose(list(got.values()), np.asarray(getattr(lin, k)),
                                       rtol=1e-3)
    md = lin._repr_markdown_()
    for z in lin.eigenvalues():
        assert f"{z.real:.4g}" in md


def test_symbolic_matrices_render_as_latex():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    md = g.formulate().to_matrices()._repr_markdown_()
    assert r"$- \frac{1}{C R}$" in md and r"| $V_{C}$ |" in md


def test_plot_returns_a_figure_pyplot_manages_with_quantities_on_its_axes(tank):
    # issue 25: plt.show() in a script shows what res.plot() returned, and each axis names
    # the quantity and its unit (Jupyter still shows it once: docs/notebook_check.py)
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    _, eqs = tank
    res = lgraph.simulate(lgraph.compile(eqs, backend="python"), (0, 0.01),
                          inputs={"P_s": 7e6})
    fig = res.plot()
    assert isinstance(fig, Figure) and fig.number in plt.get_fignums()
    assert [t.get_text() for a in fig.axes for t in a.get_legend().get_texts()] == [
        "Q_Iline", "P_Ctank"]
    assert [a.get_ylabel() for a in fig.axes] == ["flow rate Q_Iline [m^3/s]",
                                                  "pressure P_Ctank [Pa]"]
    assert fig.axes[-1].get_xlabel() == "time [s]"
    shown = res.plot(units="bar,L/min")
    assert [a.get_ylabel() for a in shown.axes] == ["flow rate Q_Iline [L/min]",
                                                    "pressure P_Ctank [bar]"]
    line = shown.axes[1].get_lines()[0]
    assert line.get_ydata()[-1] == pytest.approx(res["P_Ctank"][-1] / 1e5, rel=1e-14)
    plt.close(fig)
    plt.close(shown)
    fig2, ax = plt.subplots()
    assert res.plot("P_Ctank", ax=ax) is fig2
    plt.close(fig2)
