"""``NumericModel``: compiled state equations with a run-time parameter vector."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lgraph.constraints import violations
from lgraph.numerics import diagnose, jit
from lgraph.numerics.blocks import BlockSolver
from lgraph.numerics.derivcode import derivative_code
from lgraph.numerics.errors import CompileError, NonFiniteError, ParameterError
from lgraph.numerics.grid import solve_on_grid
from lgraph.numerics.linear_split import jacobian_pattern, narrow_band
from lgraph.numerics.model_layout import ModelLayout
from lgraph.numerics.printer import vector_helpers
from lgraph.numerics.resolve import parameter_values
from lgraph.numerics.run import MATH_ERRORS, Run
from lgraph.numerics.signals import InputSet
from lgraph.numerics.spec import runtime_namespace

__all__ = ["BACKENDS", "MATH_ERRORS", "NumericModel"]

#: Right-hand-side backends: generated Python, numba-compiled, numba when importable.
BACKENDS = ("python", "numba", "auto")


def _fmt(names: Sequence[str], values: Sequence[float], limit: int = 24) -> str:
    items = [f"{n} = {v:.6g}" for n, v in zip(names, values, strict=False)]
    if len(items) > limit:
        items = [*items[:limit], f"... ({len(items) - limit} more)"]
    return ", ".join(items)


class NumericModel(ModelLayout):
    """State equations compiled to fast scalar code.

    Built by :func:`lgraph.numerics.compile`. The right-hand side solves the algebraic blocks
    inside (closed form or warm-started Newton), and :meth:`jacobian` is analytic, including the
    implicit-function derivatives of the blocks.

    What a compiled model provides (the public names below are its whole contract; nothing
    outside the class reads its private fields):

    1. Vector layout. :attr:`states`, :attr:`inputs` followed by :attr:`input_derivatives`
       (:attr:`input_derivative_of` gives the input of each), :attr:`algebraic`,
       :attr:`outputs` and :attr:`parameter_names` fix the order of every vector.
       :meth:`state_vector` and :meth:`input_vector` build the state vector ``x``
       (``n_states``) and the input vector ``u`` (inputs then their derivatives) from a
       sequence or a mapping by name, and name what is wrong otherwise.
    2. Right-hand side. ``rhs(t, x, u)`` returns ``x'``, shape ``(n_states,)``, with the
       algebraic blocks solved inside. Math errors and non-finite values raise
       :class:`~lgraph.numerics.errors.NonFiniteError` naming the time, states and inputs
       (:meth:`math_error` builds that error for callers of the vector-level functions).
    3. Jacobian. ``jacobian(t, x, u)`` returns ``dx'/dx``, shape ``(n_states, n_states)``,
       analytic, including the implicit derivatives ``dz/dx`` of the algebraic blocks;
       ``derivative_matrix(t, x, u)`` the derivatives of ``[x'; outputs]`` by
       ``[x, u, u']`` and ``algebraic_derivative_matrix(t, x, u)`` those of the unknowns
       (for linearisation and trim).
    4. Algebraic solve. ``algebraic_values(t, x, u)`` solves the blocks at one point (a dict
       by name); ``algebraic_on_grid(t, X, U)`` at every point of a time grid, shape
       ``(n_t, n_z)``.
    5. Outputs on a grid. ``outputs_on_grid(t, X, U, Z)`` returns every element variable as
       an array over the grid (``X``: ``(n_t, n_states)``, ``U``: ``(n_t, n_u)``, ``Z``:
       ``(n_t, n_z)``); ``evaluate(t, x, u)`` gives states, unknowns and outputs at one point.
    6. Parameters. :attr:`parameters` (a copy), :attr:`parameter_vector`,
       :attr:`parameter_names` and :attr:`derived_constants` (the parameter-only
       subexpressions, computed once per parameter vector); a model's values never change:
       :meth:`with_parameters` returns a new model that shares the compiled code.
       :attr:`run_constraints` are the declared range constraints that depend on the run.
    7. Runs. The generated functions keep no state: the algebraic blocks' Newton warm starts
       (last solution, its time and slope) are an explicit vector owned by a
       :class:`~lgraph.numerics.run.Run`. :meth:`new_run` creates one (optionally with other
       parameter values); its ``rhs``, ``jac``, ``zsolve``, ``algebraic_on_grid`` and
       ``ode_functions(inputs, recorder)`` (``(fun(t, y), jac(t, y))`` for SciPy's
       integrators) take plain vectors. A compiled model is reentrant: runs of one model in
       several threads give the results of serial runs. The direct calls above (items 2-5)
       use the model's own run (:attr:`own_run`; steady states, trim and linearisation use it
       too), so they depend (to solver tolerance) on earlier direct calls;
       :meth:`reset_warm_start` returns it to the initial guess, and :meth:`ode_functions`
       gives its integrator functions.
    8. Backend. :attr:`backend` is ``"python"`` or ``"numba"``; :meth:`compiled_rhs` is the
       numba-compiled right-hand side ``rhs(t, x, u, P, K, W, F) -> status`` (``P`` the
       parameter vector, ``K`` the derived constants, ``W`` a run's warm starts, ``F`` the
       result; a nonzero status hands the call to the Python code), or ``None``;
       :meth:`compiled_jac` the same for the Jacobian (split models:
       :mod:`lgraph.numerics.jit_split`); :attr:`compiled_cache`, a dict shared by every
       model of one compilation, holds code built on them (the compiled engine's cfuncs).
    9. Diagnostics. :attr:`fallback_calls` counts the robust block solves after Newton gave
       way; :meth:`math_error` turns a math exception at a point into a
       :class:`~lgraph.numerics.errors.NonFiniteError` that names the point.
    10. Pickling. A model pickles (for process pools, joblib or Dask workers); the generated
        code is compiled again from its source on arrival (the numba flavour reloads from
        numba's disk cache) and simulates identically.
    11. Sparse form. A model compiled sparse (``compile(..., sparse=True)``, the default
        from 400 states) has :attr:`linear_split` (its right-hand side is ``A x + B u`` in
        ``scipy.sparse`` plus a nonlinear remainder); :attr:`jacobian_sparsity` gives the
        structure of its Jacobian and :attr:`jacobian_band` its band when narrow; a run's
        ``jac_sparse(t, x, u)`` and the ``jac`` of ``ode_functions`` return the Jacobian
        as a ``scipy.sparse.csr_array`` (Radau and BDF factor it sparse, odeint banded);
        with backend ``"numba"`` the ``ode_functions`` run compiled, the matrices as data.
    12. C code. :meth:`c_source` is the C99 flavour (FMU export, :mod:`lgraph.export`).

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
        self._z0 = _initial_z(spec, algebraic_guess) if _z is None else list(_z)
        self._solver = BlockSolver({}, spec.blocks, spec.states, spec.warm_layout.offsets)
        ns = runtime_namespace(fallback=self._solver.fallback,
                               nonfinite_rhs=functools.partial(diagnose.nonfinite_rhs, self),
                               nonfinite_jac=functools.partial(diagnose.nonfinite_jac, self))
        exec(spec.scalar_code, ns)
        self._solver.ns = ns
        vns: dict[str, Any] = vector_helpers()
        exec(spec.vector_code, vns)
        self._ns, self._vns = ns, vns
        if backend not in BACKENDS:
            raise ParameterError(f"backend {backend!r}: use one of {', '.join(BACKENDS)}")
        self._requested = backend
        if backend == "auto":
            backend = jit.auto_backend()
        if backend == "numba" and not jit.available():
            raise jit.missing()
        self._backend = backend
        self._install()
        self._fns = (ns["rhs"], ns["jac"], ns["zsolve"])
        self._derived: dict[str, Any] = {}
        self._own = self._new_run()

    def __reduce__(self):
        # The generated code travels as source and is compiled again on arrival (see
        # ``Spec.__getstate__``); the numba flavour reloads from numba's on-disk cache.
        backend = self._requested if self._backend == "numba" else "python"
        return (_restore, (self._spec, dict(self._values), list(self._z0), backend))

    # ------------------------------------------------------------- runs
    def _new_run(self) -> Run:
        lay = self._spec.warm_layout
        return Run(self, self._fns, lay.initial(self._z0), lay.n_unknowns, lay.n_blocks,
                   array=self._backend == "numba",
                   sparse_jac=self._ns["_sjac"] if self._spec.split else None)

    @property
    def own_run(self) -> Run:
        """The model's own :class:`~lgraph.numerics.run.Run`: the warm starts of the direct
        calls (:meth:`rhs`, :meth:`jacobian`, :meth:`derivative_matrix` ...), which steady
        states, trim and linearisation share, so each starts from the last solutions of the
        one before."""
        return self._own

    def new_run(self, parameters: Mapping[str, float] | None = None) -> Run:
        """A new :class:`~lgraph.numerics.run.Run`: its own warm starts, from the initial
        guess.

        ``parameters``: values for this run (a model with them, sharing the compiled code, is
        the run's :attr:`~lgraph.numerics.run.Run.model`; its fallback solves are counted in
        this model's :attr:`fallback_calls` too).

        Examples
        --------
        >>> import lgraph
        >>> from lgraph.numerics import compile
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
        >>> run = m.new_run({"R": 2e3})
        >>> run.model.parameters["R"], round(run.rhs(0.0, [0.0], [1.0])[0], 9)
        (2000.0, 500.0)
        """
        if not parameters:
            return self._new_run()
        other = self.with_parameters(parameters)
        other._solver.parent = self._solver
        return other._new_run()

    def reset_warm_start(self) -> None:
        """Start the algebraic blocks' Newton iterations from the initial guess again.

        The direct calls (:meth:`rhs`, :meth:`jacobian`, ...) start each block from its last
        solution (extrapolated in time along a trajectory), so results depend on earlier
        calls; :func:`simulate`
        runs on a :meth:`new_run` of its own, which makes every run reproducible.
        """
        self._own.reset()

    @property
    def linear_split(self):
        """The linear/nonlinear split of a model compiled sparse
        (:class:`~lgraph.numerics.linear_split.Split`: the entries of ``A`` and ``B``, the rows
        with a nonlinear remainder), or ``None`` for a dense one."""
        return self._spec.split

    @property
    def jacobian_sparsity(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(rows, cols)`` of the structurally nonzero entries of the Jacobian of a model
        compiled sparse (entries may repeat), or ``None`` (dense)."""
        if not self._spec.split:
            return None
        return jacobian_pattern(self._ns)

    @property
    def jacobian_band(self) -> tuple[int, int] | None:
        """``(ml, mu)``, the lower and upper bandwidth of the Jacobian of a model compiled
        sparse when the band is narrow (at most ``max(4, n_states // 8)`` diagonals: a banded
        LU pays), else ``None``."""
        pattern = self.jacobian_sparsity
        if pattern is None:
            return None
        return narrow_band(*pattern, self.n_states)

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
            from lgraph.numerics.resolve import out_of_range

            # the error path only: which equations hold the number a double cannot
            where = out_of_range(spec.equations.subs(self._values)) if self._values else []
            raise ParameterError([
                f"parameter values of {spec.name!r} give non-finite derived constants; "
                f"check {_fmt(list(self._values), list(self._values.values()))}", *where])
        self._P = np.array(p, dtype=float)
        self._K = np.array(consts, dtype=float)
        upd = dict(zip(spec.parameter_idents, p, strict=True))
        upd.update(zip(spec.constants, consts, strict=True))
        self._ns.update(upd)
        self._vns.update(upd)

    @property
    def derived_constants(self) -> np.ndarray:
        """The parameter-only subexpressions of the generated code (``K`` of
        :meth:`compiled_rhs`), computed once per parameter vector (a copy)."""
        return self._K.copy()

    @property
    def run_constraints(self) -> tuple[Any, ...]:
        """The declared range constraints that depend on a run (states, inputs, time): tuples
        ``(constraint, variable names, numpy function of them)``, built once per compiled
        equations (constant ones were checked when the parameters were given)."""
        from lgraph.numerics.ranges import constraint_functions

        return constraint_functions(self._spec, set(self.parameter_names))

    @property
    def parameters(self) -> dict[str, float]:
        """Current parameter values (a copy)."""
        return dict(self._values)

    @property
    def parameter_vector(self) -> np.ndarray:
        """Parameter values in :attr:`parameter_names` order."""
        return np.array([self._values[n] for n in self._spec.parameters], dtype=float)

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
        checked, problems = parameter_values(given)
        new.update(checked)
        problems += violations(self._spec.equations.constraints, {k: new[k] for k in given
                                                                   if k in new})
        if problems:
            raise ParameterError(problems)
        backend = self._requested if self._backend == "numba" else "python"
        return NumericModel(self._spec, new, _z=self._z0, backend=backend)

    # ------------------------------------------------------------- compilation
    # (names, vector order and equations: ModelLayout, lgraph/numerics/model_layout.py)
    @property
    def source(self) -> str:
        return self._spec.scalar_source

    @property
    def compiled_cache(self) -> dict:
        """A dict shared by every model of one compilation (item 8 of the contract)."""
        return self._spec.cache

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

    # ------------------------------------------------------------- evaluation
    def rhs(self, t: float, x, u=None) -> np.ndarray:
        """State derivatives ``x'`` at ``(t, x, u)``."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        return np.array(self._own.rhs(float(t), xv, uv), dtype=float)

    def jacobian(self, t: float, x, u=None) -> np.ndarray:
        """Analytic ``d x' / d x`` (including ``dz/dx`` of the algebraic blocks)."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        return np.array(self._own.jac(float(t), xv, uv), dtype=float).reshape(
            self.n_states, self.n_states)

    def _derivative(self, key: str):
        fn = self._derived.get(key)
        if fn is None:
            code, consts = derivative_code(self._spec, key)
            ns = dict(self._ns)  # the model's globals; the run state stays in W
            exec(code, ns)
            ns.update(zip(consts, ns[f"_prepare_d_{key}"](self._P.tolist()), strict=True))
            fn = self._derived.setdefault(key, ns[f"_d_{key}"])
        return fn

    def _matrix(self, key: str, t, x, u, rows: int, cols: int) -> np.ndarray:
        M = self._own.call(self._derivative(key), t, x, u, "the linearisation")
        return np.array(M, dtype=float).reshape(rows, cols)

    def derivative_matrix(self, t: float, x, u) -> np.ndarray:
        """``d[x'; y] / d[x, u, u']`` at a point: rows the state derivatives then every output
        (:attr:`outputs` order), columns the states, inputs and input derivatives (``x`` and
        ``u`` vectors in the model's order); through the algebraic blocks. The code is
        generated at the first call, once per compiled equations."""
        n, nu = self.n_states, len(self.inputs) + len(self.input_derivatives)
        M = self._matrix("lin", t, x, u, n + len(self._spec.outputs), n + nu)
        if self._spec.split:  # the generated derivatives are the nonlinear remainder's
            M = M + self._linear_part()
        return M

    def _linear_part(self) -> np.ndarray:
        """``[[A, B], [C, D]]`` of a model compiled sparse, dense, at its parameter values."""
        M = self._derived.get("linear part")
        if M is None:
            from lgraph.numerics.linear_split import linear_matrix

            M = linear_matrix(self._spec.split, self._ns, self._vns, self._P.tolist())
            M = self._derived.setdefault("linear part", M)
        return M

    def _split_arrays(self):
        """A split model's matrices at its parameter values as the numba kernels take them
        (:func:`lgraph.numerics.jit_split.installed`), built at the first compiled run."""
        from lgraph.numerics.jit_split import installed

        return self._derived.get("split arrays") or self._derived.setdefault(
            "split arrays", installed(self._spec, self._ns, self._P.tolist()))

    def algebraic_derivative_matrix(self, t: float, x, u) -> np.ndarray:
        """``dz / d[x, u, u']`` of the algebraic unknowns at a point (see
        :meth:`derivative_matrix`)."""
        n, nu = self.n_states, len(self.inputs) + len(self.input_derivatives)
        return self._matrix("linz", t, x, u, len(self.algebraic), n + nu)

    def algebraic_values(self, t: float, x, u=None) -> dict[str, float]:
        """Solve the algebraic blocks at ``(t, x, u)``."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        return dict(zip(self.algebraic, self._own.zsolve(float(t), xv, uv), strict=True))

    def evaluate(self, t: float, x, u=None) -> dict[str, float]:
        """Every state, algebraic unknown and output (element variable) at one point."""
        xv, uv = self.state_vector(x), self.input_vector(u, t)
        z = self._own.zsolve(float(t), xv, uv)
        out = dict(zip(self.states, xv, strict=True))
        out.update(zip(self.algebraic, z, strict=True))
        y = self.outputs_on_grid(
            np.array([float(t)]), np.array([xv]), np.array([uv]), np.array([z])
        )
        out.update({k: float(v[0]) for k, v in y.items()})
        return out

    def algebraic_on_grid(self, t, X, U, guess=None, *, run: Run | None = None) -> np.ndarray:
        """Algebraic unknowns at every grid point (n_t x n_z) by vectorised Newton.

        ``guess`` (n_t x n_z), e.g. from a :class:`~lgraph.numerics.warmstart.GridRecorder`;
        without it the start is interpolated between scalar solutions at up to 65 points.
        Each iteration works on the points not yet converged; points that do not converge
        are solved one by one (with the scalar solver's fallback), warm-started from ``run``
        (default: the model's own).
        """
        run = self._own if run is None else run
        return solve_on_grid(self._vns, self._spec.block_sizes, run.zsolve, t, X, U, guess)

    def outputs_on_grid(self, t, X, U, Z) -> dict[str, np.ndarray]:
        """Output arrays over a time grid (``X``: n_t x n_x, ``U``: n_t x n_u, ``Z``)."""
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        with np.errstate(all="ignore"):
            vals = self._vns["outputs"](t, np.asarray(X, float).T, np.asarray(U, float).T,
                                        np.asarray(Z, float).T)
        return {
            name: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
            for name, v in zip(self.outputs, vals, strict=True)
        }

    # ------------------------------------------------------------- diagnostics
    def math_error(self, exc: Exception, t, x, u, where: str, *, warm=None) -> NonFiniteError:
        """Turn a math exception of generated code at ``(t, x, u)`` into a
        :class:`NonFiniteError` naming the point (and, given a run's warm starts ``warm``, the
        last algebraic solution); ``where``: e.g. ``"the right-hand side"``."""
        return diagnose.math_error(self, exc, t, x, u, where, warm)

    # ------------------------------------------------------------- integrator plumbing
    def ode_functions(self, inputs: InputSet, recorder=None):
        """``(fun(t, y), jac(t, y))`` for any integrator on the model's own run (``y`` a
        numpy array); a :meth:`new_run` has its own (see item 7 of the contract).

        ``recorder``: a :class:`~lgraph.numerics.warmstart.GridRecorder` that ``fun`` feeds.
        """
        return self._own.ode_functions(inputs, recorder)

    def compiled_rhs(self):
        """The numba-compiled right-hand side ``rhs(t, x, u, P, K, W, F) -> status`` (compiled
        once per compiled equations, at the first call), or ``None`` for the Python backend.
        With backend ``"auto"``, a model numba cannot compile switches to Python with a
        warning."""
        if self._backend != "numba":
            return None
        try:
            return jit.jit_rhs(self._spec)
        except CompileError as exc:
            if self._requested != "auto":
                raise
            warnings.warn(f"{exc}; simulating {self.name!r} with the Python right-hand side",
                          RuntimeWarning, stacklevel=3)
            self._backend = "python"
            return None

    def compiled_jac(self):
        """The numba-compiled Jacobian ``jac(t, x, u, P, K, W, J) -> status`` (fills the
        n x n ``J``), or ``None`` for the Python backend or where numba cannot compile it
        (the integrators then use the Python Jacobian: :func:`jit.jit_jac_or_none`)."""
        if self._backend != "numba" or self.compiled_rhs() is None:
            return None
        return jit.jit_jac_or_none(self._spec)

    def c_source(self):
        """The C99 flavour of the model's code (:func:`lgraph.numerics.ccode.c_source`)."""
        from lgraph.numerics.ccode import c_source

        return c_source(self._spec, self._new_run().W)


def _restore(spec, values, z, backend) -> NumericModel:
    """Unpickle a :class:`NumericModel`."""
    return NumericModel(spec, values, _z=z, backend=backend)


def _initial_z(spec, guess) -> list[float]:
    """The starting values of the algebraic unknowns (block order; 0 where not guessed)."""
    guess = dict(guess or {})
    unknown = sorted(set(guess) - set(spec.algebraic))
    if unknown:
        raise ParameterError(
            f"algebraic_guess names {', '.join(unknown)}, which are not algebraic unknowns "
            f"(they are {', '.join(spec.algebraic) or 'none'})"
        )
    return [float(guess.get(name, 0.0)) for name in spec.algebraic]

