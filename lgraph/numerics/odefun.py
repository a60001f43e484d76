"""Integrator plumbing: ``fun(t, y)`` and ``jac(t, y)`` for a model and a set of inputs.

Two right-hand sides exist for a model: the generated Python code (backend ``"python"``) and,
with backend ``"numba"``, its compiled flavour (:mod:`lgraph.numerics.jit`). The compiled one
keeps the algebraic blocks' warm starts in an array; whenever it hands a call over to Python
(a fallback solve, a non-finite value) or the Python Jacobian runs, the warm starts are copied
across so both sides continue from the same solutions.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["WarmStarts", "ode_functions"]

#: Exceptions that generated code raises for non-finite arithmetic.
MATH_ERRORS = (ArithmeticError, ValueError)


class WarmStarts:
    """The algebraic blocks' warm starts of one model, in the Python namespace (``_Z``,
    ``_ZT``, ``_ZS``, ``_ZH``) and, for the numba backend, in the array :attr:`W`."""

    def __init__(self, ns: dict, start: list, layout=None):
        self.ns = ns
        self.start = [list(b) if isinstance(b, list) else b for b in start]
        self.layout = layout
        self.W = None if layout is None else np.zeros(layout.size)
        self.reset()

    def reset(self) -> None:
        """Back to the initial guess, with no slope information."""
        ns, start = self.ns, self.start
        ns["_Z"][:] = [list(b) if isinstance(b, list) else b for b in start]
        ns["_ZT"][:] = [math.nan] * len(start)
        ns["_ZS"][:] = [[0.0] * len(b) if isinstance(b, list) else 0.0 for b in start]
        ns["_ZH"][:] = [0.0] * len(start)
        self.to_array()

    def flat(self) -> tuple[list[float], list[float]]:
        """``(values, slopes)`` of every unknown, in block order (for output-grid guesses)."""
        if self.W is not None:
            n = self.layout.n_unknowns
            nb = self.layout.n_blocks
            return self.W[:n].tolist(), self.W[n + nb: 2 * n + nb].tolist()
        ns = self.ns
        return _flat(ns["_Z"]), _flat(ns["_ZS"])

    def to_array(self) -> None:
        """Python namespace -> array."""
        if self.W is None:
            return
        ns, lay, W = self.ns, self.layout, self.W
        n, nb = lay.n_unknowns, lay.n_blocks
        W[:n] = _flat(ns["_Z"])
        W[n: n + nb] = ns["_ZT"]
        W[n + nb: 2 * n + nb] = _flat(ns["_ZS"])
        W[2 * n + nb:] = ns["_ZH"]

    def to_namespace(self) -> None:
        """Array -> Python namespace."""
        if self.W is None:
            return
        ns, lay, W = self.ns, self.layout, self.W
        n, nb = lay.n_unknowns, lay.n_blocks
        z, zs = W[:n].tolist(), W[n + nb: 2 * n + nb].tolist()
        ends = [*lay.offsets[1:], n] if lay.offsets else []
        for b, (lo, hi) in enumerate(zip(lay.offsets, ends, strict=True)):
            ns["_Z"][b] = z[lo] if hi - lo == 1 else z[lo:hi]
            ns["_ZS"][b] = zs[lo] if hi - lo == 1 else zs[lo:hi]
        ns["_ZT"][:] = W[n: n + nb].tolist()
        ns["_ZH"][:] = W[2 * n + nb:].tolist()


def _flat(blocks) -> list[float]:
    return [v for b in blocks for v in (b if isinstance(b, list) else (b,))]


def ode_functions(model, inputs, recorder=None, warm: WarmStarts | None = None, jit=None):
    """``(fun(t, y), jac(t, y))`` for any integrator; ``y`` a numpy array.

    ``recorder``: a :class:`~lgraph.numerics.warmstart.GridRecorder` fed by ``fun``;
    ``jit``: the compiled right-hand side (with ``warm``), else the Python one is used.
    """
    rhs = model._rhs
    jac = model._ns.get("_sjac", model._jac)  # sparse for a split model (linear_split)
    err = model.math_error
    U = inputs.constant
    if U is not None:
        def vec(t):
            return U
    else:
        vec = inputs.vector
    rec_next = recorder is not None

    def dfun_py(t, y):
        try:
            return jac(t, y.tolist(), vec(t))
        except MATH_ERRORS as exc:
            raise err(exc, t, y.tolist(), vec(t), "the Jacobian") from exc

    def python_rhs(t, y):
        try:
            return rhs(t, y.tolist(), vec(t))
        except MATH_ERRORS as exc:
            raise err(exc, t, y.tolist(), vec(t), "the right-hand side") from exc

    if jit is None:
        if not rec_next:
            return python_rhs, dfun_py

        def fun(t, y):  # python_rhs written out: one call less on the hot path
            try:
                f = rhs(t, y.tolist(), vec(t))
            except MATH_ERRORS as exc:
                raise err(exc, t, y.tolist(), vec(t), "the right-hand side") from exc
            if t >= recorder.next:
                recorder.take(t)
            return f

        return fun, dfun_py

    P, K, W = model._P, model._K, warm.W
    n = model.n_states
    Uc = None if U is None else np.asarray(U, dtype=float)

    def fun(t, y):
        F = np.empty(n)
        u = Uc if Uc is not None else np.asarray(vec(t), dtype=float)
        try:
            status = jit(t, y, u, P, K, W, F)
        except MATH_ERRORS:  # a domain or range error where Python raises too
            status = -1
        if status:  # a fallback solve, a non-finite value or an error: Python's turn
            warm.to_namespace()
            F = python_rhs(t, y)
            warm.to_array()
        if rec_next and t >= recorder.next:
            recorder.take(t)
        return F

    def dfun(t, y):
        warm.to_namespace()
        J = dfun_py(t, y)
        warm.to_array()
        return J

    return fun, dfun
