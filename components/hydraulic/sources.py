"""Hydraulic sources: constant-pressure pump, flow source, tank (reference)."""

from __future__ import annotations

from lgraph import Kind
from lgraph.components.base import GroundedPort, OnePort, Parameter, params

__all__ = ["FlowSource", "PressureSource", "Tank"]


class PressureSource(OnePort):
    """Ideal pressure source (a constant-pressure pump with its compensator).

    Law
    ---
    ``P_a - P_b = p`` whatever the flow (an across source).

    Sign convention
    ---------------
    ``a`` is the pump outlet, ``b`` its suction (usually ``"ground"``, the tank). The flow
    ``Q_<name>`` passes through the source from ``a`` to ``b``, so a pump delivering into the
    circuit has ``Q < 0`` and the power it delivers is ``-p Q``. A bare symbol (``p = "P_s"``)
    not given a value is a model input.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.hydraulic import PressureSource, LaminarResistance
    >>> g = lgraph.LinearGraph()
    >>> _ = PressureSource("Ps", ("s", "ground"), p="P_s").add_to(g)
    >>> _ = LaminarResistance("R1", ("s", "ground"), mu=0.02784, L=1.0, d=0.016).add_to(g)
    >>> g.formulate().inputs
    (P_s,)
    """

    kind = "hydraulic.PressureSource"
    domain = "hydraulic"
    element_kind = Kind.ACROSS_SOURCE
    parameters = (Parameter("p", "supply pressure P_a - P_b", "Pa"),)
    example_nodes = ("s", "ground")
    example_values = params(p=7.0e6)

    @property
    def value(self):
        return self.p


class FlowSource(OnePort):
    """Ideal flow source (a fixed-displacement pump at constant speed).

    Law
    ---
    ``Q = q`` whatever the pressure (a through source).

    Sign convention
    ---------------
    ``q`` passes through the source from ``a`` to ``b``: with nodes ``("ground", "n")`` it
    draws from the tank and delivers ``q`` [m^3/s] into node ``n``.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.hydraulic import FlowSource, Capacitance
    >>> g = lgraph.LinearGraph()
    >>> _ = FlowSource("Qs", ("ground", "n"), q="Q_s").add_to(g)
    >>> _ = Capacitance("C1", ("n", "ground"), V=1e-3, beta=1e9).add_to(g)
    >>> g.formulate().derivative("P_C1")
    1000000000000.0*Q_s
    """

    kind = "hydraulic.FlowSource"
    domain = "hydraulic"
    element_kind = Kind.THROUGH_SOURCE
    parameters = (Parameter("q", "volume flow from a to b through the source", "m^3/s"),)
    example_nodes = ("ground", "n")
    example_values = params(q=1.0e-4)

    @property
    def value(self):
        return self.q


class Tank(GroundedPort):
    """Tank (reservoir) at a gauge pressure: a named return node held at ``p_T``.

    Law
    ---
    ``P_n = p_T`` (an across source from ``n`` to the hydraulic reference ``"ground"``).

    Sign convention
    ---------------
    Pressures are gauge pressures relative to the hydraulic reference node ``"ground"``
    (atmosphere). An atmospheric tank is ``p_T = 0``; you may also connect return lines
    straight to ``"ground"``. ``Q_<name>`` is the flow from ``n`` into the tank.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.hydraulic import Tank
    >>> g = lgraph.LinearGraph()
    >>> Tank("T", ["t"]).add_to(g).to_netlist()
    {'name': 'T', 'kind': 'hydraulic.Tank', 'nodes': ['t']}
    """

    kind = "hydraulic.Tank"
    domain = "hydraulic"
    element_kind = Kind.ACROSS_SOURCE
    parameters = (Parameter("p_T", "tank gauge pressure", "Pa", default=0.0),)
    example_nodes = ("t",)

    @property
    def value(self):
        return self.p_T
