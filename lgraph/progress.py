"""Say what long work is doing: a progress bar, and ``logging`` messages for slow steps.

Two small facilities, used by the library and the command line:

- :class:`Progress`, a progress bar over a known number of items (the points of a
  :func:`lgraph.sweep`): `tqdm <https://tqdm.github.io>`_ when it is installed (the optional
  extra ``progress``), otherwise a plain line on standard error every few seconds. Both stay
  silent for work that finishes within :data:`DELAY` seconds.
- :func:`slow`, a decorator that logs to the ``"lgraph"`` logger (:mod:`logging`, level INFO)
  when a call runs longer than :data:`DELAY` seconds: once while it runs ("still running")
  and once when it ends, with its duration. Code generation, numba compilation and
  simulation are decorated. The library only logs; a program shows the messages by
  configuring logging (``logging.basicConfig(level=logging.INFO)``); the ``lgraph`` command
  prints them to standard error.

Examples
--------
>>> import io
>>> from lgraph.progress import Progress
>>> out = io.StringIO()
>>> with Progress(3, "sweep", unit="points", file=out, delay=0.0, backend="plain") as bar:
...     for _ in range(3):
...         bar.update()
>>> out.getvalue().splitlines()[-1]
'lgraph: sweep: 3/3 points (100%) done in 0.0 s'
"""

from __future__ import annotations

import functools
import heapq
import itertools
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import IO, Any, TypeVar

__all__ = ["DELAY", "Progress", "logger", "slow", "tqdm_available"]

#: Seconds of work before anything is shown or logged.
DELAY = 2.0
#: Seconds between two lines of the plain progress display.
INTERVAL = 5.0

logger = logging.getLogger("lgraph")
logger.addHandler(logging.NullHandler())

F = TypeVar("F", bound=Callable[..., Any])


def tqdm_available() -> bool:
    """Whether tqdm (the optional extra ``progress``) imports."""
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


class Progress:
    """A progress bar over ``total`` items; a context manager.

    Parameters
    ----------
    total : int
        Number of items.
    description : str
        What runs ("sweep").
    unit : str
        What is counted, plural ("points").
    file : file, optional
        Where to write (default standard error).
    delay : float
        Seconds before the first display (work that ends sooner shows nothing).
    backend : {"auto", "tqdm", "plain", "off"}
        ``auto``: tqdm when installed, else plain lines.
    initial : int
        Items already done (a resumed study).

    Examples
    --------
    >>> with Progress(10, "sweep", backend="off") as bar:
    ...     bar.update(10)
    >>> bar.done
    10
    """

    def __init__(self, total: int, description: str, *, unit: str = "items",
                 file: IO[str] | None = None,
                 delay: float = DELAY, backend: str = "auto", initial: int = 0):
        if backend not in ("auto", "tqdm", "plain", "off"):
            raise ValueError(f"progress backend {backend!r}: use auto, tqdm, plain or off")
        self.total, self.description, self.done = int(total), description, int(initial)
        self.unit = unit
        self._file = file
        self._delay, self._start = float(delay), time.perf_counter()
        self._last = None  # time of the last plain line
        self._bar = None
        self._plain = backend == "plain" or (backend == "auto" and not tqdm_available())
        if backend in ("auto", "tqdm") and not self._plain:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.total, initial=self.done, desc=f"lgraph: {description}",
                             file=file if file is not None else sys.stderr, delay=self._delay,
                             unit=unit[:-1] if unit.endswith("s") else unit,
                             leave=True, dynamic_ncols=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1) -> None:
        """``n`` more items are done."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self._plain:
            now = time.perf_counter()
            ready = now - self._start >= self._delay
            if ready and (self._last is None or now - self._last >= INTERVAL):
                self._last = now
                self._line(now, final=False)

    def _line(self, now: float, final: bool) -> None:
        elapsed = now - self._start
        pct = f" ({100 * self.done / self.total:.0f}%)" if self.total else ""
        text = f"lgraph: {self.description}: {self.done}/{self.total} {self.unit}{pct}"
        if final:
            text += f" done in {elapsed:.1f} s"
        else:
            text += f", {elapsed:.0f} s elapsed"
        print(text, file=self._file if self._file is not None else sys.stderr, flush=True)

    def close(self) -> None:
        """End the display (a plain display that showed anything prints a last line)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self._plain:
            now = time.perf_counter()
            if self._last is not None or now - self._start >= self._delay:
                self._line(now, final=True)
            self._plain = False


class _Watchdog:
    """One daemon thread that logs calls still running at their deadline (cheap per call:
    a heap push; no thread per call). A finished call's message (and the arguments it
    refers to) is released at once."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int]] = []
        self._live: dict[int, Callable[[], str]] = {}
        self._lock = threading.Condition()
        self._ids = itertools.count()
        self._thread: threading.Thread | None = None

    def start(self, deadline: float, message: Callable[[], str]) -> int:
        token = next(self._ids)
        with self._lock:
            self._live[token] = message
            heapq.heappush(self._heap, (deadline, token))
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="lgraph-watchdog",
                                                daemon=True)
                self._thread.start()
            elif self._heap[0][1] == token:
                self._lock.notify()
        return token

    def stop(self, token: int) -> bool:
        """Forget a call; whether its deadline had passed (it was announced)."""
        with self._lock:
            return self._live.pop(token, None) is None

    def _run(self) -> None:  # pragma: no cover - timing dependent
        while True:
            with self._lock:
                while self._heap and self._heap[0][1] not in self._live:
                    heapq.heappop(self._heap)
                if not self._heap:
                    self._lock.wait()
                    continue
                deadline, token = self._heap[0]
                wait = deadline - time.monotonic()
                if wait > 0:
                    self._lock.wait(wait)
                    continue
                heapq.heappop(self._heap)
                message = self._live.pop(token)
            try:
                logger.info("%s (still running after %.0f s)", message(), DELAY)
            except Exception:  # a message that cannot be built must not kill the thread
                logger.info("a slow step is still running after %.0f s", DELAY)
            del message


_WATCHDOG = _Watchdog()


def _after_fork() -> None:  # a forked worker has no watchdog thread and a fresh lock
    global _WATCHDOG
    _WATCHDOG = _Watchdog()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def slow(describe: Callable[..., str]) -> Callable[[F], F]:
    """Decorate a function whose calls may be long: calls longer than :data:`DELAY` seconds are
    logged (``"lgraph"`` logger, INFO) while they run and when they end.

    Parameters
    ----------
    describe : callable
        Called with the decorated function's arguments (only when a message is due) and
        returns what the call does ("compiling 'servo' with numba").

    Examples
    --------
    >>> @slow(lambda n: f"counting to {n}")
    ... def count(n):
    ...     return sum(range(n))
    >>> count(10)
    45
    """

    def decorate(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            start = time.monotonic()
            token = _WATCHDOG.start(start + DELAY, lambda: describe(*args, **kwargs))
            ok = False
            try:
                out = fn(*args, **kwargs)
                ok = True
                return out
            finally:
                announced = _WATCHDOG.stop(token)
                elapsed = time.monotonic() - start
                if announced or elapsed >= DELAY:
                    try:
                        what = describe(*args, **kwargs)
                    except Exception:
                        what = fn.__name__
                    logger.info("%s: %s after %.1f s", what, "done" if ok else "failed",
                                elapsed)

        return wrapper  # type: ignore[return-value]

    return decorate
