"""Snapshots of the algebraic blocks' warm starts along a run, as guesses on the output grid.

A run's warm starts ``W`` hold each block's last solution, the time it was found at and its
slope in time (see :mod:`lgraph.numerics.run` and :mod:`lgraph.numerics.codegen`). A
:class:`GridRecorder` looks at them at the first right-hand-side call at or after each output
time, so that after the run every output point has a guess of second order in the step size;
the vectorised Newton of :meth:`NumericModel.algebraic_on_grid` then needs one or two
iterations instead of solving the grid from scratch. Memory: one snapshot per output time at
most.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["GridRecorder"]


class GridRecorder:
    """Record the warm starts of a run at the output times ``t_eval``.

    Parameters
    ----------
    state : callable
        ``state() -> (values, slopes)`` of every unknown (:meth:`Run.warm_values
        <lgraph.numerics.run.Run.warm_values>`).
    t_eval : array
        Output times, increasing.

    Examples
    --------
    >>> rec = GridRecorder(lambda: ([1.0], [2.0]), np.array([0.0, 1.0]))
    >>> rec.take(0.0); rec.next
    1.0
    >>> rec.guesses(1).tolist()
    [[1.0], [3.0]]
    """

    def __init__(self, state, t_eval: np.ndarray):
        self._state = state
        self._te = [float(v) for v in t_eval]
        self._k = 0
        self.next = self._te[0] if self._te else math.inf
        self._snaps: list[tuple[int, float, list[float], list[float]]] = []
        #: called with the number of output times reached after each snapshot (progress)
        self.hook = None

    def take(self, t: float) -> None:
        """Snapshot at time ``t`` (called when ``t >= self.next``)."""
        z, zs = self._state()
        self._snaps.append((self._k, t, z, zs))
        self._k = bisect.bisect_right(self._te, t, self._k)
        self.next = self._te[self._k] if self._k < len(self._te) else math.inf
        if self.hook is not None:
            self.hook(self._k)

    def guesses(self, nz: int) -> np.ndarray | None:
        """``(n_t, nz)`` guesses, or None when there are no usable snapshots."""
        snaps = self._snaps
        if not snaps or nz == 0:
            return None
        te = np.asarray(self._te)
        first = np.array([k for k, _, _, _ in snaps])
        ts = np.array([t for _, t, _, _ in snaps])
        z = np.array([v for _, _, v, _ in snaps], dtype=float).reshape(len(snaps), nz)
        zs = np.array([v for _, _, _, v in snaps], dtype=float).reshape(len(snaps), nz)
        j = np.searchsorted(first, np.arange(te.size), side="right") - 1
        if j[0] < 0:
            return None
        out = z[j] + np.nan_to_num(zs[j]) * (te - ts[j])[:, None]
        return out if np.all(np.isfinite(out)) else None
