"""Pausing Python's cyclic garbage collector around large allocations.

A formulation of a large model (validation, normal tree, derivation) and the extraction of
its matrices allocate millions of objects (sympy expressions, dicts of loops and cutsets)
that form no reference cycles: reference counting frees them. With the collector running,
its full passes over every live object grow with the heap and cost a quarter or more of the
time at 10,000 states, and make the time grow faster than the model.

The collector's switch is process-wide, so the pauses are counted across threads: the first
to enter turns the collector off (if it was on), the last to leave turns it back on.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["collector_paused"]

_lock = threading.Lock()
_depth = 0  # pauses entered and not yet left, all threads
_ours = False  # whether the outermost pause turned the collector off


@contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off for the duration, restored afterwards (also on
    an error); nothing changes where it is already off. Pauses nest and overlap across
    threads: the collector comes back on when the last one ends. Whatever cycles the block
    leaves are collected by the next pass after it.

    Examples
    --------
    >>> import gc
    >>> from lgraph.collector import collector_paused
    >>> before = gc.isenabled()
    >>> with collector_paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled() == before
    True
    """
    global _depth, _ours
    with _lock:
        if _depth == 0:
            _ours = gc.isenabled()
            if _ours:
                gc.disable()
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _ours:
                _ours = False
                gc.enable()
