"""The integration driver :func:`integrate` (segments between sample instants, breakpoints, a
callback at each instant and at each output time), on which :func:`lgraph.numerics.simulate`
and the closed-loop runtime of :mod:`lgraph.blocks` both run, and its solver segments: LSODA
through ``scipy.integrate.odeint`` (the default) and any ``solve_ivp`` method.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from lgraph.numerics.errors import NonFiniteError, SimulationError, SolverError
from lgraph.numerics.linear_split import integrator_jacobian
from lgraph.numerics.model import MATH_ERRORS
from lgraph.numerics.threads import blas_single_thread

__all__ = ["MXSTEP", "failure", "integrate"]

#: Maximum steps LSODA may take between two output times.
MXSTEP = 1_000_000


# ---------------------------------------------------------------------------- integrators
def integrate(
    fun: Callable,
    jac: Callable | None,
    y0,
    t_eval,
    *,
    t_span: tuple[float, float],
    method=None,
    rtol: float = 1e-6,
    atol=1e-9,
    max_step: float | None = None,
    first_step: float | None = None,
    breakpoints: Sequence[float] = (),
    instants: Sequence[float] = (),
    at_instant: Callable | None = None,
    at_output: Callable | None = None,
    names: Sequence[str] | None = None,
    sparse_jac: bool = False,
    band: tuple[int, int] | None = None,
    segment: Callable | None = None,
    refuse: Callable | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Integrate ``y' = fun(t, y)`` over ``t_span`` in segments; the states at ``t_eval``.

    The one integration driver of lgraph: :func:`simulate` and the closed-loop runtime of
    :mod:`lgraph.blocks` both use it.

    Parameters
    ----------
    fun, jac : callable
        ``fun(t, y)`` (``y`` a numpy array) and its Jacobian ``jac(t, y)`` (``None``: implicit
        methods difference).
    y0 : sequence of float
        The state at ``t_span[0]`` (empty: nothing is integrated, the segments still run).
    t_eval : array
        Output times, increasing, inside ``t_span``.
    t_span : (float, float)
    method : None, str or OdeSolver class
        ``None`` or ``"odeint"``: LSODA through :func:`scipy.integrate.odeint`; else a
        :func:`scipy.integrate.solve_ivp` method.
    rtol, atol, max_step, first_step
        Integrator settings (``atol`` a number or one per state).
    breakpoints : sequence of float
        Times where ``fun`` has a kink or jump (input features): the integrator stops exactly
        there (odeint's ``tcrit``; a restart for solve_ivp) and goes on with the same state.
    instants : sequence of float
        Sample instants: at each, ``at_instant(t, y)`` runs (it may change what ``fun``
        computes, e.g. held values, and returns the state to continue from, or ``None`` for
        ``y``), and the integration restarts there. Outputs are right-continuous: a point at
        an instant shows the state after ``at_instant``.
    at_output : callable, optional
        ``at_output(t, y)`` at every output time, in order, while ``fun`` computes what holds
        at that time (before the next instant): to record what depends on it.
    names : sequence of str, optional
        State names for failure messages.
    sparse_jac : bool
        ``jac`` returns ``scipy.sparse`` matrices (a split model's,
        :meth:`NumericModel.jacobian_band <lgraph.numerics.NumericModel.jacobian_band>`):
        Radau and BDF get them as they are (sparse LU), LSODA a dense copy; BLAS runs on one
        thread meanwhile (:mod:`lgraph.numerics.threads`).
    band : (int, int), optional
        ``(ml, mu)``, the lower and upper bandwidth of ``jac``: odeint (LSODA) gets the
        Jacobian in banded form (banded LU).
    segment : callable, optional
        A solver of one segment in place of odeint's, with its signature (the compiled
        engine's, :func:`lgraph.numerics.compiled.shell_segment`).
    refuse : callable, optional
        ``refuse(t, Y)``: where odeint gives up, given the output times reached and their
        states before the :class:`SolverError` is raised; it raises the run's
        :class:`~lgraph.numerics.RangeError` where the run left a declared range before the
        solver stalled (a piston past its end), the cause the report then names
        (:func:`lgraph.numerics.ranges.check_rows`).

    Returns
    -------
    Y : numpy.ndarray
        ``(len(t_eval), len(y0))``.
    record : dict
        ``method, success, message, n_steps, n_rhs, n_jac, n_lu, stiff_fraction, segments``.

    Raises
    ------
    SolverError
        Where the integrator fails: the time, states that blew up, the fastest-moving states
        and what to try.

    Examples
    --------
    >>> import numpy as np
    >>> held = [1.0]
    >>> def sample(t, y):
    ...     held[0] = -held[0]  # a relay that switches at every sample instant
    >>> Y, rec = integrate(lambda t, y: [held[0]], None, [0.0], np.array([0.0, 1.0, 2.0]),
    ...                    t_span=(0.0, 2.0), instants=[1.0], at_instant=sample)
    >>> np.round(Y[:, 0], 6).tolist(), rec["segments"]
    ([0.0, 1.0, 0.0], 2)
    """
    t0, tf = float(t_span[0]), float(t_span[1])
    te = np.asarray(t_eval, dtype=float)
    y = np.array(y0, dtype=float)
    names = list(names) if names is not None else [f"y[{i}]" for i in range(y.size)]
    eps = 1e-12 * max(1.0, abs(tf))
    acts = sorted({float(v) for v in instants if t0 - eps <= v <= tf + eps})
    edges = [t0, *(v for v in acts if t0 + eps < v < tf - eps), tf]
    first = bool(acts) and acts[0] <= t0 + eps
    final = bool(acts) and acts[-1] >= tf - eps
    bps = sorted({float(v) for v in breakpoints if t0 < v < tf})
    solve = _odeint_segment if method is None or (
        isinstance(method, str) and method.lower() == "odeint") else _ivp_segment
    cls = None if solve is _odeint_segment else _solver_class(method)
    if segment is not None:
        solve, cls = segment, None
    jac, jac_options = _solver_jacobian(jac, cls, sparse_jac, band)
    counts = {"n_steps": 0, "n_rhs": 0, "n_jac": 0, "n_lu": 0, "stiff": 0, "lsoda": 0}
    rows: list[np.ndarray] = []
    msg = ""
    # a sparse Jacobian: SuperLU on one thread, BLAS only in small vector products
    with blas_single_thread() if sparse_jac else contextlib.nullcontext():
        for i, (a, b) in enumerate(itertools.pairwise(edges)):
            if (i > 0 or first) and at_instant is not None:
                new = at_instant(a, y)
                y = y if new is None else np.array(new, dtype=float)
            last = i == len(edges) - 2
            pts = te[(te >= a - eps) & ((te <= b + eps) if last else (te < b - eps))]
            inner = [c for c in bps if a + eps < c < b - eps]
            if y.size == 0:
                Ys, y_end = np.zeros((len(pts), 0)), y
            else:
                try:
                    Ys, y_end, msg = solve(fun, jac, y, a, b, pts, inner, last, cls=cls,
                                           rtol=rtol, atol=atol, max_step=max_step,
                                           first_step=first_step, counts=counts, names=names,
                                           y0=y0, **jac_options)
                except SolverError as exc:
                    reached = getattr(exc, "rows", None)
                    if refuse is not None and reached is not None:
                        done = [*rows, reached]
                        n_done = sum(len(r) for r in done)
                        if n_done:
                            refuse(te[:n_done], np.vstack(done))
                    raise
            sample_end = (last and final and at_instant is not None and len(pts) > 0
                          and pts[-1] >= b - eps)
            if at_output is not None:
                for p, row in zip(pts[:-1] if sample_end else pts, Ys, strict=False):
                    at_output(float(p), row)
            if sample_end:  # right-continuous at the final instant too
                new = at_instant(b, Ys[-1])
                if new is not None:
                    Ys = Ys.copy()
                    Ys[-1] = new
                if at_output is not None:
                    at_output(float(pts[-1]), Ys[-1])
            rows.append(Ys)
            y = np.asarray(y_end, dtype=float)
    Y = np.vstack(rows) if rows else np.zeros((0, y.size))
    stiff = counts["stiff"] / max(1, counts["n_steps"]) if counts["lsoda"] else None
    name = ("none" if y.size == 0 else "odeint" if cls is None else cls.__name__)
    rec = dict(method=name, success=True,
               message=("no states" if y.size == 0 else msg or "ok"),
               n_steps=counts["n_steps"], n_rhs=counts["n_rhs"], n_jac=counts["n_jac"],
               n_lu=counts["n_lu"], stiff_fraction=stiff, segments=len(edges) - 1)
    return Y, rec


def _odeint_segment(fun, jac, y, a, b, pts, tcrit, last, *, cls, rtol, atol, max_step,
                    first_step, counts, names, y0, **band):
    """States at ``pts`` and at the segment's end (the last segment ends at its last point)."""
    from scipy.integrate import ODEintWarning, odeint

    eps = 1e-12 * max(1.0, abs(b))
    times, idx, at_end = [a], [], []
    for p in pts:  # points within rounding of an edge are the edge's state
        if p <= a + eps:
            idx.append(0)
        elif p >= b - eps:
            at_end.append(len(idx))
            idx.append(-1)
        else:
            times.append(float(p))
            idx.append(len(times) - 1)
    if at_end or not last:
        times.append(b)
    if len(times) < 2:
        return np.tile(y, (len(pts), 1)), y, ""
    times = np.asarray(times, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)
        Y, info = odeint(
            fun,
            np.array(y, dtype=float),
            times,
            Dfun=jac,
            tfirst=True,
            full_output=True,
            rtol=rtol,
            atol=atol,
            mxstep=MXSTEP,
            hmax=0.0 if max_step is None else float(max_step),
            h0=0.0 if first_step is None else float(first_step),
            tcrit=np.array(tcrit) if tcrit else None,
            printmessg=False,
            **band,
        )
    msg = str(info.get("message", ""))
    if not msg.startswith("Integration successful"):
        good, last_t = _reached(np.asarray(info.get("tcur", [])), times)
        try:
            failure("odeint (LSODA)", last_t, Y[good - 1], y0, atol, msg, fun, names)
        except SolverError as exc:  # the output points reached, for integrate's refuse
            rows = [len(times) - 1 if i < 0 else i for i in idx]
            n_ok = next((j for j, i in enumerate(rows) if i >= good), len(rows))
            exc.rows = Y[rows[:n_ok]]
            raise
    nst = np.asarray(info.get("nst", [0]))
    steps = np.diff(np.concatenate([[0], nst]))
    mused = np.asarray(info.get("mused", []))
    if mused.size:
        counts["lsoda"] = 1
        counts["stiff"] += int(np.sum(steps[mused == 2]))
    counts["n_steps"] += int(nst[-1]) if nst.size else 0
    nje = int(info["nje"][-1]) if len(info.get("nje", [])) else 0
    counts["n_rhs"] += int(info["nfe"][-1]) if len(info.get("nfe", [])) else 0
    counts["n_jac"] += nje
    counts["n_lu"] += nje
    return Y[idx], Y[-1], msg


def _solver_jacobian(jac, cls, sparse_jac, band):
    """``jac`` in the form the solver takes (odeint: ``cls`` None) and odeint's band
    options: dense or sparse ``jac`` results are converted only when they have to be."""
    if jac is None or not (sparse_jac or band is not None):
        return jac, {}
    from scipy.integrate import LSODA

    kind = ("odeint" if cls is None else "dense" if issubclass(cls, LSODA) else
            "sparse" if sparse_jac else "as is")
    if kind == "as is":
        return jac, {}
    return integrator_jacobian(jac, kind, band if kind == "odeint" else None)


def _reached(tcur: np.ndarray, times: np.ndarray) -> tuple[int, float]:
    """After an odeint failure: the number of valid output rows and the time reached.

    ``tcur[i]`` is the time the integrator reached while heading for ``times[i + 1]``; the
    entries after the failing one were never written (they hold whatever the memory held, such
    as 1.5e308 or NaN), so only the prefix that is finite, non-decreasing, within the span and
    reaches its output time is trusted; the first entry that falls short is the failure time.
    """
    good, last = 1, float(times[0])
    for i, tc in enumerate(tcur[: len(times) - 1]):
        tc = float(tc)
        if not (math.isfinite(tc) and last <= tc <= float(times[-1])):
            break
        last = tc
        if tc < times[i + 1]:
            break
        good = i + 2
    return min(good, len(times)), last


def _solver_class(method):
    from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, OdeSolver, Radau

    table = {c.__name__.lower(): c for c in (RK45, RK23, DOP853, Radau, BDF, LSODA)}
    if isinstance(method, str):
        cls = table.get(method.lower())
        if cls is None:
            raise SimulationError(
                f"unknown method {method!r}; use None (odeint LSODA) or one of "
                f"{', '.join(c.__name__ for c in table.values())}"
            )
        return cls
    if isinstance(method, type) and issubclass(method, OdeSolver):
        return method
    raise SimulationError(f"method must be a name or an OdeSolver class, got {method!r}")


def _ivp_segment(fun, jac, y, a, b, te, bps, last, *, cls, rtol, atol, max_step, first_step,
                 counts, names, y0):
    """States at ``te`` and at ``b`` by an ``OdeSolver`` stepping from ``a``, restarted at
    every breakpoint."""
    from scipy.integrate import BDF, LSODA, Radau

    kwargs: dict[str, Any] = {"rtol": rtol, "atol": atol}
    if max_step is not None:
        kwargs["max_step"] = float(max_step)
    if first_step is not None:
        kwargs["first_step"] = float(first_step)
    if jac is not None and issubclass(cls, Radau | BDF | LSODA):
        kwargs["jac"] = jac
    rows: list[np.ndarray] = []
    k = 0
    y = np.array(y, dtype=float)
    while k < len(te) and te[k] <= a:
        rows.append(y[None, :])
        k += 1
    msg = ""
    for lo, hi in itertools.pairwise([a, *bps, b]):
        solver = cls(fun, lo, y, hi, **kwargs)
        while solver.status == "running":
            msg = solver.step() or ""
            if solver.status == "failed":
                failure(cls.__name__, float(solver.t), solver.y, y0, atol, msg, fun, names)
            counts["n_steps"] += 1
            t_new = solver.t
            j = k
            while j < len(te) and te[j] <= t_new:
                j += 1
            if j > k:
                sol = solver.dense_output()
                rows.append(np.atleast_2d(sol(te[k:j]).T))
                k = j
        y = solver.y
        counts["n_rhs"] += solver.nfev
        counts["n_jac"] += solver.njev
        counts["n_lu"] += solver.nlu
    Y = np.vstack(rows) if rows else np.zeros((0, len(y)))
    return Y, y, msg


def failure(method: str, t: float, y, y0, atol, msg: str, fun: Callable,
            names: Sequence[str]) -> None:
    """Raise the :class:`SolverError` of a solver that gave up at ``t`` (``y``: the state
    at the last output time reached; ``y0`` and ``atol`` scale what "blew up" means;
    ``fun(t, y)`` ranks the fastest-moving states): the report of every integration path.

    Examples
    --------
    >>> import numpy as np
    >>> try:
    ...     failure("odeint (LSODA)", 0.5, np.array([2.0]), [1.0], 1e-9, "Excess work done",
    ...             lambda t, y: -1e3 * y, ["x"])
    ... except SolverError as exc:
    ...     print(exc.time, "fastest-moving states: x = 2" in str(exc))
    0.5 True
    """
    y = np.asarray(y, dtype=float)
    scale = np.abs(np.asarray(y0, dtype=float)) + np.broadcast_to(np.asarray(atol), y.shape)
    lines = [f"{method} failed at t = {t:.9g} s: {msg.strip() or 'no message'}"]
    blown = [s for s, v, s0 in zip(names, y, scale, strict=True)
             if not np.isfinite(v) or abs(v) > 1e6 * max(s0, 1.0)]
    if blown:
        lines.append("states that blew up: " + ", ".join(blown))
    try:
        f = np.asarray(fun(t, y), dtype=float)
        rate = np.abs(f) / (np.abs(y) + scale)
        order = np.argsort(-rate)[:4]
        lines.append(
            "fastest-moving states: "
            + ", ".join(f"{names[i]} = {y[i]:.6g} (rate {f[i]:.3g}/s)" for i in order)
        )
    except (*MATH_ERRORS, NonFiniteError, SimulationError):
        lines.append("the right-hand side cannot be evaluated there")
    lines.append(
        "try: method='Radau' or 'BDF' (implicit, for stiff hydraulics); a tighter rtol/atol; "
        "max_step for inputs that jump (or give signals breakpoints); check parameter values "
        "and units; keep compile(..., regularize=True) for square-root laws"
    )
    raise SolverError(lines, time=t, variables=dict(zip(names, y.tolist(), strict=True)))


# ---------------------------------------------------------------------------- results
