"""``linearize``: state-space models at an operating point.

Numerically from a :class:`NumericModel` (analytic Jacobians of the generated code, including
the implicit derivatives of the algebraic blocks), or symbolically from
:class:`lgraph.StateEquations` (sympy Jacobians at a symbolic or numeric operating point).

The model is ``dx' = A dx + B du + E du'``, ``dy = C dx + D du + F du'`` (``E``, ``F`` are zero
unless input derivatives appear). :meth:`LinearModel.to_control` exports a python-control
``StateSpace`` with state, input and output names kept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from lgraph.equations.state_equations import LinearMatrices, StateEquations
from lgraph.expressions.parser import ValueProblem, parse_value
from lgraph.numerics.errors import InputError, SimulationError
from lgraph.numerics.model import NumericModel
from lgraph.numerics.symbolic import implicit_derivative, realify
from lgraph.progress import slow

__all__ = ["LinearModel", "linearize"]


@dataclass(frozen=True)
class LinearModel:
    """Linearisation ``dx' = A dx + B du + E du'``, ``dy = C dx + D du + F du'``.

    Attributes
    ----------
    A, B, C, D, E, F : numpy.ndarray or sympy.Matrix
    states, inputs, outputs : tuple of str
    x0, u0, y0 : dict
        The operating point (``y0`` empty for a symbolic linearisation).
    symbolic : bool
    """

    A: Any
    B: Any
    C: Any
    D: Any
    E: Any
    F: Any
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    x0: dict = field(default_factory=dict)
    u0: dict = field(default_factory=dict)
    y0: dict = field(default_factory=dict)
    symbolic: bool = False
    name: str = ""

    def __repr__(self) -> str:
        kind = "symbolic" if self.symbolic else "numeric"
        return (
            f"<LinearModel {self.name!r} ({kind}): {len(self.states)} states, "
            f"{len(self.inputs)} inputs, {len(self.outputs)} outputs>"
        )

    def _repr_markdown_(self) -> str:
        from lgraph.display.render import matrices_markdown

        kind = "symbolic" if self.symbolic else "numeric"
        text = matrices_markdown(f"LinearModel {self.name} ({kind})", vars(self), self.states,
                                 self.inputs, self.outputs)
        if self.x0 or self.u0:
            point = ", ".join(f"{k} = {_num(v)}" for k, v in {**self.x0, **self.u0}.items())
            text += f"\n\noperating point: {point}"
        if not self.symbolic and self.states:
            ev = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" if z.imag else f"{z.real:.4g}"
                           for z in self.eigenvalues())
            text += f"\n\neigenvalues [1/s]: {ev}"
        return text

    @property
    def has_input_derivatives(self) -> bool:
        return any(_nonzero(m) for m in (self.E, self.F))

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``A`` (numeric models only), sorted by real part."""
        if self.symbolic:
            raise SimulationError("eigenvalues() needs a numeric linearisation")
        ev = np.linalg.eigvals(np.asarray(self.A, dtype=float))
        return ev[np.argsort(ev.real)]

    def to_matrices(self) -> LinearMatrices:
        """The matrices as :class:`lgraph.LinearMatrices`."""
        return LinearMatrices(self.A, self.B, self.C, self.D, self.E, self.F,
                              self.states, self.inputs, self.outputs)

    def output_index(self, name: str) -> int:
        return self.outputs.index(name)

    def select(self, outputs: Sequence[str]) -> LinearModel:
        """The same model with only the named outputs."""
        idx = [self.outputs.index(o) for o in outputs]
        pick = (lambda m: m[idx, :]) if not self.symbolic else (lambda m: m.extract(idx, list(
            range(m.shape[1]))))
        return LinearModel(self.A, self.B, pick(self.C), pick(self.D), self.E, pick(self.F),
                           self.states, self.inputs, tuple(outputs), self.x0, self.u0,
                           {k: v for k, v in self.y0.items() if k in outputs}, self.symbolic,
                           self.name)

    def to_control(self, *, outputs: Sequence[str] | None = None,
                   absorb_input_derivatives: bool = False):
        """A ``control.StateSpace`` with names kept (needs the optional python-control extra).

        If the model has input-derivative terms (``E``), python-control cannot represent them
        directly: pass ``absorb_input_derivatives=True`` to use the states ``xi = x - E u``
        (named ``<state>~``), which needs ``F = 0``.
        """
        if self.symbolic:
            raise SimulationError("to_control() needs a numeric linearisation")
        try:
            import control
        except ImportError as exc:  # pragma: no cover - environment dependent
            raise ImportError("to_control() needs python-control: pip install "
                              "'lgraph-dynamics[control]'") from exc
        m = self.select(outputs) if outputs is not None else self
        A, B, C, D, E, F = (np.asarray(v, dtype=float) for v in (m.A, m.B, m.C, m.D, m.E, m.F))
        states = list(m.states)
        if _nonzero(E) or _nonzero(F):
            if not absorb_input_derivatives:
                raise SimulationError(
                    "this linearisation has input-derivative terms (E or F nonzero: dependent "
                    "storage driven by a source); python-control cannot hold them. Pass "
                    "absorb_input_derivatives=True to use states x - E u"
                )
            if _nonzero(F):
                raise SimulationError("cannot absorb input derivatives: F (outputs) is nonzero")
            B, D = A @ E + B, C @ E + D
            states = [f"{s}~" for s in states]
        return control.StateSpace(A, B, C, D, states=states, inputs=list(m.inputs),
                                  outputs=list(m.outputs), name=self.name or None)


def _nonzero(m) -> bool:
    if isinstance(m, sp.MatrixBase):
        return any(v != 0 for v in m)
    return bool(np.any(np.asarray(m, dtype=float) != 0.0))


# ------------------------------------------------------------------------------ numeric
def _numeric(model: NumericModel, x0, u0, t: float, outputs) -> LinearModel:
    from lgraph.numerics.steady import OperatingPoint, steady_state

    if isinstance(x0, OperatingPoint):
        if u0 is None:
            u0 = dict(x0.u)
        x0 = x0.x
    u_map = dict(u0 or {})
    if x0 is None and not model.n_states:
        x0 = {}  # no states: the operating point is the inputs alone
    if x0 is None:
        x0 = steady_state(model, {k: v for k, v in u_map.items()
                                  if k not in model.input_derivatives}, t=t).x
    xv = model.state_vector(x0)
    uv = model.input_vector(u_map, t)
    M = model.derivative_matrix(t, xv, uv)
    n, nu, _nd = model.n_states, len(model.inputs), len(model.input_derivatives)
    out_names = list(model.outputs)
    fx, fu, fd = M[:n, :n], M[:n, n:n + nu], M[:n, n + nu:]
    yx, yu, yd = M[n:, :n], M[n:, n:n + nu], M[n:, n + nu:]
    deriv_of = model.input_derivative_of
    E = np.zeros((n, nu))
    F = np.zeros((len(out_names), nu))
    for k, i in enumerate(deriv_of):
        E[:, i] = fd[:, k]
        F[:, i] = yd[:, k]
    values = model.evaluate(t, xv, uv)
    # outputs may also name states and algebraic unknowns
    rows_C, rows_D, rows_F, names = [], [], [], []
    sel = list(outputs) if outputs is not None else out_names
    for name in sel:
        if name in out_names:
            k = out_names.index(name)
            rows_C.append(yx[k]), rows_D.append(yu[k]), rows_F.append(F[k])
        elif name in model.states:
            e = np.zeros(n)
            e[model.state_index(name)] = 1.0
            rows_C.append(e), rows_D.append(np.zeros(nu)), rows_F.append(np.zeros(nu))
        elif name in model.algebraic:
            k = model.algebraic.index(name)
            zc = model.algebraic_derivative_matrix(t, xv, uv)
            rows_C.append(zc[k, :n]), rows_D.append(zc[k, n:n + nu])
            rows_F.append(np.zeros(nu))
        else:
            raise InputError(f"no output {name!r}; outputs are element variables, states and "
                             f"algebraic unknowns of {model.name!r}")
        names.append(name)
    shape = (len(names), n)
    C = np.array(rows_C).reshape(shape)
    D = np.array(rows_D).reshape(len(names), nu)
    Fm = np.array(rows_F).reshape(len(names), nu)
    return LinearModel(
        fx.copy(), fu.copy(), C, D, E, Fm,
        states=model.states, inputs=model.inputs, outputs=tuple(names),
        x0=dict(zip(model.states, xv, strict=True)),
        u0=dict(zip([*model.inputs, *model.input_derivatives], uv, strict=True)),
        y0={k: values[k] for k in names if k in values},
        name=model.name,
    )


# ------------------------------------------------------------------------------ symbolic
def _tidy(e):
    """Drop ``DiracDelta`` terms (derivatives of ``sign`` away from its jump) and write
    ``sign(-a)`` as ``-sign(a)``, ``sign(a)**2`` as 1 (valid where the law is smooth)."""
    if not isinstance(e, sp.Basic) or e.is_Atom:
        return e
    e = e.replace(lambda q: isinstance(q, sp.DiracDelta), lambda q: sp.S.Zero)
    e = e.replace(lambda q: isinstance(q, sp.sign) and q.args[0].could_extract_minus_sign(),
                  lambda q: -sp.sign(-q.args[0]))
    e = e.replace(lambda q: q.is_Pow and isinstance(q.base, sp.sign) and q.exp.is_even,
                  lambda q: sp.S.One)
    return e


def _symbolic(eqs: StateEquations, x0, u0, z0, parameters, outputs) -> LinearModel:
    eqs = eqs.expand()  # differentiate through the named intermediates
    if parameters:
        eqs = eqs.subs(parameters)
    eqs, back = realify(eqs)
    xs, us = list(eqs.state_symbols), list(eqs.inputs)
    uds = [eqs.input_derivatives[u] for u in us if u in eqs.input_derivatives]
    deriv_of = [i for i, u in enumerate(us) if u in eqs.input_derivatives]
    by_name = {s.name: s for s in [*xs, *us, *uds, *eqs.algebraic_symbols]}

    def mapping(m) -> dict:
        out = {}
        for k, v in (m or {}).items():
            key = k.name if isinstance(k, sp.Symbol) else str(k)
            if key not in by_name:
                raise InputError(f"{key!r} is not a state, input or algebraic unknown of "
                                 f"{eqs.name!r}")
            try:
                out[by_name[key]] = parse_value(v)
            except ValueProblem as exc:
                raise InputError(f"{key} = {v!r}: {exc}") from None
        return out

    point = {**mapping(x0), **mapping(u0), **mapping(z0)}
    blocks = [(b.unknowns, b.residuals) for b in eqs.algebraic]
    out_list = list(eqs.outputs)
    sel = list(outputs) if outputs is not None else [o.symbol.name for o in out_list]
    exprs = []
    for name in sel:
        hit = [o.expr for o in out_list if o.symbol.name == name]
        if hit:
            exprs.append(hit[0])
        elif name in by_name:
            exprs.append(by_name[name])
        else:
            raise InputError(f"no output {name!r} in {eqs.name!r}")
    _, rows = implicit_derivative(blocks, [*eqs.rhs, *exprs], [*xs, *us, *uds], symbolic=True)
    M = sp.Matrix(rows)
    if point:
        M = M.xreplace(point)
    M = M.xreplace(back).applyfunc(_tidy)
    n, nu = len(xs), len(us)
    ny = len(exprs)

    def cols(r0, r1, c0, c1):
        return M[r0:r1, c0:c1] if (r1 > r0 and c1 > c0) else sp.zeros(r1 - r0, c1 - c0)

    E = sp.zeros(n, nu)
    F = sp.zeros(ny, nu)
    for k, i in enumerate(deriv_of):
        E[:, i] = M[:n, n + nu + k]
        F[:, i] = M[n:, n + nu + k]
    return LinearModel(
        cols(0, n, 0, n), cols(0, n, n, n + nu), cols(n, n + ny, 0, n),
        cols(n, n + ny, n, n + nu), E, F,
        states=tuple(s.name for s in xs), inputs=tuple(u.name for u in us),
        outputs=tuple(sel),
        x0={k.name: v for k, v in point.items() if k in xs},
        u0={k.name: v for k, v in point.items() if k in us},
        symbolic=True, name=eqs.name,
    )


@slow(lambda model, *_, **__: f"linearising {getattr(model, 'name', '?')!r}")
def linearize(
    model: NumericModel | StateEquations,
    x0=None,
    u0: Mapping[str, Any] | None = None,
    *,
    t: float = 0.0,
    outputs: Sequence[str] | None = None,
    z0: Mapping[str, Any] | None = None,
    parameters: Mapping[str, Any] | None = None,
) -> LinearModel:
    """Linearise at an operating point.

    Parameters
    ----------
    model : NumericModel or StateEquations
        Numeric (analytic Jacobians of the compiled code) or symbolic (sympy).
    x0 : mapping, sequence or OperatingPoint, optional
        States at the operating point. Numeric default: :func:`steady_state` for ``u0``;
        symbolic default: the state symbols themselves (a symbolic operating point). An
        :class:`OperatingPoint` (from :func:`steady_state` or :func:`trim`) also supplies the
        inputs, the solved ones included, unless ``u0`` is given.
    u0 : mapping, optional
        Input values (and ``<u>_dot`` derivatives, default 0).
    t : float
        Time (numeric only).
    outputs : sequence of str, optional
        Output rows: element variables, states or algebraic unknowns. Default: every element
        variable.
    z0 : mapping, optional
        Symbolic only: values of algebraic unknowns at the point (else they stay symbols).
    parameters : mapping, optional
        Symbolic only: parameter values to substitute.

    Returns
    -------
    LinearModel
    """
    if isinstance(model, StateEquations):
        return _symbolic(model, x0, u0, z0, parameters, outputs)
    if not isinstance(model, NumericModel):
        raise SimulationError(f"linearize() needs a NumericModel or StateEquations, got "
                              f"{type(model).__name__}")
    if z0 is not None or parameters is not None:
        model = model.with_parameters(parameters) if parameters else model
    return _numeric(model, x0, u0, t, outputs)


def _num(v) -> str:
    try:
        return f"{float(v):.6g}"
    except (TypeError, ValueError):
        return str(v)
