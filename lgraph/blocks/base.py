"""Ports, the block base classes and the error family of signal blocks.

A block has named input and output *ports*; a port carries a signal of ``size`` scalar
elements. A *symbolic* block (:class:`SymbolicBlock`) states its law in sympy: states with
derivative expressions, outputs as expressions of its states, its inputs, input derivatives,
parameters and time ``t``. Every symbol of a block is global and unambiguous: the input ``u`` of
block ``pd`` is the symbol ``pd.u`` (elements ``pd.u[0]``, ``pd.u[1]`` of a vector port), its
state ``x`` the symbol ``pd.x``, the derivative of an input ``pd.u_dot``. Any other name is a
parameter, shared with the plant (a model-based controller may use the plant's ``A_1``).

*Direct feedthrough* follows from the expressions: an output that depends on an input (or on an
input's derivative) feeds it through; that is what the algebraic-loop check of a
:class:`~lgraph.blocks.Diagram` uses.

Numeric signals of time that a symbolic block needs (a table, random noise) are *exogenous*
(:class:`Exogenous`): a symbol with a :class:`~lgraph.numerics.Signal` behind it, which becomes an
input of the compiled closed loop fed by that signal, with exact derivatives on request.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, ClassVar

import sympy as sp

from lgraph.equations.state_equations import t as T
from lgraph.errors import LGraphError
from lgraph.expressions.parser import ValueProblem, parse_value

__all__ = ["Block", "BlockError", "Exogenous", "Port", "SymbolicBlock"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class BlockError(LGraphError):
    """A block, a port, a connection or a diagram is ill-formed.

    Like every :class:`lgraph.errors.LGraphError`, it lists all problems found (``.problems``),
    each naming the block or port and saying how to fix it.
    """


def check_name(name: object, what: str = "block") -> str:
    """Return ``name`` if it is a valid block/port name (an identifier), else raise."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise BlockError(
            f"{what} name {name!r} is not valid: use letters, digits and '_' "
            "(no dots: 'pid.u' means port u of block pid)"
        )
    return name


def element_name(path: str, size: int, i: int) -> str:
    """Name of element ``i`` of a signal called ``path`` with ``size`` elements."""
    return path if size == 1 else f"{path}[{i}]"


def parse(value: object, *, block: str, what: str) -> sp.Expr:
    """Parse a number, string or sympy expression; errors name the block and the quantity."""
    try:
        return parse_value(value)
    except ValueProblem as exc:
        raise BlockError(f"block {block!r}: {what}: {exc}") from None


def broadcast(value: object, size: int, *, block: str, what: str) -> tuple[sp.Expr, ...]:
    """A parameter given as one value or one value per element, as ``size`` expressions."""
    if isinstance(value, str | sp.Basic) or not isinstance(value, Iterable):
        e = parse(value, block=block, what=what)
        return (e,) * size
    items = list(value)
    if len(items) != size:
        raise BlockError(
            f"block {block!r}: {what} has {len(items)} values for a signal of size {size}; "
            "give one value or one per element"
        )
    return tuple(parse(v, block=block, what=f"{what}[{i}]") for i, v in enumerate(items))


def sizes(spec: Mapping[str, int] | Sequence[str] | None, *, block: str, what: str
          ) -> dict[str, int]:
    """Port sizes from a mapping ``name -> size`` or a sequence of names (size 1)."""
    if spec is None:
        return {}
    if isinstance(spec, str):
        spec = [spec]
    items = spec.items() if isinstance(spec, Mapping) else ((n, 1) for n in spec)
    out: dict[str, int] = {}
    for n, s in items:
        check_name(n, f"{what} port of block {block!r}:")
        if isinstance(s, bool) or not isinstance(s, int) or s < 1:
            raise BlockError(f"block {block!r}: {what} port {n!r} has size {s!r}; give an int >= 1")
        out[n] = s
    return out


class Port:
    """One input or output of a block or plant.

    Attributes
    ----------
    owner : Block or Plant
    name : str
    direction : {"input", "output"}
    size : int
        Number of scalar elements.
    unit : str
        SI unit if known (``""`` accepts any).
    """

    __slots__ = ("direction", "name", "owner", "size", "unit")

    def __init__(self, owner: Any, name: str, direction: str, size: int = 1, unit: str = ""):
        self.owner, self.name, self.direction = owner, name, direction
        self.size, self.unit = size, unit

    @property
    def path(self) -> str:
        """``"<owner>.<port>"``, as accepted by :meth:`Diagram.connect`."""
        return f"{self.owner.name}.{self.name}"

    def element_names(self) -> list[str]:
        return [element_name(self.path, self.size, i) for i in range(self.size)]

    def __repr__(self) -> str:
        size = "" if self.size == 1 else f", size {self.size}"
        unit = f" [{self.unit}]" if self.unit else ""
        return f"<{self.direction} {self.path}{unit}{size}>"


class Exogenous:
    """A numeric signal of time that enters the closed loop as an input.

    Parameters
    ----------
    symbol : sympy.Symbol
        The symbol used in the block's expressions.
    signal : Signal
        Object with ``value(t)`` and ``derivative(t)``.
    derivative : callable, optional
        Returns the :class:`Exogenous` of the time derivative (exact); ``None`` if not
        available.
    """

    def __init__(self, symbol: sp.Symbol, signal: Any,
                 derivative: Callable[[], Exogenous] | None = None):
        self.symbol, self.signal, self._derivative = symbol, signal, derivative

    def derivative(self) -> Exogenous | None:
        return None if self._derivative is None else self._derivative()

    def __repr__(self) -> str:
        return f"Exogenous({self.symbol}, {self.signal!r})"


def gain_factor(block: str, gain_unit: object, gains: Sequence[sp.Expr], base: str = "1"
                ) -> str | None:
    """The unit factor from a block's input to its output: ``base`` (``"1/s"`` for a
    derivative, ``"s"`` for an integrator) times the unit of its gain; ``None`` (unknown) for
    a gain other than 1 without a declared unit.

    Raises
    ------
    BlockError
        If ``gain_unit`` is not an SI unit.
    """
    if gain_unit is None:
        return base if all(k == 1 for k in gains) else None
    msg = _unit_problem(gain_unit)
    if msg:
        raise BlockError(f"block {block!r}, unit of the gain: {msg}")
    from lgraph.expressions.units import canonical

    return canonical(f"({gain_unit or '1'})*({base})")


def _unit_problem(unit: object) -> str | None:
    """Why ``unit`` cannot label a signal (values in lgraph are SI), or ``None``."""
    from lgraph.expressions.units import parse_unit

    if not isinstance(unit, str):
        return f"unit must be a string such as 'A' or 'm^3/s', got {unit!r}"
    try:
        u = parse_unit(unit)
    except ValueError as exc:
        return str(exc)
    if u.factor != 1:
        return (f"unit {unit!r} is not an SI unit (signals are in SI units); give the SI "
                "unit of its dimension and show display units in res.plot(units=...)")
    return None


class HasPorts:
    """Port lookup shared by blocks and plants: ``_ports`` maps names to :class:`Port`, and
    ``_no_port(name)`` makes the error for a name that is not there."""

    _ports: dict[str, Port]

    @property
    def input_ports(self) -> tuple[Port, ...]:
        return tuple(p for p in self._ports.values() if p.direction == "input")

    @property
    def output_ports(self) -> tuple[Port, ...]:
        return tuple(p for p in self._ports.values() if p.direction == "output")

    def port(self, name: str) -> Port:
        """The input or output port called ``name``."""
        try:
            return self._ports[name]
        except KeyError:
            raise self._no_port(name) from None

    def __getitem__(self, name: str) -> Port:
        return self.port(name)

    def _no_port(self, name: str) -> BlockError:
        return BlockError(f"no port {name!r}")


class Block(HasPorts):
    """Base of every signal block: a name and named ports.

    Subclasses: :class:`SymbolicBlock` (continuous, sympy), :class:`~lgraph.blocks.FunctionBlock`
    (continuous, Python functions), :class:`~lgraph.blocks.DiscreteBlock` (sampled).

    Ports are reached with ``block["u"]`` (input or output by name), ``block.out`` (the first
    output) and ``block.inp`` (the first input).
    """

    #: ``"continuous"`` (symbolic), ``"function"`` (Python, continuous) or ``"discrete"``.
    kind: ClassVar[str] = "continuous"
    #: Groups of ports whose signals share one unit (``(("u", "y"),)`` for a filter): where one
    #: of them has a unit, results show it for the others (:mod:`lgraph.blocks.signal_units`).
    same_unit: ClassVar[tuple[tuple[str, ...], ...]] = ()
    #: ``(output, input, factor)``: the output's unit is the input's times the unit ``factor``
    #: (``("y", "u", "1/s")`` for a derivative); carried both ways and checked
    #: (:mod:`lgraph.blocks.signal_units`).
    unit_relations: ClassVar[tuple[tuple[str, str, str], ...]] = ()

    def __init__(self, name: str, *, inputs: Mapping[str, int] | Sequence[str] | None = None,
                 outputs: Mapping[str, int] | Sequence[str] | None = None,
                 units: Mapping[str, str] | None = None):
        self.name = check_name(name)
        ins = sizes(inputs, block=name, what="input")
        outs = sizes(outputs, block=name, what="output")
        both = sorted(set(ins) & set(outs))
        if both:
            raise BlockError(f"block {name!r}: {both} named both as input and output; rename one")
        units = dict(units or {})
        bad = sorted(set(units) - set(ins) - set(outs))
        if bad:
            raise BlockError(f"block {name!r}: units given for unknown ports {bad}")
        problems = [f"block {name!r}, port {n!r}: {msg}" for n, u in units.items()
                    if (msg := _unit_problem(u))]
        if problems:
            raise BlockError(problems)
        self._ports: dict[str, Port] = {}
        for n, s in ins.items():
            self._ports[n] = Port(self, n, "input", s, units.get(n, ""))
        for n, s in outs.items():
            self._ports[n] = Port(self, n, "output", s, units.get(n, ""))
        #: Connections a block asks for when it joins a diagram: input name -> source port.
        self.pending: dict[str, Port] = {}

    # ------------------------------------------------------------------ ports
    def _no_port(self, name: str) -> BlockError:
        return BlockError(
            f"block {self.name!r} has no port {name!r}; inputs "
            f"{[p.name for p in self.input_ports]}, outputs "
            f"{[p.name for p in self.output_ports]}"
        )

    @property
    def out(self) -> Port:
        """The first (main) output port."""
        if not self.output_ports:
            raise BlockError(f"block {self.name!r} has no output")
        return self.output_ports[0]

    @property
    def inp(self) -> Port:
        """The first input port."""
        if not self.input_ports:
            raise BlockError(f"block {self.name!r} has no input")
        return self.input_ports[0]

    # ------------------------------------------------------------- structure
    def feedthrough(self) -> dict[str, set[str]]:
        """Output port -> input ports it depends on at the same instant."""
        raise NotImplementedError

    def local_names(self) -> set[str]:
        """Names of every port and state (must be unique in the block)."""
        return set(self._ports)

    def __repr__(self) -> str:
        ins = ", ".join(p.name for p in self.input_ports)
        outs = ", ".join(p.name for p in self.output_ports)
        return f"<{type(self).__name__} {self.name!r}: ({ins}) -> ({outs})>"


class SymbolicBlock(Block):
    """A continuous block whose law is sympy: ``x' = f(x, u, u', t)``, ``y = h(x, u, u', t)``.

    Library blocks build themselves with :meth:`input_symbols`, :meth:`new_state`,
    :meth:`set_output`; :class:`~lgraph.blocks.UserBlock` builds one from user expressions.

    Attributes
    ----------
    states : tuple of sympy.Symbol
        ``<block>.<state>`` symbols.
    initial : tuple of sympy.Expr
        Initial values (numbers or parameter expressions), state order.
    rhs : tuple of sympy.Expr
        Derivatives, state order.
    outputs : dict
        Output port name -> tuple of expressions (one per element).
    exogenous : dict
        Symbol -> :class:`Exogenous` for numeric signals of time used in the expressions.
    """

    kind: ClassVar[str] = "continuous"

    def __init__(self, name: str, *, inputs=None, outputs=None, units=None):
        super().__init__(name, inputs=inputs, outputs=outputs, units=units)
        self._in: dict[str, tuple[sp.Symbol, ...]] = {}
        self._dot: dict[str, tuple[sp.Symbol, ...]] = {}
        for p in self.input_ports:
            names = p.element_names()
            self._in[p.name] = tuple(sp.Symbol(n) for n in names)
            self._dot[p.name] = tuple(sp.Symbol(f"{n}_dot") for n in names)
        self._state_names: list[str] = []
        self.states: tuple[sp.Symbol, ...] = ()
        self.initial: tuple[sp.Expr, ...] = ()
        self._rhs: dict[sp.Symbol, sp.Expr] = {}
        self.outputs: dict[str, tuple[sp.Expr, ...]] = {}
        self.exogenous: dict[sp.Symbol, Exogenous] = {}

    # ------------------------------------------------------------- building
    def input_symbols(self, port: str) -> tuple[sp.Symbol, ...]:
        """Symbols of the elements of input ``port``."""
        self._check_port(port, "input")
        return self._in[port]

    def input_derivative_symbols(self, port: str) -> tuple[sp.Symbol, ...]:
        """Symbols of the time derivatives of input ``port``; the closed loop replaces them by
        the exact total derivative of the connected signal (an error if it has none)."""
        self._check_port(port, "input")
        return self._dot[port]

    def new_state(self, name: str, initial: object = 0.0) -> sp.Symbol:
        """Declare a state ``<block>.<name>``; set its derivative with :meth:`set_derivative`."""
        check_name(name, f"state of block {self.name!r}:")
        if name in self._ports or name in self._state_names:
            raise BlockError(f"block {self.name!r}: state name {name!r} is already used")
        sym = sp.Symbol(f"{self.name}.{name}")
        self._state_names.append(name)
        self.states = (*self.states, sym)
        self.initial = (*self.initial, parse(initial, block=self.name, what=f"initial {name}"))
        return sym

    def set_derivative(self, state: sp.Symbol, expr: object) -> None:
        if state not in self.states:
            raise BlockError(f"block {self.name!r}: {state} is not one of its states")
        self._rhs[state] = parse(expr, block=self.name, what=f"derivative of {state}")

    def set_output(self, port: str, exprs: object) -> None:
        """Set the expressions of output ``port`` (one per element; a scalar for size 1)."""
        p = self._check_port(port, "output")
        if isinstance(exprs, str | sp.Basic) or not isinstance(exprs, Iterable):
            exprs = [exprs]
        items = [parse(e, block=self.name, what=f"output {port}") for e in exprs]
        if len(items) != p.size:
            raise BlockError(
                f"block {self.name!r}: output {port} has size {p.size}, got {len(items)} "
                "expressions"
            )
        self.outputs[port] = tuple(items)

    def add_exogenous(self, exo: Exogenous) -> sp.Symbol:
        self.exogenous[exo.symbol] = exo
        return exo.symbol

    def _check_port(self, port: str, direction: str) -> Port:
        p = self.port(port)
        if p.direction != direction:
            raise BlockError(f"block {self.name!r}: {port!r} is an {p.direction}, not an "
                             f"{direction}")
        return p

    # ------------------------------------------------------------- reading
    @property
    def rhs(self) -> tuple[sp.Expr, ...]:
        return tuple(self._rhs[s] for s in self.states)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self._state_names)

    def local_names(self) -> set[str]:
        return set(self._ports) | set(self._state_names)

    def own_symbols(self) -> set[sp.Symbol]:
        """States, input and input-derivative symbols and exogenous symbols of this block."""
        out = set(self.states) | set(self.exogenous)
        for p in self._in:
            out |= set(self._in[p]) | set(self._dot[p])
        return out

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        """Free symbols that are neither the block's own symbols nor time, sorted by name."""
        own = self.own_symbols() | {T}
        fs: set[sp.Symbol] = set()
        for e in self._expressions():
            fs |= {s for s in e.free_symbols if isinstance(s, sp.Symbol)}
        return tuple(sorted(fs - own, key=lambda s: s.name))

    def _expressions(self) -> list[sp.Expr]:
        return [*self._rhs.values(), *self.initial, *(e for v in self.outputs.values() for e in v)]

    def check(self) -> list[str]:
        """Problems of the block's definition (missing derivatives or outputs)."""
        problems = []
        for s in self.states:
            if s not in self._rhs:
                problems.append(f"block {self.name!r}: state {s} has no derivative")
        for p in self.output_ports:
            if p.name not in self.outputs:
                problems.append(f"block {self.name!r}: output {p.name} has no expression")
        return problems

    def feedthrough(self) -> dict[str, set[str]]:
        out: dict[str, set[str]] = {}
        for port, exprs in self.outputs.items():
            fs = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
            out[port] = {
                p for p in self._in
                if fs & (set(self._in[p]) | set(self._dot[p]))
            }
        return out

    def linear_form(self):
        """``(A, B, C, D)`` sympy matrices if the block is linear time-invariant, else ``None``.

        Inputs are the input elements in port order; input derivatives must not appear.
        """
        u = [s for p in self._in for s in self._in[p]]
        ud = {s for p in self._dot for s in self._dot[p]}
        x = list(self.states)
        f = sp.Matrix(list(self.rhs)) if x else sp.zeros(0, 1)
        h = sp.Matrix([e for p in self.output_ports for e in self.outputs[p.name]])
        if any((e.free_symbols & ud) or T in e.free_symbols for e in [*f, *h]):
            return None
        xu = [*x, *u]

        def jac(m, cols):
            return m.jacobian(cols) if cols and m.shape[0] else sp.zeros(m.shape[0], len(cols))

        mats = [jac(f, x), jac(f, u), jac(h, x), jac(h, u)]
        if any(e.free_symbols & set(xu) for m in mats for e in m):
            return None
        zero = dict.fromkeys(xu, 0)
        if any(sp.simplify(e.xreplace(zero)) != 0 for e in [*f, *h]):
            return None
        return tuple(mats)

    def __str__(self) -> str:
        lines = [repr(self)]
        for s, f in zip(self.states, self.rhs, strict=True):
            lines.append(f"  d{s}/dt = {f}")
        for port, exprs in self.outputs.items():
            for n, e in zip(self.port(port).element_names(), exprs, strict=True):
                lines.append(f"  {n} = {e}")
        return "\n".join(lines)
