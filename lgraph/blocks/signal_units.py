"""Units of signals in a diagram: declared, and carried along connections where unambiguous.

A port has a unit when it is declared: a plant port (the unit of the plant variable, of the
variable a source sets, or the unit a component declared for a modulating input), or a block
port given one (``UserBlock(..., units={"u": "A"})``). :func:`port_units` fills in the others:

- along a connection, the source and its destinations carry one signal, so one unit: when
  the ports of a connection that have a unit all agree, the others take it;
- inside a block, ports its class declares in :attr:`~lgraph.blocks.Block.same_unit`
  (``PID``'s reference ``r`` and measurement ``y``, every input and the output of ``Sum``, the
  input and output of a ``LowPass``, ``Saturation``, ``ZeroOrderHold``) share a unit.

Ports joined by these rules, directly or through others, share a unit. A port whose joined
ports disagree (one unitless output driving inputs in ``m`` and in ``A``) stays without a unit:
nothing is guessed. The units only
label results (plots, CSV headers); the connection check of :meth:`Diagram.connect` still
compares declared units only.

Examples
--------
>>> import lgraph
>>> from lgraph.blocks import PD, Diagram, Step
>>> g = lgraph.LinearGraph("msd")
>>> _ = g.add_through_source("F", "translational", ("ground", "m"), "F_in")
>>> _ = g.add_A("M", "translational", ("m", "ground"), "m")
>>> _ = g.add_T("K", "translational", ("m", "ground"), "1/k")
>>> _ = g.add_displacement("x", "translational", ("m", "ground"))
>>> d = Diagram("pd")
>>> plant = d.plant(g.formulate())
>>> pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
>>> d.connect(Step("r", 0.01), pd["r"])
>>> d.connect(plant["x"], pd["y"])
>>> d.connect(pd, plant["F_in"])
>>> u = port_units(d)
>>> u[("r", "y")], u[("pd", "u")]
('m', 'N')
"""

from __future__ import annotations

from typing import Any

import networkx as nx

__all__ = ["port_units"]


def port_units(diagram: Any) -> dict[tuple[str, str], str]:
    """The unit of every port of ``diagram`` that has one, declared or carried:
    ``{(node name, port name): unit}``.

    Ports joined by connections and by blocks' :attr:`same_unit` form classes (connected
    components); a class whose declared units are one unit gives it to every member, a class
    with two declared units or none gives nothing to its unitless members."""
    nodes = diagram.nodes
    declared: dict[tuple[str, str], str] = {
        (n, p.name): p.unit for n, node in nodes.items()
        for p in (*node.input_ports, *node.output_ports) if p.unit}
    joined = nx.Graph()
    for src, dst in diagram.connections:
        joined.add_edge((src.owner.name, src.name), (dst.owner.name, dst.name))
    for n, node in nodes.items():
        for same in getattr(node, "same_unit", ()):
            nx.add_path(joined, [(n, p) for p in same if p in node._ports])
    unit = dict(declared)
    for cls in nx.connected_components(joined):
        known = {declared[k] for k in cls if k in declared}
        if len(known) == 1:
            (u,) = known
            unit.update(dict.fromkeys((k for k in cls if k not in declared), u))
    return unit
