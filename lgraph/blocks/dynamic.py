"""Blocks with dynamics: filters, derivatives, integrator, rate limiter, delay, PID.

All are symbolic. Those with states and no direct feedthrough (:class:`LowPass`,
:class:`Integrator`, :class:`RateLimiter`, a strictly proper :class:`TransferFunction`) break
algebraic loops; :class:`FilteredDerivative`, :class:`Derivative`, :class:`Delay` (Padé, with
a direct term) and :class:`PID` feed their input through.

The ideal :class:`Derivative` (and the PID's derivative when ``tau`` is ``None``) uses the input
derivative symbol ``<block>.u_dot``: the closed loop replaces it by the exact total derivative of
the connected signal (a state's derivative is its right-hand side, a symbolic source's derivative
its sympy derivative); a signal without an exact derivative (a held discrete output, an
algebraic unknown of the plant, a Python block's output) is an error at build time.

Units (:mod:`lgraph.blocks.signal_units`): with gain 1 the output of :class:`Derivative` and
:class:`FilteredDerivative` is in the input's unit per second, of :class:`Integrator` in the
input's unit times seconds, of :class:`LowPass` in the input's unit; ``gain_unit="N/m"``
declares the unit of a gain other than 1 (the output is then in that unit times the above);
without it such a gain leaves the output's unit unknown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import sympy as sp

from lgraph.blocks.base import BlockError, SymbolicBlock, broadcast, gain_factor, parse
from lgraph.blocks.library import _size

__all__ = ["PD", "PID", "Delay", "Derivative", "FilteredDerivative", "Integrator", "LowPass",
           "RateLimiter", "TransferFunction", "pade"]


def _state_name(base: str, n: int, i: int) -> str:
    return base if n == 1 else f"{base}{i}"


class _FirstOrder(SymbolicBlock):
    """Element-wise first-order block: a state ``x`` per element and ``_law(u, x, gain, tau)
    -> (x', y)``."""

    #: Unit of ``y`` over the unit of ``u`` with gain 1 (``"1/s"`` for a derivative).
    per = "1"

    def __init__(self, name: str, tau: object, *, gain: object = 1, initial: object = 0.0,
                 size: int = 1, gain_unit: str | None = None):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        taus = broadcast(tau, n, block=name, what="tau")
        ks = broadcast(gain, n, block=name, what="gain")
        x0 = broadcast(initial, n, block=name, what="initial")
        self.same_unit = ()  # the rule below says it (and with a gain's unit, too)
        factor = gain_factor(name, gain_unit, ks, self.per)
        self.unit_relations = (("y", "u", factor),) if factor is not None else ()
        ys = []
        for i, u in enumerate(self.input_symbols("u")):
            _positive(name, "tau", taus[i])
            x = self.new_state(_state_name("x", n, i), x0[i])
            dx, y = self._law(u, x, ks[i], taus[i])
            self.set_derivative(x, dx)
            ys.append(y)
        self.set_output("y", ys)

    @staticmethod
    def _law(u, x, k, tau):  # pragma: no cover - abstract
        raise NotImplementedError


class LowPass(_FirstOrder):
    """First-order filter ``tau y' = gain u - y`` (state ``x`` = ``y``, no feedthrough).

    Examples
    --------
    >>> b = LowPass("f", 0.01)
    >>> b.rhs, b.outputs["y"]
    ((100.0*f.u - 100.0*f.x,), (f.x,))
    """

    @staticmethod
    def _law(u, x, k, tau):
        return (k * u - x) / tau, x


def _positive(name: str, what: str, v: sp.Expr) -> None:
    if v.is_number and not v > 0:
        raise BlockError(f"block {name!r}: {what} must be > 0, got {v}")


class FilteredDerivative(_FirstOrder):
    """``y = gain s/(tau s + 1) u``: ``x' = (u - x)/tau``, ``y = gain (u - x)/tau``.

    Examples
    --------
    >>> FilteredDerivative("d", "tau_d").outputs["y"]
    ((d.u - d.x)/tau_d,)
    """

    per = "1/s"

    @staticmethod
    def _law(u, x, k, tau):
        return (u - x) / tau, k * (u - x) / tau


class Derivative(SymbolicBlock):
    """Ideal derivative ``y = gain du/dt``, exact (see the module notes).

    Examples
    --------
    >>> Derivative("d").outputs["y"]
    (d.u_dot,)
    """

    def __init__(self, name: str, *, gain: object = 1, size: int = 1,
                 gain_unit: str | None = None):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        ks = broadcast(gain, n, block=name, what="gain")
        self.set_output("y", [k * d for k, d in zip(ks, self.input_derivative_symbols("u"),
                                                        strict=True)])
        factor = gain_factor(name, gain_unit, ks, "1/s")
        self.unit_relations = (("y", "u", factor),) if factor is not None else ()


class Integrator(SymbolicBlock):
    """``y' = gain u`` from ``initial``, optionally clamped to ``[lower, upper]``.

    With limits, integration stops while the state is at a limit and the input pushes it out
    (``y' = 0`` if ``y >= upper`` and ``gain u > 0``, or ``y <= lower`` and ``gain u < 0``).

    Examples
    --------
    >>> Integrator("I", gain=2).rhs
    (2*I.u,)
    """

    def __init__(self, name: str, *, gain: object = 1, initial: object = 0.0,
                 lower: object = None, upper: object = None, size: int = 1,
                 gain_unit: str | None = None):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        ks = broadcast(gain, n, block=name, what="gain")
        factor = gain_factor(name, gain_unit, ks, "s")
        self.unit_relations = (("y", "u", factor),) if factor is not None else ()
        x0 = broadcast(initial, n, block=name, what="initial")
        lo = broadcast(lower, n, block=name, what="lower") if lower is not None else None
        hi = broadcast(upper, n, block=name, what="upper") if upper is not None else None
        u = self.input_symbols("u")
        ys = []
        for i in range(n):
            x = self.new_state(_state_name("x", n, i), x0[i])
            rate = ks[i] * u[i]
            stop = []
            if hi is not None:
                stop.append(sp.And(x >= hi[i], rate > 0))
            if lo is not None:
                stop.append(sp.And(x <= lo[i], rate < 0))
            self.set_derivative(x, sp.Piecewise((0, sp.Or(*stop)), (rate, True)) if stop
                                else rate)
            ys.append(x)
        self.set_output("y", ys)


class RateLimiter(SymbolicBlock):
    """Follows ``u`` with a slope limited to ``[falling, rising]`` (units of u per s).

    Continuous law: ``y' = min(max((u - y)/tau, falling), rising)``, a tracking loop with time
    constant ``tau`` (small against the signal's time scale) whose rate is saturated; ``y`` is
    a state, so the block has no direct feedthrough.

    Examples
    --------
    >>> RateLimiter("rl", 5.0, tau=1e-3).rhs
    (Min(5.0, Max(-5.0, 1000.0*rl.u - 1000.0*rl.x)),)
    """

    same_unit = (("u", "y"),)

    def __init__(self, name: str, rising: object, falling: object = None, *,
                 tau: object = 1e-3, initial: object = 0.0, size: int = 1):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        up = broadcast(rising, n, block=name, what="rising")
        down = (tuple(-r for r in up) if falling is None
                else broadcast(falling, n, block=name, what="falling"))
        taus = broadcast(tau, n, block=name, what="tau")
        x0 = broadcast(initial, n, block=name, what="initial")
        u = self.input_symbols("u")
        ys = []
        for i in range(n):
            _positive(name, "tau", taus[i])
            if up[i].is_number and down[i].is_number and not down[i] < 0 < up[i]:
                raise BlockError(f"rate limiter {name!r}: need falling < 0 < rising, got "
                                 f"{down[i]} and {up[i]}")
            x = self.new_state(_state_name("x", n, i), x0[i])
            self.set_derivative(x, sp.Min(sp.Max((u[i] - x) / taus[i], down[i]), up[i]))
            ys.append(x)
        self.set_output("y", ys)


class TransferFunction(SymbolicBlock):
    """SISO ``y/u = num(s)/den(s)``, proper; coefficients highest power first (as scipy).

    Realised in controllable canonical form with states ``x1..xn`` (``x1`` the lowest
    derivative); a direct term when ``num`` has the degree of ``den``.

    Examples
    --------
    >>> b = TransferFunction("G", [1.0], [1.0, 2.0, 1.0])
    >>> b.rhs, b.outputs["y"]
    ((G.x2, G.u - 1.0*G.x1 - 2.0*G.x2), (1.0*G.x1,))
    """

    def __init__(self, name: str, num: Sequence[object], den: Sequence[object], *,
                 initial: Sequence[object] | None = None):
        super().__init__(name, inputs={"u": 1}, outputs={"y": 1})
        b = [parse(v, block=name, what="numerator") for v in num]
        a = [parse(v, block=name, what="denominator") for v in den]
        while a and a[0].is_zero:
            a.pop(0)
        while len(b) > 1 and b[0].is_zero:
            b.pop(0)
        if not a or len(b) > len(a):
            raise BlockError(f"transfer function {name!r}: needs a nonzero denominator of at "
                             "least the numerator's degree (a proper transfer function)")
        self.num, self.den = normalized(b, a)
        u = self.input_symbols("u")[0]
        n = len(self.den) - 1
        x0 = list(initial) if initial is not None else [0.0] * n
        if len(x0) != n:
            raise BlockError(f"transfer function {name!r}: {len(x0)} initial values for {n} "
                             "states")
        y = realize(self, self.num, self.den, u, "x", x0)
        self.set_output("y", y)


def normalized(b: list[sp.Expr], a: list[sp.Expr]) -> tuple[tuple[sp.Expr, ...], ...]:
    """Numerator padded to the denominator's length, both divided by ``a[0]``."""
    a0 = a[0]
    den = tuple(v / a0 for v in a)
    num = tuple([sp.S.Zero] * (len(a) - len(b)) + [v / a0 for v in b])
    return num, den


def realize(block: SymbolicBlock, num: Sequence[sp.Expr], den: Sequence[sp.Expr],
            u: sp.Expr, prefix: str, initial: Sequence[object]) -> sp.Expr:
    """Add the controllable canonical states ``<prefix>1..n`` of ``num/den`` (normalised, of
    equal length) driven by ``u`` to ``block``; return the output expression."""
    n = len(den) - 1
    xs = [block.new_state(f"{prefix}{i + 1}", initial[i]) for i in range(n)]
    for i in range(n - 1):
        block.set_derivative(xs[i], xs[i + 1])
    if n:
        block.set_derivative(xs[-1], u - sp.Add(*(den[n - i] * xs[i] for i in range(n))))
    d = num[0]
    return d * u + sp.Add(*((num[n - i] - den[n - i] * d) * xs[i] for i in range(n)))


def pade(delay: object, order: int) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Numerator and denominator (highest power first) of the ``[order/order]`` Padé
    approximant of ``exp(-delay s)``.

    Examples
    --------
    >>> pade(2, 1)
    ([-1, 1], [1, 1])
    """
    if isinstance(order, bool) or not isinstance(order, int) or order < 1:
        raise BlockError(f"Padé order must be an int >= 1, got {order!r}")
    T = parse(delay, block="pade", what="delay")
    n = order
    c = [sp.Rational(math.factorial(2 * n - k) * math.factorial(n),
                     math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
         for k in range(n + 1)]
    num = [(-1) ** k * c[k] * T**k for k in range(n, -1, -1)]
    den = [c[k] * T**k for k in range(n, -1, -1)]
    return num, den


class Delay(TransferFunction):
    """Transport delay ``exp(-delay s)`` by its ``[order/order]`` Padé approximant.

    Gain 1 at all frequencies; phase error at ``w = 3/delay`` rad/s: 0.86 degrees for order 3
    (2.0 at ``w = 2/delay`` for order 2, 4.2 at ``w = 1/delay`` for order 1), falling as
    ``w^(2 order + 1)`` below. It has a direct term, so it does not break algebraic loops (a
    true delay would; use a sampled block for an exact delay of whole samples).

    Examples
    --------
    >>> [float(c) for c in Delay("dl", 0.01, order=2).den]
    [1.0, 600.0, 120000.0]
    """

    def __init__(self, name: str, delay: object, *, order: int = 3):
        d = parse(delay, block=name, what="delay")
        _positive(name, "delay", d)
        num, den = pade(d, order)
        super().__init__(name, num, den)
        self.delay, self.order = d, order


class PID(SymbolicBlock):
    """PID controller with derivative filter, output limits and anti-windup.

    ``v = kp e + I + D``, ``u = min(max(v, lower), upper)`` (no limits: ``u = v``), with

    - derivative ``D = kd d(e_d)/dt`` exact if ``tau`` is ``None``, else filtered
      ``D = kd s/(tau s + 1) e_d`` (state ``D``); ``e_d = e`` (``derivative_on="error"``) or
      ``e_d = -y`` (``"measurement"``: no derivative kick on set-point steps);
    - integral state ``I`` (the integral term itself): ``I' = ki e`` plus the anti-windup law:

      ``"back_calculation"``: ``I' = ki e + (u - v)/T_t``, tracking time ``T_t = tracking`` or by
      default ``sqrt(T_i T_d)`` (``T_i = kp/ki``, ``T_d = kd/kp``; ``T_i`` if ``kd = 0``);
      ``"clamping"`` (conditional integration): ``I' = 0`` while ``v`` is beyond a limit and
      ``ki e`` pushes further out; ``None``: no anti-windup.

    Ports: input ``e`` (``derivative_on="error"``) or ``r`` and ``y`` with ``e = r - y``
    (``"measurement"``); output ``u``.

    Examples
    --------
    >>> c = PID("c", 2.0, 1.0, lower=-1, upper=1)
    >>> c.outputs["u"]
    (Min(1, Max(-1, c.I + 2.0*c.e)),)
    """

    same_unit = (("r", "y"),)

    def __init__(self, name: str, kp: object, ki: object = 0.0, kd: object = 0.0, *,
                 tau: object = None, lower: object = None, upper: object = None,
                 anti_windup: str | None = "back_calculation", tracking: object = None,
                 derivative_on: str = "error"):
        if derivative_on not in ("error", "measurement"):
            raise BlockError(f"PID {name!r}: derivative_on={derivative_on!r}; use 'error' or "
                             "'measurement'")
        if anti_windup not in ("back_calculation", "clamping", None):
            raise BlockError(f"PID {name!r}: anti_windup={anti_windup!r}; use "
                             "'back_calculation', 'clamping' or None")
        inputs = ("e",) if derivative_on == "error" else ("r", "y")
        super().__init__(name, inputs=inputs, outputs={"u": 1})
        p, i_, d = (parse(v, block=name, what=w) for v, w in ((kp, "kp"), (ki, "ki"),
                                                               (kd, "kd")))
        self.kp, self.ki, self.kd = p, i_, d
        if derivative_on == "error":
            e = self.input_symbols("e")[0]
            ed, ed_dot = e, self.input_derivative_symbols("e")[0]
        else:
            r, y = self.input_symbols("r")[0], self.input_symbols("y")[0]
            e = r - y
            ed, ed_dot = -y, -self.input_derivative_symbols("y")[0]
        if d.is_zero:
            D = sp.S.Zero
        elif tau is None:
            D = d * ed_dot
        else:
            tf = parse(tau, block=name, what="tau")
            _positive(name, "tau", tf)
            xd = self.new_state("D")
            self.set_derivative(xd, (ed - xd) / tf)
            D = d * (ed - xd) / tf
        v = p * e + D
        xi = None if i_.is_zero else self.new_state("I")
        if xi is not None:
            v = v + xi
        u = _limit(v, lower, upper, name)
        limited = u != v
        if xi is not None:
            rate = i_ * e
            if limited and anti_windup == "back_calculation":
                rate = rate + (u - v) / self._tracking(tracking, p, i_, d)
            elif limited and anti_windup == "clamping":
                out = []
                if upper is not None:
                    out.append(sp.And(v > parse(upper, block=name, what="upper"), rate > 0))
                if lower is not None:
                    out.append(sp.And(v < parse(lower, block=name, what="lower"), rate < 0))
                rate = sp.Piecewise((0, sp.Or(*out)), (rate, True))
            self.set_derivative(xi, rate)
        self.set_output("u", u)

    def _tracking(self, tracking, p, i_, d) -> sp.Expr:
        if tracking is not None:
            tt = parse(tracking, block=self.name, what="tracking")
            _positive(self.name, "tracking", tt)
            return tt
        if p.is_zero:
            raise BlockError(f"PID {self.name!r}: back-calculation needs tracking= (a time "
                             "constant) when kp = 0")
        ti = p / i_
        return ti if d.is_zero else sp.sqrt(ti * d / p)


def _limit(v: sp.Expr, lower: object, upper: object, name: str) -> sp.Expr:
    u = v
    if lower is not None:
        u = sp.Max(u, parse(lower, block=name, what="lower"))
    if upper is not None:
        u = sp.Min(u, parse(upper, block=name, what="upper"))
    return u


class PD(PID):
    """PD controller ``u = kp e + kd de/dt`` (a :class:`PID` with ``ki = 0``).

    Examples
    --------
    >>> PD("pd", 100.0, 5.0, derivative_on="measurement").outputs["u"]
    (100.0*pd.r - 100.0*pd.y - 5.0*pd.y_dot,)
    """

    def __init__(self, name: str, kp: object, kd: object, *, tau: object = None,
                 lower: object = None, upper: object = None, derivative_on: str = "error"):
        super().__init__(name, kp, 0.0, kd, tau=tau, lower=lower, upper=upper,
                         anti_windup=None, derivative_on=derivative_on)
