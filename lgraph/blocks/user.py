"""User blocks: a law in sympy expressions, or Python functions with their own states.

:class:`UserBlock` keeps the closed loop symbolic: its expressions merge into the closed-loop
:class:`~lgraph.StateEquations` (a model-based controller written this way can be inspected and
simplified with the plant). :class:`FunctionBlock` runs arbitrary Python; its outputs enter the
compiled closed loop as inputs ``<block>.<port>`` computed at every right-hand-side evaluation,
and its states are integrated with the rest (the integrator then differences the Jacobian).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import ClassVar

import numpy as np
import sympy as sp

from lgraph.blocks.base import Block, BlockError, SymbolicBlock, check_name, parse
from lgraph.blocks.substitution import substitute
from lgraph.equations.state_equations import t as T

__all__ = ["FunctionBlock", "UserBlock"]


class UserBlock(SymbolicBlock):
    """A continuous block defined by sympy expressions (or strings).

    In the expressions: an input ``u`` is ``u`` (elements ``u_0``, ``u_1`` ... of a vector
    input), its exact time derivative ``u_dot`` (``u_0_dot`` ...), a state ``x`` is ``x``, time is
    ``t``; every other name is a parameter, shared with the plant and the other blocks and given
    a value when the closed loop is compiled.

    Parameters
    ----------
    name : str
    inputs : sequence of str or mapping name -> size
    outputs : mapping
        Output name -> expression (a sequence of expressions for a vector output).
    states : mapping, optional
        State name -> initial value.
    derivatives : mapping, optional
        State name -> derivative expression (one for every state).
    units : mapping, optional
        Port name -> SI unit (``{"i": "A"}``): checked when connected, shown in results.

    Examples
    --------
    The paper's model-based force controller, Eq. (27):

    >>> c = UserBlock("mbfc", inputs=["F_d", "F_s"],
    ...               outputs={"i": "(F_d_dot + K_F*(F_d - F_s) - K_sv0)/K_sv"})
    >>> c.outputs["i"]
    ((K_F*(mbfc.F_d - mbfc.F_s) - K_sv0 + mbfc.F_d_dot)/K_sv,)
    >>> [p.name for p in c.parameters]
    ['K_F', 'K_sv', 'K_sv0']
    """

    def __init__(self, name: str, *, inputs: Sequence[str] | Mapping[str, int] = (),
                 outputs: Mapping[str, object], states: Mapping[str, object] | None = None,
                 derivatives: Mapping[str, object] | None = None,
                 units: Mapping[str, str] | None = None):
        if not isinstance(outputs, Mapping) or not outputs:
            raise BlockError(f"user block {name!r}: outputs must be a mapping name -> "
                             "expression with at least one entry")

        def size_of(v):
            return 1 if isinstance(v, str | sp.Basic) or not isinstance(v, Iterable) else len(
                list(v))

        super().__init__(name, inputs=inputs, outputs={k: size_of(v) for k, v in
                                                       outputs.items()}, units=units)
        states = dict(states or {})
        derivatives = dict(derivatives or {})
        local: dict[sp.Symbol, sp.Symbol] = {}
        for p in self.input_ports:
            syms, dots = self.input_symbols(p.name), self.input_derivative_symbols(p.name)
            if p.size == 1:
                local[sp.Symbol(p.name)] = syms[0]
                local[sp.Symbol(f"{p.name}_dot")] = dots[0]
            else:
                for i in range(p.size):
                    local[sp.Symbol(f"{p.name}_{i}")] = syms[i]
                    local[sp.Symbol(f"{p.name}_{i}_dot")] = dots[i]
        for s, x0 in states.items():
            local[sp.Symbol(s)] = self.new_state(s, x0)
        local[sp.Symbol("t")] = T
        problems = []
        missing = sorted(set(states) - set(derivatives))
        extra = sorted(set(derivatives) - set(states))
        if missing:
            problems.append(f"user block {name!r}: states {missing} have no derivative; give "
                            "derivatives={name: expression}")
        if extra:
            problems.append(f"user block {name!r}: derivatives given for {extra}, which are not "
                            f"states (states: {sorted(states)})")
        if problems:
            raise BlockError(problems)

        memo: dict = {}

        def read(v, what):
            return substitute(parse(v, block=name, what=what), local, memo)

        for s, e in derivatives.items():
            self.set_derivative(local[sp.Symbol(s)], read(e, f"derivative of {s}"))
        for port, v in outputs.items():
            items = [v] if self.port(port).size == 1 else list(v)
            self.set_output(port, [read(e, f"output {port}") for e in items])


class FunctionBlock(Block):
    """A continuous block computed by Python functions, with optional states.

    Parameters
    ----------
    name : str
    inputs, outputs : sequence of str or mapping name -> size
    output : callable
        ``output(t, x, u) -> y``: ``x`` the block's states and ``u`` its inputs (numpy arrays,
        ports concatenated in declaration order), ``y`` a sequence of all output elements.
    derivative : callable, optional
        ``derivative(t, x, u) -> x'`` (required when there are states).
    states : mapping or sequence, optional
        State name -> initial value (or names, starting at 0).
    feedthrough : bool
        Whether ``output`` uses ``u`` (default True). A block without feedthrough breaks
        algebraic loops; one with feedthrough is evaluated after the signals it reads.
    units : mapping, optional
        Port name -> SI unit (``{"y": "N"}``): checked when connected, shown in results.

    Notes
    -----
    The block's outputs are inputs ``<block>.<port>`` of the compiled closed loop, evaluated in
    every right-hand-side call; the closed-loop Jacobian is then left to the integrator's
    finite differences. Output derivatives are not available (a plant input derivative or an
    ideal derivative block fed by it is an error).

    Examples
    --------
    >>> import math
    >>> b = FunctionBlock("sq", inputs=["u"], outputs=["y"],
    ...                   output=lambda t, x, u: [math.copysign(u[0] ** 2, u[0])])
    >>> b.evaluate_output(0.0, [], [-3.0])
    [-9.0]
    """

    kind: ClassVar[str] = "function"

    def __init__(self, name: str, *, inputs: Sequence[str] | Mapping[str, int] = (),
                 outputs: Sequence[str] | Mapping[str, int],
                 output: Callable, derivative: Callable | None = None,
                 states: Mapping[str, float] | Sequence[str] | None = None,
                 feedthrough: bool = True, units: Mapping[str, str] | None = None):
        super().__init__(name, inputs=inputs, outputs=outputs, units=units)
        if not self.output_ports:
            raise BlockError(f"function block {name!r}: give at least one output")
        if not callable(output) or (derivative is not None and not callable(derivative)):
            raise BlockError(f"function block {name!r}: output and derivative must be callables "
                             "f(t, x, u)")
        if isinstance(states, Mapping):
            init = {k: float(v) for k, v in states.items()}
        else:
            init = dict.fromkeys(states or (), 0.0)
        for s in init:
            check_name(s, f"state of block {name!r}:")
            if s in self._ports:
                raise BlockError(f"function block {name!r}: state {s!r} has a port's name")
        if init and derivative is None:
            raise BlockError(f"function block {name!r}: states {list(init)} need derivative="
                             "f(t, x, u)")
        self.state_names = tuple(init)
        self.initial = tuple(init.values())
        self.output_fn, self.derivative_fn = output, derivative
        self.has_feedthrough = bool(feedthrough)
        self.n_in = sum(p.size for p in self.input_ports)
        self.n_out = sum(p.size for p in self.output_ports)

    def local_names(self) -> set[str]:
        return set(self._ports) | set(self.state_names)

    def feedthrough(self) -> dict[str, set[str]]:
        ins = {p.name for p in self.input_ports} if self.has_feedthrough else set()
        return {p.name: set(ins) for p in self.output_ports}

    def evaluate_output(self, t: float, x, u) -> list[float]:
        """``output(t, x, u)`` as a list of floats, checked for length and finiteness."""
        y = self.output_fn(t, np.asarray(x, dtype=float), np.asarray(u, dtype=float))
        return self._checked(y, self.n_out, "output")

    def evaluate_derivative(self, t: float, x, u, *, what: str = "derivative") -> list[float]:
        """``derivative(t, x, u)`` as a list of floats (``what`` names it in errors)."""
        if not self.state_names:
            return []
        dx = self.derivative_fn(t, np.asarray(x, dtype=float), np.asarray(u, dtype=float))
        return self._checked(dx, len(self.state_names), what)

    def _checked(self, v, n: int, what: str) -> list[float]:
        try:
            out = [float(a) for a in np.asarray(v, dtype=float).ravel()]
        except (TypeError, ValueError):
            raise BlockError(f"function block {self.name!r}: {what}() returned {v!r}, not "
                             "numbers") from None
        if len(out) != n:
            raise BlockError(f"function block {self.name!r}: {what}() returned {len(out)} "
                             f"values, expected {n}")
        if not all(np.isfinite(out)):
            raise BlockError(f"function block {self.name!r}: {what}() returned non-finite "
                             f"values {out}")
        return out
