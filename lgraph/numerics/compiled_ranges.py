"""The compiled engine's failures: a declared range left, located and refused in compiled
code (:func:`integrate_refusing`), and LSODA's excess work reported as today's
:class:`~lgraph.numerics.SolverError` (:func:`stall_report`).

See :mod:`lgraph.numerics.compiled` (the cfunc's status -2 and its range check switch) and
:func:`lgraph.numerics.ranges.check_rows` (the refusal of rows, as today's result check).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from lgraph.numerics.compiled import CompiledRun

__all__ = ["METHOD", "QUICK_STEPS", "integrate_refusing", "stall_report"]

#: LSODA's step limit between output times in the compiled rerun that locates a crossing
#: (:func:`integrate_refusing`; a stall past the crossing ends there, the full
#: :data:`MXSTEP` only where no crossing shows before it).
QUICK_STEPS = 20_000

#: The solver's name in the failure reports of compiled runs.
METHOD = "numbalsoda LSODA (compiled)"


def stall_report(fun: Any, y0: Any, atol: Any, names: Any, *, method: str = METHOD) -> Any:
    """The ``stalled`` callback of :meth:`CompiledRun.integrate`: raises the
    :class:`~lgraph.numerics.SolverError` today's path raises where odeint gives up (the
    time, the states that blew up, the fastest-moving states by ``fun(t, y)``, what to
    try; :func:`lgraph.numerics.integrator.failure`), with the solver's name ``method``.

    Examples
    --------
    >>> from lgraph.numerics import SolverError
    >>> stalled = stall_report(lambda t, y: -y, [1.0], 1e-9, ["x"])
    >>> try:
    ...     stalled(0.25, np.array([0.5]), "Excess work done")
    ... except SolverError as exc:
    ...     print(exc.time, str(exc).splitlines()[1].strip())
    0.25 - numbalsoda LSODA (compiled) failed at t = 0.25 s: Excess work done
    """
    from lgraph.numerics.integrator import failure

    def stalled(t, y, message):
        failure(method, t, y, y0, atol, message, fun, names)

    return stalled


def integrate_refusing(cr: CompiledRun, D: np.ndarray, y0, te: np.ndarray, t_span,
                       breakpoints, *, rtol, atol, stalled: Any, refuse: Any
                       ) -> tuple[np.ndarray | None, str, np.ndarray | None, np.ndarray, float]:
    """:meth:`CompiledRun.integrate` that locates a declared range left in compiled code.

    Where the cfunc reports a range left (status -2 at the time ``t_c`` of that call,
    which may be a trial point of a step LSODA would not have taken), the run is integrated
    again from its start with the check off up to the first output time at or after
    ``t_c`` only, and ``refuse(t, Y)`` (it raises the run's
    :class:`~lgraph.numerics.RangeError`, :func:`lgraph.numerics.ranges.check_rows`) is
    given the rows: where none fails (a trial point only), the run goes on from there with
    the check on. Returns ``(Y, why, y_end, D, calls)``: ``Y`` None and ``why`` where the
    run is handed back, ``D`` the data vector of the last pass (its warm starts), ``calls``
    the right-hand-side calls of all passes.

    Examples
    --------
    As :func:`lgraph.numerics.simulate` calls it (``cr`` from
    :func:`lgraph.numerics.compiled.prepare`, ``refuse`` raising the run's RangeError):

    >>> Y, why, y_end, D, calls = integrate_refusing(  # doctest: +SKIP
    ...     cr, cr.data(model, run, 1e-9, inputs=inp), y0, te, (0.0, 1.0), (), rtol=1e-6, atol=1e-9,
    ...     stalled=None, refuse=refuse)
    """
    t0, tf = float(t_span[0]), float(t_span[1])
    Y, why, y_end = cr.integrate(D, y0, te, (t0, tf), breakpoints, rtol=rtol, atol=atol,
                                 stalled=stalled)
    calls = float(D[1])
    rows: list[np.ndarray] = []
    t_a, y, k0 = t0, np.asarray(y0, dtype=float), 0
    while Y is None and D[0] == -2:
        k = max(min(int(np.searchsorted(te, D[2])), len(te) - 1), k0)
        if te[k] <= t_a and k < len(te) - 1:  # at least one output time further
            k += 1
        grid = te[k0: k + 1]
        end = tf if k == len(te) - 1 else float(te[k])
        D = _restart(D, unchecked=True)
        before = list(rows)

        def reached(t, Y, before=before):
            refuse(te[: sum(map(len, before)) + len(Y)], np.vstack([*before, Y]))

        # first with a short step limit: past the crossing a piston beyond its end stalls
        # LSODA, and the rows up to the stall show the range left (refuse raises)
        D0 = D
        Yg, why, y_end = cr.integrate(D, y, grid, (t_a, end), breakpoints, rtol=rtol,
                                      atol=atol, refuse=reached, mxstep=QUICK_STEPS)
        calls += D[1]
        if Yg is None and D[0] == 0.0:  # stalled short of a crossing: with the full limit
            quick, D = D, _restart(D0, unchecked=True)
            tail = getattr(cr, "tail", None)
            if tail is not None:  # the solver's counts of the short pass are kept
                D[tail: tail + 4] = quick[tail: tail + 4]
            Yg, why, y_end = cr.integrate(D, y, grid, (t_a, end), breakpoints, rtol=rtol,
                                          atol=atol, stalled=stalled, refuse=reached)
            calls += D[1]
        if Yg is None:
            return None, why, None, D, calls
        rows.append(Yg)
        refuse(te[: k + 1], np.vstack(rows))
        if k == len(te) - 1:
            return np.vstack(rows), "", y_end, D, calls
        t_a, y, k0 = float(te[k]), y_end, k + 1  # a trial point only: on, checked
        D = _restart(D, unchecked=False)
        Y, why, y_end = cr.integrate(D, y, te[k0:], (t_a, tf), breakpoints, rtol=rtol,
                                     atol=atol, stalled=stalled)
        calls += D[1]
    if Y is not None and rows:
        Y = np.vstack([*rows, Y])
    return Y, why, y_end, D, calls


def _restart(D: np.ndarray, *, unchecked: bool) -> np.ndarray:
    """A copy of ``D`` for a new pass: status, calls and times cleared, the warm starts and
    held inputs kept, the range check on or off."""
    new = D.copy()
    new[:4] = 0.0
    new[4] = 1.0 if unchecked else 0.0
    return new


