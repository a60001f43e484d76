"""Progress of a simulation: how far the simulated time has come, shown for long runs.

:func:`tracked` wraps the right-hand side that :func:`lgraph.numerics.simulate.integrate`
calls: every :data:`EVERY` calls it looks at the time the integrator asks for and advances a
:class:`lgraph.progress.Progress` bar counted in output times reached (so ``501/1001`` output
times means half of ``t_end``). The bar shows nothing for runs shorter than
:data:`lgraph.progress.DELAY` seconds (``progress=None``), always (``True``) or never
(``False``). It writes to standard error: tqdm when installed, else a plain line every few
seconds.

Examples
--------
>>> import io, numpy as np
>>> from lgraph.numerics.simulate import integrate
>>> out = io.StringIO()
>>> te = np.linspace(0.0, 1.0, 11)
>>> with tracked(lambda t, y: [-y[0]], te, progress=True, description="decay",
...              file=out, backend="plain") as fun:
...     Y, rec = integrate(fun, None, [1.0], te, t_span=(0.0, 1.0))
>>> out.getvalue().splitlines()[-1].split(" done")[0]
'lgraph: decay: 11/11 output times (100%)'
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import IO

import numpy as np

from lgraph import progress as _progress
from lgraph.numerics.errors import InputError

__all__ = ["EVERY", "check_option", "tracked"]

#: Right-hand-side calls between two looks at the simulated time.
EVERY = 64


def check_option(progress: object) -> None:
    """Refuse a ``progress`` option that is not ``True``, ``False`` or ``None``."""
    if progress is not None and not isinstance(progress, bool):
        raise InputError(f"progress={progress!r}: use True (always show), False (never) or "
                         "None (show when the run takes longer than "
                         f"{_progress.DELAY:g} s)")


@contextlib.contextmanager
def tracked(fun: Callable, t_eval, *, progress: bool | None, description: str,
            file: IO[str] | None = None, backend: str = "auto",
            recorder=None) -> Iterator[Callable]:
    """``fun`` wrapped to advance a progress bar over the output times ``t_eval``.

    Parameters
    ----------
    fun : callable
        ``fun(t, y)``, the right-hand side given to ``integrate``.
    t_eval : array
        The output times, increasing.
    progress : bool or None
        ``None``: show after :data:`lgraph.progress.DELAY` seconds; ``True``: at once;
        ``False``: ``fun`` is returned unwrapped.
    description : str
        What runs (``"simulating 'servo' to t = 0.5 s"``).
    file, backend
        As for :class:`lgraph.progress.Progress`.
    recorder : GridRecorder, optional
        The run's :class:`~lgraph.numerics.warmstart.GridRecorder`, which ``fun`` feeds at
        every output time it passes: the bar advances from there and ``fun`` is returned
        unwrapped (no cost per call).

    Examples
    --------
    >>> f = lambda t, y: y
    >>> with tracked(f, [0.0, 1.0], progress=False, description="x") as g:
    ...     g is f
    True
    """
    check_option(progress)
    if progress is False:
        yield fun
        return
    te = np.asarray(t_eval, dtype=float)
    delay = 0.0 if progress else _progress.DELAY
    with _progress.Progress(len(te), description, unit="output times", file=file,
                            delay=delay, backend=backend) as bar:
        if recorder is not None:
            def reached(k):
                if k > bar.done:
                    bar.update(k - bar.done)

            recorder.hook = reached
            try:
                yield fun
            finally:
                recorder.hook = None
            if bar.done < len(te):
                bar.update(len(te) - bar.done)
            return
        calls = 0

        def wrapped(t, y):
            nonlocal calls
            calls += 1
            if calls % EVERY == 0:
                reached = int(np.searchsorted(te, t, side="right"))
                if reached > bar.done:
                    bar.update(reached - bar.done)
            return fun(t, y)

        yield wrapped
        if bar.done < len(te):  # the run finished: every output time is reached
            bar.update(len(te) - bar.done)
