"""Sources of signals: blocks without inputs, with exact time derivatives.

Every source has three outputs: ``y``, ``y_dot`` and ``y_ddot`` (the value and its first two
exact derivatives, for controllers that use ``F_d'`` or ``x_d''``); higher derivatives are exact
too when the closed loop needs them. Every source is also a :class:`lgraph.numerics.Signal`
(``value(t)``, ``derivative(t, order=1)``, ``breakpoints``), so it can drive a plant input in
:func:`lgraph.numerics.simulate` directly.

*Symbolic* sources (:class:`Source`, :class:`Constant`, :class:`Step`, :class:`Ramp`,
:class:`Sine`, :class:`Chirp`, :class:`Multisine`) are sympy expressions of ``t``: they enter the
closed-loop equations as such and their derivatives are sympy derivatives. *Numeric* sources
(:class:`TableSource`, :class:`RandomSignal`, :class:`FunctionSource`) enter the compiled closed
loop as inputs named ``<source>.y`` (``.y_dot``...) fed by the source itself; their derivatives
are those of the interpolant (tables), of the sum of sinusoids (random) or the ones given
(callables).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import sympy as sp

from lgraph.blocks.base import BlockError, SymbolicBlock, parse
from lgraph.equations.state_equations import t as T

__all__ = ["Chirp", "Constant", "Multisine", "Ramp", "Sine", "Source", "Step"]

#: Output ports of every source, by derivative order.
PORTS = ("y", "y_dot", "y_ddot")


def derivative_name(signal: str, order: int) -> str:
    """``signal``, ``signal_dot``, ``signal_ddot``, then ``signal_d<order>``."""
    return signal + ("", "_dot", "_ddot")[order] if order < 3 else f"{signal}_d{order}"


def _check_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise BlockError(f"derivative order must be an int >= 0, got {order!r}")
    return order


class Source(SymbolicBlock):
    """A source given by a sympy expression (or string) of time ``t``.

    Parameters
    ----------
    name : str
    expr : str or sympy.Expr
        The signal, e.g. ``"0.01*sin(2*pi*t)"``; other names are parameters.
    breakpoints : iterable of float, optional
        Times where the signal or its derivative jumps (the integrator steps onto them).
    unit : str, optional

    Examples
    --------
    >>> s = Source("xd", "0.01*sin(2*pi*t)")
    >>> round(s.value(0.25), 6), round(s.derivative(0.0), 6)
    (0.01, 0.062832)
    >>> s.outputs["y_dot"]
    (0.02*pi*cos(2*pi*t),)
    """

    unit_relations = (("y_dot", "y", "1/s"), ("y_ddot", "y", "1/s^2"))

    def __init__(self, name: str, expr: object, *, breakpoints: Iterable[float] = (),
                 unit: str = ""):
        super().__init__(name, outputs=dict.fromkeys(PORTS, 1),
                         units=dict.fromkeys(PORTS[:1], unit) if unit else None)
        e = parse(expr, block=name, what="expression")
        self.expr = e
        for k, port in enumerate(PORTS):
            self.set_output(port, sp.diff(e, T, k) if k else e)
        self._breakpoints = tuple(float(b) for b in breakpoints)
        self._fns: dict[int, Callable[[float], float]] = {}

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times where the signal or a derivative jumps."""
        return self._breakpoints

    def _fn(self, order: int) -> Callable[[float], float]:
        fn = self._fns.get(order)
        if fn is None:
            e = sp.diff(self.expr, T, order) if order else self.expr
            e = e.replace(sp.DiracDelta, lambda *a: sp.S.Zero)
            extra = sorted(s.name for s in e.free_symbols if s != T)
            if extra:
                raise BlockError(
                    f"source {self.name!r} has symbolic parameters {extra}: give numbers to "
                    "evaluate it as a signal (symbolic values are fine inside a diagram)"
                )
            fn = sp.lambdify(T, e, "math")
            self._fns[order] = fn
        return fn

    def value(self, t: float) -> float:
        """The signal at time ``t``."""
        return float(self._fn(0)(float(t)))

    def derivative(self, t: float, order: int = 1) -> float:
        """Exact ``order``-th time derivative at ``t``."""
        return float(self._fn(_check_order(order))(float(t)))


class Constant(Source):
    """A constant signal ``y = value``.

    Examples
    --------
    >>> Constant("Ps", 100e5).value(3.0)
    10000000.0
    """

    def __init__(self, name: str, value: object, *, unit: str = ""):
        super().__init__(name, value, unit=unit)


class Step(Source):
    """A step: ``initial`` before ``time``, ``initial + amplitude`` from ``time`` on.

    Written as a sympy ``Piecewise`` (right-continuous); its derivatives are zero away from the
    jump, and ``time`` is a breakpoint.

    Examples
    --------
    >>> s = Step("r", 0.01, time=0.1)
    >>> s.value(0.0999), s.value(0.1), s.derivative(0.2)
    (0.0, 0.01, 0.0)
    """

    def __init__(self, name: str, amplitude: object = 1.0, *, time: float = 0.0,
                 initial: object = 0.0, unit: str = ""):
        a = parse(amplitude, block=name, what="amplitude")
        y0 = parse(initial, block=name, what="initial")
        expr = sp.Piecewise((y0, T < time), (y0 + a, True))
        super().__init__(name, expr, breakpoints=(time,), unit=unit)


class Ramp(Source):
    """A ramp of ``slope`` starting at ``start`` from ``initial``; held after ``stop``.

    Examples
    --------
    >>> r = Ramp("r", 2.0, start=1.0, stop=2.0)
    >>> r.value(0.5), r.value(1.5), r.value(3.0), r.derivative(1.5)
    (0.0, 1.0, 2.0, 2.0)
    """

    def __init__(self, name: str, slope: object = 1.0, *, start: float = 0.0,
                 stop: float | None = None, initial: object = 0.0, unit: str = ""):
        k = parse(slope, block=name, what="slope")
        y0 = parse(initial, block=name, what="initial")
        pieces = [(y0, T < start)]
        bps = [start]
        if stop is not None:
            if stop <= start:
                raise BlockError(f"ramp {name!r}: stop ({stop}) must come after start ({start})")
            pieces.append((y0 + k * (T - start), T < stop))
            pieces.append((y0 + k * (stop - start), True))
            bps.append(stop)
        else:
            pieces.append((y0 + k * (T - start), True))
        super().__init__(name, sp.Piecewise(*pieces), breakpoints=bps, unit=unit)


class Sine(Source):
    """``y = offset + amplitude sin(2 pi frequency t + phase)`` (frequency in Hz).

    Examples
    --------
    >>> s = Sine("xd", 0.01, 2.0)
    >>> round(s.derivative(0.125, 2), 6)
    -1.579137
    """

    def __init__(self, name: str, amplitude: object = 1.0, frequency: object = 1.0, *,
                 phase: object = 0.0, offset: object = 0.0, unit: str = ""):
        a = parse(amplitude, block=name, what="amplitude")
        f = parse(frequency, block=name, what="frequency")
        ph = parse(phase, block=name, what="phase")
        c = parse(offset, block=name, what="offset")
        super().__init__(name, c + a * sp.sin(2 * sp.pi * f * T + ph), unit=unit)


class Chirp(Source):
    """A swept sine from ``f0`` to ``f1`` Hz over ``duration`` s, starting at ``start``.

    ``method="linear"``: instantaneous frequency ``f0 + (f1 - f0) tau/duration``;
    ``"exponential"``: ``f0 (f1/f0)^(tau/duration)`` (equal time per octave). Before ``start``
    the output is ``offset``; after the sweep it continues at ``f1`` with a continuous phase, so
    value and derivatives stay continuous except the derivatives at ``start``.

    Examples
    --------
    >>> c = Chirp("u", 1.0, 1.0, 10.0, 2.0)
    >>> c.frequency(0.0), c.frequency(1.0), c.frequency(5.0)
    (1.0, 5.5, 10.0)
    """

    def __init__(self, name: str, amplitude: object, f0: object, f1: object,
                 duration: float, *, method: str = "linear", start: float = 0.0,
                 offset: object = 0.0, unit: str = ""):
        if not duration > 0:
            raise BlockError(f"chirp {name!r}: duration must be > 0, got {duration!r}")
        a = parse(amplitude, block=name, what="amplitude")
        fa = parse(f0, block=name, what="f0")
        fb = parse(f1, block=name, what="f1")
        c = parse(offset, block=name, what="offset")
        tau = T - start
        if method == "linear":
            phase = 2 * sp.pi * (fa * tau + (fb - fa) * tau**2 / (2 * duration))
        elif method == "exponential":
            k = fb / fa
            phase = 2 * sp.pi * fa * duration * (k ** (tau / duration) - 1) / sp.log(k)
        else:
            raise BlockError(f"chirp {name!r}: method {method!r}; use 'linear' or 'exponential'")
        end = phase.subs(T, start + duration)
        expr = sp.Piecewise(
            (c, T < start),
            (c + a * sp.sin(phase), T < start + duration),
            (c + a * sp.sin(end + 2 * sp.pi * fb * (tau - duration)), True),
        )
        self.method, self.start, self.duration = method, float(start), float(duration)
        self._phase = phase
        super().__init__(name, expr, breakpoints=(start,), unit=unit)

    def frequency(self, t: float) -> float:
        """Instantaneous frequency in Hz at time ``t`` (0 before the start)."""
        if t < self.start:
            return 0.0
        tt = min(float(t), self.start + self.duration)
        return float(sp.diff(self._phase, T).subs(T, tt) / (2 * sp.pi))


class Multisine(Source):
    """A sum of sines ``offset + sum_k a_k sin(2 pi f_k t + phi_k)``.

    Parameters
    ----------
    frequencies : sequence of float
        In Hz.
    amplitudes : float or sequence
        One for all, or one per frequency.
    phases : None, "schroeder" or sequence
        Zero phases, Schroeder's low-crest-factor phases ``-pi k (k - 1)/K``, or given.

    Examples
    --------
    >>> m = Multisine("u", [1.0, 3.0], [1.0, 0.5])
    >>> round(m.value(0.125), 6)
    1.06066
    """

    def __init__(self, name: str, frequencies: Sequence[float], amplitudes: object = 1.0,
                 phases: object = None, *, offset: object = 0.0, unit: str = ""):
        f = [parse(v, block=name, what="frequency") for v in frequencies]
        if not f:
            raise BlockError(f"multisine {name!r}: give at least one frequency")
        n = len(f)
        if isinstance(amplitudes, Iterable) and not isinstance(amplitudes, str):
            a = [parse(v, block=name, what="amplitude") for v in amplitudes]
        else:
            a = [parse(amplitudes, block=name, what="amplitude")] * n
        if phases is None:
            ph = [sp.S.Zero] * n
        elif isinstance(phases, str):
            if phases != "schroeder":
                raise BlockError(f"multisine {name!r}: phases {phases!r}; use None, "
                                 "'schroeder' or a sequence")
            ph = [-sp.pi * k * (k - 1) / n for k in range(1, n + 1)]
        else:
            ph = [parse(v, block=name, what="phase") for v in phases]
        if len(a) != n or len(ph) != n:
            raise BlockError(f"multisine {name!r}: {n} frequencies, {len(a)} amplitudes, "
                             f"{len(ph)} phases; give one amplitude/phase per frequency")
        c = parse(offset, block=name, what="offset")

        def num(e):  # floats keep sympy from reasoning about multiples of pi (slow)
            return sp.Float(float(e)) if e.is_number else e

        expr = c + sp.Add(*(ak * sp.sin(num(2 * sp.pi * fk) * T + num(pk))
                            for ak, fk, pk in zip(a, f, ph, strict=True)))
        super().__init__(name, expr, unit=unit)
