"""The step-by-step record of a formulation ("show your work")."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import sympy as sp

if TYPE_CHECKING:  # pragma: no cover
    from .display import Report
    from .equations import StateEquations
    from .tree import NormalTree

__all__ = ["Derivation"]


@dataclass(frozen=True)
class Derivation:
    """What the formulation did, in order.

    Attributes
    ----------
    tree : NormalTree
        Branches and links.
    elements : tuple of Element
        The graph's elements (their elemental equations are rendered from them).
    displacements : tuple of Displacement
    compatibility : list of (symbol, expr)
        Each link's across variable from its fundamental loop.
    continuity : list of (symbol, expr)
        Each branch's through variable from its fundamental cutset.
    dependent : list of str
        Dependent energy-storage elements and why.
    steps : list of (method, unknowns, elements)
        The blocks in solving order: ``"explicit"``, ``"linear block"``,
        ``"explicit in tear variables"`` or ``"implicit (algebraic unknowns)"``.
    xdot : dict
        Internal derivative placeholders -> state symbols (for display).
    """

    tree: NormalTree
    elements: tuple = ()
    displacements: tuple = ()
    compatibility: list = field(default_factory=list)
    continuity: list = field(default_factory=list)
    dependent: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    xdot: dict = field(default_factory=dict)

    def laws(self) -> list[tuple[str, sp.Expr, sp.Expr]]:
        """Elemental equations ``(element, lhs, rhs)`` as each element states them."""
        from .equations import t

        d = sp.Derivative
        out = []
        for el in self.elements:
            if el.is_two_port:
                (a1, f1), (a2, f2) = ((e.across, e.through) for e in el.edges)
                m = el.value
                if el.kind == "transformer":
                    out += [(el.name, a2, m * a1), (el.name, f2, -f1 / m)]
                else:
                    out += [(el.name, f2, -m * a1), (el.name, a2, f1 / m)]
                continue
            a, f = el.edge.across, el.edge.through
            if el.kind == "across_source":
                out.append((el.name, a, el.value))
            elif el.kind == "through_source":
                out.append((el.name, f, el.value))
            elif el.kind == "A":
                out.append((el.name, f, el.value * d(a, t)))
            elif el.kind == "T":
                out.append((el.name, a, el.value * d(f, t)))
            elif el.value is not None:
                out.append((el.name, a, el.value * f))
            else:
                if el.law is not None:
                    out.append((el.name, a, el.law))
                if el.admittance is not None:
                    out.append((el.name, f, el.admittance))
        out += [(x.name, d(x.symbol, t), sp.Symbol(f"v_{x.a}") - sp.Symbol(f"v_{x.b}"))
                for x in self.displacements]
        return out

    def _name(self, s: sp.Symbol, latex: bool) -> str:
        from .display import dot_latex

        if s in self.xdot:
            x = self.xdot[s]
            return dot_latex(x) if latex else f"d{x.name}/dt"
        return sp.latex(s) if latex else str(s)

    def _repr_markdown_(self) -> str:
        return self.report()

    def report(self, eqs: StateEquations | None = None, *, fmt: str = "markdown") -> Report:
        """Render the derivation as Markdown (with ``$...$`` math) or a LaTeX body.

        Parameters
        ----------
        eqs : StateEquations, optional
            The equations this derivation produced; without them the states and the final
            state equations are left out.
        fmt : {"markdown", "latex"}

        Returns
        -------
        lgraph.display.Report
            The text (a ``str``) that Jupyter renders as Markdown or LaTeX.
        """
        from .display import Report

        if fmt not in ("markdown", "latex"):
            raise ValueError(f"fmt must be 'markdown' or 'latex', got {fmt!r}")
        md = fmt == "markdown"

        def m(expr) -> str:
            return f"${sp.latex(expr)}$"

        def eq(lhs, rhs) -> str:
            return f"${sp.latex(lhs)} = {sp.latex(rhs)}$"

        h = (lambda s: f"## {s}") if md else (lambda s: rf"\subsection*{{{s}}}")
        item = "- " if md else r"\item "
        name = eqs.name if eqs is not None else "a linear graph"
        out = [f"# Derivation of {name}" if md else rf"\section*{{Derivation of {name}}}"]

        def listing(lines):
            if md:
                out.extend(lines)
            else:
                out.append(r"\begin{itemize}")
                out.extend(lines)
                out.append(r"\end{itemize}")

        edges = self.tree.edges
        out.append(h("1. Normal tree"))
        listing([f"{item}branches (tree): {', '.join(self.tree.branches) or 'none'}",
                 f"{item}links (cotree): {', '.join(self.tree.links) or 'none'}"])
        out.append(h("2. Primary and secondary variables"))
        prim = [edges[b].across for b in self.tree.branches] + [
            edges[k].through for k in self.tree.links]
        sec = [edges[k].across for k in self.tree.links] + [
            edges[b].through for b in self.tree.branches]
        listing([f"{item}primary (branch across, link through): "
                 + ", ".join(m(p) for p in prim),
                 f"{item}secondary (link across, branch through): "
                 + ", ".join(m(s) for s in sec)])
        out.append(h("3. Elemental equations"))
        listing([f"{item}{el}: {eq(lhs, rhs)}" for el, lhs, rhs in self.laws()])
        out.append(h("4. Compatibility (fundamental loops)"))
        listing([f"{item}{eq(s, e)}" for s, e in self.compatibility] or [f"{item}none"])
        out.append(h("5. Continuity (fundamental cutsets)"))
        listing([f"{item}{eq(s, e)}" for s, e in self.continuity] or [f"{item}none"])
        out.append(h("6. States"))
        lines = [f"{item}{m(s.symbol)}: {s.variable} of {s.element} [{s.unit}]"
                 for s in (eqs.states if eqs is not None else ())] or [
            f"{item}{'none' if eqs is not None else 'see the state equations'}"]
        lines += [f"{item}dependent storage: {d}" for d in self.dependent]
        listing(lines)
        out.append(h("7. Elimination (block lower triangular order)"))
        listing([
            f"{item}{how}: "
            + ", ".join(f"${self._name(u, True)}$" for u in unknowns)
            + f" (from {', '.join(els)})"
            for how, unknowns, els in self.steps
        ] or [f"{item}nothing to eliminate"])
        if eqs is not None:
            out.append(h("8. State equations"))
            out.append(f"$$\n{eqs.latex()}\n$$")
        return Report("\n\n".join(out) + "\n", fmt)
