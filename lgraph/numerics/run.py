"""A run of a compiled model: its own warm starts, and the model's functions on plain vectors.

The generated functions of a :class:`~lgraph.numerics.NumericModel` keep no state. The one
thing that changes along a run, the algebraic blocks' warm starts (each block's last solution,
the time it was found at and its slope in time, from which the next Newton iteration starts),
is the vector ``W`` that every block-solving function takes as its last argument, in both
flavours of generated code (layout :class:`~lgraph.numerics.warmcode.WarmLayout`). A
:class:`Run` owns one ``W``: a Python list for the generated Python code, a float64 array for
the numba-compiled right-hand side. When the compiled code hands a call to Python (a fallback
solve, a non-finite value) or a Python function runs, the call gets a list copy of the array
and writes it back, so both continue from the same solutions; nothing else is synchronised.

Several runs of one model are independent: threads may each drive their own.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["MATH_ERRORS", "Run"]

#: Exceptions that generated code raises for non-finite arithmetic.
MATH_ERRORS = (ArithmeticError, ValueError)


def _plain(v) -> list[float]:
    """A list of Python floats (generated code must not see numpy scalars: they do not raise
    on a division by zero)."""
    return v if isinstance(v, list) else np.asarray(v, dtype=float).ravel().tolist()


class Run:
    """One run of a compiled model: its warm starts and the model's functions on vectors.

    Created by :meth:`NumericModel.new_run <lgraph.numerics.NumericModel.new_run>`. Methods
    take plain vectors in the model's order (states ``x``; inputs then input derivatives
    ``u``), without names or checks: they are what integrators and solvers call in their
    inner loops. Math errors and non-finite values raise
    :class:`~lgraph.numerics.errors.NonFiniteError` naming the time, states and inputs.

    Attributes
    ----------
    model : NumericModel
        The model this run evaluates (its parameter values).
    W : list or numpy.ndarray
        The warm starts (a list for the Python backend, a float64 array for numba).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.numerics import compile
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> run = compile(g.formulate(), {"R": 1e3, "C": 1e-6}).new_run()
    >>> round(run.rhs(0.0, [0.0], [1.0])[0], 9)  # V_s = 1 V into 1 uF through 1 kOhm
    1000.0
    """

    def __init__(self, model, functions: tuple[Callable, Callable, Callable], start: Sequence,
                 n_unknowns: int, n_blocks: int, *, array: bool = False,
                 sparse_jac: Callable | None = None):
        self.model = model
        self._rhs, self._jac, self._zsolve = functions
        # a split model (linear part A x + B u in scipy.sparse): its rhs takes arrays, and
        # its Jacobian for the integrators is a sparse matrix
        self._sjac = sparse_jac
        self._start = [float(v) for v in start]
        self._nz, self._nb = n_unknowns, n_blocks
        self._array = bool(array)
        self.W: Any = np.array(self._start, dtype=float) if array else list(self._start)

    def reset(self) -> None:
        """Back to the initial guess, with no slope information."""
        self.W[:] = self._start

    def warm_values(self) -> tuple[list[float], list[float]]:
        """``(values, slopes)`` of every algebraic unknown, in block order (the guesses a
        :class:`~lgraph.numerics.warmstart.GridRecorder` records along a run)."""
        W, n, nb = self.W, self._nz, self._nb
        if self._array:
            return W[:n].tolist(), W[n + nb: 2 * n + nb].tolist()
        return W[:n], W[n + nb: 2 * n + nb]

    def _call(self, fn: Callable, t: float, x: list, u: list):
        W = self.W
        if not self._array:
            return fn(t, x, u, W)
        w = W.tolist()
        out = fn(t, x, u, w)
        W[:] = w
        return out

    def call(self, fn: Callable, t: float, x, u, where: str):
        """``fn(t, x, u, W)`` with this run's warm starts: any generated function that solves
        the blocks (the model's derivative functions too); a math error becomes the model's
        :class:`~lgraph.numerics.errors.NonFiniteError` naming ``where``."""
        x, u = _plain(x), _plain(u)
        try:
            return self._call(fn, float(t), x, u)
        except MATH_ERRORS as exc:
            raise self.model.math_error(exc, t, x, u, where, warm=self.W) from exc

    def rhs(self, t: float, x, u) -> list[float]:
        """State derivatives ``x'`` (the algebraic blocks solved inside)."""
        return self.call(self._rhs, t, x, u, "the right-hand side")

    def jac(self, t: float, x, u) -> list[list[float]]:
        """``dx'/dx`` (rows: derivatives, columns: states), analytic."""
        return self.call(self._jac, t, x, u, "the Jacobian")

    def jac_sparse(self, t: float, x, u):
        """``dx'/dx`` as a ``scipy.sparse.csr_array`` (the model's linear part ``A`` plus the
        nonlinear remainder's entries) for a model compiled sparse
        (:attr:`NumericModel.linear_split <lgraph.numerics.NumericModel.linear_split>`),
        else ``None``."""
        if self._sjac is None:
            return None
        return self.call(self._sjac, t, x, u, "the Jacobian")

    def zsolve(self, t: float, x, u) -> list[float]:
        """The algebraic unknowns (in :attr:`NumericModel.algebraic` order)."""
        return self.call(self._zsolve, t, x, u, "the algebraic blocks")

    def algebraic_on_grid(self, t, X, U, guess=None) -> np.ndarray:
        """:meth:`NumericModel.algebraic_on_grid` with this run's warm starts for the points
        solved one by one."""
        return self.model.algebraic_on_grid(t, X, U, guess, run=self)

    def ode_functions(self, inputs, recorder=None, *, reuse: bool = False
                      ) -> tuple[Callable, Callable]:
        """``(fun(t, y), jac(t, y))`` for any integrator (``y`` a numpy array), with the
        model's backend for ``fun`` (and ``jac``). For a model compiled sparse, ``fun`` takes
        ``y`` as it is (no list round trip) and ``jac`` returns a ``scipy.sparse.csr_array``.

        ``inputs``: an :class:`~lgraph.numerics.signals.InputSet` of the model;
        ``recorder``: a :class:`~lgraph.numerics.warmstart.GridRecorder` that ``fun`` feeds;
        ``reuse``: the numba functions return the same output array at every call (for an
        integrator that copies each result before the next call, as odeint does).
        """
        jit = self.model.compiled_rhs() if self._array else None
        if self._array and jit is None:  # numba could not compile: the Python code, a list
            self.W, self._array = self.W.tolist(), False
        U = inputs.constant
        if U is not None:
            def vec(t):
                return U
        else:
            vec = inputs.vector
        if self._sjac is not None:  # a split model: the kernels of jit_split when compiled
            fun, dfun = self._split_functions(vec, None if jit else recorder)
            if jit is None:
                return fun, dfun
            from lgraph.numerics.jit_split import ode_functions

            return ode_functions(self.model, self.model._split_arrays(), jit,
                                 self.model.compiled_jac(), self.W, U, vec, recorder, reuse,
                                 fun, dfun)
        python_rhs, dfun_py = self._python_calls(vec)
        if jit is None:
            return self._python_rhs(vec, recorder), dfun_py
        return self._jit_functions(jit, U, vec, recorder, reuse, python_rhs, dfun_py)

    def _python_calls(self, vec) -> tuple[Callable, Callable]:
        """``(rhs(t, y), jac(t, y))`` through the Python code (the fallback of the compiled
        functions, and the Jacobian where none is compiled)."""
        rhs, jac = self._rhs, self._jac
        err = self.model.math_error
        call = self._call

        def dfun_py(t, y):
            x = y.tolist()
            try:
                return call(jac, t, x, vec(t))
            except MATH_ERRORS as exc:
                raise err(exc, t, x, vec(t), "the Jacobian", warm=self.W) from exc

        def python_rhs(t, y):
            x = y.tolist()
            try:
                return call(rhs, t, x, vec(t))
            except MATH_ERRORS as exc:
                raise err(exc, t, x, vec(t), "the right-hand side", warm=self.W) from exc

        return python_rhs, dfun_py

    def _python_rhs(self, vec, recorder) -> Callable:
        """:meth:`ode_functions`' ``fun`` in Python (feeding ``recorder`` if there is one)."""
        rhs, W = self._rhs, self.W
        err = self.model.math_error
        if recorder is None:
            def fun_plain(t, y):  # python_rhs written out: one call less on the hot path
                try:
                    return rhs(t, y.tolist(), vec(t), W)
                except MATH_ERRORS as exc:
                    raise err(exc, t, y.tolist(), vec(t), "the right-hand side",
                              warm=W) from exc

            return fun_plain

        def fun(t, y):
            try:
                f = rhs(t, y.tolist(), vec(t), W)
            except MATH_ERRORS as exc:
                raise err(exc, t, y.tolist(), vec(t), "the right-hand side",
                          warm=W) from exc
            if t >= recorder.next:
                recorder.take(t)
            return f

        return fun

    def _jit_functions(self, jit, U, vec, recorder, reuse: bool, python_rhs: Callable,
                       dfun_py: Callable) -> tuple[Callable, Callable]:
        """:meth:`ode_functions` with the numba kernels (Python's turn on a nonzero status)."""
        W = self.W
        rec_next = recorder is not None
        P = np.asarray(self.model.parameter_vector, dtype=float)
        K = np.asarray(self.model.derived_constants, dtype=float)
        n = self.model.n_states
        Uc = None if U is None else np.asarray(U, dtype=float)

        jjac = self.model.compiled_jac()
        if reuse:
            out_f, out_j = np.empty(n), np.empty((n, n))

            def empty(shape):
                return out_f if shape == n else out_j
        else:
            empty = np.empty
        if Uc is not None and not rec_next:
            def fun_jit(t, y):  # the hot path: constant inputs, no recorder
                F = empty(n)
                try:
                    status = jit(t, y, Uc, P, K, W, F)
                except MATH_ERRORS:
                    status = -1
                return python_rhs(t, y) if status else F
        else:
            def fun_jit(t, y):
                F = empty(n)
                u = Uc if Uc is not None else np.asarray(vec(t), dtype=float)
                try:
                    status = jit(t, y, u, P, K, W, F)
                except MATH_ERRORS:  # a domain or range error where Python raises too
                    status = -1
                if status:  # a fallback solve, a non-finite value or an error: Python's turn
                    F = python_rhs(t, y)
                if rec_next and t >= recorder.next:
                    recorder.take(t)
                return F

        if jjac is None:
            return fun_jit, dfun_py

        def dfun_jit(t, y):
            J = empty((n, n))
            u = Uc if Uc is not None else np.asarray(vec(t), dtype=float)
            try:
                status = jjac(t, y, u, P, K, W, J)
            except MATH_ERRORS:
                status = -1
            return dfun_py(t, y) if status else J

        return fun_jit, dfun_jit

    def _split_functions(self, vec, recorder) -> tuple[Callable, Callable]:
        """:meth:`ode_functions` of a split model in Python: arrays in, the sparse Jacobian
        (with the numba backend, the calls the compiled kernels hand to Python)."""
        rhs, sjac, W = self._rhs, self._sjac, self.W
        err = self.model.math_error
        call = self._call if self._array else (lambda fn, t, x, u: fn(t, x, u, W))

        def fun(t, y):
            try:
                f = call(rhs, t, y, vec(t))
            except MATH_ERRORS as exc:
                raise err(exc, t, y.tolist(), vec(t), "the right-hand side",
                          warm=self.W) from exc
            if recorder is not None and t >= recorder.next:
                recorder.take(t)
            return f

        def jac(t, y):
            try:
                return call(sjac, t, y, vec(t))
            except MATH_ERRORS as exc:
                raise err(exc, t, y.tolist(), vec(t), "the Jacobian", warm=self.W) from exc

        return fun, jac
