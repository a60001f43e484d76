"""``steady_state(model, inputs)``: operating points, numerically.

Solves ``f(x, u) = 0`` for constant inputs (``u' = 0``) with the model's analytic Jacobian:

1. Newton with a minimum-norm step (least squares on column-scaled ``J``), damped by the
   affine-invariant natural monotonicity test (no residual weights to choose: the test compares
   Newton corrections ``J^+ f`` measured in state units). A point counts as converged when the
   correction is below tolerance *and* every derivative is either negligible against the terms
   that make it up or removed by the correction (the linear model is consistent there): where a
   law's slope vanishes (quadratic drag at rest, an orifice at zero flow) the correction is zero
   although the derivative is not, and that is a stall, not a solution.
2. If Newton stalls, pseudo-transient continuation (implicit Euler with a step that grows as
   the residual falls, Kelley and Keyes 1998): it follows the physical transient towards a stable
   equilibrium, then Newton polishes. Its first step is taken from the residual where the
   Jacobian gives no time scale (all slopes zero) and treats infinite slopes (a power law
   ``|dp|**0.6`` at zero drop) explicitly, so it leaves such starting points.

States that the equilibrium does not determine (a free piston position ``x_p`` when the piston
stands still; any pure integrator) keep their starting value; they are reported in
``OperatingPoint.undetermined``. Pass ``x_guess`` to choose them. To prescribe states and solve
for inputs instead, see :func:`lgraph.numerics.trim`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lgraph.numerics.errors import ConvergenceError, NonFiniteError
from lgraph.numerics.model import MATH_ERRORS, NumericModel
from lgraph.numerics.signals import InputSet
from lgraph.progress import slow

__all__ = ["OperatingPoint", "steady_state"]

#: A derivative is negligible below this fraction of the magnitude of the terms making it up.
NEGLIGIBLE = 1e-8


@dataclass(frozen=True)
class OperatingPoint:
    """An equilibrium of a model.

    Attributes
    ----------
    x : dict
        State values by name.
    u : dict
        Input values by name (input derivatives are zero), including the inputs solved for by
        :func:`~lgraph.numerics.trim`.
    values : dict
        Every state, algebraic unknown and element variable at the point.
    residual : dict
        ``x'`` at the point (zero to solver tolerance), by state.
    undetermined : tuple of str
        States (and solved inputs) the equilibrium leaves free (kept at their guess).
    iterations : int
    method : str
        ``"newton"``, ``"pseudo-transient"`` or, for a trim, ``"nested"`` (the inputs solved in
        an outer loop around steady states of the other states).
    t : float
    solved : tuple of str
        Inputs that were solved for (empty for :func:`steady_state`).
    fixed : tuple of str
        States that were prescribed (empty for :func:`steady_state`).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> m = lgraph.compile(g.formulate(), {"R": 1e3, "C": 1e-6})
    >>> op = lgraph.steady_state(m, {"V_s": 2.0})
    >>> round(op.x["V_C"], 12), op["I_R"]
    (2.0, 0.0)
    """

    x: dict[str, float]
    u: dict[str, float]
    values: dict[str, float] = field(repr=False)
    residual: dict[str, float] = field(repr=False)
    undetermined: tuple[str, ...] = ()
    iterations: int = 0
    method: str = "newton"
    t: float = 0.0
    solved: tuple[str, ...] = ()
    fixed: tuple[str, ...] = ()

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
        sol = (f"; solved: {', '.join(f'{k}={self.u[k]:.6g}' for k in self.solved)}"
               if self.solved else "")
        und = f"; undetermined: {', '.join(self.undetermined)}" if self.undetermined else ""
        return f"<OperatingPoint {xs}{sol}{und}>"


def _input_values(model: NumericModel, inputs, t: float) -> list[float]:
    inp = InputSet(model, inputs)
    vec = list(inp.vector(t))
    for i in range(len(model.inputs), len(vec)):
        vec[i] = 0.0  # constant inputs at an equilibrium
    return vec


class _System:
    """``f(x, u)`` on chosen rows, as a function of chosen states and inputs ``y``.

    ``cols`` are the state indices solved for, ``ui`` the input indices solved for (their
    Jacobian columns come from ``jxu(t, x, u)``, the array ``df/d[x, u]``); every other state
    and input keeps its value in ``x``, ``u``. ``rows`` are the equations kept.
    """

    def __init__(self, model: NumericModel, t: float, x, u, cols, rows=None, ui=(),
                 jxu: Callable | None = None, atol=1e-12):
        self.model, self.t = model, float(t)
        self.run = model.own_run  # the direct calls' warm starts (linearisation goes on from them)
        self.x = np.array(x, dtype=float)
        self.u = np.array(u, dtype=float)
        self.xi = np.asarray(cols, dtype=int)
        self.ui = np.asarray(ui, dtype=int)
        n = model.n_states
        self.rows = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
        self.jxu = jxu
        at = np.broadcast_to(np.asarray(atol, dtype=float), (n,))
        self.at_x = at.copy()
        at_u = float(np.min(at)) if n else 1e-12
        self.at = np.concatenate([at[self.xi], np.full(len(self.ui), at_u)])
        self.nf = 0
        self._J: tuple | None = None

    # y <-> (x, u)
    def y0(self) -> np.ndarray:
        return np.concatenate([self.x[self.xi], self.u[self.ui]])

    def point(self, y) -> tuple[np.ndarray, np.ndarray]:
        x, u = self.x.copy(), self.u.copy()
        k = len(self.xi)
        x[self.xi] = y[:k]
        u[self.ui] = y[k:]
        return x, u

    def full(self, y) -> np.ndarray | None:
        """Every derivative at ``y`` (``None`` where it cannot be evaluated)."""
        self.nf += 1
        x, u = self.point(y)
        try:
            v = np.array(self.run.rhs(self.t, x.tolist(), u.tolist()), dtype=float)
        except (*MATH_ERRORS, NonFiniteError):
            return None
        return v if np.all(np.isfinite(v)) else None

    def F(self, y) -> np.ndarray | None:
        v = self.full(y)
        return None if v is None else v[self.rows]

    def J(self, y, *, partial: bool = False) -> np.ndarray | None:
        """``dF/dy``; with ``partial`` non-finite entries (infinite slopes) become 0."""
        x, u = self.point(y)
        n = self.model.n_states
        try:
            with np.errstate(all="ignore"):
                if self.jxu is not None:
                    M = self.jxu(self.t, x.tolist(), u.tolist())
                    Jx, Ju = M[:, :n], M[:, n:]
                else:
                    Jx = np.array(self.run.jac(self.t, x.tolist(), u.tolist()),
                                  dtype=float).reshape(n, n)
                    Ju = None
        except (*MATH_ERRORS, NonFiniteError):
            return None
        finite = np.all(np.isfinite(Jx)) and (Ju is None or np.all(np.isfinite(Ju)))
        if not finite:
            if not partial:
                return None
            Jx = np.where(np.isfinite(Jx), Jx, 0.0)
            Ju = None if Ju is None else np.where(np.isfinite(Ju), Ju, 0.0)
        self._J = (x, u, Jx, Ju)
        parts = [Jx[np.ix_(self.rows, self.xi)]]
        if len(self.ui):
            parts.append(Ju[np.ix_(self.rows, self.ui)])
        return np.hstack(parts)

    def terms(self) -> np.ndarray:
        """Magnitude of the terms of each kept derivative at the last Jacobian point."""
        x, u, Jx, Ju = self._J
        T = np.abs(Jx[self.rows]) @ (np.abs(x) + self.at_x)
        if Ju is not None:
            T = T + np.abs(Ju[self.rows]) @ np.abs(u[: Ju.shape[1]])
        return T


def _lstsq_step(J: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Minimum-norm least-squares Newton correction ``J^+ f`` (column-scaled)."""
    col = np.linalg.norm(J, axis=0)
    col[col == 0.0] = 1.0
    step, *_ = np.linalg.lstsq(J / col, f, rcond=1e-13)
    return step / col


def _small(dy: np.ndarray, y: np.ndarray, rtol: float, at: np.ndarray) -> bool:
    return bool(np.all(np.abs(dy) <= rtol * np.abs(y) + at))


def _rows_ok(F: np.ndarray, J: np.ndarray, dy: np.ndarray, T: np.ndarray) -> bool:
    """Every derivative negligible against its terms, or removed by the correction ``dy``."""
    r = F - J @ dy
    tiny = NEGLIGIBLE * T
    return bool(np.all((np.abs(F) <= tiny) | (np.abs(r) <= 0.1 * np.abs(F) + tiny)))


def _newton(p: _System, y: np.ndarray, rtol: float, at: np.ndarray, max_iter: int
            ) -> tuple[np.ndarray, bool, int]:
    f = p.F(y)
    if f is None:
        return y, False, 0
    for k in range(1, max_iter + 1):
        J = p.J(y)
        if J is None:
            return y, False, k
        dy = _lstsq_step(J, f)
        if not np.all(np.isfinite(dy)):
            return y, False, k
        if _small(dy, y, rtol, at):
            # a zero correction with a nonzero derivative is a stall (a vanishing slope)
            return (y - dy, True, k) if _rows_ok(f, J, dy, p.terms()) else (y, False, k)
        norm0 = np.linalg.norm(dy / (np.abs(y) + at + np.abs(dy)))
        lam = 1.0
        while lam >= 1e-6:
            yt = y - lam * dy
            ft = p.F(yt)
            if ft is not None:
                dyt = _lstsq_step(J, ft)
                norm1 = np.linalg.norm(dyt / (np.abs(y) + at + np.abs(dy)))
                if norm1 <= (1.0 - lam / 4.0) * norm0 or norm1 < 1e-14:
                    break
            lam *= 0.5
        else:
            return y, False, k
        y, f = yt, ft
    return y, False, max_iter


def _pseudo_transient(p: _System, y: np.ndarray, rtol: float, at: np.ndarray, max_iter: int
                      ) -> tuple[np.ndarray, bool, int]:
    """Implicit Euler towards a stable equilibrium of the square system ``y' = F(y)``.

    ``p`` must keep the rows of the states it solves for, in the same order. The step ``h``
    starts at the fastest time scale of the Jacobian (or, where every slope is zero or the
    Jacobian cannot be evaluated, at a thousandth of the time the residual needs to change a
    state by its own size; such slopes are treated explicitly), grows with the residual's fall
    (switched evolution relaxation) and tenfold while the states barely move, shrinks where
    the model cannot be evaluated; Newton polishes whenever ``h`` has grown a hundredfold.
    Returns ``(y, converged, iterations)``, Newton's iterations included.
    """
    f = p.F(y)
    if f is None:
        return y, False, 0
    if not np.any(f):
        return y, True, 0
    n = len(y)
    J = _partial_jacobian(p, y, n)
    lam = float(np.max(np.abs(np.linalg.eigvals(J)))) if n else 0.0
    if lam > 0.0 and np.isfinite(lam):
        h = 1.0 / lam
    else:
        nz = f != 0.0
        h = 1e-3 * float(np.min((np.abs(y[nz]) + at[nz]) / np.abs(f[nz])))
    h_polish = h
    fn = float(np.linalg.norm(f / (np.abs(y) + at)))
    polish = 0  # Newton iterations spent polishing
    k = 0
    for k in range(1, max_iter + 1):
        if J is None:
            J = _partial_jacobian(p, y, n)
        try:
            dy = np.linalg.solve(np.eye(n) / h - J, f)
        except np.linalg.LinAlgError:
            dy = None
        yt = y + dy if dy is not None and np.all(np.isfinite(dy)) else None
        ft = p.F(yt) if yt is not None else None
        if ft is None:
            h *= 0.1
            if h < 1e-300:
                return y, False, k + polish
            continue
        rel = float(np.max(np.abs(dy) / (np.abs(yt) + at))) if n else 0.0
        y, f, J = yt, ft, None
        if not np.any(f):
            return y, True, k + polish
        fn_new = float(np.linalg.norm(f / (np.abs(y) + at)))
        ratio = fn / fn_new
        # SER, with at least doubling while the residual does not grow (a plateau, as when
        # a state leaves zero along a steep law) and tenfold while the states barely move
        grow = 10.0 if rel < 1e-2 else min(max(ratio, 2.0 if ratio >= 0.9 else 0.2), 10.0)
        h, fn = min(h * grow, 1e300), fn_new
        if h >= 100.0 * h_polish or rel < 1e-9:
            h_polish = h
            yn, ok, kn = _newton(p, y, rtol, at, 30)
            polish += kn
            if ok:
                return yn, True, k + polish
    return y, False, k + polish


def _partial_jacobian(p: _System, y: np.ndarray, n: int) -> np.ndarray:
    """The Jacobian with infinite slopes as 0; all 0 (an explicit step) where it raises."""
    J = p.J(y, partial=True)
    return np.zeros((n, n)) if J is None else J


def _undetermined(p: _System, y: np.ndarray, names: Sequence[str]) -> tuple[str, ...]:
    """Unknowns the equilibrium leaves free: the null space of ``dF/dy`` at ``y``.

    Rows are scaled by the magnitude of their terms (each derivative measured against what it
    is made of); a column whose entries times its value (well above ``atol``) are negligible
    in every row (a piston position, whose effect on the chamber equations vanishes with the
    flows) is null by itself; the others are normalised and any remaining null space is found
    by SVD.
    """
    J = p.J(y)
    if J is None or not J.size:
        return ()
    T = p.terms()
    T[T == 0.0] = 1.0
    R = J / T[:, None]
    mag = np.max(np.abs(R), axis=0) * np.abs(y)
    negligible = (np.abs(y) > 1e3 * p.at) & (mag <= NEGLIGIBLE)
    R[:, negligible] = 0.0
    col = np.linalg.norm(R, axis=0)
    col[col == 0.0] = 1.0
    _, s, vt = np.linalg.svd(R / col)
    rank = int(np.sum(s > 1e-10 * max(s[0], 1e-300))) if s.size else 0
    null = vt[rank:]
    if not null.size:
        return ()
    weight = np.max(np.abs(null), axis=0)
    return tuple(n for n, w in zip(names, weight, strict=True) if w > 1e-6)


def _derivatives(model: NumericModel, f: np.ndarray | None, x: np.ndarray, at: np.ndarray,
                 rows: Sequence[int] | None = None) -> str:
    """The largest remaining derivatives, relative to their states."""
    if f is None:
        return "not computable"
    idx = np.arange(len(f)) if rows is None else np.asarray(rows, dtype=int)
    order = idx[np.argsort(-np.abs(f[idx]) / (np.abs(x[idx]) + at[idx]))][:4]
    return ", ".join(f"d{model.states[i]}/dt = {f[i]:.3g}" for i in order)


@slow(lambda model, *_, **__: f"finding the operating point of {getattr(model, 'name', '?')!r}")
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

    Examples
    --------
    A mass pushed by 8 N against quadratic drag ``F = 2 v|v|`` settles at 2 m/s (the drag's
    slope is zero at the start, ``v = 0``):

    >>> import lgraph
    >>> g = lgraph.LinearGraph("drag")
    >>> _ = g.add_through_source("F", "translational", ("ground", "v"), "F0")
    >>> _ = g.add_A("M", "translational", ("v", "ground"), "M")
    >>> _ = g.add_D("Dr", "translational", ("v", "ground"), admittance="c*across*Abs(across)")
    >>> m = lgraph.compile(g.formulate(), {"M": 1.0, "c": 2.0})
    >>> round(lgraph.steady_state(m, {"F0": 8.0}).x["v_M"], 12)
    2.0
    """
    u = _input_values(model, inputs, t)
    x = np.array(model.state_vector(x_guess) if x_guess is not None else [0.0] * model.n_states)
    at = np.broadcast_to(np.asarray(atol, dtype=float), x.shape).copy()
    if hold is None:
        hold = [s.name for s in model.numeric_equations.states if s.variable == "displacement"]
    held = [model.state_index(str(h)) for h in hold]
    free = np.array([i for i in range(model.n_states) if i not in held], dtype=int)
    every = _System(model, t, x, u, free, atol=at)
    y0 = every.y0()
    method = "newton"
    if model.n_states == 0:
        ys, ok, its = y0, every.full(y0) is not None, 0
    else:
        ys, ok, its = _newton(every, y0.copy(), rtol, every.at, max_iter)
    shown = ys
    if not ok:
        # the transient of the free states, held states clamped (their derivatives checked by
        # the final Newton on every row)
        own = _System(model, t, x, u, free, rows=free, atol=at)
        method = "pseudo-transient"
        yp, okp, its2 = _pseudo_transient(own, y0.copy(), rtol, own.at, 10 * max_iter)
        its += its2
        shown = yp
        if okp:
            ys, ok, its3 = _newton(every, yp, rtol, every.at, max_iter)
            its += its3
    xs, _ = every.point(ys if ok else shown)
    f = every.full(ys if ok else shown) if model.n_states else np.zeros(0)
    if not ok or f is None:
        raise ConvergenceError(
            [
                f"no operating point found for {model.name!r} with inputs "
                f"{dict(zip(model.inputs, u, strict=False))} after {its} iterations",
                f"largest remaining derivatives: {_derivatives(model, f, xs, at)}",
                *(
                    [f"held at their guess: {', '.join(model.states[i] for i in held)} "
                     "(pass hold=() to solve for them too)"]
                    if held else []
                ),
                "the system may have no equilibrium for these inputs (a cylinder moving at "
                "constant velocity, an unbounded integrator); otherwise give x_guess={...} "
                "near the expected point, or prescribe states and solve for inputs with "
                "trim(...)",
            ],
            time=t,
            variables=dict(zip(model.states, xs.tolist(), strict=True)),
        )
    whole = _System(model, t, xs, u, np.arange(model.n_states), atol=at)
    undetermined = _undetermined(whole, whole.y0(), model.states)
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
