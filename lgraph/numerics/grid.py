"""The algebraic blocks solved at every point of a time grid at once (vectorised Newton)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from lgraph.numerics.codegen import RRES

__all__ = ["solve_on_grid"]


def solve_on_grid(residuals: Mapping[str, Callable], block_sizes: Sequence[int],
                  zsolve: Callable, t, X, U, guess=None) -> np.ndarray:
    """Algebraic unknowns at every grid point (``n_t x n_z``).

    ``residuals``: the vector module's ``_vg<b>`` functions (residuals, Jacobian and scales of
    block ``b`` over arrays) and, for a block explicit in its unknown, ``_vs<b>`` (its value,
    assigned without iterating); ``zsolve(t, x, u)``: the scalar solve of one point (with the
    fallback), used where vectorised Newton does not converge. ``guess`` (``n_t x n_z``), e.g.
    from a :class:`~lgraph.numerics.warmstart.GridRecorder`; without it the start is
    interpolated between scalar solutions at up to 65 points. Each iteration works on the
    points not yet converged.
    """
    t = np.asarray(t, dtype=float)
    X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
    n = len(t)
    nz = int(sum(block_sizes))
    if nz == 0:
        return np.zeros((n, 0))
    if guess is not None:
        Z = np.array(guess, dtype=float).reshape(n, nz)
    else:
        idx = np.unique(np.linspace(0, n - 1, min(n, 65)).round().astype(int))
        Zs = np.array([zsolve(float(t[i]), X[i].tolist(), U[i].tolist()) for i in idx])
        Z = np.empty((n, nz))
        for j in range(nz):
            Z[:, j] = np.interp(t, t[idx], Zs[:, j]) if len(idx) > 1 else Zs[0, j]
    Xt, Ut = X.T, U.T
    bad = np.zeros(n, dtype=bool)
    col = 0
    with np.errstate(all="ignore"):
        for b, size in enumerate(block_sizes):
            g = residuals[f"_vg{b}"]
            z = Z[:, col: col + size].T.copy()
            zp = Z[:, :col].T
            act = np.arange(n)
            explicit = residuals.get(f"_vs{b}")
            if explicit is not None:  # exact: no iteration (a non-finite value is redone below)
                (v,) = explicit(list(z), t, Xt, Ut, list(zp))
                z[0] = np.broadcast_to(np.asarray(v, dtype=float), (n,))
                act = act[:0]
            for _ in range(8 if act.size else 0):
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
        Z[i] = zsolve(float(t[i]), X[i].tolist(), U[i].tolist())
    return Z
