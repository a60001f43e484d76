"""Units of signals in a diagram: declared, carried along connections and derived through
blocks, and checked.

A port has a unit when it is declared: a plant port (the unit of the plant variable, of the
variable a source sets, or the unit a component declared for a modulating input), or a block
port given one (``UserBlock(..., units={"u": "A"})``, ``Gain(..., unit="N/m")`` for the gain
itself). :func:`port_units` fills in the others:

- along a connection, the source and its destinations carry one signal, so one unit. A
  connection whose declared units disagree (one unitless output driving inputs in ``m`` and in
  ``A``) gives none: the signal is a bare number used twice, and nothing is guessed;
- inside a block, the ports its class declares in :attr:`~lgraph.blocks.Block.same_unit`
  share a unit (``Sum``'s inputs and output, ``PID``'s reference ``r`` and measurement ``y``, the
  input and output of a ``LowPass`` with gain 1, ``Saturation``, ``ZeroOrderHold``), and the
  ports of :attr:`~lgraph.blocks.Block.unit_relations` follow from each other: the output of a
  ``Derivative`` (gain 1) is in the input's unit per second, of an ``Integrator`` in the input's
  unit times seconds, a source's ``y_dot`` and ``y_ddot`` in its ``y``'s per s and per s^2, and
  the output of a ``Gain`` with a ``unit`` in that unit times the input's.

The units are carried both ways (from an output to the input it follows from, too). Where a
block's rule meets two different units (``m`` and ``N`` added by a ``Sum``, a reference in
``m`` compared by a ``PID`` with a measurement in ``rad``, a ``Gain`` in ``N/m`` from ``m``
into an input in ``Pa``) :func:`port_units` raises a :class:`BlockError` that names the block,
its ports and where each unit comes from; :meth:`Diagram.build` reports it with the other
problems. Carried units label results (plots, CSV headers); the connection check of
:meth:`Diagram.connect` compares declared units.

Examples
--------
>>> import lgraph
>>> from lgraph.blocks import PD, Derivative, Diagram, Step
>>> g = lgraph.LinearGraph("msd")
>>> _ = g.add_through_source("F", "translational", ("ground", "m"), "F_in")
>>> _ = g.add_A("M", "translational", ("m", "ground"), "m")
>>> _ = g.add_T("K", "translational", ("m", "ground"), "1/k")
>>> _ = g.add_displacement("x", "translational", ("m", "ground"))
>>> d = Diagram("pd")
>>> plant = d.plant(g.formulate())
>>> pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
>>> d.connect(Step("r", 0.01), pd["r"])
>>> d.connect(plant["x"], pd["y"], Derivative("v")["u"])
>>> d.connect(pd, plant["F_in"])
>>> u = port_units(d)
>>> u[("r", "y")], u[("pd", "u")], u[("v", "y")], u[("r", "y_dot")]
('m', 'N', 'm/s', 'm/s')
"""

from __future__ import annotations

from collections import deque
from itertools import pairwise
from typing import Any

from lgraph.blocks.base import BlockError
from lgraph.expressions.units import UnitProblem, canonical, parse_unit

__all__ = ["port_units", "signal_units"]

Key = tuple[str, str]


def _same(a: str, b: str) -> bool:
    try:
        ua, ub = parse_unit(a), parse_unit(b)
    except UnitProblem:
        return a == b
    return ua.dimension == ub.dimension and ua.factor == ub.factor


def _times(unit: str, factor: str, power: int) -> str:
    """``unit`` times ``factor`` (``power`` 1) or divided by it (``power`` -1), canonical."""
    op = "*" if power > 0 else "/"
    return canonical(f"({unit or '1'}){op}({factor or '1'})")


def _show(unit: str) -> str:
    return unit if unit not in ("", "1") else "1 (dimensionless)"


def signal_units(diagram: Any) -> tuple[dict[Key, str], list[str]]:
    """The unit of every port of ``diagram`` that has one, and the unit mismatches found at
    blocks (messages naming the block and its ports).

    Stages: the nets (a source port and the inputs it drives carry one signal), the units
    declared on each net, the block rules as edges between nets, and the propagation of units
    along the edges (a rule that meets two units is a mismatch at its block).

    Returns
    -------
    units : dict
        ``{(node name, port name): unit}``.
    problems : list of str
    """
    nodes = diagram.nodes
    declared: dict[Key, str] = {
        (n, p.name): p.unit for n, node in nodes.items()
        for p in (*node.input_ports, *node.output_ports) if p.unit}
    net = _nets(diagram)

    def root(k: Key) -> Key:
        return net.get(k, k)

    value, ambiguous = _seeds(declared, root)
    edges = _rules(nodes, root)
    problems = _propagate(nodes, value, ambiguous, edges)
    units: dict[Key, str] = {}
    for k in {*declared, *net, *((n, p) for n, node in nodes.items()
                                 for p in getattr(node, "_ports", {}))}:
        r = root(k)
        if k in declared:
            units[k] = declared[k]
        elif r in value:
            units[k] = value[r][0]
    return units, problems


def _nets(diagram: Any) -> dict[Key, Key]:
    """Each connected port -> the source port of its net."""
    net: dict[Key, Key] = {}
    for src, dst in diagram.connections:
        a, b = (src.owner.name, src.name), (dst.owner.name, dst.name)
        net.setdefault(a, a)
        net[b] = net[a]
    return net


def _seeds(declared: dict[Key, str], root) -> tuple[dict[Key, tuple[str, str]], set[Key]]:
    """The unit each net is declared in, with where it comes from; nets declared in two
    different units are ambiguous (left to the blocks' rules)."""
    value: dict[Key, tuple[str, str]] = {}
    ambiguous: set[Key] = set()
    for k in sorted(declared):
        r = root(k)
        if r in ambiguous:
            continue
        if r in value and not _same(value[r][0], declared[k]):
            ambiguous.add(r)
            del value[r]
        elif r not in value:
            value[r] = (declared[k], f"{k[0]}.{k[1]}")
    return value, ambiguous


def _rules(nodes: dict[str, Any], root) -> dict[Key, list[tuple[Key, str, int, str, Key, Key]]]:
    """The blocks' unit rules as edges between nets: unit(b) = unit(a) * factor**power."""
    edges: dict[Key, list[tuple[Key, str, int, str, Key, Key]]] = {}

    def edge(blk: str, pa: str, pb: str, factor: str) -> None:
        a, b = root((blk, pa)), root((blk, pb))
        edges.setdefault(a, []).append((b, factor, 1, blk, (blk, pa), (blk, pb)))
        edges.setdefault(b, []).append((a, factor, -1, blk, (blk, pb), (blk, pa)))

    for n, node in nodes.items():
        ports = getattr(node, "_ports", {})
        for same in getattr(node, "same_unit", ()):
            same = [p for p in same if p in ports]
            for pa, pb in pairwise(same):
                edge(n, pa, pb, "1")
        for out, inp, factor in getattr(node, "unit_relations", ()):
            if out in ports and inp in ports:
                edge(n, inp, out, factor)
    return edges


def _propagate(nodes, value, ambiguous, edges) -> list[str]:
    """Carry units along the rules (breadth first from the declared nets, filling ``value``);
    one problem per block whose rule meets two different units."""
    problems: list[str] = []
    blamed: set[str] = set()
    queue = deque(sorted(value))
    while queue:
        a = queue.popleft()
        ua, came = value[a]
        for b, factor, power, blk, pa, pb in edges.get(a, ()):
            if b in ambiguous:
                continue
            want = ua if factor in ("", "1") else _times(ua, factor, power)
            if b not in value:
                value[b] = (want, came)
                queue.append(b)
            elif not _same(value[b][0], want) and blk not in blamed:
                blamed.add(blk)
                kind = type(nodes[blk]).__name__
                out, inp = (pb, pa) if power > 0 else (pa, pb)
                rule = ("its ports share one unit" if factor in ("", "1") else
                        f"{out[1]} is {inp[1]} times {factor}")
                problems.append(
                    f"unit mismatch at block {blk!r} ({kind}, {rule}): {pa[0]}.{pa[1]} is in "
                    f"{_show(ua)} (from {came}), so {pb[0]}.{pb[1]} would be in {_show(want)}, "
                    f"but it is in {_show(value[b][0])} (from {value[b][1]}); connect signals "
                    "of matching units (or convert with a Gain that has a unit)")
    return problems


def port_units(diagram: Any) -> dict[tuple[str, str], str]:
    """The unit of every port of ``diagram`` that has one, declared, carried or derived:
    ``{(node name, port name): unit}`` (see the module notes).

    Raises
    ------
    BlockError
        Listing every block whose rule meets two different units.
    """
    units, problems = signal_units(diagram)
    if problems:
        raise BlockError(problems)
    return units
