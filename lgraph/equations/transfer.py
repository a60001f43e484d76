"""Transfer functions ``G(s) = C (sI - A)^-1 (B + E s) + D + F s`` of linear models.

:func:`transfer_function` (what :meth:`lgraph.StateEquations.transfer_function` calls) reads the
matrices of ``x' = A x + B u + E u'``, ``y = C x + D u + F u'`` (:mod:`lgraph.equations.matrices`)
of a linear :class:`lgraph.StateEquations`, or takes them from a linearisation
(:func:`lgraph.numerics.linearize`'s ``LinearModel``, any object with ``A, B, C, D`` and the names
``states, inputs, outputs``), and returns the single-input single-output :class:`TransferFunction`
from one input to one output (an element variable or a state). No matrix is inverted: one
column ``x = (sI - A)^-1 (B + E s)`` comes from sympy's LU solve, and the rational function is
reduced with ``sympy.cancel``. Numeric matrices (a linearisation at an operating point) are
read as the exact decimals they print as, so the reduction is exact and the poles and zeros are
found to full precision from the reduced polynomials.

Layer: the equations wing (``docs/architecture.md``, "Layers"); nothing here imports numerics.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from lgraph.errors import FormulationError
from lgraph.expressions.parser import ValueProblem, parse_value

__all__ = ["TransferFunction", "TransferFunctionError", "transfer_function"]


class TransferFunctionError(FormulationError, ValueError):
    """A transfer function cannot be formed: unknown input or output, or a nonlinear model."""


@dataclass(frozen=True)
class TransferFunction:
    """The transfer function ``G(s) = numerator / denominator`` from one input to one output.

    Attributes
    ----------
    input, output : str
        The input's and the output's names.
    numerator, denominator : sympy.Expr
        Polynomials in :attr:`s` with no common factor (coefficients factored when symbolic,
        floating-point numbers when the model was numeric; the denominator is then monic).
    s : sympy.Symbol
        The Laplace variable.
    numeric : bool
        True if the model had numbers for every coefficient (a linearisation at an operating
        point, or equations with every parameter given).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> tf = g.formulate().transfer_function("V_s", "V_C")
    >>> tf.expr
    1/(C*R*s + 1)
    >>> tf.poles()
    (-1/(C*R),)
    >>> tf.subs({"R": 1e3, "C": 1e-6}).poles()
    (-1000.00000000000,)
    """

    input: str
    output: str
    numerator: sp.Expr
    denominator: sp.Expr
    s: sp.Symbol
    numeric: bool = False
    # the reduced polynomials with exact coefficients (roots are found from these)
    _exact: tuple[sp.Expr, sp.Expr] = field(default=(sp.S.Zero, sp.S.One), repr=False,
                                            compare=False)

    @property
    def expr(self) -> sp.Expr:
        """The rational function ``numerator / denominator`` in :attr:`s`."""
        return self.numerator / self.denominator

    def poles(self) -> tuple[sp.Expr, ...]:
        """Roots of the denominator, each repeated by its multiplicity.

        Exact (sympy ``roots``) when solvable in radicals; numeric (15 digits) otherwise if
        every coefficient is a number, and always for a numeric model.

        Raises
        ------
        TransferFunctionError
            If a symbolic denominator has no roots in radicals (give parameter values with
            :meth:`subs` first).
        """
        return _roots(self._exact[1], self.s, self.numeric, "poles")

    def zeros(self) -> tuple[sp.Expr, ...]:
        """Roots of the numerator (none if ``G(s)`` is identically zero); see :meth:`poles`."""
        if self._exact[0] == 0:
            return ()
        return _roots(self._exact[0], self.s, self.numeric, "zeros")

    def subs(self, values: Mapping[str | sp.Symbol, Any]) -> TransferFunction:
        """Return ``G(s)`` with parameters replaced by ``values`` (names or symbols),
        reduced again (numeric once every coefficient is a number)."""
        rep, bad = {}, []
        for k, v in values.items():
            try:  # strings are parsed by the one safe parser, never evaluated
                rep[sp.Symbol(k) if isinstance(k, str) else k] = parse_value(v)
            except ValueProblem as exc:
                bad.append(f"parameter {k}: {exc}")
        if bad:
            raise TransferFunctionError(bad)
        num, den = (e.xreplace(rep) for e in self._exact)
        return _result(self.input, self.output, num / den, self.s)

    def __str__(self) -> str:
        return f"G(s) = {self.expr}  [{self.input} -> {self.output}]"

    def _repr_latex_(self) -> str:
        return (f"$G_{{{sp.latex(sp.Symbol(self.output))},{sp.latex(sp.Symbol(self.input))}}}"
                f"({sp.latex(self.s)}) = {sp.latex(self.expr)}$")


def _roots(poly_expr: sp.Expr, s: sp.Symbol, numeric: bool, what: str) -> tuple[sp.Expr, ...]:
    poly = sp.Poly(poly_expr, s)
    if poly.degree() <= 0:
        return ()
    symbolic = bool(poly.free_symbols - {s})
    if not numeric:
        found = sp.roots(poly)
        if sum(found.values()) == poly.degree():
            return tuple(r for r, k in found.items() for _ in range(k))
        if symbolic:
            raise TransferFunctionError(
                f"the {what} of {poly_expr} (degree {poly.degree()} in {s} with symbolic "
                "coefficients) are not solvable in radicals; give parameter values first: "
                "tf.subs({...}).%s()" % what)
    return tuple(poly.nroots(n=15, maxsteps=500))


def _exact_number(v: Any) -> sp.Expr:
    """A matrix entry as sympy: floats as the exact decimal they print as."""
    if isinstance(v, sp.Basic):
        return v.xreplace({f: sp.Rational(repr(float(f))) for f in v.atoms(sp.Float)})
    if isinstance(v, complex) or (hasattr(v, "imag") and v.imag):
        return sp.Rational(repr(float(v.real))) + sp.I * sp.Rational(repr(float(v.imag)))
    if isinstance(v, int | bool):
        return sp.Integer(int(v))
    return sp.Rational(repr(float(v)))


def _entry(m: Any, i: int, j: int) -> sp.Expr:
    if hasattr(m, "toarray"):
        m = m.toarray()
    return _exact_number(m[i, j])


def _coefficients_factored(p: sp.Expr, s: sp.Symbol) -> sp.Expr:
    poly = sp.Poly(p, s)
    return sp.Add(*(sp.factor(c) * s**k for (k,), c in poly.terms()))


def _result(inp: str, out: str, g: sp.Expr, s: sp.Symbol) -> TransferFunction:
    g = sp.cancel(sp.together(g), s)
    num, den = sp.fraction(g)
    num, den = sp.expand(num), sp.expand(den)
    numeric = not ((num.free_symbols | den.free_symbols) - {s})
    if numeric:
        lead = sp.Poly(den, s).LC()
        num, den = sp.expand(num / lead), sp.expand(den / lead)
        shown = tuple(sp.Poly(p, s).as_expr().evalf(15) for p in (num, den))
        return TransferFunction(inp, out, *shown, s=s, numeric=True, _exact=(num, den))
    return TransferFunction(inp, out, _coefficients_factored(num, s),
                            _coefficients_factored(den, s), s=s, _exact=(num, den))


def _names(kind: str, name: str, valid, model: str) -> None:
    if name not in valid:
        what = "outputs and states" if kind == "output" else f"{kind}s"
        raise TransferFunctionError(
            f"unknown {kind} {name!r} of {model}; valid {what}: {', '.join(valid) or 'none'}")


def transfer_function(model: Any, input: str | sp.Symbol, output: str | sp.Symbol, *,
                      values: Mapping[str | sp.Symbol, Any] | None = None,
                      s: str = "s") -> TransferFunction:
    """The transfer function ``G(s) = C (sI - A)^-1 (B + E s) + D + F s`` from ``input`` to
    ``output`` (zero initial state).

    Parameters
    ----------
    model : StateEquations or linear model
        Linear state equations (symbolic or numeric), or anything with matrices ``A, B, C, D``
        (optionally ``E, F``, the input-derivative terms) and names ``states, inputs,
        outputs``: :meth:`lgraph.StateEquations.to_matrices`'s ``LinearMatrices`` or the
        ``LinearModel`` of :func:`lgraph.numerics.linearize` (then ``G(s)`` has numeric
        coefficients).
    input : str or sympy.Symbol
        An input's name, e.g. ``"V_s"``.
    output : str or sympy.Symbol
        An output's (element variable's) name or a state's name.
    values : mapping, optional
        Parameter values (names or symbols) substituted into state equations first.
    s : str
        Name of the Laplace variable (must not be a parameter's name).

    Returns
    -------
    TransferFunction

    Raises
    ------
    TransferFunctionError
        For an unknown input or output (the message lists the valid names), a Laplace variable
        that clashes with a parameter, or nonlinear equations (linearise them first).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.equations.transfer import transfer_function
    >>> g = lgraph.LinearGraph("series RLC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_T("L", "electrical", ("b", "c"), "L")
    >>> _ = g.add_A("C", "electrical", ("c", "ground"), "C")
    >>> tf = transfer_function(g.formulate(), "V_s", "V_C")
    >>> tf.denominator
    C*L*s**2 + C*R*s + 1
    >>> transfer_function(g.formulate(), "V_s", "I_L").expr
    C*s/(C*L*s**2 + C*R*s + 1)
    >>> transfer_function(g.formulate(), "V_s", "V_C", values={"R": 3, "L": 1, "C": 0.5}).poles()
    (-2.00000000000000, -1.00000000000000)
    """
    input, output = str(input), str(output)
    lap = sp.Symbol(s)
    from lgraph.equations.state_equations import StateEquations

    if isinstance(model, StateEquations):
        eqs = model.subs(values) if values else model
        label = f"the equations {eqs.name!r}"
        if lap in eqs.parameters:
            raise TransferFunctionError(
                f"the Laplace variable {s!r} is a parameter of {label}; pass another name: s=...")
        # names first: a wrong name is reported even for a nonlinear model
        _names("input", input, [u.name for u in eqs.inputs], label)
        _names("output", output, _unique([*(o.symbol.name for o in eqs.outputs),
                                           *(x.name for x in eqs.state_symbols)]), label)
        try:
            m = eqs.to_matrices()
        except FormulationError as exc:
            raise TransferFunctionError(
                [f"transfer_function() needs a linear model and {label} are not linear; "
                 "linearise first at an operating point (lgraph.numerics.linearize) and pass "
                 "its result to lgraph.equations.transfer.transfer_function", *exc.problems[1:]]
            ) from None
    else:
        m, label = model, f"the linear model {getattr(model, 'name', '') or ''!r}".replace(
            " ''", "")
        if values:
            raise TransferFunctionError("values= applies to state equations only")
    states, inputs, outputs = (tuple(getattr(m, k)) for k in ("states", "inputs", "outputs"))
    _names("input", input, list(inputs), label)
    _names("output", output, _unique([*outputs, *states]), label)
    n, j = len(states), inputs.index(input)
    e_mat, f_mat = getattr(m, "E", None), getattr(m, "F", None)
    b = sp.Matrix(n, 1, lambda i, _: _entry(m.B, i, j) + (
        _entry(e_mat, i, j) * lap if e_mat is not None else 0))
    if output in outputs:
        k = outputs.index(output)
        c = sp.Matrix(1, n, lambda _, i: _entry(m.C, k, i))
        d = _entry(m.D, k, j) + (_entry(f_mat, k, j) * lap if f_mat is not None else 0)
    else:
        c = sp.Matrix(1, n, lambda _, i: int(i == states.index(output)))
        d = sp.S.Zero
    g = d
    if n and any(c) and any(b):
        a = sp.Matrix(n, n, lambda r, q: _entry(m.A, r, q))
        x = (lap * sp.eye(n) - a).LUsolve(b)
        g = d + sum((ci * xi for ci, xi in zip(c, x, strict=True) if ci != 0), sp.S.Zero)
    return _result(input, output, g, lap)


def _unique(names) -> list[str]:
    return list(dict.fromkeys(names))
