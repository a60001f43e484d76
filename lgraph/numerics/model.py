"""``NumericModel``: compiled state equations with a run-time parameter vector."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..constraints import violations
from ..expressions import ValueProblem, parse_number
from . import jit
from .blocks import RECOVER, BlockSolver, NotConverged, lsolve, lsolve_m
from .codegen import MAXIT, RRES, RTOL
from .errors import CompileError, InputError, NonFiniteError, ParameterError
from .odefun import MATH_ERRORS, WarmStarts, ode_functions
from .printer import runtime_helpers, vector_helpers
from .roots import two_root
from .signals import InputSet

__all__ = ["BACKENDS", "NumericModel"]

#: Right-hand-side backends: generated Python, numba-compiled, numba when importable.
BACKENDS = ("python", "numba", "auto")



def _fmt(names: Sequence[str], values: Sequence[float], limit: int = 24) -> str:
    items = [f"{n} = {v:.6g}" for n, v in zip(names, values, strict=False)]
    if len(items) > limit:
        items = [*items[:limit], f"... ({len(items) - limit} more)"]
    return ", ".join(items)


class NumericModel:
    """State equations compiled to fast scalar code.

    Built by :func:`lgraph.numerics.compile`. The right-hand side solves the algebraic blocks
    inside (closed form or warm-started Newton), and :meth:`jacobian` is analytic, including the
    implicit-function derivatives of the blocks.

    What a compiled model provides (the public names below are its whole contract):

    1. Vector layout. :attr:`states`, :attr:`inputs` followed by :attr:`input_derivatives`,
       :attr:`algebraic`, :attr:`outputs` and :attr:`parameter_names` fix the order of every
       vector. :meth:`state_vector` and :meth:`input_vector` build the state vector
       ``x`` (``n_states``) and the input vector ``u`` (inputs then their derivatives) from a
       sequence or a mapping by name, and name what is wrong otherwise.
    2. Right-hand side. ``rhs(t, x, u)`` returns ``x'``, shape ``(n_states,)``, with the
       algebraic blocks solved inside. Math errors and non-finite values raise
       :class:`~lgraph.numerics.errors.NonFiniteError` naming the time, states and inputs.
    3. Jacobian. ``jacobian(t, x, u)`` returns ``dx'/dx``, shape ``(n_states, n_states)``,
       analytic, including the implicit derivatives ``dz/dx`` of the algebraic blocks.
    4. Algebraic solve. ``algebraic_values(t, x, u)`` solves the blocks at one point (a dict
       by name); ``algebraic_on_grid(t, X, U)`` at every point of a time grid, shape
       ``(n_t, n_z)``.
    5. Outputs on a grid. ``outputs_on_grid(t, X, U, Z)`` returns every element variable as
       an array over the grid (``X``: ``(n_t, n_states)``, ``U``: ``(n_t, n_u)``, ``Z``:
       ``(n_t, n_z)``); ``evaluate(t, x, u)`` gives states, unknowns and outputs at one point.
    6. Parameters. :attr:`parameters` (a copy), :attr:`parameter_vector` and
       :attr:`parameter_names`; a model's values never change: :meth:`with_parameters`
       returns a new model that shares the compiled code.
    7. Integrator plumbing. ``ode_functions(inputs, recorder)`` returns ``(fun(t, y),
       jac(t, y))`` for SciPy's integrators, using the :attr:`backend`'s right-hand side.
    8. Runs. The blocks' Newton iterations start from the last solution (a warm start), so
       direct calls depend (to solver tolerance) on earlier ones; :meth:`reset_warm_start`
       returns to the initial guess. :func:`~lgraph.numerics.simulate` runs on a private copy
       of the model, so several runs of one model at once (threads) give the results of
       serial runs.
    9. Pickling. A model pickles (for process pools, joblib or Dask workers); the generated
       code is compiled again from its source on arrival (the numba flavour reloads from
       numba's disk cache) and simulates identically.

    Attributes
    ----------
    name : str
    states, inputs, algebraic : tuple of str
        Names in vector order.
    input_derivatives : tuple of str
        ``<u>_dot`` names, for inputs whose derivative appears in the equations.
    outputs : tuple of str
        Every element variable (``P_C1``, ``Q_R1`` ...).
    parameters : dict
        Current parameter values (a copy).
    equations : StateEquations
        The equations as given (exact laws); :attr:`numeric_equations` are the regularised ones.
    source : str
        The generated scalar code (for inspection).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.numerics import compile
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
    >>> m.rhs(0.0, [0.0], {"V_s": 1.0})
    array([1000.])
    """

    def __init__(self, spec, values: Mapping[str, float], *, algebraic_guess=None, _z=None,
                 backend: str = "python"):
        self._spec = spec
        self._values = {n: float(values[n]) for n in spec.parameters}
        ns: dict[str, Any] = runtime_helpers()
        z0 = _initial_z(spec, algebraic_guess) if _z is None else _z
        ns.update(
            _lsolve=lsolve,
            _lsolve_m=lsolve_m,
            _NotConverged=NotConverged,
            _RECOVER=RECOVER,
            _ITER=range(MAXIT),
            _RTOL=RTOL,
            _RRES=RRES,
            _Z=[],
            _ZT=[],
            _ZS=[],
            _ZH=[],
            _two_root=two_root,
            _nonfinite_rhs=self._nonfinite_rhs,
            _nonfinite_jac=self._nonfinite_jac,
        )
        self._solver = BlockSolver(ns, spec.blocks, spec.states)
        ns["_fallback"] = self._solver.fallback
        exec(spec.scalar_code, ns)
        vns: dict[str, Any] = vector_helpers()
        exec(spec.vector_code, vns)
        self._ns, self._vns = ns, vns
        if backend not in BACKENDS:
            raise ParameterError(f"backend {backend!r}: use one of {', '.join(BACKENDS)}")
        self._requested = backend
        if backend == "auto":  # a sparse (split) model has no numba flavour
            backend = "python" if spec.split else jit.auto_backend()
        if backend == "numba" and spec.split:
            raise CompileError(f"{spec.name!r} is compiled sparse (linear split), which runs "
                               "on the Python backend; compile with sparse=False for numba")
        if backend == "numba" and not jit.available():
            raise jit.missing()
        self._backend = backend
        self._warm = WarmStarts(ns, z0, spec.jit_layout if backend == "numba" else None)
        self._install()
        self._rhs = ns["rhs"]
        self._jac = ns["jac"]
        self._zsolve = ns["zsolve"]
        self._outputs_vec = vns["outputs"]

    def __reduce__(self):
        # The generated code travels as source and is compiled again on arrival (see
        # ``Spec.__getstate__``); the numba flavour reloads from numba's on-disk cache.
        backend = self._requested if self._backend == "numba" else "python"
        return (_restore, (self._spec, dict(self._values), self._warm.start, backend))

    def reset_warm_start(self) -> None:
        """Start the algebraic blocks' Newton iterations from the initial guess again.

        The right-hand side starts each block from its last solution (extrapolated in time
        along a trajectory), so results would depend on earlier calls; :func:`simulate` calls
        this first, which makes every run reproducible.
        """
        self._warm.reset()

    @property
    def backend(self) -> str:
        """``"python"`` or ``"numba"`` (the right-hand side used by :func:`simulate`)."""
        return self._backend

    # ------------------------------------------------------------- parameters
    def _install(self) -> None:
        spec = self._spec
        p = [self._values[n] for n in spec.parameters]
        try:
            consts = self._ns["_prepare"](p)
        except MATH_ERRORS as exc:
            zero = [n for n, v in self._values.items() if v == 0.0]
            raise ParameterError(
                [
                    f"parameter values of {spec.name!r} make a derived constant undefined ({exc})",
                    f"zero-valued parameters: {', '.join(zero) or 'none'}",
                ]
            ) from exc
        bad = [c for c in consts if not math.isfinite(c)]
        if bad:
            raise ParameterError(
                f"parameter values of {spec.name!r} give non-finite derived constants; "
                f"check {_fmt(list(self._values), list(self._values.values()))}"
            )
        self._P = np.array(p, dtype=float)
        self._K = np.array(consts, dtype=float)
        upd = dict(zip(spec.parameter_idents, p, strict=True))
        upd.update(zip(spec.constants, consts, strict=True))
        self._ns.update(upd)
        self._vns.update(upd)

    @property
    def parameters(self) -> dict[str, float]:
        """Current parameter values (a copy)."""
        return dict(self._values)

    @property
    def parameter_vector(self) -> np.ndarray:
        """Parameter values in :attr:`parameter_names` order."""
        return np.array([self._values[n] for n in self._spec.parameters], dtype=float)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self._spec.parameters

    def with_parameters(self, values: Mapping[str, float] | Sequence[float] | None = None,
                        **kwargs: float) -> NumericModel:
        """A model with some parameter values changed; shares the compiled code (no recompile).

        ``values`` is a mapping by name or a full vector in :attr:`parameter_names` order.
        """
        new = dict(self._values)
        if values is not None and not isinstance(values, Mapping):
            vec = list(values)
            if len(vec) != len(self._spec.parameters):
                raise ParameterError(
                    f"parameter vector has {len(vec)} values, the model has "
                    f"{len(self._spec.parameters)}: {', '.join(self._spec.parameters)}"
                )
            values = dict(zip(self._spec.parameters, vec, strict=True))
        given = {**(values or {}), **kwargs}
        given = {(k.name if hasattr(k, "name") and not isinstance(k, str) else str(k)): v
                 for k, v in given.items()}
        unknown = sorted(set(given) - set(new))
        if unknown:
            raise ParameterError(
                f"not parameters of {self.name!r}: {', '.join(unknown)}; "
                f"parameters are {', '.join(self._spec.parameters) or 'none'}"
            )
        problems = []
        for k, v in given.items():
            try:
                new[k] = parse_number(v)
            except ValueProblem as exc:
                problems.append(f"parameter {k}: {exc}")
        problems += violations(self._spec.equations.constraints, {k: new[k] for k in given
                                                                   if k in new})
        if problems:
            raise ParameterError(problems)
        backend = self._requested if self._backend == "numba" else "python"
        return NumericModel(self._spec, new, _z=self._warm.start, backend=backend)

    # ------------------------------------------------------------- metadata
    @property
    def name(self) -> str:
        return self._spec.name

    @property
    def states(self) -> tuple[str, ...]:
        return self._spec.states

    @property
    def state_units(self) -> tuple[str, ...]:
        return self._spec.units

    @property
    def inputs(self) -> tuple[str, ...]:
        return self._spec.inputs

    @property
    def input_derivatives(self) -> tuple[str, ...]:
        return self._spec.input_derivatives

    @property
    def algebraic(self) -> tuple[str, ...]:
        return self._spec.algebraic

    @property
    def outputs(self) -> tuple[str, ...]:
        return tuple(o.symbol.name for o in self._spec.outputs)

    @property
    def output_info(self) -> tuple[Any, ...]:
        """The :class:`lgraph.Output` records (element, variable, port, unit) in order."""
        return self._spec.outputs

    @property
    def equations(self):
        return self._spec.equations

    @property
    def numeric_equations(self):
        return self._spec.numeric

    @property
    def regularized(self) -> bool:
        return self._spec.regularized

    @property
    def transition(self) -> float | None:
        return self._spec.transition

    @property
    def source(self) -> str:
        return self._spec.scalar_source

    @property
    def n_states(self) -> int:
        return len(self._spec.states)

    @property
    def compile_time(self) -> float:
        """Seconds spent generating and compiling code."""
        return self._spec.compile_time

    @property
    def fallback_calls(self) -> int:
        """How many times Newton on a block gave way to the robust fallback."""
        return self._solver.calls

    def __repr__(self) -> str:
        return (
            f"<NumericModel {self.name!r}: {self.n_states} states, {len(self.inputs)} inputs, "
            f"{len(self.algebraic)} algebraic unknowns in {len(self._spec.blocks)} blocks, "
            f"{len(self._spec.parameters)} parameters"
            + (f", regularised (transition {self.transition:g})" if self.regularized else "")
            + f", {self._backend} right-hand side>"
        )

    def state_index(self, name: str) -> int:
        try:
            return self._spec.states.index(name)
        except ValueError:
            raise KeyError(f"no state {name!r}; states are {list(self.states)}") from None

    # ------------------------------------------------------------- evaluation
    def state_vector(self, x) -> list[float]:
        """A state vector (list of floats) from a sequence or a mapping by name (others 0)."""
        n = self.n_states
        if isinstance(x, Mapping):
            unknown = sorted(str(k) for k in x if str(k) not in self._spec.states)
            if unknown:
                raise InputError(
                    f"not states of {self.name!r}: {', '.join(unknown)}; "
                    f"states are {', '.join(self.states)}"
                )
            vec = [0.0] * n
            for k, v in x.items():
                vec[self._spec.states.index(str(k))] = float(v)
            return vec
        vec = [float(v) for v in np.asarray(x, dtype=float).ravel()]
        if len(vec) != n:
            raise InputError(
                f"state vector of length {len(vec)}; {self.name!r} has {n} states "
                f"({', '.join(self.states)})"
            )
        return vec

    def input_vector(self, u=None, t: float = 0.0) -> list[float]:
        """Input values then input derivatives, from a mapping (name -> number or signal) or a
        sequence (values, optionally followed by the derivatives; missing derivatives are 0)."""
        nu, nd = len(self.inputs), len(self.input_derivatives)
        if u is None:
            u = {}
        if isinstance(u, Mapping):
            deriv = {k: float(v) for k, v in u.items() if str(k) in self.input_derivatives}
            rest = {k: v for k, v in u.items() if str(k) not in self.input_derivatives}
            vec = InputSet(self, rest).vector(t)
            vec = list(vec)
            for i, name in enumerate(self.input_derivatives):
                if name in deriv:
                    vec[nu + i] = deriv[name]
            return vec
        vec = [float(v) for v in np.asarray(u, dtype=float).ravel()]
        if len(vec) == nu:
            vec += [0.0] * nd
        if len(vec) != nu + nd:
            raise InputError(
                f"input vector of length {len(vec)}; {self.name!r} has inputs "
                f"{list(self.inputs)} and input derivatives {list(self.input_derivatives)}"
            )
        return vec

    def rhs(self, t: float, x, u=None) -> np.ndarray:
        """State derivatives ``x'`` at ``(t, x, u)``."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        try:
            return np.array(self._rhs(float(t), xv, uv), dtype=float)
        except MATH_ERRORS as exc:
            raise self.math_error(exc, t, xv, uv, "the right-hand side") from exc

    def jacobian(self, t: float, x, u=None) -> np.ndarray:
        """Analytic ``d x' / d x`` (including ``dz/dx`` of the algebraic blocks)."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        try:
            return np.array(self._jac(float(t), xv, uv), dtype=float).reshape(
                self.n_states, self.n_states
            )
        except MATH_ERRORS as exc:
            raise self.math_error(exc, t, xv, uv, "the Jacobian") from exc

    def algebraic_values(self, t: float, x, u=None) -> dict[str, float]:
        """Solve the algebraic blocks at ``(t, x, u)``."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        return dict(zip(self.algebraic, self._zsolve(float(t), xv, uv), strict=True))

    def evaluate(self, t: float, x, u=None) -> dict[str, float]:
        """Every state, algebraic unknown and output (element variable) at one point."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        z = self._zsolve(float(t), xv, uv)
        out = dict(zip(self.states, xv, strict=True))
        out.update(zip(self.algebraic, z, strict=True))
        y = self.outputs_on_grid(
            np.array([float(t)]), np.array([xv]), np.array([uv]), np.array([z])
        )
        out.update({k: float(v[0]) for k, v in y.items()})
        return out

    def algebraic_on_grid(self, t, X, U, guess=None) -> np.ndarray:
        """Algebraic unknowns at every grid point (n_t x n_z) by vectorised Newton.

        ``guess`` (n_t x n_z), e.g. from a :class:`~lgraph.numerics.warmstart.GridRecorder`;
        without it the start is interpolated between scalar solutions at up to 65 points.
        Each iteration works on the points not yet converged; points that do not converge
        are solved one by one (with the scalar solver's fallback).
        """
        t = np.asarray(t, dtype=float)
        X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
        n, spec = len(t), self._spec
        nz = len(spec.algebraic)
        if nz == 0:
            return np.zeros((n, 0))
        zs = self._zsolve
        if guess is not None:
            Z = np.array(guess, dtype=float).reshape(n, nz)
        else:
            idx = np.unique(np.linspace(0, n - 1, min(n, 65)).round().astype(int))
            Zs = np.array([zs(float(t[i]), X[i].tolist(), U[i].tolist()) for i in idx])
            Z = np.empty((n, nz))
            for j in range(nz):
                Z[:, j] = np.interp(t, t[idx], Zs[:, j]) if len(idx) > 1 else Zs[0, j]
        Xt, Ut = X.T, U.T
        bad = np.zeros(n, dtype=bool)
        col = 0
        with np.errstate(all="ignore"):
            for b, size in enumerate(spec.block_sizes):
                g = self._vns[f"_vg{b}"]
                z = Z[:, col: col + size].T.copy()
                zp = Z[:, :col].T
                act = np.arange(n)
                for _ in range(8):
                    out = g(list(z[:, act]), t[act], Xt[:, act], Ut[:, act], list(zp[:, act]))
                    m = act.size
                    out = [np.broadcast_to(np.asarray(v, dtype=float), (m,)) for v in out]
                    r = np.array(out[:size])
                    J = np.array(out[size: size + size * size]).reshape(size, size, m)
                    sc = np.array(out[size + size * size:])
                    conv = np.all((np.abs(r) <= RRES * sc) & np.isfinite(sc), axis=0)
                    if conv.all():
                        act = act[:0]
                        break
                    keep = ~conv
                    r, J = r[:, keep], J[:, :, keep]
                    act = act[keep]
                    if size == 1:
                        step = r / J[0]
                    else:
                        try:
                            step = np.linalg.solve(np.moveaxis(J, 2, 0),
                                                   r.T[..., None])[..., 0].T
                        except np.linalg.LinAlgError:  # a singular point: solve one by one
                            break
                    z[:, act] -= step
                bad[act] = True
                bad |= ~np.all(np.isfinite(z), axis=0)
                Z[:, col: col + size] = z.T
                col += size
        for i in np.flatnonzero(bad):
            Z[i] = zs(float(t[i]), X[i].tolist(), U[i].tolist())
        return Z

    def outputs_on_grid(self, t, X, U, Z) -> dict[str, np.ndarray]:
        """Output arrays over a time grid (``X``: n_t x n_x, ``U``: n_t x n_u, ``Z``)."""
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        with np.errstate(all="ignore"):
            vals = self._outputs_vec(t, np.asarray(X, float).T, np.asarray(U, float).T,
                                     np.asarray(Z, float).T)
        return {
            name: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
            for name, v in zip(self.outputs, vals, strict=True)
        }

    # ------------------------------------------------------------- diagnostics
    def _point_report(self, t, x, u) -> list[str]:
        lines = ["states: " + _fmt(self.states, x)]
        names = [*self.inputs, *self.input_derivatives]
        if names:
            lines.append("inputs: " + _fmt(names, u))
        try:
            z = list(self._ns["_Z"])
            flat = [v for b in z for v in (b if isinstance(b, list) else [b])]
            if flat:
                lines.append("algebraic (last solve): " + _fmt(self.algebraic, flat))
            with np.errstate(all="ignore"):
                y = self.outputs_on_grid(np.array([t]), np.array([x]), np.array([u]),
                                         np.array([flat]))
            bad = {k: float(v[0]) for k, v in y.items() if not np.isfinite(v[0])}
            if bad:
                lines.append("non-finite element variables: " + _fmt(list(bad), list(bad.values())))
        except Exception:
            pass
        return lines

    def _nonfinite_rhs(self, t, x, u, vals):
        bad = [(f"d{n}/dt", v) for n, v in zip(self.states, vals, strict=True)
               if not math.isfinite(v)]
        badx = [(n, v) for n, v in zip(self.states, x, strict=True) if not math.isfinite(v)]
        lines = [
            f"non-finite right-hand side of {self.name!r} at t = {t:.9g}: "
            + ", ".join(f"{n} = {v}" for n, v in bad)
        ]
        if badx:
            lines.append("non-finite states: " + ", ".join(n for n, _ in badx))
        lines += self._point_report(t, x, u)
        lines.append(
            "check parameter values (a zero capacitance or inertance divides by zero) and "
            "inputs; an exact square-root law (regularize=False) has an infinite slope at zero"
        )
        raise NonFiniteError(lines, time=t, variables=dict(bad + badx))

    def _nonfinite_jac(self, t, x, u, vals):
        lines = [
            f"non-finite Jacobian of {self.name!r} at t = {t:.9g}",
            *self._point_report(t, x, u),
            "an exact square-root law (compile(..., regularize=False)) has an infinite "
            "derivative where its argument is zero: keep the default regularisation",
        ]
        raise NonFiniteError(lines, time=t, variables=dict(zip(self.states, x, strict=True)))

    def math_error(self, exc: Exception, t, x, u, where: str) -> NonFiniteError:
        """Turn a math exception of generated code into a :class:`NonFiniteError`."""
        kind = {
            ZeroDivisionError: "division by zero",
            OverflowError: "overflow",
        }.get(type(exc), str(exc))
        if "math domain error" in str(exc):
            kind = "math domain error (square root, log or power of a negative number)"
        lines = [f"{kind} in {where} of {self.name!r} at t = {float(t):.9g}"]
        lines += self._point_report(float(t), list(x), list(u))
        hint = "check parameters and states that divide (a zero capacitance, volume or mass)"
        if self.regularized:
            lines.append(hint)
        else:
            lines.append(hint + "; exact square-root laws (compile(..., regularize=False)) have "
                         "an infinite slope at zero: keep the default regularisation")
        return NonFiniteError(lines, time=float(t), variables=dict(zip(self.states, x,
                                                                       strict=False)))

    # ------------------------------------------------------------- integrator plumbing
    def ode_functions(self, inputs: InputSet, recorder=None):
        """``(fun(t, y), jac(t, y))`` for any integrator; ``y`` a numpy array.

        ``recorder``: a :class:`~lgraph.numerics.warmstart.GridRecorder` that ``fun`` feeds.
        """
        return ode_functions(self, inputs, recorder, self._warm, self._resolve_backend())

    def _resolve_backend(self):
        """The numba-compiled right-hand side (``None`` for the Python backend); with backend
        ``"auto"``, a model numba cannot compile switches to Python with a warning."""
        fn = None
        if self._backend == "numba":
            try:
                fn = jit.jit_rhs(self._spec)  # compiled once per spec
            except CompileError as exc:
                if self._requested != "auto":
                    raise
                warnings.warn(f"{exc}; simulating {self.name!r} with the Python right-hand side",
                              RuntimeWarning, stacklevel=3)
                self._backend = "python"
                self._warm.W = self._warm.layout = None  # the namespace holds the warm starts
        return fn


def _restore(spec, values, z, backend) -> NumericModel:
    """Unpickle a :class:`NumericModel`."""
    return NumericModel(spec, values, _z=z, backend=backend)


def _initial_z(spec, guess) -> list:
    guess = dict(guess or {})
    unknown = sorted(set(guess) - set(spec.algebraic))
    if unknown:
        raise ParameterError(
            f"algebraic_guess names {', '.join(unknown)}, which are not algebraic unknowns "
            f"(they are {', '.join(spec.algebraic) or 'none'})"
        )
    out: list = []
    k = 0
    for size in spec.block_sizes:
        vals = [float(guess.get(spec.algebraic[k + i], 0.0)) for i in range(size)]
        out.append(vals[0] if size == 1 else vals)
        k += size
    return out

