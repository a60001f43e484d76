"""Input-output linearising controllers generated from a plant's state equations.

For an output ``y(x)`` of relative degree one in an input ``u``, the derivative along the
plant's equations is ``y' = a(x) u + b(x)``; the law

    u = (y_d' + K (y_d - y) - b(x)) / a(x)

makes the tracking error ``e = y_d - y`` obey ``e' = -K e`` wherever the controller's model
matches the plant and the command is not saturated.

A valve makes ``y'`` *piecewise* affine: affine on each side of ``u = 0`` (``Max(u, 0)``,
``Min``, ``Piecewise``, ``Heaviside``, ``sign``, ``Abs`` of ``u``). Each branch is resolved by
writing ``u = +w`` or ``u = -w`` with ``0 < w <= u_max`` and deciding every comparison that
involves ``u`` (a comparison must be affine in ``u`` with coefficients free of the states; its
sign at the two ends of the branch is decided with the controller's parameter values). The law
computes both branch commands and takes the one whose sign agrees with its branch:
``Piecewise((u_+, u_+ > 0), (u_-, u_- < 0), (0, True))``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from lgraph.blocks.base import BlockError, SymbolicBlock, check_name, parse
from lgraph.blocks.diagram import Plant
from lgraph.blocks.substitution import substitute
from lgraph.equations.state_equations import StateEquations
from lgraph.equations.state_equations import t as T

__all__ = ["LinearizingController", "linearizing_controller"]

_PIECES = (sp.Max, sp.Min, sp.Piecewise, sp.Heaviside, sp.sign, sp.Abs)


def _time_derivative(y: sp.Expr, eqs: StateEquations) -> sp.Expr:
    xs = eqs.state_symbols
    return sp.Add(*(sp.diff(y, x) * f for x, f in zip(xs, eqs.rhs, strict=True))) + sp.diff(y, T)


def _solve(v: sp.Expr, a: sp.Expr, b: sp.Expr) -> sp.Expr:
    """``(v - b)/a``, written as ``v/a - b/a`` with each part cancelled when that is cheap
    (the paper's form ``(v - K_sv,o)/K_sv`` is kept for large expressions)."""
    if sp.count_ops(a) + sp.count_ops(b) > 60:
        return (v - b) / a
    return v * sp.cancel(1 / a) + sp.cancel(-b / a)


class _Resolver:
    """Resolve the u-dependent pieces of an expression on one branch ``u = s w``."""

    def __init__(self, w: sp.Symbol, w_max: float | None, values: Mapping[sp.Symbol, float],
                 what: str):
        self.w, self.w_max, self.values, self.what = w, w_max, values, what
        self.problems: list[str] = []

    def sign(self, d: sp.Expr) -> int | None:
        """Sign of ``d`` (affine in w) over ``0 < w <= w_max``, or None if undecided."""
        d = sp.expand(d)
        if d == 0:
            return 0
        try:
            poly = sp.Poly(d, self.w) if d.has(self.w) else None
        except sp.PolynomialError:
            poly = None
            self.problems.append(f"{self.what}: cannot decide the sign of {d} (not affine in "
                                 "the input)")
            return None
        if poly is not None and poly.degree() > 1:
            self.problems.append(f"{self.what}: cannot decide the sign of {d} (not affine in "
                                 "the input)")
            return None
        c1 = poly.coeff_monomial(self.w) if poly is not None else sp.S.Zero
        c0 = sp.expand(d - c1 * self.w)
        num = []
        for c in (c0, c1):
            v = c.xreplace(dict(self.values))
            if not v.is_number:
                self.problems.append(
                    f"{self.what}: cannot decide the sign of {d}: give values for "
                    f"{sorted(s.name for s in v.free_symbols)} in parameters= (a comparison "
                    "with the input must not depend on the states)")
                return None
            num.append(float(v))
        a0, a1 = num
        start = a0 if a0 != 0 else a1  # the value just after w = 0
        if self.w_max is None:
            end = a1 if a1 != 0 else a0  # the sign as w -> infinity
        else:
            end = a0 + a1 * self.w_max
        if start > 0 and end >= 0:
            return 1
        if start < 0 and end <= 0:
            return -1
        if start == 0 and end == 0:
            return 0
        bound = "w -> infinity (give u_max=)" if self.w_max is None else f"|u| = {self.w_max}"
        self.problems.append(f"{self.what}: {d} changes sign between u = 0 and {bound}; the "
                             "input enters neither affinely nor piecewise affinely on this side")
        return None

    def truth(self, c: object) -> bool | None:
        if c is sp.true or c is True:
            return True
        if c is sp.false or c is False:
            return False
        if isinstance(c, sp.And | sp.Or | sp.Not):
            vals = [self.truth(a) for a in c.args]
            if None in vals:
                return None
            if isinstance(c, sp.Not):
                return not vals[0]
            return all(vals) if isinstance(c, sp.And) else any(vals)
        if isinstance(c, sp.core.relational.Relational):
            s = self.sign(c.lhs - c.rhs)
            if s is None:
                return None
            return {sp.StrictGreaterThan: s > 0, sp.GreaterThan: s >= 0,
                    sp.StrictLessThan: s < 0, sp.LessThan: s <= 0,
                    sp.Equality: s == 0, sp.Unequality: s != 0}[type(c)]
        self.problems.append(f"{self.what}: cannot decide the condition {c}")
        return None

    def __call__(self, e: sp.Expr) -> sp.Expr:
        if self.problems or not isinstance(e, sp.Basic) or not e.has(self.w) or not e.args:
            return e
        if isinstance(e, sp.Piecewise):
            for expr, cond in e.args:
                if cond is not sp.true and cond.has(self.w):
                    ok = self.truth(cond)
                else:
                    ok = True if cond is sp.true else None
                    if ok is None:
                        self.problems.append(f"{self.what}: the branch {e} depends on the input "
                                             f"under the condition {cond}, not decidable")
                if ok is None:
                    return e
                if ok:
                    return self(expr)
            self.problems.append(f"{self.what}: no piece of {e} applies")
            return e
        args = [self(a) for a in e.args]
        if isinstance(e, sp.Max | sp.Min) and any(a.has(self.w) for a in args):
            best = args[0]
            for a in args[1:]:
                s = self.sign(a - best)
                if s is None:
                    return e
                if (s > 0) == isinstance(e, sp.Max) and s != 0:
                    best = a
            return best
        if isinstance(e, sp.Heaviside | sp.sign | sp.Abs) and args[0].has(self.w):
            s = self.sign(args[0])
            if s is None:
                return e
            if isinstance(e, sp.Heaviside):
                return sp.S.One if s > 0 else sp.S.Zero
            if isinstance(e, sp.sign):
                return sp.Integer(s)
            return args[0] * s
        return e.func(*args)


class LinearizingController(SymbolicBlock):
    """The input-output linearising law ``u = (y_d' + K (y_d - y) - b(x)) / a(x)`` as a block.

    Built by :func:`linearizing_controller` (read it for the parameters). Input ``y_d`` (its
    exact derivative ``y_d_dot`` is taken from the connected signal), one input per plant
    variable the law uses (named after it), output ``u`` (saturated at ``+-u_max`` if given).

    Attributes
    ----------
    law : sympy.Eq
        ``u = ...`` in the plant's symbols, with ``y_d``, ``y_d_dot`` and the gain, before
        the controller's parameter values and the saturation.
    branches : dict
        ``{"u": (a, b)}`` for an affine input, ``{"u > 0": (a, b), "u < 0": (a, b)}`` for a
        piecewise-affine one: ``y' = a u + b`` on each branch.
    output_expr, input, gain, u_max, values : the output y, the plant input, K, the limit and
        the controller's parameter values.
    """

    def __init__(self, name: str, *, law: sp.Eq, branches: dict, output_expr: sp.Expr,
                 input_symbol: sp.Symbol, gain: sp.Expr, u_max: sp.Expr | None,
                 measured: Sequence[sp.Symbol], values: Mapping[sp.Symbol, sp.Expr],
                 reference: str, y_d: sp.Symbol, y_d_dot: sp.Symbol):
        super().__init__(name, inputs=[reference, *(s.name for s in measured)], outputs=["u"])
        self.law, self.branches, self.output_expr = law, branches, output_expr
        self.input, self.gain, self.u_max, self.values = input_symbol, gain, u_max, dict(values)
        self._names = {y_d: sp.latex(y_d), y_d_dot: rf"\dot{{{sp.latex(y_d)}}}"}
        rep = {y_d: self.input_symbols(reference)[0],
               y_d_dot: self.input_derivative_symbols(reference)[0]}
        for s in measured:
            rep[s] = self.input_symbols(s.name)[0]
        u = substitute(substitute(law.rhs, dict(values)), rep)
        if u_max is not None:  # unevaluated: comparing the law with the limits takes seconds
            lim = u_max.xreplace(dict(values))
            u = sp.Min(lim, sp.Max(-lim, u, evaluate=False), evaluate=False)
        self.set_output("u", u)

    def latex(self) -> str:
        """The law ``u = ...`` in LaTeX (plant symbols, before parameter values)."""
        return sp.latex(self.law, symbol_names=self._names)


def linearizing_controller(
    name: str,
    equations: StateEquations,
    *,
    output: str | sp.Expr,
    input: str,
    gain: object = "K",
    parameters: Mapping[str, object] | None = None,
    shared: Sequence[str] = (),
    assumptions: Mapping[str, object] | None = None,
    u_max: object = None,
    reference: str = "y_d",
    measure: Plant | None = None,
) -> LinearizingController:
    """Generate the input-output linearising controller of ``output`` by ``input``.

    ``y' = a(x) u + b(x)`` is derived along ``equations`` (with ``assumptions`` substituted)
    and the law ``u = (y_d' + K (y_d - y) - b(x)) / a(x)`` gives the error dynamics
    ``e' = -K e`` (``e = y_d - y``) on the controller's model. A piecewise-affine input (a valve)
    gets one ``(a, b)`` per side of ``u = 0`` and the branch whose command has that sign.

    Parameters
    ----------
    name : str
        Block name.
    equations : StateEquations
        The controller's model of the plant (named intermediates are inlined).
    output : str or sympy.Expr
        ``y``: a state name or an expression of states, element variables (``"F_Ks"``,
        replaced by their expressions), parameters and ``t``.
    input : str
        The plant input ``u``.
    gain : number, str or sympy expression
        ``K`` [1/s]; a name stays a symbol of the law (give its value in ``parameters``).
    parameters : mapping, optional
        The controller's own value of every parameter in the law (may differ from the
        plant's: an estimate of a mass or a supply pressure). Substituted in the block; plant
        parameters the law does not use are ignored, other unknown names refused.
    shared : sequence of str
        Parameters left as parameters of the closed loop (given at ``compile``) instead.
    assumptions : mapping, optional
        Simplifying substitutions stated by the user, applied to the equations before the
        derivation: ``{"P_p": "P_s", "P_T": 0}`` (values parsed by the safe parser).
    u_max : number or str, optional
        Current limit: the command is saturated at ``+-u_max``, and comparisons of ``u`` with
        parameters in a piecewise input are decided over ``0 < |u| <= u_max``.
    reference : str
        Name of the reference input port (default ``"y_d"``).
    measure : Plant, optional
        Connect every measured input to the plant variable of the same name when the block is
        added to a diagram.

    Returns
    -------
    LinearizingController

    Raises
    ------
    BlockError
        Listing every problem: unknown names, ``y'`` free of ``u`` (relative degree > 1),
        ``y'`` neither affine nor piecewise affine in ``u``, missing parameter values.

    Examples
    --------
    A mass ``M`` with a damper ``B`` driven by a force ``F``; ``y = v``:

    >>> import lgraph
    >>> g = lgraph.LinearGraph("md")
    >>> _ = g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    >>> _ = g.add_A("M", "translational", ("m", "ground"), "M")
    >>> _ = g.add_D("B", "translational", ("m", "ground"), "1/B")
    >>> c = linearizing_controller("c", g.formulate(), output="v_M", input="F_in",
    ...                            parameters={"M": 2.0, "B": 0.5, "K": 10.0})
    >>> c.law
    Eq(F_in, B*v_M + M*(K*(-v_M + y_d) + y_d_dot))
    >>> print(c.latex())
    F_{in} = B v_{M} + M \\left(K \\left(- v_{M} + y_{d}\\right) + \\dot{y_{d}}\\right)
    >>> c.outputs["u"]
    (-19.5*c.v_M + 20.0*c.y_d + 2.0*c.y_d_dot,)
    """
    check_name(name)
    check_name(reference, f"reference port of block {name!r}:")
    if not isinstance(equations, StateEquations):
        raise BlockError(f"linearizing controller {name!r}: needs StateEquations "
                         f"(graph.formulate()), got {type(equations).__name__}")
    eqs = equations.expand()
    what = f"linearizing controller {name!r}"
    states = set(eqs.state_symbols)
    known = {s.name: s for s in [*eqs.state_symbols, *eqs.inputs, *eqs.parameters]}
    known |= {n: sp.Symbol(n) for n in eqs.graph_symbols if n not in known}
    y, sub, K, u_lim, values = _requests(name, what, eqs, known, output, input, gain,
                                         parameters, assumptions, u_max)
    y_name = str(output)
    u = next(s for s in eqs.inputs if s.name == input)
    ydot = _output_derivative(what, eqs, y, y_name, u, sub)
    y = y.xreplace(sub)
    numeric = {s: v for s, v in values.items() if v.is_number}
    w_max = None
    if u_lim is not None:
        lim = u_lim.xreplace(numeric)
        if not lim.is_number or not float(lim) > 0:
            raise BlockError(f"{what}: u_max = {u_max!r} must be a positive number (or a "
                             "parameter given in parameters=)")
        w_max = float(lim)
    branches = _branches(what, ydot, u, y_name, w_max, numeric)
    y_d, y_d_dot = sp.Symbol(reference), sp.Symbol(f"{reference}_dot")
    v = y_d_dot + K * (y_d - y)
    laws = [_solve(v, a, b) for a, b in branches.values()]
    if len(laws) == 1:
        rhs = laws[0]
    elif all(sp.expand(p - q) == 0 for p, q in zip(*branches.values(), strict=True)):
        rhs = laws[0]
        branches = {input: next(iter(branches.values()))}
    else:
        rhs = sp.Piecewise((laws[0], laws[0] > 0), (laws[1], laws[1] < 0), (0, True))
    law = sp.Eq(u, rhs, evaluate=False)
    free = rhs.free_symbols | (u_lim.free_symbols if u_lim is not None else set())
    measured = sorted((free & (states | set(eqs.inputs))) - {u}, key=lambda q: q.name)
    params = free - set(measured) - {u, y_d, y_d_dot, T}
    shared_syms = _check_parameters(what, eqs, known, params, shared, values, u_lim,
                                    reference, measured)
    block = LinearizingController(
        name, law=law, branches=branches, output_expr=y, input_symbol=u, gain=K, u_max=u_lim,
        measured=measured, values={k: v for k, v in values.items() if k not in shared_syms},
        reference=reference, y_d=y_d, y_d_dot=y_d_dot)
    if measure is not None:
        if not isinstance(measure, Plant):
            raise BlockError(f"{what}: measure= takes a Plant, got {measure!r}")
        for m in measured:
            if m in states:
                block.pending[m.name] = measure.port(m.name)
    return block


def _requests(name, what, eqs, known, output, input, gain, parameters, assumptions, u_max):
    """The checked arguments of :func:`linearizing_controller`: ``(y, sub, K, u_lim, values)``
    (the output in states and parameters, the assumptions, the gain, the current limit, the
    controller's parameter values); raises one BlockError listing every problem."""
    problems: list[str] = []
    states = set(eqs.state_symbols)
    inputs = {s.name: s for s in eqs.inputs}
    if input not in inputs:
        problems.append(f"{what}: {input!r} is not an input of {eqs.name!r}; inputs are "
                        f"{sorted(inputs)}")
    y = parse(output, block=name, what="output")
    if isinstance(output, str) and output in {s.name for s in states}:
        y = next(s for s in states if s.name == output)
    y_name = str(output)
    y = y.xreplace({o.symbol: o.expr for o in eqs.outputs if o.symbol not in states})
    bad = sorted(s.name for s in y.free_symbols - states - set(eqs.parameters) - {T})
    if bad:
        problems.append(f"{what}: output {y_name!r} uses {bad}, which are not states or "
                        f"parameters of {eqs.name!r} (states: "
                        f"{sorted(s.name for s in states)})")
    if not y.free_symbols & states:
        problems.append(f"{what}: output {y_name!r} depends on no state")
    sub: dict[sp.Symbol, sp.Expr] = {}
    for k, v in (assumptions or {}).items():
        if k not in known:
            problems.append(f"{what}: assumption {k!r}: not a state, input or parameter of "
                            f"{eqs.name!r}")
            continue
        if k == input:
            problems.append(f"{what}: assumption {k!r} replaces the controlled input")
            continue
        sub[known[k]] = parse(v, block=name, what=f"assumption {k}")
    K = parse(gain, block=name, what="gain")
    u_lim = None if u_max is None else parse(u_max, block=name, what="u_max")
    values: dict[sp.Symbol, sp.Expr] = {}
    for k, v in (parameters or {}).items():
        values[sp.Symbol(k)] = parse(v, block=name, what=f"parameter {k}")
    if problems:
        raise BlockError(problems)
    return y, sub, K, u_lim, values


def _output_derivative(what, eqs, y, y_name, u, sub) -> sp.Expr:
    """``y'`` along the equations (``sub`` substituted); it must use the input ``u`` and no
    input derivative."""
    if eqs.algebraic and any(f.free_symbols & set(eqs.algebraic_symbols) for f in eqs.rhs):
        raise BlockError(f"{what}: the equations of {eqs.name!r} keep algebraic unknowns "
                         f"{[s.name for s in eqs.algebraic_symbols]}; y' cannot be written in "
                         "the states")
    ydot = _time_derivative(y, eqs).xreplace(sub)
    dots = sorted(s.name for s in ydot.free_symbols & set(eqs.input_derivative_symbols))
    if dots:
        raise BlockError(f"{what}: the derivative of output {y_name!r} uses the input "
                         f"derivatives {dots}; the law needs y' = a(x) u + b(x)")
    if not ydot.has(u):
        raise BlockError(f"{what}: the derivative of output {y_name!r} does not depend on input "
                         f"{u.name!r} (relative degree > 1): d{y_name}/dt = {ydot}; choose an "
                         "output the input reaches in one integration")
    return ydot


def _branches(what, ydot, u, y_name, w_max, numeric) -> dict[str, tuple[sp.Expr, sp.Expr]]:
    """``{side: (a, b)}`` of ``y' = a u + b``: one side ``input``, or ``input > 0`` and
    ``input < 0`` for a piecewise-affine input."""
    w = sp.Dummy("w", positive=True)
    pieces = any(a.has(u) for a in ydot.atoms(*_PIECES))
    sides = [("u > 0", 1), ("u < 0", -1)] if pieces else [("u", 1)]
    branches: dict[str, tuple[sp.Expr, sp.Expr]] = {}
    for tag, s in sides:
        res = _Resolver(w, w_max, numeric, f"{what}: d{y_name}/dt on the side {tag}")
        e = res(ydot.xreplace({u: s * w}))
        if res.problems:
            raise BlockError(res.problems)
        e = e.xreplace({w: s * u})
        a = sp.diff(e, u)
        b = e.xreplace({u: 0})
        if a.has(u) or a == 0 or sp.expand(e - a * u - b) != 0:
            raise BlockError(f"{what}: d{y_name}/dt is not affine in {u.name!r}"
                             f"{'' if tag == 'u' else ' on the side ' + tag}: {e}")
        branches[tag.replace("u", u.name)] = (a, b)
    return branches


def _check_parameters(what, eqs, known, params, shared, values, u_lim, reference,
                      measured) -> set[sp.Symbol]:
    """The shared parameters' symbols; raises one BlockError listing every problem with the
    parameters (shared, missing, extra) and the ports (a measured variable named like one)."""
    problems: list[str] = []
    shared_syms = set()
    for n in shared:
        if sp.Symbol(n) not in params:
            problems.append(f"{what}: shared parameter {n!r} is not a parameter of the law "
                            f"({sorted(p.name for p in params)})")
        shared_syms.add(sp.Symbol(n))
    missing = sorted(p.name for p in params - shared_syms - set(values))
    if missing:
        problems.append(f"{what}: give the controller's value of {missing} in parameters= (or "
                        "list them in shared= to take them from the closed loop)")
    extra = sorted(k.name for k in values if k not in params and k.name not in known
                   and k not in (u_lim.free_symbols if u_lim is not None else set()))
    if extra:
        problems.append(f"{what}: parameters {extra} are neither parameters of the law "
                        f"({sorted(p.name for p in params)}) nor of {eqs.name!r}")
    clash = sorted({reference, "u"} & {m.name for m in measured})
    if clash:
        problems.append(f"{what}: plant variables {clash} clash with the block's ports; give "
                        "another reference=")
    if problems:
        raise BlockError(problems)
    return shared_syms
