"""Fluid capacitance: a fixed volume, and a chamber whose volume follows a piston."""

from __future__ import annotations

from lgraph import Kind
from lgraph.components.base import OnePort, Parameter, params
from lgraph.components.parameters import as_expr

__all__ = ["Capacitance", "Chamber"]


class Capacitance(OnePort):
    """Fluid capacitance of a fixed volume of compressible fluid (A-type).

    Law
    ---
    ``Q = C dP/dt`` with ``C = V/beta`` [m^3/Pa] (a volume ``V`` of fluid of effective bulk
    modulus ``beta``; include hose or wall compliance in ``beta``), or ``C`` given directly
    (a lumped section of a line, a measured compliance).

    Sign convention
    ---------------
    ``P = P_a - P_b`` with ``b`` normally ``"ground"``; ``Q`` is the flow into the volume at
    ``a``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import Capacitance
    >>> Capacitance("C1", ("n", "ground"), V=2.0e-4, beta=1.0e9).value
    2.00000000000000e-13
    >>> Capacitance("C2", ("n", "ground"), C="C_L1").value
    C_L1
    """

    kind = "hydraulic.Capacitance"
    domain = "hydraulic"
    element_kind = Kind.A
    parameters = (
        Parameter("C", "capacitance, instead of V and beta", "m^3/Pa", default=None,
                  constraint="positive"),
        Parameter("V", "fluid volume", "m^3", default=None, constraint="positive"),
        Parameter("beta", "effective bulk modulus", "Pa", default=None, constraint="positive"),
    )
    alternatives = ((("C",), ("V", "beta")),)
    example_nodes = ("n", "ground")
    example_values = params(V=2.0e-4, beta=1.0e9)

    @property
    def value(self):
        if self.given("C"):
            return self.C
        return self.V / self.beta


class Chamber(OnePort):
    """Cylinder chamber: a capacitance whose volume depends on the piston position.

    Law
    ---
    ``Q_C = C(x) dP/dt`` with ``C(x) = (V0 + A x)/beta`` [m^3/Pa]. The volume change
    ``A dx/dt`` is *not* in this element: the piston gyrator carries it (``Q = A v``), so the
    chamber's continuity reads ``C(x) dP/dt = Q_in - A v`` (paper Eqs. 8-9).

    Sign convention
    ---------------
    ``x`` is any expression of the piston position that grows with this chamber's volume:
    ``"x_p"`` for the head side, ``"L - x_p"`` for the rod side of a stroke ``L``. Declare the
    position as a displacement state (``graph.add_displacement("x_p", "translational",
    (rod_node, "ground"))``), or let :class:`~lgraph.components.hydraulic.Cylinder` do it. ``P`` is
    ``P_a - P_b`` with ``b`` normally ``"ground"``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import Chamber
    >>> Chamber("C1", ("A", "ground"), V0=3e-5, A=1.9635e-3, x="x_p", beta=1e9).value
    1.9635e-12*x_p + 3.0e-14
    """

    kind = "hydraulic.Chamber"
    domain = "hydraulic"
    element_kind = Kind.A
    parameters = (
        Parameter("V0", "dead volume at x = 0", "m^3", constraint="positive"),
        Parameter("A", "piston area", "m^2", constraint="positive"),
        Parameter("x", "position expression that grows with the volume", "m"),
        Parameter("beta", "effective bulk modulus", "Pa", constraint="positive"),
    )
    example_nodes = ("A", "ground")
    example_values = params(V0=3.0e-5, A=1.9635e-3, x="x_p", beta=1.0e9)

    def check(self) -> list[str]:
        vol = as_expr(self.V0 + self.A * self.x)
        if vol.is_number and not vol > 0:
            return [f"volume V0 + A x = {float(vol)!r} m^3 at x = {self.x} is not positive"]
        return []

    @property
    def value(self):
        return (self.V0 + self.A * self.x) / self.beta

    def build(self, b) -> None:
        super().build(b)
        b.constraint(None, self.V0 + self.A * self.x, "positive",
                     f"chamber volume V0 + A*x = {self.V0 + self.A * self.x}")
