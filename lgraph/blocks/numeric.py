"""Numeric sources: tables (from CSV), band-limited random signals, Python callables.

They enter the compiled closed loop as inputs named ``<source>.y`` (``.y_dot``, ``.y_ddot``,
higher orders ``.y_d<n>``) fed by the source object; derivatives are exact for the interpolant
(tables) and the sum of sinusoids (random signals).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from pathlib import Path

import numpy as np
import sympy as sp

from lgraph.blocks.base import BlockError, Exogenous, SymbolicBlock
from lgraph.blocks.sources import PORTS, _check_order, derivative_name

__all__ = ["FunctionSource", "RandomSignal", "SignalSource", "TableSource"]

class _Derived:
    """The ``order``-th derivative of a numeric source, as a Signal."""

    def __init__(self, source: SignalSource, order: int):
        self.source, self.order = source, order
        self.breakpoints = source.breakpoints

    def value(self, t: float) -> float:
        return self.source.derivative(t, self.order) if self.order else self.source.value(t)

    def derivative(self, t: float) -> float:
        return self.source.derivative(t, self.order + 1)

    def __repr__(self) -> str:
        return f"<d^{self.order}/dt^{self.order} of {self.source.name}>"


class SignalSource(SymbolicBlock):
    """Base of numeric sources: subclasses implement ``evaluate(t, order)`` (t float or array).

    The outputs are exogenous symbols ``<name>.y``, ``<name>.y_dot``, ``<name>.y_ddot``: the
    closed loop feeds them from this object.
    """

    def __init__(self, name: str, *, unit: str = ""):
        super().__init__(name, outputs=dict.fromkeys(PORTS, 1),
                         units={"y": unit} if unit else None)
        for k, port in enumerate(PORTS):
            self.set_output(port, self.add_exogenous(self.exogenous_signal(k)))

    def exogenous_signal(self, order: int, symbol: str | None = None) -> Exogenous:
        """The :class:`Exogenous` of the ``order``-th derivative, as symbol
        ``derivative_name(symbol, order)`` (default symbol ``<name>.y``)."""
        base = symbol or f"{self.name}.y"
        return Exogenous(sp.Symbol(derivative_name(base, order)), _Derived(self, order),
                         partial(self.exogenous_signal, order + 1, base))  # picklable

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return ()

    @property
    def content(self) -> tuple | None:
        """Plain values that determine the signal completely (a key of the derived-data
        store, :func:`lgraph.memo.remember`), or None where they do not exist (a
        Python callable): a loop with this source is then not stored."""
        return None

    def evaluate(self, t, order: int = 0):  # pragma: no cover - abstract
        raise NotImplementedError

    def value(self, t: float) -> float:
        """The signal at time ``t``."""
        return float(self.evaluate(float(t), 0))

    def derivative(self, t: float, order: int = 1) -> float:
        """The ``order``-th time derivative at ``t``."""
        return float(self.evaluate(float(t), _check_order(order)))

    def __call__(self, t):
        """Values at a time or an array of times."""
        return self.evaluate(t, 0)


class FunctionSource(SignalSource):
    """A source from a Python callable of time.

    Parameters
    ----------
    f : callable
        ``f(t) -> float``.
    derivatives : sequence of callables, optional
        Exact ``f'``, ``f''``, ...; a derivative not given is the fourth-order central
        difference of the previous one with step ``h = 1e-4 * max(1, |t|)`` s (relative error
        about ``(w h)^4/30`` for a component of angular frequency ``w``): give the exact ones
        when a controller differentiates the signal.
    breakpoints : iterable of float, optional

    Examples
    --------
    >>> import math
    >>> s = FunctionSource("xd", math.sin, derivatives=[math.cos])
    >>> s.derivative(0.0), abs(s.derivative(0.0, 2)) < 1e-9
    (1.0, True)
    """

    def __init__(self, name: str, f: Callable[[float], float], *,
                 derivatives: Sequence[Callable[[float], float]] = (),
                 breakpoints: Iterable[float] = (), unit: str = ""):
        if not callable(f) or not all(callable(d) for d in derivatives):
            raise BlockError(f"source {name!r}: f and derivatives must be callables of t; for a "
                             "sympy expression use Source(name, expr)")
        self._f = [f, *derivatives]
        self._bps = tuple(float(b) for b in breakpoints)
        super().__init__(name, unit=unit)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return self._bps

    def evaluate(self, t, order: int = 0):
        if np.ndim(t):
            return np.array([self.evaluate(float(v), order) for v in np.ravel(t)])
        if order < len(self._f):
            return float(self._f[order](t))
        h = 1e-4 * max(1.0, abs(t))

        def g(s):
            return self.evaluate(s, order - 1)

        return (8.0 * (g(t + h) - g(t - h)) - (g(t + 2 * h) - g(t - 2 * h))) / (12.0 * h)



_KINDS = ("linear", "previous", "cubic", "pchip")
_EXTRAP = ("hold", "extrapolate", "periodic")
#: Periodic tables declare the knots of this many periods as breakpoints.
PERIODIC_BREAKPOINT_PERIODS = 1000


class TableSource(SignalSource):
    """A signal interpolated in a table of ``(time, value)`` samples.

    Parameters
    ----------
    times, values : sequence of float
        Strictly increasing times and the values there (at least two points).
    interpolation : {"linear", "previous", "cubic", "pchip"}
        Straight lines; zero-order hold (value of the last knot); a not-a-knot cubic spline
        (periodic spline with ``extrapolation="periodic"``); monotone cubic (PCHIP).
    extrapolation : {"hold", "extrapolate", "periodic"}
        Hold the end values (derivatives zero) outside the table, continue the end pieces, or
        repeat the table (needs equal first and last values).

    Notes
    -----
    Derivatives are those of the interpolant: piecewise constant for ``"linear"`` (right
    derivative at a knot), zero for ``"previous"``; knots where the interpolant or its slope
    jumps are breakpoints.

    Examples
    --------
    >>> s = TableSource("F_d", [0.0, 1.0, 2.0], [0.0, 10.0, 0.0])
    >>> s.value(0.5), s.derivative(0.5), s.derivative(1.5), s.value(5.0)
    (5.0, 10.0, -10.0, 0.0)
    """

    def __init__(self, name: str, times: Sequence[float], values: Sequence[float], *,
                 interpolation: str = "linear", extrapolation: str = "hold", unit: str = ""):
        from scipy.interpolate import CubicSpline, PchipInterpolator, PPoly

        x = np.asarray(times, dtype=float).ravel()
        y = np.asarray(values, dtype=float).ravel()
        problems = []
        if interpolation not in _KINDS:
            problems.append(f"interpolation {interpolation!r}; use one of {list(_KINDS)}")
        if extrapolation not in _EXTRAP:
            problems.append(f"extrapolation {extrapolation!r}; use one of {list(_EXTRAP)}")
        if x.size != y.size:
            problems.append(f"{x.size} times but {y.size} values")
        elif x.size < 2:
            problems.append("a table needs at least two points")
        elif not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            problems.append("times and values must be finite")
        elif np.any(np.diff(x) <= 0):
            k = int(np.argmax(np.diff(x) <= 0))
            problems.append(f"times must increase strictly (t[{k}] = {x[k]}, t[{k + 1}] = "
                            f"{x[k + 1]})")
        if not problems and extrapolation == "periodic" and y[0] != y[-1]:
            problems.append(f"a periodic table needs equal first and last values, got {y[0]} "
                            f"and {y[-1]}")
        if problems:
            raise BlockError([f"table source {name!r}: {p}" for p in problems])
        self.times, self.values = x, y
        self.interpolation, self.extrapolation = interpolation, extrapolation
        if interpolation == "linear":
            pp = PPoly(np.vstack([np.diff(y) / np.diff(x), y[:-1]]), x)
        elif interpolation == "previous":
            pp = PPoly(y[None, :-1], x)
        elif interpolation == "cubic":
            bc = "periodic" if extrapolation == "periodic" else "not-a-knot"
            pp = CubicSpline(x, y, bc_type=bc)
        else:
            pp = PchipInterpolator(x, y)
        self._pp: dict[int, object] = {0: pp}
        super().__init__(name, unit=unit)

    @classmethod
    def from_csv(cls, name: str, path: str | Path, *, time: int | str = 0,
                 value: int | str = 1, delimiter: str = ",", interpolation: str = "linear",
                 extrapolation: str = "hold", unit: str = "") -> TableSource:
        """Read the table from a CSV file.

        Blank lines and lines starting with ``#`` are skipped; a first row that is not numeric
        is a header, and ``time``/``value`` may then be column names (else column indices).

        Examples
        --------
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "fd.csv"
        >>> _ = p.write_text("t,F\\n0,0\\n1,100\\n")
        >>> TableSource.from_csv("F_d", p, value="F").value(0.25)
        25.0
        """
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise BlockError(f"table source {name!r}: cannot read {path}: {exc}") from None
        rows = [r for r in csv.reader(text.splitlines(), delimiter=delimiter)
                if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
        header: list[str] = []

        def numeric(row):
            try:
                [float(c) for c in row]
            except ValueError:
                return False
            return True

        if rows and not numeric(rows[0]):
            header = [c.strip() for c in rows[0]]
            rows = rows[1:]
        cols = []
        for what, key in (("time", time), ("value", value)):
            if isinstance(key, str):
                if key not in header:
                    raise BlockError(f"table source {name!r}: {path} has no {what} column "
                                     f"{key!r}; columns are {header or 'unnamed (no header)'}")
                cols.append(header.index(key))
            else:
                cols.append(int(key))
        data = []
        for i, r in enumerate(rows):
            try:
                data.append([float(r[c]) for c in cols])
            except (ValueError, IndexError):
                raise BlockError(f"table source {name!r}: {path} data row {i + 1} ({r}) lacks "
                                 f"numbers in columns {cols}") from None
        if not data:
            raise BlockError(f"table source {name!r}: {path} has no data rows")
        arr = np.array(data)
        return cls(name, arr[:, 0], arr[:, 1], interpolation=interpolation,
                   extrapolation=extrapolation, unit=unit)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        x = self.times
        if self.interpolation in ("linear", "previous"):
            knots = x
        elif self.extrapolation == "hold":
            knots = x[[0, -1]]
        else:
            return ()
        if self.extrapolation != "periodic":
            return tuple(float(v) for v in knots)
        span = x[-1] - x[0]
        periods = max(1, min(PERIODIC_BREAKPOINT_PERIODS, 100_000 // len(knots)))
        return tuple(float(v + k * span) for k in range(periods) for v in knots[:-1])

    def _poly(self, order: int):
        pp = self._pp.get(order)
        if pp is None:
            pp = self._pp[order] = self._pp[0].derivative(order)
        return pp

    def evaluate(self, t, order: int = 0):
        x = self.times
        tt = np.asarray(t, dtype=float)
        if self.extrapolation == "periodic":
            tt = x[0] + np.mod(tt - x[0], x[-1] - x[0])
        if self.interpolation == "linear" and order == 0:
            out = np.interp(tt, x, self.values)
        elif self.interpolation == "linear" and order > 1:
            out = np.zeros_like(tt)
        elif self.interpolation == "previous" and order > 0:
            out = np.zeros_like(tt)
        else:
            out = np.asarray(self._poly(order)(tt, extrapolate=True), dtype=float)
        if self.extrapolation == "hold":
            if order == 0:
                out = np.where(tt < x[0], self.values[0], out)
                out = np.where(tt >= x[-1], self.values[-1], out)
            else:
                out = np.where((tt < x[0]) | (tt >= x[-1]), 0.0, out)
        return float(out) if out.ndim == 0 else out


class RandomSignal(SignalSource):
    """Band-limited random signal with a seed: a random sum of sinusoids.

    ``y(t) = mean + sum_k c_k cos(2 pi f_k t + theta_k)`` over the frequencies
    ``f_k = k/period`` inside ``band``, with Gaussian random Fourier coefficients (so ``c_k`` is
    Rayleigh and ``theta_k`` uniform) drawn from ``numpy.random.default_rng(seed)`` and scaled so
    that the RMS of ``y - mean`` over a period is exactly ``rms``. The spectrum is exactly zero
    outside the band, the signal is periodic with ``period`` (choose it longer than the run) and
    every derivative is exact. Same seed, same signal.

    Parameters
    ----------
    rms : float
        Root mean square of the fluctuation.
    bandwidth : float, optional
        Upper band edge in Hz (band ``[1/period, bandwidth]``).
    band : (float, float), optional
        Band ``[f_lo, f_hi]`` in Hz instead of ``bandwidth``.
    period : float
        Period in s; also the frequency resolution ``1/period``. Cost per evaluation grows with
        the number of components ``(f_hi - f_lo) * period``.
    seed : int
    mean : float

    Examples
    --------
    >>> a = RandomSignal("F_d", rms=100.0, bandwidth=10.0, period=5.0, seed=1)
    >>> b = RandomSignal("F_d", rms=100.0, bandwidth=10.0, period=5.0, seed=1)
    >>> a.value(0.3) == b.value(0.3), len(a.frequencies)
    (True, 50)
    """

    def __init__(self, name: str, *, rms: float = 1.0, bandwidth: float | None = None,
                 band: tuple[float, float] | None = None, period: float = 10.0,
                 seed: int = 0, mean: float = 0.0, unit: str = ""):
        if (bandwidth is None) == (band is None):
            raise BlockError(f"random signal {name!r}: give exactly one of bandwidth= (Hz) or "
                             "band=(f_lo, f_hi)")
        if not period > 0 or not rms >= 0:
            raise BlockError(f"random signal {name!r}: period must be > 0 and rms >= 0")
        lo, hi = (0.0, float(bandwidth)) if band is None else (float(band[0]), float(band[1]))
        k_lo = max(1, math.ceil(lo * period - 1e-9))
        k_hi = math.floor(hi * period + 1e-9)
        if k_hi < k_lo:
            raise BlockError(
                f"random signal {name!r}: no frequency k/period = k/{period:g} Hz lies in the "
                f"band [{lo:g}, {hi:g}] Hz; widen the band or lengthen the period"
            )
        rng = np.random.default_rng(seed)
        k = np.arange(k_lo, k_hi + 1)
        a, b = rng.standard_normal(k.size), rng.standard_normal(k.size)
        c = np.hypot(a, b)
        c *= rms / math.sqrt(0.5 * float(np.sum(c**2)))
        self.frequencies = k / period
        self.amplitudes = c
        self.phases = np.arctan2(-b, a)
        self.omega = 2 * math.pi * self.frequencies
        self.rms, self.mean, self.period, self.seed = float(rms), float(mean), float(period), seed
        self.band = (lo, hi)
        self._unit = unit
        super().__init__(name, unit=unit)

    @property
    def content(self) -> tuple:
        """``("RandomSignal", name, rms, band, period, seed, mean, unit)``: same content,
        same signal."""
        return ("RandomSignal", self.name, self.rms, self.band, self.period, int(self.seed),
                self.mean, self._unit)

    def evaluate(self, t, order: int = 0):
        w = self.omega
        c = self.amplitudes * w**order if order else self.amplitudes
        ph = self.phases + order * (math.pi / 2)
        offset = self.mean if order == 0 else 0.0
        tt = np.asarray(t, dtype=float)
        if tt.ndim == 0:
            return offset + float(np.dot(c, np.cos(w * float(tt) + ph)))
        flat = tt.ravel()
        out = np.empty(flat.size)
        step = max(1, 2_000_000 // w.size)
        for i in range(0, flat.size, step):
            out[i:i + step] = np.cos(np.outer(flat[i:i + step], w) + ph) @ c
        return (offset + out).reshape(tt.shape)
