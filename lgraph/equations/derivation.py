"""The step-by-step record of a formulation ("show your work").

The record holds the equations the formulation solved, as it wrote them: each element's law
in the form its place in the normal tree asks for, with its secondary variable replaced by
its fundamental loop or cutset, so every equation is in primary variables, states and
inputs. The report renders that record; nothing in it is derived a second time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import sympy as sp
from sympy.core.parameters import distribute, global_parameters
from sympy.printing.latex import LatexPrinter

from lgraph.kinds import Kind

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.display.render import Report
    from lgraph.equations.state_equations import StateEquations
    from lgraph.formulation.tree import NormalTree

__all__ = ["Derivation", "Law", "deferred", "record_laws"]


@dataclass(frozen=True)
class Law:
    """One equation the formulation solved: ``lhs = rhs``.

    Attributes
    ----------
    element : str
        The element (or displacement) whose law it is.
    role : str
        How the formulation used the law: ``"A-type branch"``, ``"D-type link"``,
        ``"gyrator law 1"``, ``"across source"``, ``"displacement"``, ``"dependent A-type"``,
        ``"d/dt of D-type branch"``...
    lhs, rhs : sympy.Expr
        The equation; a time derivative is a ``sympy.Derivative`` in ``lgraph.t``. For an
        implicit law ``lhs`` is 0 and ``rhs`` the residual.
    """

    element: str
    role: str
    lhs: sp.Expr
    rhs: sp.Expr


class _Deferred:
    """A :attr:`Derivation.equations` built when first read, with sympy's evaluation switches
    as they were when the record was made (so it is the tuple an eager build gave)."""

    __slots__ = ("build", "switches")

    def __init__(self, build: Callable[[], Iterable[Law]]):
        self.build = build
        self.switches = (global_parameters.evaluate, global_parameters.distribute)

    def __call__(self) -> tuple[Law, ...]:
        evaluate, dist = self.switches
        with sp.evaluate(evaluate), distribute(dist):
            return tuple(self.build())


def deferred(build: Callable[[], Iterable[Law]]) -> _Deferred:
    """``Derivation(equations=deferred(build))``: the law records are made by ``build()`` on
    first access to :attr:`Derivation.equations` (a large formulation makes thousands that
    only a report reads)."""
    return _Deferred(build)


def record_laws(sources: Iterable[tuple[str, str, sp.Symbol, sp.Expr]], equations: Iterable,
                derivatives: Mapping[sp.Symbol, sp.Symbol], finish) -> tuple[Law, ...]:
    """The formulation's equations as :class:`Law` records (used by
    :mod:`lgraph.formulation.formulate`).

    Parameters
    ----------
    sources : iterable of (element, role, symbol, value)
        The primaries that sources fix.
    equations : iterable of lgraph.formulation.blt.Equation
        The element laws in primaries, in the order the formulation wrote them.
    derivatives : mapping
        Derivative placeholder -> the variable it differentiates (shown as ``d/dt``).
    finish : callable
        Puts the element values' numbers in place of their placeholders.
    """
    from lgraph.equations.state_equations import t

    d = {k: sp.Derivative(v, t) for k, v in derivatives.items()}

    def show(e):
        return finish(e).xreplace(d)

    out = [Law(el, role, sym, show(v)) for el, role, sym, v in sources]
    for eq in equations:
        if eq.rhs is not None:
            out.append(Law(eq.element, eq.role, show(eq.owner), show(eq.rhs)))
        else:
            out.append(Law(eq.element, eq.role, sp.S.Zero, show(eq.residual)))
    return tuple(out)


class _DotPrinter(LatexPrinter):
    """LaTeX with a dot on the base letter for first time derivatives (``\\dot{P}_{C1}``)."""

    def _print_Derivative(self, expr):
        from lgraph.display.render import dot_latex
        from lgraph.equations.state_equations import t

        if expr.variables == (t,) and isinstance(expr.expr, sp.Symbol):
            return dot_latex(expr.expr)
        return super()._print_Derivative(expr)


def latex(expr: sp.Expr) -> str:
    """LaTeX of ``expr`` with dotted time derivatives."""
    return _DotPrinter().doprint(expr)


@dataclass(frozen=True)
class Derivation:
    """What the formulation did, in order.

    Attributes
    ----------
    tree : NormalTree
        Branches and links.
    elements : tuple of Element
        The graph's elements (with the component each came from in ``info``).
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
    equations : tuple of Law
        The equations the formulation solved, in the order it wrote them (made when first
        read if given as :func:`deferred`).
    """

    tree: NormalTree
    elements: tuple = ()
    displacements: tuple = ()
    compatibility: list = field(default_factory=list)
    continuity: list = field(default_factory=list)
    dependent: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    xdot: dict = field(default_factory=dict)
    equations: tuple[Law, ...] = ()

    def __getstate__(self) -> dict:  # pickles and copies hold the records, not their recipe
        state = dict(self.__dict__)
        state["_equations"] = self.equations
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        if "equations" in state:  # pickled before the records could be deferred
            state["_equations"] = state.pop("equations")
        self.__dict__.update(state)

    def laws(self) -> list[tuple[str, sp.Expr, sp.Expr]]:
        """The equations the formulation solved, ``(element, lhs, rhs)``, in its order (see
        :attr:`equations`)."""
        return [(q.element, q.lhs, q.rhs) for q in self.equations]

    def source(self, element: str) -> str:
        """Where an element came from: ``"hydraulic.Chamber in hydraulic.Cylinder 'cyl'"``,
        ``"hydraulic.Orifice 'R1'"``, or ``""`` for an element added directly."""
        from lgraph.display.render import element_source

        el = next((e for e in self.elements if e.name == element), None)
        return element_source(el) if el is not None else ""

    def _name(self, s: sp.Symbol, latex: bool) -> str:
        from lgraph.display.render import dot_latex

        if s in self.xdot:
            x = self.xdot[s]
            return dot_latex(x) if latex else f"d{x.name}/dt"
        return sp.latex(s) if latex else str(s)

    def _law_line(self, q: Law, kinds: Mapping) -> str:
        what = q.role
        kind = kinds.get(q.element)
        if kind is not None and not q.role.startswith(("d/dt", "kept")):
            if kind is Kind.D:  # the form the placement asks for, or the other one, implicit
                impedance = q.role.endswith("branch") == (q.lhs != 0)
                what += (", impedance across = g(through)" if impedance
                         else ", admittance through = h(across)")
                what += "" if q.lhs != 0 else ", kept implicit"
            else:
                what += f", {kind.law}"
        src = self.source(q.element)
        head = f"{q.element} ({what}{'; from ' + src if src else ''})"
        return f"{head}: ${latex(q.lhs)} = {latex(q.rhs)}$"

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
        lgraph.display.render.Report
            The text (a ``str``) that Jupyter renders as Markdown or LaTeX.
        """
        from lgraph.display.render import Report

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
        out.append("Each law in the form its place in the tree asks for, its secondary "
                   "variable replaced by its loop (4) or cutset (5): the equations solved.")
        kinds = {el.name: el.kind for el in self.elements}
        listing([f"{item}{self._law_line(q, kinds)}" for q in self.equations]
                or [f"{item}none"])
        # a kept secondary variable is its own unknown: its loop or cutset is its kept law
        kept = {q.lhs: q.rhs for q in self.equations if q.role.startswith("kept")}
        out.append(h("4. Compatibility (fundamental loops)"))
        listing([f"{item}{eq(s, kept.get(s, e) if s == e else e)}"
                 for s, e in self.compatibility] or [f"{item}none"])
        out.append(h("5. Continuity (fundamental cutsets)"))
        listing([f"{item}{eq(s, kept.get(s, e) if s == e else e)}"
                 for s, e in self.continuity] or [f"{item}none"])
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


def _get_equations(self: Derivation) -> tuple[Law, ...]:
    value = self.__dict__["_equations"]
    if isinstance(value, _Deferred):
        value = value()
        self.__dict__["_equations"] = value  # made once (the instance is otherwise frozen)
    return value


def _set_equations(self: Derivation, value) -> None:  # the dataclass __init__ only
    self.__dict__["_equations"] = value


Derivation.equations = property(  # type: ignore[assignment]
    _get_equations, _set_equations,
    doc="The equations the formulation solved (tuple of :class:`Law`), in its order.")
