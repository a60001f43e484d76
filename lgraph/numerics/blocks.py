"""Run-time support for algebraic blocks: small dense solves and the robust fallbacks.

The generated right-hand side solves each block with a few Newton iterations warm-started
from the block's previous solution. When Newton fails (no convergence in ``MAXIT`` iterations,
a zero derivative, a math domain error) the generated code calls :meth:`BlockSolver.fallback`:

- scalar blocks (the servovalve bridge nodes): the root is bracketed by stepping away from the
  warm start in the downhill direction with doubling steps, then refined by Brent's method (the
  residual of a monotone law has exactly one sign change, so this cannot miss it);
- larger blocks: Newton with a backtracking line search on the scaled residual norm, then MINPACK
  ``hybr`` (``scipy.optimize.root``).

If that fails too, :class:`~lgraph.numerics.errors.ConvergenceError` names the block, its
unknowns and elements, the time and the states.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from lgraph.numerics.errors import ConvergenceError, NonFiniteError

__all__ = ["RECOVER", "BlockInfo", "BlockSolver", "NotConverged", "lsolve", "lsolve_m"]


class NotConverged(Exception):
    """Raised inside generated code when Newton runs out of iterations."""


#: Exceptions after which generated Newton code calls the fallback.
RECOVER = (ArithmeticError, ValueError, NotConverged)


def _factor(a: list[list[float]]) -> tuple[list[list[float]], list[int]]:
    n = len(a)
    a = [list(map(float, r)) for r in a]
    perm = list(range(n))
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(a[i][k]))
        piv = a[p][k]
        if piv == 0.0 or piv != piv or abs(piv) == math.inf:
            raise ZeroDivisionError("singular block Jacobian")
        if p != k:
            a[k], a[p] = a[p], a[k]
            perm[k], perm[p] = perm[p], perm[k]
        for i in range(k + 1, n):
            f = a[i][k] / piv
            if f != 0.0:
                ai, ak = a[i], a[k]
                ai[k] = f
                for j in range(k + 1, n):
                    ai[j] -= f * ak[j]
            else:
                a[i][k] = 0.0
    return a, perm


def _solve_factored(lu, perm, b: Sequence[float]) -> list[float]:
    n = len(lu)
    y = [float(b[perm[i]]) for i in range(n)]
    for i in range(n):
        row = lu[i]
        s = y[i]
        for j in range(i):
            s -= row[j] * y[j]
        y[i] = s
    for i in range(n - 1, -1, -1):
        row = lu[i]
        s = y[i]
        for j in range(i + 1, n):
            s -= row[j] * y[j]
        y[i] = s / row[i]
    return y


def lsolve(a: list[list[float]], b: Sequence[float]) -> list[float]:
    """Solve ``a x = b`` (small dense, partial pivoting); ``ZeroDivisionError`` if singular."""
    lu, perm = _factor(a)
    return _solve_factored(lu, perm, b)


def lsolve_m(a: list[list[float]], m: list[list[float]]) -> list[float]:
    """Solve ``a X = m`` for a matrix ``m``; return ``X`` flattened row-major."""
    lu, perm = _factor(a)
    cols = len(m[0]) if m else 0
    sol = [_solve_factored(lu, perm, [row[j] for row in m]) for j in range(cols)]
    return [sol[j][i] for i in range(len(a)) for j in range(cols)]


class BlockInfo:
    """What an error message says about a block."""

    def __init__(self, index: int, unknowns: Sequence[str], elements: Sequence[str]):
        self.index = index
        self.unknowns = tuple(unknowns)
        self.elements = tuple(elements)

    def describe(self) -> str:
        els = f"; elements {', '.join(self.elements)}" if self.elements else ""
        return f"algebraic block {self.index} (unknowns {', '.join(self.unknowns)}{els})"


class BlockSolver:
    """Fallback solver bound to one model namespace.

    Parameters
    ----------
    namespace : dict
        The generated module's globals (the ``_g<b>`` and ``_r<b>`` residual functions).
    blocks : sequence of BlockInfo
    state_names : sequence of str
        For error messages.
    offsets : sequence of int
        Where block ``b``'s unknowns start in the warm-start vector ``W`` of a run.
    """

    def __init__(
        self, namespace: dict, blocks: Sequence[BlockInfo], state_names: Sequence[str],
        offsets: Sequence[int] = (),
    ):
        self.ns = namespace
        self.blocks = list(blocks)
        self.state_names = list(state_names)
        self.offsets = list(offsets)
        self.calls = 0
        #: the solver of the model a run was copied from (it counts the run's calls too)
        self.parent: BlockSolver | None = None

    # ---------------------------------------------------------------- entry point
    def fallback(self, b: int, t: float, x, u, zp, W):
        """Solve block ``b`` robustly, starting from its warm start in ``W``; return its
        unknown (scalar) or list of unknowns."""
        self.calls += 1
        if self.parent is not None:
            self.parent.calls += 1
        g: Callable = self.ns[f"_g{b}"]
        info = self.blocks[b]
        n = len(info.unknowns)
        lo = self.offsets[b]
        warm = [float(w) if math.isfinite(w) else 0.0 for w in W[lo: lo + n]]

        def evaluate(z):
            try:
                out = g(z, t, x, u, zp)
            except (ArithmeticError, ValueError):
                return None
            r = out[:n]
            jac = [out[n + i * n : n + (i + 1) * n] for i in range(n)]
            sc = out[n + n * n :]
            return r, jac, sc

        if n == 1:
            res: Callable = self.ns[f"_r{b}"]

            def residual(z: float) -> float:
                try:
                    return res([z], t, x, u, zp)[0]
                except (ArithmeticError, ValueError):
                    return math.nan

            return self._scalar(evaluate, residual, warm[0], t, x, info)
        return self._vector(evaluate, warm, t, x, info)

    # ---------------------------------------------------------------- scalar
    def _scalar(self, evaluate, f, z0: float, t, x, info: BlockInfo) -> float:
        r0 = f(z0)
        if r0 == 0.0:
            return z0
        if not math.isfinite(r0):
            z0 = 0.0
            r0 = f(z0)
            if not math.isfinite(r0):
                self._nonfinite(info, t, x, z0, r0)
        got = evaluate([z0])
        d0 = got[1][0][0] if got else math.nan
        if math.isfinite(d0) and d0 != 0.0:
            h = abs(r0 / d0)
            directions = [-math.copysign(1.0, r0 / d0), math.copysign(1.0, r0 / d0)]
        else:
            h = 0.0
            directions = [1.0, -1.0]
        h = max(h, 1e-9 * abs(z0), 1e-300)
        for direction in directions:
            a, fa = z0, r0
            step = h
            for _ in range(2100):
                bz = z0 + direction * step
                fb = f(bz)
                if not math.isfinite(fb):
                    break
                if fb == 0.0:
                    return bz
                if (fa < 0.0) != (fb < 0.0):
                    return self._brent(f, a, bz, fa, fb, t, x, info)
                a, fa = bz, fb
                step *= 2.0
                if abs(step) > 1e300:
                    break
        raise ConvergenceError(
            [
                f"{info.describe()} has no root near {z0:.6g} at t = {t:.9g}: the residual "
                f"keeps the sign of {r0:.6g} in both directions",
                "states: " + _fmt_states(self.state_names, x),
                "check the parameter values and signs of the elements' laws; a block law "
                "should be monotone in its unknown (an orifice, a pipe, a valve land)",
            ],
            time=t,
            variables=dict(zip(self.state_names, x, strict=False)),
        )

    def _brent(self, f, a, b, fa, fb, t, x, info) -> float:
        from scipy.optimize import brentq

        lo, hi = (a, b) if a < b else (b, a)
        try:
            return brentq(f, lo, hi, xtol=1e-300, rtol=4 * 2.220446049250313e-16, maxiter=500)
        except (RuntimeError, ValueError) as exc:  # scipy: "Failed to converge", NaN inside
            raise ConvergenceError(
                [
                    f"{info.describe()}: the bracketing solver found no root in "
                    f"[{lo:.6g}, {hi:.6g}] at t = {t:.9g} ({exc}); the residual changes sign "
                    "there but is discontinuous or not finite inside",
                    "states: " + _fmt_states(self.state_names, x),
                    "check the laws of the block's elements (a jump, a division by zero, a "
                    "root of a negative number)",
                ],
                time=t,
                variables=dict(zip(self.state_names, x, strict=False)),
            ) from None

    # ---------------------------------------------------------------- vector
    def _vector(self, evaluate, z0: list[float], t, x, info: BlockInfo) -> list[float]:
        z = list(z0)
        got = evaluate(z)
        if got is None:
            z = [0.0] * len(z)
            got = evaluate(z)
            if got is None:
                self._nonfinite(info, t, x, z, None)
        for _ in range(100):
            r, jac, sc = got
            norm = _scaled_norm(r, sc)
            if norm <= 1e-13:
                return z
            try:
                step = lsolve(jac, r)
            except ZeroDivisionError:
                break
            lam = 1.0
            while lam > 1e-10:
                trial = [zi - lam * si for zi, si in zip(z, step, strict=True)]
                tg = evaluate(trial)
                if tg is not None and _scaled_norm(tg[0], tg[2]) < norm:
                    z, got = trial, tg
                    break
                lam *= 0.5
            else:
                break
            rel = (abs(s) * lam / (abs(zi) + 1e-300) for s, zi in zip(step, z, strict=True))
            if max(rel) < 1e-13:
                return z
        return self._hybr(evaluate, z, t, x, info)

    def _hybr(self, evaluate, z, t, x, info) -> list[float]:
        import numpy as np
        from scipy.optimize import root

        def fun(v):
            got = evaluate(list(v))
            if got is None:
                return np.full(len(v), np.nan), np.full((len(v), len(v)), np.nan)
            return np.array(got[0]), np.array(got[1])

        sol = root(fun, np.array(z), jac=True, method="hybr", options={"xtol": 1e-13})
        if sol.success and np.all(np.isfinite(sol.x)):
            return [float(v) for v in sol.x]
        raise ConvergenceError(
            [
                f"{info.describe()} did not converge at t = {t:.9g} ({sol.message.strip()})",
                "last iterate: "
                + ", ".join(f"{n} = {v:.6g}" for n, v in zip(info.unknowns, sol.x, strict=True)),
                "states: " + _fmt_states(self.state_names, x),
                "check parameter values; give a better starting guess with "
                "compile(..., algebraic_guess={...})",
            ],
            time=t,
            variables=dict(zip(self.state_names, x, strict=False)),
        )

    def _nonfinite(self, info, t, x, z, r):
        raise NonFiniteError(
            [
                f"{info.describe()}: its residual is not finite at t = {t:.9g} "
                f"(unknowns {z}, residual {r})",
                "states: " + _fmt_states(self.state_names, x),
            ],
            time=t,
            variables=dict(zip(self.state_names, x, strict=False)),
        )


def _scaled_norm(r, sc) -> float:
    return max((abs(ri) / (abs(si) + 1e-300) for ri, si in zip(r, sc, strict=True)), default=0.0)


def _fmt_states(names, x) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, x, strict=False))
