"""Fluid inertance of a line (the mass of the fluid column)."""

from __future__ import annotations

from lgraph import Kind
from lgraph.components.base import OnePort, Parameter, params

__all__ = ["Inertance"]


class Inertance(OnePort):
    """Fluid inertance of a column of fluid in a line (T-type).

    Law
    ---
    ``P_a - P_b = I dQ/dt``: give ``I`` [kg/m^4] directly, or the fluid density, the column
    length and its flow area for ``I = rho L/A`` (for a round line ``A = pi d^2/4``).

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b``; a positive ``P_a - P_b`` accelerates it.

    Examples
    --------
    >>> from lgraph.components.hydraulic import Inertance
    >>> f"{float(Inertance('I1', ('a', 'b'), rho=870, L=1.0, A=2.0106e-4).value):.4g}"
    '4.327e+06'
    >>> Inertance("I2", ("a", "b"), I="I_L1").value
    I_L1
    """

    kind = "hydraulic.Inertance"
    domain = "hydraulic"
    element_kind = Kind.T
    parameters = (
        Parameter("I", "inertance, instead of rho, L, A", "kg/m^4", default=None,
                  constraint="positive"),
        Parameter("rho", "fluid density", "kg/m^3", default=None, constraint="positive"),
        Parameter("L", "line length", "m", default=None, constraint="positive"),
        Parameter("A", "flow area", "m^2", default=None, constraint="positive"),
    )
    alternatives = ((("I",), ("rho", "L", "A")),)
    example_nodes = ("a", "b")
    example_values = params(rho=870.0, L=1.0, A=2.0106e-4)

    @property
    def value(self):
        if self.given("I"):
            return self.I
        return self.rho * self.L / self.A
