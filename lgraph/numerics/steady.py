"""``steady_state(model, inputs)``: operating points, numerically (issue 3, item 4).

Solves ``f(x, u) = 0`` for constant inputs (``u' = 0``) with the model's analytic Jacobian:

1. Newton with a minimum-norm step (least squares on column-scaled ``J``), damped by the
   affine-invariant natural monotonicity test (no residual weights to choose: the test compares
   Newton corrections ``J^+ f`` measured in state units);
2. if Newton stalls, pseudo-transient continuation (implicit Euler with a step that grows as
   the residual falls, Kelley and Keyes 1998): it follows the physical transient towards a stable
   equilibrium, then Newton polishes.

States that the equilibrium does not determine (a free piston position ``x_p`` when the piston
stands still; any pure integrator) keep their starting value; they are reported in
``OperatingPoint.undetermined``. Pass ``x_guess`` to choose them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .errors import ConvergenceError, NonFiniteError
from .model import MATH_ERRORS, NumericModel
from .signals import InputSet

__all__ = ["OperatingPoint", "steady_state"]


@dataclass(frozen=True)
class OperatingPoint:
    """An equilibrium of a model.

    Attributes
    ----------
    x : dict
        State values by name.
    u : dict
        Input values by name (input derivatives are zero).
    values : dict
        Every state, algebraic unknown and element variable at the point.
    residual : dict
        ``x'`` at the point (zero to solver tolerance), by state.
    undetermined : tuple of str
        States the equilibrium leaves free (kept at their guess).
    iterations : int
    method : str
        ``"newton"`` or ``"pseudo-transient"``.
    """

    x: dict[str, float]
    u: dict[str, float]
    values: dict[str, float] = field(repr=False)
    residual: dict[str, float] = field(repr=False)
    undetermined: tuple[str, ...] = ()
    iterations: int = 0
    method: str = "newton"
    t: float = 0.0

    def __getitem__(self, name: str) -> float:
        if name in self.values:
            return self.values[name]
        if name in self.u:
            return self.u[name]
        raise KeyError(f"no variable {name!r} at this operating point")

    @property
    def x_vector(self) -> np.ndarray:
        return np.array(list(self.x.values()), dtype=float)

    def __repr__(self) -> str:
        xs = ", ".join(f"{k}={v:.6g}" for k, v in self.x.items())
        und = f"; undetermined: {', '.join(self.undetermined)}" if self.undetermined else ""
        return f"<OperatingPoint {xs}{und}>"


def _input_values(model: NumericModel, inputs, t: float) -> list[float]:
    inp = InputSet(model, inputs)
    vec = list(inp.vector(t))
    for i in range(len(model.inputs), len(vec)):
        vec[i] = 0.0  # constant inputs at an equilibrium
    return vec


class _Problem:
    def __init__(self, model: NumericModel, t: float, u: list[float]):
        self.model, self.t, self.u = model, t, u
        self.nf = 0

    def f(self, x: np.ndarray) -> np.ndarray | None:
        self.nf += 1
        try:
            v = np.array(self.model._rhs(self.t, x.tolist(), self.u), dtype=float)
        except (*MATH_ERRORS, NonFiniteError):
            return None
        return v if np.all(np.isfinite(v)) else None

    def J(self, x: np.ndarray) -> np.ndarray | None:
        try:
            v = np.array(self.model._jac(self.t, x.tolist(), self.u), dtype=float)
        except (*MATH_ERRORS, NonFiniteError):
            return None
        return v if np.all(np.isfinite(v)) else None


def _lstsq_step(J: np.ndarray, f: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
    """Minimum-norm least-squares Newton correction on the ``free`` states (others 0)."""
    Jf = J if free is None else J[:, free]
    col = np.linalg.norm(Jf, axis=0)
    col[col == 0.0] = 1.0
    step, *_ = np.linalg.lstsq(Jf / col, f, rcond=1e-13)
    if free is None:
        return step / col
    out = np.zeros(J.shape[1])
    out[free] = step / col
    return out


def _converged(dx: np.ndarray, x: np.ndarray, rtol: float, atol: np.ndarray) -> bool:
    return bool(np.all(np.abs(dx) <= rtol * np.abs(x) + atol))


def _newton(p: _Problem, x: np.ndarray, rtol, atol, max_iter, free=None
            ) -> tuple[np.ndarray, bool, int]:
    f = p.f(x)
    if f is None:
        return x, False, 0
    for k in range(1, max_iter + 1):
        J = p.J(x)
        if J is None:
            return x, False, k
        dx = _lstsq_step(J, f, free)
        if not np.all(np.isfinite(dx)):
            return x, False, k
        if _converged(dx, x, rtol, atol):
            return x - dx, True, k
        norm0 = np.linalg.norm(dx / (np.abs(x) + atol + np.abs(dx)))
        lam = 1.0
        while lam >= 1e-6:
            xt = x - lam * dx
            ft = p.f(xt)
            if ft is not None:
                dxt = _lstsq_step(J, ft, free)
                norm1 = np.linalg.norm(dxt / (np.abs(x) + atol + np.abs(dx)))
                if norm1 <= (1.0 - lam / 4.0) * norm0 or norm1 < 1e-14:
                    break
            lam *= 0.5
        else:
            return x, False, k
        x, f = xt, ft
    return x, False, max_iter


def _pseudo_transient(p: _Problem, x: np.ndarray, rtol, atol, max_iter, free
                      ) -> tuple[np.ndarray, bool, int]:
    f = p.f(x)
    if f is None:
        return x, False, 0
    J = p.J(x)
    if J is None:
        return x, False, 0
    Jff = J[np.ix_(free, free)]
    lam = np.max(np.abs(np.linalg.eigvals(Jff))) if Jff.size else 1.0
    h = 1.0 / max(lam, 1e-12)  # start with the fastest time scale
    n = len(free)
    w = (np.abs(x) + atol)[free]

    def norm(v):
        return float(np.linalg.norm(v[free] / w))

    fn = norm(f)
    for k in range(1, max_iter + 1):
        J = p.J(x)
        if J is None:
            return x, False, k
        dx = np.zeros_like(x)
        try:
            dx[free] = np.linalg.solve(np.eye(n) / h - J[np.ix_(free, free)], f[free])
        except np.linalg.LinAlgError:
            h *= 0.1
            continue
        xt = x + dx
        ft = p.f(xt)
        if ft is None:
            h *= 0.1
            continue
        x, f = xt, ft
        w = (np.abs(x) + atol)[free]
        fn_new = norm(f)
        h = min(h * max(0.1, min(fn / max(fn_new, 1e-300), 1e3)), 1e12)
        fn = fn_new
        if h >= 1e6 or _converged(dx, x, 1e-3, atol * 1e3):
            xn, ok, kn = _newton(p, x, rtol, atol, 30, free)
            if ok:
                return xn, True, k + kn
    return x, False, max_iter


def steady_state(
    model: NumericModel,
    inputs: Mapping | None = None,
    *,
    x_guess=None,
    t: float = 0.0,
    rtol: float = 1e-10,
    atol: float | np.ndarray = 1e-12,
    max_iter: int = 100,
    hold=None,
) -> OperatingPoint:
    """Find an equilibrium ``f(x, u) = 0`` for constant inputs.

    Parameters
    ----------
    model : NumericModel
    inputs : mapping, optional
        Input values (numbers, or signals evaluated at ``t``); every input is required.
    x_guess : sequence or mapping, optional
        Starting point (by value or by name; others 0). Undetermined states keep it.
    t : float
        Time at which time-dependent terms are evaluated.
    rtol, atol : float
        Convergence: every Newton correction below ``rtol*|x| + atol``.
    max_iter : int
        Newton iterations (the pseudo-transient phase gets ten times as many).
    hold : iterable of str, optional
        States kept at their guess while solving. Default: the displacement states (a piston
        position is free at rest; holding it keeps it where ``x_guess`` puts it instead of
        letting Newton trade it against chamber volumes, which it can make infinite to stop a
        drift). Pass ``hold=()`` to solve for them too (a spring whose force is a function of a
        position).

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ConvergenceError
        With the states whose derivatives could not be brought to zero and what to try.
    """
    u = _input_values(model, inputs, t)
    x = np.array(model.state_vector(x_guess) if x_guess is not None else [0.0] * model.n_states)
    at = np.broadcast_to(np.asarray(atol, dtype=float), x.shape).copy()
    p = _Problem(model, float(t), u)
    if hold is None:
        hold = [s.name for s in model.numeric_equations.states if s.variable == "displacement"]
    held = [model.state_index(str(h)) for h in hold]
    free = np.array([i for i in range(model.n_states) if i not in held], dtype=int)
    method = "newton"
    xs, ok, its = x, model.n_states == 0, 0
    for fr in [free]:
        method = "newton"
        xs, ok, its1 = _newton(p, x.copy(), rtol, at, max_iter, fr)
        its += its1
        if not ok:
            method = "pseudo-transient"
            xs, ok, its2 = _pseudo_transient(p, x.copy(), rtol, at, 10 * max_iter, fr)
            its += its2
        if ok:
            # a least-squares point (held states) is an equilibrium only if every derivative
            # is negligible against the terms that make it up: |f_i| << sum_j |J_ij| |x_j|
            J = p.J(xs)
            f0 = p.f(xs)
            ok = J is not None and f0 is not None and bool(np.all(
                np.abs(f0) <= 1e-6 * (np.abs(J) @ (np.abs(xs) + at)) + 1e-300))
    f = p.f(xs) if model.n_states else np.zeros(0)
    if not ok or f is None:
        f = p.f(xs)
        show = ""
        if f is not None:
            order = np.argsort(-np.abs(f) / (np.abs(xs) + at))[:4]
            show = ", ".join(f"d{model.states[i]}/dt = {f[i]:.3g}" for i in order)
        raise ConvergenceError(
            [
                f"no operating point found for {model.name!r} with inputs "
                f"{dict(zip(model.inputs, u, strict=False))} after {its} iterations",
                f"largest remaining derivatives: {show or 'not computable'}",
                *(
                    [f"held at their guess: {', '.join(model.states[i] for i in held)} "
                     "(pass hold=() to solve for them too)"]
                    if held else []
                ),
                "the system may have no equilibrium for these inputs (a cylinder moving at "
                "constant velocity, an unbounded integrator); otherwise give x_guess={...} "
                "near the expected point",
            ],
            time=t,
            variables=dict(zip(model.states, xs.tolist(), strict=True)),
        )
    J = p.J(xs)
    undetermined: tuple[str, ...] = ()
    if J is not None and J.size:
        col = np.linalg.norm(J, axis=0)
        col[col == 0.0] = 1.0
        _, s, vt = np.linalg.svd(J / col)
        null = vt[s <= 1e-10 * max(s[0], 1e-300)]
        if null.size:
            weight = np.max(np.abs(null), axis=0)
            undetermined = tuple(n for n, wgt in zip(model.states, weight, strict=True)
                                 if wgt > 1e-6)
    values = model.evaluate(t, xs, u)
    return OperatingPoint(
        x=dict(zip(model.states, xs.tolist(), strict=True)),
        u=dict(zip(model.inputs, u[: len(model.inputs)], strict=True)),
        values=values,
        residual=dict(zip(model.states, f.tolist(), strict=True)),
        undetermined=undetermined,
        iterations=its,
        method=method,
        t=float(t),
    )
