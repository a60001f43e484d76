"""Discrete (sampled) blocks: a controller as it runs on a real-time computer.

A discrete block with sample time ``Ts`` and ``offset`` acts at ``t_k = offset + k Ts``: it
samples its inputs ``u_k``, computes its outputs ``y_k = h(x_k, u_k, t_k)`` and its next state
``x_(k+1) = f(x_k, u_k, t_k)``; the outputs are held constant until the next sample (zero-order
hold). At an instant where several discrete blocks act, they act in signal order (a block
reads the fresh outputs of the blocks it depends on). Before its first sample a block outputs
zeros.

:class:`Discrete` discretises any symbolic continuous block (``"zoh"``, ``"tustin"``,
``"euler"``, ``"backward"``; linear blocks through :func:`scipy.signal.cont2discrete`, nonlinear
ones by forward Euler); :class:`DiscretePID` is the textbook backward-difference PID;
:class:`UnitDelay` delays by whole samples (and breaks algebraic loops);
:class:`ZeroOrderHold` samples and holds; :class:`DiscreteUserBlock` takes difference
equations in sympy; :class:`DiscreteFunction` takes Python functions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import ClassVar

import numpy as np
import sympy as sp

from lgraph.blocks.base import Block, BlockError, SymbolicBlock, check_name, parse
from lgraph.blocks.user import FunctionBlock, UserBlock
from lgraph.equations.state_equations import t as T

__all__ = ["Discrete", "DiscreteBlock", "DiscreteFunction", "DiscretePID", "DiscreteUserBlock",
           "Stepper", "UnitDelay", "ZeroOrderHold"]


class Stepper:
    """The numeric form of a discrete block for one run.

    Attributes
    ----------
    initial : list of float
        State at the first sample.
    step : callable
        ``step(t, x, u) -> (y, x_next)`` (lists of floats).
    output : callable or None
        ``output(t, x) -> y`` for a block without direct feedthrough (its outputs are set
        before any input is sampled); default ``step(t, x, 0)[0]``.
    """

    def __init__(self, initial: Sequence[float], step: Callable,
                 output: Callable | None = None):
        self.initial, self.step = [float(v) for v in initial], step
        self._output = output

    def output(self, t: float, x: Sequence[float], n_in: int) -> list[float]:
        if self._output is not None:
            return list(self._output(t, x))
        return list(self.step(t, x, [0.0] * n_in)[0])


def _sample_time(name: str, sample_time: object, offset: object) -> tuple[float, float]:
    try:
        ts, off = float(sample_time), float(offset)
    except (TypeError, ValueError):
        raise BlockError(f"discrete block {name!r}: sample_time and offset must be numbers") \
            from None
    if not (math.isfinite(ts) and ts > 0):
        raise BlockError(f"discrete block {name!r}: sample_time must be > 0, got {sample_time!r}")
    if not (math.isfinite(off) and off >= 0):
        raise BlockError(f"discrete block {name!r}: offset must be >= 0, got {offset!r}")
    return ts, off


class DiscreteBlock(Block):
    """Base of sampled blocks (see the module notes for the timing).

    Subclasses implement :meth:`feedthrough`, :meth:`prepare` and may list
    :attr:`parameters` (symbols that need values when the closed loop is compiled).
    """

    kind: ClassVar[str] = "discrete"

    def __init__(self, name: str, *, sample_time: float, offset: float = 0.0, inputs=None,
                 outputs=None, state_names: Sequence[str] = ()):
        super().__init__(name, inputs=inputs, outputs=outputs)
        self.sample_time, self.offset = _sample_time(name, sample_time, offset)
        for s in state_names:
            check_name(s, f"state of block {name!r}:")
        self.state_names = tuple(state_names)
        self.n_in = sum(p.size for p in self.input_ports)
        self.n_out = sum(p.size for p in self.output_ports)

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        return ()

    def local_names(self) -> set[str]:
        return set(self._ports) | set(self.state_names)

    def feedthrough(self) -> dict[str, set[str]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def prepare(self, values: Mapping[str, float]) -> Stepper:  # pragma: no cover - abstract
        """A :class:`Stepper` for one run, with parameter ``values`` by name."""
        raise NotImplementedError


def _numeric(block: str, exprs: Sequence[sp.Expr], args: Sequence[sp.Symbol],
             values: Mapping[str, float]) -> Callable:
    """``f(*args) -> list`` of ``exprs`` with parameters replaced by ``values``."""
    allowed = set(args)
    rep = {}
    missing = set()
    for e in exprs:
        for s in e.free_symbols - allowed:
            if s.name in values:
                rep[s] = sp.Float(values[s.name])
            else:
                missing.add(s.name)
    if missing:
        raise BlockError(f"discrete block {block!r}: parameters without a value: "
                         f"{sorted(missing)}; give them to compile(parameters=...)")
    ex = [e.xreplace(rep).replace(sp.DiracDelta, lambda *a: sp.S.Zero) for e in exprs]
    f = sp.lambdify(list(args), ex, "math")
    return lambda *a: [float(v) for v in f(*a)]


class DiscreteUserBlock(DiscreteBlock):
    """Difference equations in sympy: ``x[k+1] = update(x, u, t)``, ``y = output(x, u, t)``.

    Names in the expressions as for :class:`~lgraph.blocks.UserBlock` (inputs, states, ``t``,
    parameters); input derivatives are not available.

    Examples
    --------
    A moving average of the last two samples:

    >>> b = DiscreteUserBlock("avg", sample_time=1e-3, inputs=["u"], states={"p": 0.0},
    ...                       update={"p": "u"}, outputs={"y": "(u + p)/2"})
    >>> s = b.prepare({})
    >>> s.step(0.0, [1.0], [3.0])
    ([2.0], [3.0])
    """

    def __init__(self, name: str, *, sample_time: float, inputs=(), outputs: Mapping,
                 states: Mapping[str, object] | None = None,
                 update: Mapping[str, object] | None = None, offset: float = 0.0):
        law = UserBlock(name, inputs=inputs, outputs=outputs, states=states, derivatives=update)
        super().__init__(name, sample_time=sample_time, offset=offset,
                         inputs={p.name: p.size for p in law.input_ports},
                         outputs={p.name: p.size for p in law.output_ports},
                         state_names=law.state_names)
        dots = {s for p in law.input_ports for s in law.input_derivative_symbols(p.name)}
        if any(e.free_symbols & dots for e in law._expressions()):
            raise BlockError(f"discrete block {name!r}: input derivatives (<input>_dot) are not "
                             "available in a discrete block; use differences of samples")
        self.law = law

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        return self.law.parameters

    def feedthrough(self) -> dict[str, set[str]]:
        return self.law.feedthrough()

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        law = self.law
        u = [s for p in law.input_ports for s in law.input_symbols(p.name)]
        args = [T, *law.states, *u]
        ys = [e for p in law.output_ports for e in law.outputs[p.name]]
        fy = _numeric(self.name, ys, args, values)
        fx = _numeric(self.name, list(law.rhs), args, values)
        x0 = _numeric(self.name, list(law.initial), [], values)()

        def step(t, x, uu):
            return fy(t, *x, *uu), fx(t, *x, *uu)

        return Stepper(x0, step)


class Discrete(DiscreteBlock):
    """A symbolic continuous block run at a sample time.

    Parameters
    ----------
    block : SymbolicBlock
        The continuous law (a PID, a filter, a user block ...); it is not itself added to the
        diagram: the discrete block takes its ports and its name (or ``name``).
    sample_time : float
    method : {None, "zoh", "tustin", "euler", "backward"}
        Linear time-invariant blocks: exact zero-order-hold equivalent, bilinear (Tustin),
        forward or backward Euler, via :func:`scipy.signal.cont2discrete`. Other blocks: only
        ``"euler"`` (``x_(k+1) = x_k + Ts f(x_k, u_k, t_k)``). ``None``: ``"tustin"`` if
        linear, else ``"euler"``.
    offset : float
    name : str, optional

    Notes
    -----
    Initial values apply to the discrete state; for ``"tustin"`` and ``"backward"`` that is a
    transformed state (equal to the continuous one only at rest). Tustin and backward Euler feed
    inputs through to outputs whenever a state links them.

    Examples
    --------
    >>> from lgraph.blocks import LowPass
    >>> d = Discrete(LowPass("f", 0.01), 1e-3, method="zoh")
    >>> y, x = d.prepare({}).step(0.0, [0.0], [1.0])
    >>> y, round(x[0], 6)
    ([0.0], 0.095163)
    """

    _METHODS: ClassVar[dict[str, str]] = {"zoh": "zoh", "tustin": "bilinear", "euler": "euler",
                                          "backward": "backward_diff"}

    def __init__(self, block: SymbolicBlock, sample_time: float, *, method: str | None = None,
                 offset: float = 0.0, name: str | None = None):
        if not isinstance(block, SymbolicBlock):
            raise BlockError(f"Discrete() needs a symbolic block, got {block!r}; for Python "
                             "code use DiscreteFunction")
        nm = name or block.name
        dots = {s for p in block.input_ports for s in block.input_derivative_symbols(p.name)}
        if any(e.free_symbols & dots for e in block._expressions()):
            raise BlockError(f"discrete block {nm!r}: {block.name!r} uses exact input "
                             "derivatives, which a sampled block cannot; give the derivative a "
                             "filter (tau=...) or use DiscretePID")
        self.linear = block.linear_form()
        if method is None:
            method = "tustin" if self.linear is not None else "euler"
        if method not in self._METHODS:
            raise BlockError(f"discrete block {nm!r}: method {method!r}; use one of "
                             f"{list(self._METHODS)}")
        if method != "euler" and self.linear is None:
            raise BlockError(f"discrete block {nm!r}: method {method!r} needs a linear "
                             f"time-invariant block and {block.name!r} is not; use "
                             "method='euler'")
        super().__init__(nm, sample_time=sample_time, offset=offset,
                         inputs={p.name: p.size for p in block.input_ports},
                         outputs={p.name: p.size for p in block.output_ports},
                         state_names=block.state_names)
        self.block, self.method = block, method

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        return self.block.parameters

    def feedthrough(self) -> dict[str, set[str]]:
        direct = self.block.feedthrough()
        if self.method in ("zoh", "euler") or not self.block.states:
            return direct
        b = self.block
        reach: dict[str, set[sp.Symbol]] = {}
        for p in b.input_ports:
            found: set[sp.Symbol] = set()
            frontier = set(b.input_symbols(p.name))
            while frontier:
                new = {x for x, f in zip(b.states, b.rhs, strict=True)
                       if f.free_symbols & frontier and x not in found}
                found |= new
                frontier = new
            reach[p.name] = found
        out = {}
        for port, exprs in b.outputs.items():
            fs = set().union(*(e.free_symbols for e in exprs))
            out[port] = direct[port] | {p for p, xs in reach.items() if fs & xs}
        return out

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        b = self.block
        x0 = _numeric(self.name, list(b.initial), [], values)()
        u = [s for p in b.input_ports for s in b.input_symbols(p.name)]
        exo = list(b.exogenous)
        signals = [b.exogenous[s].signal for s in exo]
        ts = self.sample_time
        if self.method == "euler" and self.linear is None:
            args = [T, *b.states, *u, *exo]
            ys = [e for p in b.output_ports for e in b.outputs[p.name]]
            fy = _numeric(self.name, ys, args, values)
            fx = _numeric(self.name, list(b.rhs), args, values)

            def step(t, x, uu):
                w = [s.value(t) for s in signals]
                dx = fx(t, *x, *uu, *w)
                return fy(t, *x, *uu, *w), [a + ts * d for a, d in zip(x, dx, strict=True)]

            return Stepper(x0, step)
        from scipy.signal import cont2discrete

        mats = []
        for m in self.linear:
            f = _numeric(self.name, list(m), [], values)
            mats.append(np.array(f(), dtype=float).reshape(m.shape))
        A, B, C, D = mats
        if A.shape[0]:
            Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), ts, method=self._METHODS[self.method])
        else:
            Ad, Bd, Cd, Dd = A, B, C, D

        def lstep(t, x, uu):
            xv, uv = np.asarray(x, dtype=float), np.asarray(uu, dtype=float)
            y = Cd @ xv + Dd @ uv
            return y.tolist(), (Ad @ xv + Bd @ uv).tolist()

        return Stepper(x0, lstep)


class DiscretePID(DiscreteBlock):
    """PID in backward differences, as coded on a real-time computer.

    At each sample: ``P = kp e``, ``D_k = (tau D_(k-1) + kd (e_d,k - e_d,k-1))/(tau + Ts)``
    (``tau = 0``: the plain difference quotient; the first sample has no derivative kick),
    ``v = P + I + D``, ``u = min(max(v, lower), upper)``; then the integral advances by forward
    Euler, ``I += Ts ki e`` plus the anti-windup law: ``"clamping"`` skips the increment while
    ``v`` is beyond a limit and ``ki e`` pushes further out, ``"back_calculation"`` adds
    ``Ts (u - v)/tracking``. Ports and ``derivative_on`` as :class:`~lgraph.blocks.PID`.

    Examples
    --------
    >>> c = DiscretePID("pd", 10.0, kd=1.0, sample_time=0.01)
    >>> s = c.prepare({})
    >>> y0, x = s.step(0.0, s.initial, [1.0])
    >>> y1, x = s.step(0.01, x, [1.5])
    >>> y0, y1
    ([10.0], [65.0])
    """

    def __init__(self, name: str, kp: object, ki: object = 0.0, kd: object = 0.0, *,
                 sample_time: float, tau: object = 0.0, lower: object = None,
                 upper: object = None, anti_windup: str | None = "clamping",
                 tracking: object = None, derivative_on: str = "error", offset: float = 0.0):
        if derivative_on not in ("error", "measurement"):
            raise BlockError(f"PID {name!r}: derivative_on={derivative_on!r}; use 'error' or "
                             "'measurement'")
        if anti_windup not in ("back_calculation", "clamping", None):
            raise BlockError(f"PID {name!r}: anti_windup={anti_windup!r}; use "
                             "'back_calculation', 'clamping' or None")
        if anti_windup == "back_calculation" and tracking is None:
            raise BlockError(f"discrete PID {name!r}: back-calculation needs tracking= (s)")
        inputs = ("e",) if derivative_on == "error" else ("r", "y")
        super().__init__(name, sample_time=sample_time, offset=offset, inputs=inputs,
                         outputs={"u": 1}, state_names=("I", "D", "e_prev", "started"))
        self.gains = {k: parse(v, block=name, what=k) for k, v in
                      (("kp", kp), ("ki", ki), ("kd", kd), ("tau", tau))}
        self.limits = tuple(None if v is None else parse(v, block=name, what=w)
                            for v, w in ((lower, "lower"), (upper, "upper")))
        self.tracking = None if tracking is None else parse(tracking, block=name,
                                                            what="tracking")
        self.anti_windup, self.derivative_on = anti_windup, derivative_on

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        exprs = [*self.gains.values(), *(v for v in self.limits if v is not None)]
        if self.tracking is not None:
            exprs.append(self.tracking)
        fs = set().union(*(e.free_symbols for e in exprs))
        return tuple(sorted(fs, key=lambda s: s.name))

    def feedthrough(self) -> dict[str, set[str]]:
        return {"u": {p.name for p in self.input_ports}}

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        exprs = [*self.gains.values(), *(v if v is not None else sp.S.Zero for v in self.limits),
                 self.tracking if self.tracking is not None else sp.S.One]
        kp, ki, kd, tau, lo, hi, tt = _numeric(self.name, exprs, [], values)()
        lo = -math.inf if self.limits[0] is None else lo
        hi = math.inf if self.limits[1] is None else hi
        ts, mode, meas = self.sample_time, self.anti_windup, self.derivative_on == "measurement"

        def step(t, x, u):
            integ, dterm, prev, started = x
            e = u[0] - u[1] if meas else u[0]
            ed = -u[1] if meas else e
            if not started:
                prev = ed
            dterm = (tau * dterm + kd * (ed - prev)) / (tau + ts)
            v = kp * e + integ + dterm
            out = min(max(v, lo), hi)
            inc = ts * ki * e
            if mode == "clamping" and ((v > hi and inc > 0) or (v < lo and inc < 0)):
                inc = 0.0
            elif mode == "back_calculation":
                inc += ts * (out - v) / tt
            return [out], [integ + inc, dterm, ed, 1.0]

        return Stepper([0.0, 0.0, 0.0, 0.0], step)


class UnitDelay(DiscreteBlock):
    """``y_k = u_(k - samples)`` (``initial`` before that): an exact delay of whole samples.

    It has no direct feedthrough, so it breaks algebraic loops.

    Examples
    --------
    >>> s = UnitDelay("z", sample_time=0.1, samples=2).prepare({})
    >>> x = s.initial
    >>> [s.step(0, x, [v])[0][0] for v in (1.0,)], len(x)
    ([0.0], 2)
    """

    same_unit = (("u", "y"),)

    def __init__(self, name: str, *, sample_time: float, samples: int = 1, size: int = 1,
                 initial: float = 0.0, offset: float = 0.0):
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise BlockError(f"unit delay {name!r}: samples must be an int >= 1")
        super().__init__(name, sample_time=sample_time, offset=offset, inputs={"u": size},
                         outputs={"y": size},
                         state_names=tuple(f"z{k}" for k in range(samples * size)))
        self.samples, self.size, self.initial_value = samples, size, float(initial)

    def feedthrough(self) -> dict[str, set[str]]:
        return {"y": set()}

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        n = self.size

        def step(t, x, u):
            return list(x[:n]), [*x[n:], *u]

        return Stepper([self.initial_value] * (self.samples * n), step,
                       lambda t, x: list(x[:n]))


class ZeroOrderHold(DiscreteBlock):
    """Sample ``u`` at the sample instants and hold it: ``y_k = u_k``.

    Examples
    --------
    >>> ZeroOrderHold("h", sample_time=1e-3).prepare({}).step(0.0, [], [2.5])
    ([2.5], [])
    """

    same_unit = (("u", "y"),)

    def __init__(self, name: str, *, sample_time: float, size: int = 1, offset: float = 0.0):
        super().__init__(name, sample_time=sample_time, offset=offset, inputs={"u": size},
                         outputs={"y": size})

    def feedthrough(self) -> dict[str, set[str]]:
        return {"y": {"u"}}

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        return Stepper([], lambda t, x, u: (list(u), []))


class DiscreteFunction(DiscreteBlock):
    """A sampled block computed by Python functions.

    Parameters
    ----------
    output : callable
        ``output(t, x, u) -> y`` (numpy arrays in, a sequence of all output elements out).
    update : callable, optional
        ``update(t, x, u) -> x_next`` (required with states).
    states : mapping or sequence, optional
        Initial values by name (or names, starting at 0).
    feedthrough : bool
        Whether ``output`` reads ``u``.

    Examples
    --------
    >>> b = DiscreteFunction("cnt", sample_time=0.5, outputs=["n"], states={"k": 0.0},
    ...                      output=lambda t, x, u: [x[0]], update=lambda t, x, u: [x[0] + 1])
    >>> b.prepare({}).step(0.0, [3.0], [])
    ([3.0], [4.0])
    """

    def __init__(self, name: str, *, sample_time: float, inputs=(), outputs,
                 output: Callable, update: Callable | None = None,
                 states: Mapping[str, float] | Sequence[str] | None = None,
                 feedthrough: bool = True, offset: float = 0.0):
        if states and update is None:
            raise BlockError(f"discrete function {name!r}: states need update=f(t, x, u)")
        fb = FunctionBlock(name, inputs=inputs, outputs=outputs, output=output,
                           derivative=update, states=states, feedthrough=feedthrough)
        super().__init__(name, sample_time=sample_time, offset=offset,
                         inputs={p.name: p.size for p in fb.input_ports},
                         outputs={p.name: p.size for p in fb.output_ports},
                         state_names=fb.state_names)
        self.function = fb

    def feedthrough(self) -> dict[str, set[str]]:
        return self.function.feedthrough()

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        fb = self.function

        def step(t, x, u):
            return fb.evaluate_output(t, x, u), fb.evaluate_derivative(t, x, u, what="update")

        return Stepper(fb.initial, step,
                       lambda t, x: fb.evaluate_output(t, x, [0.0] * fb.n_in))
