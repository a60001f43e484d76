"""``Diagram``: blocks wired to plants (state equations of linear graphs) by ports.

A :class:`Plant` wraps :class:`~lgraph.StateEquations`: its input ports are the graph's inputs
(source values, modulating inputs such as a valve current), its output ports every state,
element variable and algebraic unknown, plus expressions of them
(:meth:`Plant.output`). :meth:`Diagram.connect` joins an output to inputs and checks at once that
the names exist, directions and sizes agree, units agree (when both are known) and no input is
driven twice. :meth:`Diagram.build` checks the whole (unconnected inputs, algebraic loops,
missing derivatives), raises once with every problem, and returns the
:class:`~lgraph.blocks.ClosedLoop`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import sympy as sp

from lgraph.blocks.base import Block, BlockError, HasPorts, Port, check_name, parse
from lgraph.equations.state_equations import StateEquations
from lgraph.equations.state_equations import t as T

__all__ = ["Diagram", "Plant"]


class Plant(HasPorts):
    """State equations of a linear graph as a node of a diagram.

    Parameters
    ----------
    equations : StateEquations
    name : str, optional
        Default: the equations' name if it is an identifier, else ``"plant"``.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("rc")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> p = Plant(g.formulate())
    >>> p["V_s"], p["V_C"]
    (<input rc.V_s [V]>, <output rc.V_C [V]>)
    >>> p.output("V_s - V_C", name="V_R2")
    <output rc.V_R2>
    """

    kind: ClassVar[str] = "plant"

    def __init__(self, equations: StateEquations, *, name: str | None = None):
        if not isinstance(equations, StateEquations):
            raise BlockError(f"Plant() needs StateEquations (graph.formulate()), got "
                             f"{type(equations).__name__}")
        if name is None:
            name = equations.name if equations.name.isidentifier() else "plant"
        self.name = check_name(name, "plant")
        equations = equations.expand()  # the closed loop is assembled from the inlined form
        self.equations = equations
        self._ports: dict[str, Port] = {}
        self.expressions: dict[str, sp.Expr] = {}
        self.derived: list[str] = []
        units = {o.symbol.name: o.unit for o in equations.outputs}
        for u in equations.inputs:  # a source's value has the unit of its variable
            unit = equations.input_units.get(u.name) or next(
                (o.unit for o in equations.outputs if o.expr == u), "")
            self._ports[u.name] = Port(self, u.name, "input", 1, unit)
        for s in equations.states:
            self._add_output(s.name, s.symbol, s.unit)
        for o in equations.outputs:
            self._add_output(o.symbol.name, o.expr, o.unit)
        for z in equations.algebraic_symbols:
            self._add_output(z.name, z, units.get(z.name, ""))
        self._sub = {o.symbol: o.expr for o in equations.outputs}

    def _add_output(self, name: str, expr: sp.Expr, unit: str) -> None:
        if name not in self._ports:
            self._ports[name] = Port(self, name, "output", 1, unit)
            self.expressions[name] = expr

    def _no_port(self, name: str) -> BlockError:
        return BlockError(
            f"plant {self.name!r} has no port {name!r}; inputs "
            f"{[p.name for p in self.input_ports]}, outputs: states "
            f"{[s.name for s in self.equations.states]} and element variables (e.g. "
            f"{[o.symbol.name for o in self.equations.outputs[:6]]}); use "
            "plant.output('expression', name=...) for an expression"
        )

    def output(self, what: str | sp.Expr, *, name: str | None = None, unit: str = "") -> Port:
        """An output port: an existing variable by name, or an expression of plant variables.

        Parameters
        ----------
        what : str or sympy.Expr
            A variable name (``"P_1"``) or an expression (``"A_1*P_1 - A_2*P_2"``) of states,
            element variables, algebraic unknowns, inputs, parameters and ``t``.
        name : str
            Port name (required for an expression); the closed loop reports it as
            ``<plant>.<name>``.
        """
        if isinstance(what, str) and what in self._ports and name is None:
            return self.port(what)
        if name is None:
            raise BlockError(f"plant {self.name!r}: give name= for the output {what!r}")
        check_name(name, f"output of plant {self.name!r}:")
        if name in self._ports:
            raise BlockError(f"plant {self.name!r} already has a port {name!r}")
        expr = parse(what, block=self.name, what=f"output {name}")
        eqs = self.equations
        known = {*eqs.state_symbols, *eqs.inputs, *eqs.algebraic_symbols, *eqs.parameters, T,
                 *self._sub}
        extra = sorted(s.name for s in expr.free_symbols - known)
        if extra:
            raise BlockError(f"plant {self.name!r}: output {name}: {extra} are not variables "
                             f"or parameters of the plant")
        self._ports[name] = Port(self, name, "output", 1, unit)
        self.expressions[name] = expr.xreplace(self._sub)
        self.derived.append(name)
        return self._ports[name]

    def local_names(self) -> set[str]:
        return set(self._ports)

    def __repr__(self) -> str:
        return (f"<Plant {self.name!r}: {self.equations.order} states, inputs "
                f"{[u.name for u in self.equations.inputs]}>")


Node = Block | Plant


class Diagram:
    """Blocks and plants connected by ports; :meth:`build` gives the closed loop.

    Examples
    --------
    A mass-spring-damper with a PD position controller:

    >>> import lgraph
    >>> from lgraph.blocks import Constant, Diagram, PD
    >>> g = lgraph.LinearGraph("msd")
    >>> _ = g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    >>> _ = g.add_A("M", "translational", ("m", "ground"), "m")
    >>> _ = g.add_D("B", "translational", ("m", "ground"), "1/b")
    >>> _ = g.add_T("K", "translational", ("m", "ground"), "1/k")
    >>> _ = g.add_displacement("x", "translational", ("m", "ground"))
    >>> d = Diagram("pd")
    >>> plant = d.plant(g.formulate())
    >>> pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
    >>> d.connect(Constant("r", "x_ref"), pd["r"])
    >>> d.connect(plant["x"], pd["y"])
    >>> d.connect(pd, plant["F_in"])
    >>> cl = d.build()
    >>> cl.equations.derivative("v_M")
    (-F_K - b*v_M - k_d*v_M + k_p*(-x + x_ref))/m
    """

    def __init__(self, name: str = "diagram"):
        self.name = str(name)
        self._nodes: dict[str, Node] = {}
        self._driver: dict[tuple[str, str], Port] = {}
        self._exposed: dict[tuple[str, str], str] = {}

    # ------------------------------------------------------------------ nodes
    def add(self, *nodes: Node | StateEquations) -> Any:
        """Add blocks or plants (StateEquations are wrapped in a :class:`Plant`).

        Returns the (last) node added. Blocks are also added by :meth:`connect`.
        """
        out = None
        for n in nodes:
            out = self._add(Plant(n) if isinstance(n, StateEquations) else n)
        return out

    def plant(self, equations: StateEquations, *, name: str | None = None) -> Plant:
        """Add a plant for ``equations`` and return it."""
        return self._add(Plant(equations, name=name))

    def _add(self, node: Node) -> Node:
        if not isinstance(node, Block | Plant):
            raise BlockError(f"cannot add {node!r} to diagram {self.name!r}: give blocks, "
                             "plants or StateEquations")
        have = self._nodes.get(node.name)
        if have is node:
            return node
        if have is not None:
            raise BlockError(f"diagram {self.name!r} already has a node named {node.name!r} "
                             f"({have!r}); give every block a unique name")
        self._nodes[node.name] = node
        try:
            for port_name, source in getattr(node, "pending", {}).items():
                self.connect(source, node.port(port_name))
        except BlockError:
            del self._nodes[node.name]
            for key in [k for k in self._driver if k[0] == node.name]:
                del self._driver[key]
            raise
        return node

    @property
    def nodes(self) -> dict[str, Node]:
        """Every block and plant by name."""
        return dict(self._nodes)

    @property
    def blocks(self) -> dict[str, Block]:
        return {k: v for k, v in self._nodes.items() if isinstance(v, Block)}

    @property
    def plants(self) -> dict[str, Plant]:
        return {k: v for k, v in self._nodes.items() if isinstance(v, Plant)}

    @property
    def connections(self) -> list[tuple[Port, Port]]:
        """``(source, destination)`` pairs."""
        return [(src, self._nodes[n].port(p)) for (n, p), src in self._driver.items()]

    @property
    def exposed(self) -> dict[Port, str]:
        """Inputs left open as inputs of the closed loop, with their names."""
        return {self._nodes[n].port(p): name for (n, p), name in self._exposed.items()}

    def driver(self, port: Port) -> Port | None:
        """The output port driving input ``port`` (``None`` if unconnected)."""
        return self._driver.get((port.owner.name, port.name))

    # ------------------------------------------------------------------ ports
    def port(self, ref: Port | Node | str, *, direction: str = "output") -> Port:
        """Resolve a port reference: a Port, a block (its main ``direction`` port), or a name
        ``"block.port"``, ``"block"`` or a plant port name such as ``"i_sv"``."""
        if isinstance(ref, Port):
            self._add(ref.owner)
            return ref
        if isinstance(ref, Block | Plant):
            self._add(ref)
            ports = ref.output_ports if direction == "output" else ref.input_ports
            if isinstance(ref, Block) and ports:
                return ports[0]
            if len(ports) == 1:
                return ports[0]
            raise BlockError(f"{ref!r} has {len(ports)} {direction} ports; name one "
                             f"({[p.name for p in ports][:8]})")
        if not isinstance(ref, str):
            raise BlockError(f"cannot use {ref!r} as a port: give a Port, a block or a name "
                             "'block.port'")
        if "." in ref:
            node, _, pname = ref.partition(".")
            if node not in self._nodes:
                raise BlockError(f"diagram {self.name!r} has no block {node!r} (in {ref!r}); "
                                 f"nodes are {sorted(self._nodes)}")
            return self._nodes[node].port(pname)
        if ref in self._nodes:
            return self.port(self._nodes[ref], direction=direction)
        found = [pl.port(ref) for pl in self.plants.values() if ref in pl.local_names()]
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise BlockError(f"{ref!r} is a port of several plants; write 'plant.{ref}'")
        raise BlockError(f"diagram {self.name!r}: no block or plant port {ref!r}; nodes are "
                         f"{sorted(self._nodes)} (write 'block.port')")

    def connect(self, source: Port | Node | str, *destinations: Port | Node | str) -> None:
        """Connect output ``source`` to one or more inputs; every check happens now.

        Raises
        ------
        BlockError
            Listing every problem: unknown names, an input given as source (or an output as
            destination), size or unit mismatch, an input already driven.
        """
        if not destinations:
            raise BlockError("connect(source, destination, ...) needs at least one destination")
        problems = []
        try:
            src = self.port(source, direction="output")
        except BlockError as exc:
            problems += exc.problems
            src = None
        if src is not None and src.direction != "output":
            problems.append(f"source {src.path} is an input; connect(source_output, "
                            "destination_input)")
        dsts = []
        for d in destinations:
            try:
                dsts.append(self.port(d, direction="input"))
            except BlockError as exc:
                problems += exc.problems
        for dst in dsts:
            key = (dst.owner.name, dst.name)
            if dst.direction != "input":
                problems.append(f"destination {dst.path} is an output; connect(source_output, "
                                "destination_input)")
                continue
            if key in self._driver:
                problems.append(f"input {dst.path} is already driven by "
                                f"{self._driver[key].path}; an input takes one signal (use a "
                                "Sum block to add signals)")
            if key in self._exposed:
                problems.append(f"input {dst.path} is exposed as closed-loop input "
                                f"{self._exposed[key]!r}")
            if src is None:
                continue
            if src.direction == "output" and src.size != dst.size:
                problems.append(f"size mismatch: {src.path} has {src.size} elements, {dst.path} "
                                f"takes {dst.size} (use Mux/Demux or size=)")
            if src.unit and dst.unit and src.unit != dst.unit:
                problems.append(f"type mismatch: {src.path} is in {src.unit}, {dst.path} "
                                f"expects {dst.unit}")
        if problems:
            raise BlockError(problems)
        for dst in dsts:
            self._driver[(dst.owner.name, dst.name)] = src

    def expose(self, port: Port | str, *, name: str | None = None) -> str:
        """Leave input ``port`` open as an input of the closed loop (given at simulation).

        Returns its name: ``name``, else the plant input's own name or ``"block.port"``.
        """
        p = self.port(port, direction="input")
        if p.direction != "input":
            raise BlockError(f"expose() takes an input; {p.path} is an output")
        key = (p.owner.name, p.name)
        if key in self._driver:
            raise BlockError(f"input {p.path} is driven by {self._driver[key].path}; it cannot "
                             "also be exposed")
        if p.size != 1:
            raise BlockError(f"expose(): {p.path} has {p.size} elements; expose scalar inputs "
                             "(Demux a vector)")
        nm = name or (p.name if isinstance(p.owner, Plant) else p.path)
        if nm in self._exposed.values() and self._exposed.get(key) != nm:
            raise BlockError(f"closed-loop input name {nm!r} is already used")
        self._exposed[key] = nm
        return nm

    # ------------------------------------------------------------------ build
    def unconnected(self) -> list[Port]:
        """Inputs neither connected nor exposed."""
        out = []
        for node in self._nodes.values():
            for p in node.input_ports:
                key = (node.name, p.name)
                if key not in self._driver and key not in self._exposed:
                    out.append(p)
        return out

    def build(self) -> Any:
        """Check the diagram and return its :class:`~lgraph.blocks.ClosedLoop`.

        Raises
        ------
        BlockError
            With every problem: unconnected inputs, algebraic loops (naming the blocks on each
            loop), derivatives that do not exist, name clashes.
        """
        from lgraph.blocks.assemble import assemble
        from lgraph.blocks.closedloop import ClosedLoop

        return ClosedLoop(self, assemble(self))

    def __repr__(self) -> str:
        return (f"<Diagram {self.name!r}: {len(self.plants)} plants, {len(self.blocks)} blocks, "
                f"{len(self._driver)} connections>")

