"""`StateEquations`: the frozen result of formulating a linear graph.

``x' = f(x, z, u, u', t)`` with algebraic unknowns ``z`` defined block by block by residuals
``0 = g(x, z, u, t)`` (block lower triangular order: a block's residuals use only its own
unknowns and those of earlier blocks), plus output expressions for every element variable.
Input derivatives ``u'`` appear only where physics puts them (dependent energy storage driven by
a source); they are separate symbols named ``<input>_dot``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import sympy as sp

from lgraph.constraints import Constraint, violations
from lgraph.equations.intermediates import Definition, expansion
from lgraph.equations.matrices import LinearMatrices, _as_rows, is_linear, linear_matrices
from lgraph.equations.variables import AlgebraicBlock, Output, State, t
from lgraph.errors import ElementError, FormulationError
from lgraph.expressions.parser import ValueProblem, parse_value

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.equations.derivation import Derivation
    from lgraph.equations.transfer import TransferFunction

__all__ = ["AlgebraicBlock", "Definition", "LinearMatrices", "Output", "State", "StateEquations"]


def _same(e):
    return e


@dataclass(frozen=True)
class StateEquations:
    """State equations of a linear graph, with provenance.

    Produced by :func:`lgraph.formulation.formulate` (or ``LinearGraph.formulate()``); never built
    by hand
    except in tests of downstream layers.

    Attributes
    ----------
    name : str
        Name of the graph.
    states : tuple of State
    rhs : tuple of sympy.Expr
        ``x'`` in state order.
    inputs : tuple of sympy.Symbol
    input_derivatives : dict
        Input symbol -> symbol of its time derivative, for inputs whose derivative appears.
    parameters : tuple of sympy.Symbol
        Free symbols that are neither states, inputs, algebraic unknowns nor time.
    algebraic : tuple of AlgebraicBlock
        In solving order.
    outputs : tuple of Output
        Every element's across and through variable.
    derivation : Derivation or None
        The step-by-step record (normal tree, primary/secondary variables, equations).
    definitions : tuple of Definition
        Named intermediates (``G_PA = ...``, kept element variables), in order; ``rhs``,
        residuals and outputs may use their symbols. :meth:`expand` substitutes them.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> eqs = g.formulate()
    >>> eqs.derivative("V_C")
    (-V_C + V_s)/(C*R)
    """

    name: str
    states: tuple[State, ...]
    rhs: tuple[sp.Expr, ...]
    inputs: tuple[sp.Symbol, ...]
    input_derivatives: Mapping[sp.Symbol, sp.Symbol]
    parameters: tuple[sp.Symbol, ...]
    algebraic: tuple[AlgebraicBlock, ...]
    outputs: tuple[Output, ...]
    derivation: Derivation | None = field(default=None, compare=False, repr=False)
    time: sp.Symbol = t
    #: Names of every symbol the graph's elements use (a parameter may cancel out of the
    #: equations, e.g. parallel capacitors with no source; ``subs`` still accepts its name).
    graph_symbols: frozenset[str] = field(default=frozenset(), compare=False, repr=False)
    definitions: tuple[Definition, ...] = ()
    #: Range constraints of symbolic values (:mod:`lgraph.constraints`), checked by ``subs``
    #: and when compiling with parameter values.
    constraints: tuple[Constraint, ...] = field(default=(), compare=False, repr=False)
    #: SI unit of each input the graph knows one for (a source's variable, a declared unit).
    input_units: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    # ------------------------------------------------------------------ access
    @property
    def order(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        """State symbols in order."""
        return tuple(s.symbol for s in self.states)

    @property
    def algebraic_symbols(self) -> tuple[sp.Symbol, ...]:
        """All algebraic unknowns, block after block."""
        return tuple(z for b in self.algebraic for z in b.unknowns)

    @property
    def input_derivative_symbols(self) -> tuple[sp.Symbol, ...]:
        """Symbols of input derivatives that appear, in input order."""
        return tuple(self.input_derivatives[u] for u in self.inputs if u in self.input_derivatives)

    @property
    def definition_symbols(self) -> tuple[sp.Symbol, ...]:
        """Symbols of the named intermediates, in order."""
        return tuple(d.symbol for d in self.definitions)

    def definition(self, name: str | sp.Symbol) -> Definition:
        """The named intermediate called ``name``."""
        key = str(name)
        for d in self.definitions:
            if d.name == key:
                return d
        raise KeyError(f"no named intermediate {key!r}; they are "
                       f"{[d.name for d in self.definitions]}")

    def expand(self) -> StateEquations:
        """The same equations with every named intermediate substituted (none left).

        This is the form that is differentiated and compiled: Jacobians, linearisations and
        ``to_matrices`` see through the intermediates (the chain rule by substitution).

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("tank")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> G = g.define("G", "1/R", unit="m^3/(s Pa)", description="line conductance")
        >>> _ = g.add_D("R1", "hydraulic", ("s", "n"), admittance="G*across")
        >>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
        >>> eqs = g.formulate()
        >>> eqs.rhs, eqs.expand().rhs
        ((G*(-P_C1 + P_s)/C,), ((-P_C1 + P_s)/(C*R),))
        """
        if not self.definitions:
            return self
        full = expansion(self.definitions)
        return replace(self, definitions=()).map(lambda e: e.xreplace(full))

    def derivative(self, state: str | sp.Symbol) -> sp.Expr:
        """Right-hand side of the state named ``state``."""
        name = str(state)
        for s, f in zip(self.states, self.rhs, strict=True):
            if s.name == name:
                return f
        raise KeyError(f"no state {name!r}; states are {[s.name for s in self.states]}")

    def output(self, name: str) -> sp.Expr:
        """Expression of the output (element variable) named ``name``, e.g. ``"Q_R1"``."""
        for o in self.outputs:
            if o.symbol.name == name:
                return o.expr
        raise KeyError(f"no output {name!r}; outputs are {[o.symbol.name for o in self.outputs]}")

    def element_variable(self, element: str, variable: str, port: int | None = None) -> sp.Expr:
        """Expression of ``element``'s ``"across"`` or ``"through"`` variable (port 1/2)."""
        for o in self.outputs:
            if o.element == element and o.variable == variable and o.port == port:
                return o.expr
        raise KeyError(f"element {element!r} has no {variable} variable at port {port}")

    # ---------------------------------------------------------------- linear
    @property
    def linear(self) -> bool:
        """True if there are no algebraic unknowns and rhs and outputs are linear (no offset)."""
        return is_linear(self)

    def to_matrices(self, values: Mapping[str | sp.Symbol, Any] | None = None, *,
                    sparse: bool = False) -> LinearMatrices:
        """Return ``A, B, C, D, E, F`` of ``x' = A x + B u + E u'``, ``y = C x + D u + F u'``.

        The coefficients are read off the equations' linear structure in one walk over each
        expression (cost proportional to the number of terms, no differentiation), so the
        matrices of a model with thousands of states take seconds.

        Parameters
        ----------
        values : mapping, optional
            Parameter values (by name or symbol). If every parameter gets a number, the matrices
            are numeric; otherwise sympy sparse matrices.
        sparse : bool
            Numeric matrices as ``scipy.sparse.csr_array`` (only the non-zero entries are
            stored: the form for large models) instead of dense numpy arrays. Symbolic
            matrices are ``sympy.ImmutableSparseMatrix`` either way.

        Raises
        ------
        FormulationError
            If the equations are not linear; the message names the offending state or output.

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> m = g.formulate().to_matrices({"R": 1e3, "C": 1e-6}, sparse=True)
        >>> m.A.toarray(), m.B.toarray()
        (array([[-1000.]]), array([[1000.]]))
        """
        return linear_matrices(self, values, sparse=sparse)

    def transfer_function(self, input: str | sp.Symbol, output: str | sp.Symbol, *,
                          values: Mapping[str | sp.Symbol, Any] | None = None,
                          s: str = "s") -> TransferFunction:
        """Return the symbolic ``G(s) = C (sI - A)^-1 (B + E s) + D + F s`` of a linear model.

        From ``input`` to ``output`` (an element variable or a state), reduced to lowest terms,
        with :meth:`~lgraph.equations.transfer.TransferFunction.poles` and
        :meth:`~lgraph.equations.transfer.TransferFunction.zeros`. See
        :func:`lgraph.equations.transfer.transfer_function` (which also takes a numeric
        linearisation).

        Parameters
        ----------
        input : str or sympy.Symbol
            An input's name.
        output : str or sympy.Symbol
            An output's or a state's name.
        values : mapping, optional
            Parameter values substituted first.
        s : str
            Name of the Laplace variable.

        Returns
        -------
        lgraph.equations.transfer.TransferFunction

        Raises
        ------
        lgraph.equations.transfer.TransferFunctionError
            Unknown input or output (the valid names are listed), or nonlinear equations
            (linearise first with :func:`lgraph.numerics.linearize`).

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("series RLC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_T("L", "electrical", ("b", "c"), "L")
        >>> _ = g.add_A("C", "electrical", ("c", "ground"), "C")
        >>> g.formulate().transfer_function("V_s", "V_C").expr
        1/(C*L*s**2 + C*R*s + 1)
        """
        from lgraph.equations.transfer import transfer_function

        return transfer_function(self, input, output, values=values, s=s)

    # ----------------------------------------------------------- substitution
    def subs(self, values: Mapping[str | sp.Symbol, Any]) -> StateEquations:
        """Return a copy with parameters replaced by ``values`` (names or symbols).

        Raises
        ------
        KeyError
            If a name is neither a parameter of these equations nor a symbol of the graph's
            elements (a parameter that cancelled out is accepted and has no effect).
        lgraph.ElementError
            If a value is not a number or an expression the safe parser accepts (strings are
            parsed, never evaluated), or violates a range constraint (a negative capacitance).
        """
        by_name = {p.name: p for p in self.parameters}
        rep: dict[sp.Symbol, sp.Expr] = {}
        unknown, bad = [], []
        special = {x.name: f"a state of {self.name!r}" for x in self.state_symbols}
        special.update({u.name: f"an input of {self.name!r}" for u in self.inputs})
        special.update({d.name: "an input derivative" for d in self.input_derivatives.values()})
        special[self.time.name] = "time"
        for k, v in values.items():
            key = k.name if isinstance(k, sp.Symbol) else str(k)
            if key in special and key not in by_name:  # as compile() refuses it
                bad.append(f"{key!r} is {special[key]}, not a parameter: subs() would leave "
                           "the equations unchanged; give inputs to simulate() and initial "
                           "states as x0")
                continue
            if key not in by_name:
                if key not in self.graph_symbols:
                    unknown.append(key)
                continue
            try:
                rep[by_name[key]] = parse_value(v)
            except ValueProblem as exc:
                bad.append(f"parameter {key}: {exc}")
        numbers = {s.name: v for s, v in rep.items() if v.is_number}
        bad += violations(self.constraints, numbers)
        if bad:
            raise ElementError(bad)
        if unknown:
            raise KeyError(
                f"not parameters of {self.name!r}: {unknown}; "
                f"parameters are {sorted(by_name)}"
            )

        kept = tuple(p for p in self.parameters if p not in rep)
        return replace(self, parameters=kept).map(lambda e: e.xreplace(rep))

    # -------------------------------------------------------------- transform
    def map(self, f: Callable[[sp.Expr], sp.Expr], *, symbols: bool = False) -> StateEquations:
        """Return a copy with ``f`` applied to every expression of the equations.

        The one transform of equations: substituting parameters (:meth:`subs`), expanding the
        named intermediates (:meth:`expand`), regularising or realifying them for code
        generation all go through it, so every expression-holding field is transformed alike:
        the right-hand sides, the residuals of every algebraic block, the outputs' expressions,
        the named intermediates' expressions and the range constraints' quantities
        (:meth:`expressions` lists them in the order ``f`` sees them).

        Parameters
        ----------
        f : callable
            ``sympy.Expr -> sympy.Expr``.
        symbols : bool
            Also apply ``f`` to every symbol field (states, inputs and their derivatives,
            parameters, algebraic unknowns, outputs' and intermediates' symbols, time): for a
            transform that replaces symbols by symbols (renaming, real symbols). By default the
            symbols stay as they are.

        Returns
        -------
        StateEquations
            The :attr:`derivation` record, the graph's symbol names and the input units are
            kept as they are (they describe the graph the equations come from).

        Examples
        --------
        >>> import lgraph, sympy
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> eqs = g.formulate().map(lambda e: e.xreplace({sympy.Symbol("R"): 1000}))
        >>> eqs.rhs, eqs.output("I_R")
        (((-V_C + V_s)/(1000*C),), -V_C/1000 + V_s/1000)
        """
        s = f if symbols else _same
        return replace(
            self,
            states=tuple(replace(x, symbol=s(x.symbol)) for x in self.states)
            if symbols else self.states,
            rhs=tuple(f(e) for e in self.rhs),
            inputs=tuple(s(u) for u in self.inputs),
            input_derivatives={s(u): s(d) for u, d in self.input_derivatives.items()}
            if symbols else self.input_derivatives,
            parameters=tuple(s(p) for p in self.parameters),
            algebraic=tuple(replace(b, unknowns=tuple(s(z) for z in b.unknowns),
                                    residuals=tuple(f(r) for r in b.residuals))
                            for b in self.algebraic),
            outputs=tuple(replace(o, symbol=s(o.symbol), expr=f(o.expr)) for o in self.outputs),
            time=s(self.time),
            definitions=tuple(replace(d, symbol=s(d.symbol), expr=f(d.expr))
                              for d in self.definitions),
            constraints=tuple(replace(c, expr=f(c.expr)) for c in self.constraints),
        )

    def expressions(self) -> tuple[sp.Expr, ...]:
        """Every expression that :meth:`map` transforms, in the order it sees them.

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> len(g.formulate().expressions())  # 1 rhs, 6 outputs, 2 constraints (R, C > 0)
        9
        """
        return (*self.rhs, *(r for b in self.algebraic for r in b.residuals),
                *(o.expr for o in self.outputs), *(d.expr for d in self.definitions),
                *(c.expr for c in self.constraints))

    def under(self, assumptions: Iterable[str | sp.Basic]) -> StateEquations:
        """Return a copy valid where ``assumptions`` hold, with every ``sign``, ``Abs``,
        ``Heaviside``, ``Min``/``Max`` and ``Piecewise`` condition they decide settled
        (:func:`lgraph.equations.assume.under`; exact, not valid outside the region).

        Parameters
        ----------
        assumptions : iterable of str or sympy relational
            Affine inequalities on the states, inputs, parameters, algebraic unknowns or time
            (``["0 < P_1 < P_s"]``); any other name, an equality or a contradiction is refused
            (:class:`lgraph.equations.assume.AssumptionError`).

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("drain")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("O", "hydraulic", ("s", "ground"),
        ...             admittance="G*sign(across)*sqrt(Abs(across))")
        >>> g.formulate().under(["P_s > 0"]).output("Q_O")
        G*sqrt(P_s)
        """
        from lgraph.equations.assume import Region, parse_assumptions, under

        known = {*self.state_symbols, *self.inputs, *self.parameters, *self.algebraic_symbols,
                 *self.definition_symbols, self.time}
        region = Region(parse_assumptions(assumptions, symbols=known))
        return self.map(lambda e: under(e, region))

    # ---------------------------------------------------------------- naming
    def rename(self, mapping: Mapping[str | sp.Symbol, str]) -> StateEquations:
        """Return a copy with variables renamed to the names of one's own model.

        The renaming reaches everything: states, right-hand sides, algebraic unknowns and
        residuals, outputs, the derivation record (so :meth:`report` and :meth:`latex`), the
        JSON of :meth:`to_dict`, and whatever is compiled or simulated from the result (state
        and output columns use the new names). Units, owning elements and variable kinds stay
        with the renamed symbol. Renames are simultaneous, so two names may be swapped.

        Parameters
        ----------
        mapping : mapping
            Old name (or symbol) -> new name, for states, algebraic unknowns and element
            variables (the names listed in :attr:`outputs`). New names are identifiers;
            ``t`` and ``time`` are reserved.

        Returns
        -------
        StateEquations

        Raises
        ------
        lgraph.equations.naming.NamingError
            Listing every refused entry: an unknown name, a parameter or input (they keep the
            names the element values give them), an invalid new name, or a new name that is
            already a symbol of the equations (parameter, input, another variable) or is given
            twice.

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> eqs = g.formulate().rename({"V_C": "u_C", "I_R": "i"})
        >>> eqs.rhs, eqs.output("i")
        (((V_s - u_C)/(C*R),), (V_s - u_C)/R)
        """
        from lgraph.equations.naming import rename_equations

        return rename_equations(self, mapping)

    # ---------------------------------------------------------------- display
    def __str__(self) -> str:
        lines = [f"StateEquations {self.name!r}: order {self.order}"]
        lines.append(
            "states: "
            + ", ".join(f"{s.name} ({s.element} {s.variable})" for s in self.states)
        )
        lines.append("inputs: " + (", ".join(u.name for u in self.inputs) or "none"))
        lines.append("parameters: " + (", ".join(p.name for p in self.parameters) or "none"))
        for d in self.definitions:
            lines.append(f"  {d.name} = {d.expr}")
        for s, f in zip(self.states, self.rhs, strict=True):
            lines.append(f"  d{s.name}/dt = {f}")
        for b in self.algebraic:
            zs = ", ".join(z.name for z in b.unknowns)
            for r in b.residuals:
                lines.append(f"  0 = {r}    [solve for {zs}]")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"<StateEquations {self.name!r}: {self.order} states, {len(self.inputs)} inputs, "
            f"{len(self.algebraic_symbols)} algebraic unknowns>"
        )

    def latex(self) -> str:
        """LaTeX ``aligned`` environment with the named intermediates, the state and the
        algebraic equations."""
        from lgraph.display.render import dot_latex

        rows = [rf"{sp.latex(d.symbol)} &= {sp.latex(d.expr)}" for d in self.definitions]
        rows += [
            rf"{dot_latex(s.symbol)} &= {sp.latex(f)}"
            for s, f in zip(self.states, self.rhs, strict=True)
        ]
        for b in self.algebraic:
            rows += [rf"0 &= {sp.latex(r)}" for r in b.residuals]
        return "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"

    def _repr_latex_(self) -> str:
        return "$$" + self.latex() + "$$"

    def report(self, fmt: str = "markdown") -> str:
        """Step-by-step derivation report (normal tree, variables, equations, eliminations).

        Parameters
        ----------
        fmt : {"markdown", "latex"}
            Markdown with LaTeX math, or a standalone LaTeX body.

        Returns
        -------
        lgraph.display.render.Report
            A ``str`` that Jupyter renders (as Markdown or LaTeX) instead of quoting it.
        """
        if self.derivation is None:
            raise FormulationError("these equations carry no derivation record")
        return self.derivation.report(self, fmt=fmt)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the ``lgraph equations --format json`` payload)."""
        out: dict[str, Any] = {
            "name": self.name,
            "order": self.order,
            "states": [
                {"symbol": s.name, "element": s.element, "variable": s.variable}
                for s in self.states
            ],
            "inputs": [u.name for u in self.inputs],
            "input_derivatives": {u.name: d.name for u, d in self.input_derivatives.items()},
            "parameters": [p.name for p in self.parameters],
            "rhs": [str(f) for f in self.rhs],
            "algebraic": [
                {"symbol": z.name, "residual": str(r), "block": i}
                for i, b in enumerate(self.algebraic)
                for z, r in zip(b.unknowns, b.residuals, strict=True)
            ],
            "outputs": {o.symbol.name: str(o.expr) for o in self.outputs},
            "linear": self.linear,
        }
        if self.definitions:
            out["definitions"] = [
                {"symbol": d.name, "expr": str(d.expr), "unit": d.unit,
                 "description": d.description, "element": d.element}
                for d in self.definitions
            ]
        if out["linear"]:
            m = self.to_matrices()
            out["matrices"] = {
                k: [[str(v) for v in row] for row in _as_rows(getattr(m, k))]
                for k in ("A", "B", "C", "D", "E")
            }
        return out
