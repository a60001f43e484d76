"""Rich display (Jupyter) of lgraph objects: Markdown tables with LaTeX math.

IPython shows an object through its ``_repr_markdown_``, ``_repr_latex_``, ``_repr_html_`` or
``_repr_svg_`` method; the methods of the lgraph classes call the renderers here.

Examples
--------
>>> import sympy as sp
>>> dot_latex(sp.Symbol("Q_Iline"))
'\\\\dot{Q}_{Iline}'
>>> r = Report("# Derivation", "markdown")
>>> r == "# Derivation" and r._repr_markdown_() == "# Derivation"
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import sympy as sp
from sympy.printing.conventions import split_super_sub

from lgraph.domains import REFERENCE

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.formulation.tree import NormalTree
    from lgraph.graph.linear_graph import LinearGraph

__all__ = ["Report", "dot_latex", "element_source", "graph_markdown", "matrices_markdown",
           "tree_markdown"]


class Report(str):
    """A report's text (a ``str``, unchanged for every string use) that Jupyter renders.

    Parameters
    ----------
    text : str
    fmt : {"markdown", "latex"}
        What the text is; a Markdown report renders as Markdown, a LaTeX one as LaTeX.
    """

    fmt: str

    def __new__(cls, text: str, fmt: str = "markdown") -> Report:
        obj = super().__new__(cls, text)
        obj.fmt = fmt
        return obj

    def _repr_markdown_(self) -> str | None:
        return str(self) if self.fmt == "markdown" else None

    def _repr_latex_(self) -> str | None:
        return str(self) if self.fmt == "latex" else None


def dot_latex(symbol: sp.Symbol) -> str:
    r"""LaTeX of the time derivative of ``symbol`` with the dot on the base letter only:
    ``Q_Iline`` -> ``\dot{Q}_{Iline}`` (not ``\dot{Q_{Iline}}``)."""
    name = symbol.name
    base, _, _ = split_super_sub(name)
    if not base or not name.startswith(base):
        return rf"\dot{{{sp.latex(symbol)}}}"
    rest = name[len(base):]
    head = sp.latex(sp.Symbol(base))
    # the sub/superscripts as sympy prints them, rendered on a neutral one-letter base
    tail = sp.latex(sp.Symbol("X" + rest))[1:] if rest else ""
    return rf"\dot{{{head}}}{tail}"


def _cell(v: Any) -> str:
    if isinstance(v, sp.Basic):
        if v.is_Number:
            return f"{float(v):.4g}" if v != 0 else "0"
        return f"${sp.latex(v)}$".replace("|", r"\vert ")
    return f"{float(v):.4g}" if v != 0 else "0"


def _table(rows: Sequence[str], cols: Sequence[str], cell) -> list[str]:
    out = ["| | " + " | ".join(f"${sp.latex(sp.Symbol(c))}$" for c in cols) + " |",
           "|---|" + "---:|" * len(cols)]
    for i, r in enumerate(rows):
        out.append(f"| ${sp.latex(sp.Symbol(r))}$ | "
                   + " | ".join(cell(i, j) for j in range(len(cols))) + " |")
    return out


def matrices_markdown(title: str, mats: Mapping[str, Any], states: Sequence[str],
                      inputs: Sequence[str], outputs: Sequence[str]) -> str:
    """Labelled Markdown tables of ``A, B, C, D`` (and ``E, F`` when not all zero)."""
    axes = {"A": (states, states, "d/dt of states x states"),
            "B": (states, inputs, "d/dt of states x inputs"),
            "C": (outputs, states, "outputs x states"),
            "D": (outputs, inputs, "outputs x inputs"),
            "E": (states, inputs, "d/dt of states x input derivatives"),
            "F": (outputs, inputs, "outputs x input derivatives")}
    out = [f"**{title}**"]
    for k, (rows, cols, what) in axes.items():
        m = mats.get(k)
        if m is None:
            continue
        rows_ = [list(r) for r in (m.tolist() if hasattr(m, "tolist") else m)]
        if k in ("E", "F") and not any(v != 0 for r in rows_ for v in r):
            continue
        out.append(f"*{k}* ({what})")
        if not rows or not cols:
            out.append(f"empty ({len(rows)} x {len(cols)})")
            continue
        out.append("\n".join(_table(rows, cols, lambda i, j, m=rows_: _cell(m[i][j]))))
    return "\n\n".join(out)


def _expr_cell(e) -> str:
    return "" if e is None else f"${sp.latex(e)}$".replace("|", r"\vert ")


def _node(key: str) -> str:
    return key.split("@", 1)[0]


def element_source(el) -> str:
    """The component an element came from: ``"hydraulic.Chamber in hydraulic.Cylinder 'cyl'"``
    (a macro's part), ``"hydraulic.Orifice 'R1'"``, or ``""`` (added directly)."""
    info = el.info
    comp = info.get("component")
    if not comp:
        return ""
    made = f"{comp} {info.get('instance', el.name)!r}"
    return f"{info['part']} in {made}" if info.get("part") else made


def _node_velocity(d) -> str:
    """``v_a - v_b`` of a displacement's nodes, the reference node's zero velocity left out."""
    terms = [("", d.a), ("-", d.b)]
    kept = [(sign, _node(n)) for sign, n in terms if not n.startswith(f"{REFERENCE}@")]
    if not kept:
        return "0"
    text = " ".join(f"{sign} v_{{{n}}}" if sign else f"v_{{{n}}}" for sign, n in kept)
    return text.strip() if not text.startswith("-") else "- " + text[1:].strip()


def graph_markdown(graph: LinearGraph) -> str:
    """A table of the graph's elements: kind, domain, nodes, value or law, component."""
    out = [f"**LinearGraph {graph.name}**: {len(graph.elements)} elements, "
           f"{len(graph.displacements)} displacements",
           "",
           "| element | kind | domain | nodes (a → b) | value / law | from |",
           "|---|---|---|---|---|---|"]
    for el in graph.elements:
        doms = ", ".join(dict.fromkeys(e.domain.name for e in el.edges))
        nodes = "; ".join(f"{_node(e.a)} → {_node(e.b)}" for e in el.edges)
        law = [x for x in (_expr_cell(el.value),) if x]
        derived = str(el.info.get("derived", ""))
        if el.law is not None and not derived.startswith("law"):
            law.append(f"${sp.latex(el.edge.across)} = {sp.latex(el.law)}$")
        if el.admittance is not None and not derived.startswith("admittance"):
            law.append(f"${sp.latex(el.edge.through)} = {sp.latex(el.admittance)}$")
        src = element_source(el)
        out.append(f"| {el.name} | {el.kind} | {doms} | {nodes} | "
                   f"{'; '.join(law).replace('|', chr(92) + 'vert ')} | {src} |")
    for d in graph.displacements:
        out.append(f"| {d.name} | displacement | {d.domain} | {_node(d.a)} → {_node(d.b)} | "
                   f"${dot_latex(d.symbol)} = {_node_velocity(d)}$ | |")
    if graph.declared_inputs:
        out += ["", "declared inputs: " + ", ".join(graph.declared_inputs)]
    return "\n".join(out)


def tree_markdown(tree: NormalTree) -> str:
    """Branches and links of a normal tree with their primary variables and equations."""
    out = ["**Normal tree**", "",
           "| edge | element kind | in the tree | primary variable | equation |",
           "|---|---|---|---|---|"]
    for b in tree.branches:
        e = tree.edges[b]
        cut = " + ".join(f"{'-' if c < 0 else ''}{sp.latex(tree.edges[k].through)}"
                         for k, c in tree.cutsets.get(b, {}).items()) or "0"
        out.append(f"| {b} | {e.kind} | branch | ${sp.latex(e.across)}$ | "
                   f"continuity: ${sp.latex(e.through)} = {cut}$ |")
    for k in tree.links:
        e = tree.edges[k]
        loop = " + ".join(f"{'-' if c < 0 else ''}{sp.latex(tree.edges[b].across)}"
                          for b, c in tree.loops.get(k, {}).items()) or "0"
        out.append(f"| {k} | {e.kind} | link | ${sp.latex(e.through)}$ | "
                   f"compatibility: ${sp.latex(e.across)} = {loop}$ |")
    return "\n".join(out).replace("+ -", "- ")
