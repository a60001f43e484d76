"""Sensors: a plant variable (or any signal) with lag, transport delay, noise, quantisation.

Give the measured signal as ``measure`` (a port: ``plant["P_1"]``, or an expression of plant
variables through ``plant.output("A_1*P_1 - A_2*P_2", name="F_p")``) and the sensor wires itself
when added to a diagram; or connect its input ``u`` later.

Continuous :class:`Sensor`, in signal order ``u -> delay -> lag -> + noise -> quantise -> y``:

- ``delay``: the ``[order/order]`` Padé approximant of ``exp(-delay s)`` (states ``p1..pn``);
  exact gain, phase error 0.86 degrees at ``3/delay`` rad/s for order 3 (see
  :class:`~lgraph.blocks.Delay`); it has a direct term.
- ``lag``: first-order ``lag y' = u - y`` (state ``x``, starting at ``initial``).
- ``noise``: a band-limited :class:`~lgraph.blocks.RandomSignal` of RMS ``noise`` up to
  ``noise_bandwidth`` Hz with ``seed`` (periodic with ``noise_period``), an input
  ``<sensor>.noise`` of the compiled loop.
- ``quantization``: ``q floor(v/q + 1/2)`` (round to the nearest multiple of ``q``).

:class:`SampledSensor` is the sensor read by a real-time computer: sampled every
``sample_time`` s, the lag as the exact discrete equivalent of the first-order filter on the
samples (``x_k = a x_(k-1) + (1 - a) u_k``, ``a = exp(-Ts/lag)``), the delay as a buffer of
``delay/Ts`` whole samples (exact), white Gaussian noise of standard deviation ``noise`` per
sample (``numpy.random.default_rng(seed)``, restarted every run), then quantisation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import sympy as sp

from lgraph.blocks.base import BlockError, Port, SymbolicBlock, parse
from lgraph.blocks.discrete import DiscreteBlock, Stepper
from lgraph.blocks.dynamic import normalized, pade, realize
from lgraph.blocks.numeric import RandomSignal

__all__ = ["SampledSensor", "Sensor"]


def _positive(name: str, what: str, v: object) -> float | sp.Expr:
    e = parse(v, block=name, what=what)
    if e.is_number and not e > 0:
        raise BlockError(f"sensor {name!r}: {what} must be > 0, got {v!r}")
    return e


def _attach(block, measure: Port | None) -> None:
    if measure is None:
        return
    if not isinstance(measure, Port):
        raise BlockError(f"sensor {block.name!r}: measure must be a port (plant['P_1'], "
                         f"plant.output('expression'), block.out), got {measure!r}")
    if measure.direction != "output":
        raise BlockError(f"sensor {block.name!r}: measure {measure.path} is an input; give an "
                         "output port")
    block.pending["u"] = measure
    if measure.unit and not block.port("u").unit:  # a sensor reads in the measured unit
        block.port("u").unit = block.port("y").unit = measure.unit


class Sensor(SymbolicBlock):
    """A continuous sensor (see the module notes for the laws and their order).

    Parameters
    ----------
    name : str
    measure : Port, optional
        The measured signal; connected when the sensor is added to a diagram.
    lag : float, optional
        Time constant in s.
    delay : float, optional
        Transport delay in s (Padé of order ``delay_order``).
    noise : float, optional
        RMS of additive noise (needs ``noise_bandwidth``).
    quantization : float, optional
        Resolution.
    initial : float
        Initial output of the lag.

    Examples
    --------
    >>> s = Sensor("p1", lag=1e-3, quantization=1e5)
    >>> s.outputs["y"]
    (100000.0*floor(1.0e-5*p1.x + 1/2),)
    """

    def __init__(self, name: str, measure: Port | None = None, *, lag: object = None,
                 delay: object = None, delay_order: int = 3, noise: float | None = None,
                 noise_bandwidth: float | None = None, noise_period: float = 1.0,
                 seed: int = 0, quantization: object = None, initial: object = 0.0,
                 unit: str = ""):
        super().__init__(name, inputs={"u": 1}, outputs={"y": 1},
                         units={"u": unit, "y": unit} if unit else None)
        _attach(self, measure)
        v: sp.Expr = self.input_symbols("u")[0]
        if delay is not None:
            num, den = pade(_positive(name, "delay", delay), delay_order)
            num, den = normalized(list(num), list(den))
            v = realize(self, num, den, v, "p", [0.0] * delay_order)
        if lag is not None:
            tau = _positive(name, "lag", lag)
            x = self.new_state("x", initial)
            self.set_derivative(x, (v - x) / tau)
            v = x
        self.noise_source = None
        if noise is not None:
            if noise_bandwidth is None:
                raise BlockError(f"sensor {name!r}: continuous noise needs noise_bandwidth= "
                                 "(Hz); or use SampledSensor for white noise per sample")
            src = RandomSignal(f"{name}_noise", rms=noise, bandwidth=noise_bandwidth,
                               period=noise_period, seed=seed)
            self.noise_source = src
            v = v + self.add_exogenous(src.exogenous_signal(0, f"{name}.noise"))
        if quantization is not None:
            q = _positive(name, "quantization", quantization)
            v = q * sp.floor(v / q + sp.Rational(1, 2))
        self.set_output("y", v)


class SampledSensor(DiscreteBlock):
    """A sensor read at a sample time (see the module notes).

    Parameters
    ----------
    name : str
    measure : Port, optional
    sample_time : float
    lag, delay, noise, quantization : float, optional
        ``delay`` must be a whole number of samples; ``noise`` is the standard deviation per
        sample.
    seed : int
    initial : float
        Lag state before the first sample, and the output until delayed samples arrive.

    Examples
    --------
    >>> s = SampledSensor("x", sample_time=1e-3, delay=2e-3, quantization=0.5).prepare({})
    >>> x = s.initial
    >>> outs = []
    >>> for u in (1.2, 2.2, 3.2, 4.2):
    ...     y, x = s.step(0.0, x, [u])
    ...     outs.append(y[0])
    >>> outs
    [0.0, 0.0, 1.0, 2.0]
    """

    def __init__(self, name: str, measure: Port | None = None, *, sample_time: float,
                 lag: float | None = None, delay: float | None = None,
                 noise: float | None = None, seed: int = 0,
                 quantization: float | None = None, initial: float = 0.0, offset: float = 0.0,
                 unit: str = ""):
        ts = float(sample_time)
        n = 0
        if delay is not None:
            n = round(float(delay) / ts) if ts > 0 else 0
            if delay < 0 or abs(n * ts - float(delay)) > 1e-9 * max(1.0, float(delay) / ts) * ts:
                raise BlockError(f"sampled sensor {name!r}: delay {delay!r} s is not a whole "
                                 f"number of samples of {ts!r} s; use a multiple, or a "
                                 "continuous Sensor (Padé)")
        states = (*(("x",) if lag is not None else ()), *(f"z{k}" for k in range(n)))
        super().__init__(name, sample_time=sample_time, offset=offset, inputs={"u": 1},
                         outputs={"y": 1}, state_names=states)
        if unit:
            self.port("u").unit = self.port("y").unit = unit
        for what, val in (("lag", lag), ("noise", noise), ("quantization", quantization)):
            if val is not None and not float(val) > 0:
                raise BlockError(f"sampled sensor {name!r}: {what} must be > 0, got {val!r}")
        _attach(self, measure)
        self.lag, self.delay_samples, self.noise = lag, n, noise
        self.quantization, self.seed, self.initial_value = quantization, seed, float(initial)

    def feedthrough(self) -> dict[str, set[str]]:
        return {"y": set() if self.delay_samples else {"u"}}

    def prepare(self, values: Mapping[str, float]) -> Stepper:
        a = None if self.lag is None else math.exp(-self.sample_time / float(self.lag))
        rng = np.random.default_rng(self.seed)
        sigma, q = self.noise, self.quantization

        n = self.delay_samples
        lagged = a is not None

        def step(t, x, u):
            v = u[0]
            if lagged:
                v = a * x[0] + (1.0 - a) * v
            reading = v
            if sigma is not None:
                reading += float(rng.normal(0.0, sigma))
            if q is not None:
                reading = q * math.floor(reading / q + 0.5)
            head = [v] if lagged else []
            if not n:
                return [reading], head
            buf = list(x[1:] if lagged else x)
            return [buf[0]], head + buf[1:] + [reading]

        init = [self.initial_value] * (len(self.state_names))
        return Stepper(init, step, (lambda t, x: [x[1 if lagged else 0]]) if n else None)
