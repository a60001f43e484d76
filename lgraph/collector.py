"""Pausing Python's cyclic garbage collector around large allocations.

A formulation of a large model (validation, normal tree, derivation) and the extraction of
its matrices allocate millions of objects (sympy expressions, dicts of loops and cutsets)
that form no reference cycles: reference counting frees them. With the collector running,
its full passes over every live object grow with the heap and cost a quarter or more of the
time at 10,000 states, and make the time grow faster than the model.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["collector_paused"]


@contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off for the duration, restored afterwards (also on
    an error); a no-op where it is already off. Whatever cycles the block leaves are
    collected by the next pass after it.

    Examples
    --------
    >>> import gc
    >>> from lgraph.collector import collector_paused
    >>> with collector_paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
