"""One BLAS thread while an integration's linear algebra is sparse.

scipy's Radau and BDF do their per-step vector work with numpy: products of ``(n, 3)`` and
``(order, n)`` arrays with small coefficient matrices. For a model of thousands of states
these calls are big enough for OpenBLAS to split them over threads, and each split costs more
than the product: on a busy machine, where the helper threads have to be woken, about 1 ms per
call. With a sparse Jacobian (a model compiled sparse, :mod:`lgraph.numerics.linear_split`) the
factorisations are SuperLU's, which runs on one thread anyway, so nothing gains from the BLAS
threads and Radau runs up to ten times faster without them (measured in
``benchmarks/scale.py``). :func:`blas_single_thread` limits BLAS to one thread for the
duration of such an integration, through threadpoolctl (optional: ``pip install
threadpoolctl``, or the ``fast`` extra); without it, nothing changes and the limit can be set
for the whole process with the environment variable ``OPENBLAS_NUM_THREADS=1``.

The limit is process-wide: other threads that use BLAS meanwhile run on one thread too, and
the previous setting is restored when the integration ends.
"""

from __future__ import annotations

import contextlib
import logging

__all__ = ["blas_single_thread"]

log = logging.getLogger("lgraph")
_told: list[bool] = []


def blas_single_thread() -> contextlib.AbstractContextManager:
    """A context manager that limits BLAS (OpenBLAS, MKL, BLIS) to one thread while it is
    active, or does nothing (logged once, at INFO) when threadpoolctl is not installed.

    Examples
    --------
    >>> import numpy as np
    >>> from lgraph.numerics.threads import blas_single_thread
    >>> with blas_single_thread():
    ...     v = np.ones((2000, 3)) @ np.ones(3)
    >>> float(v.sum())
    6000.0
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        if not _told:
            _told.append(True)
            log.info("threadpoolctl is not installed: BLAS keeps its threads during sparse "
                     "integrations (slower for Radau/BDF on large models; pip install "
                     "threadpoolctl, or set OPENBLAS_NUM_THREADS=1)")
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
