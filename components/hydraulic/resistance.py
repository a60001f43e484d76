"""Linear hydraulic resistances: laminar line friction and internal leakage."""

from __future__ import annotations

import sympy as sp

from lgraph import Kind, across, through
from lgraph.components.base import OnePort, Parameter, params
from lgraph.components.parameters import numeric

__all__ = ["LaminarResistance", "Leakage"]


class LaminarResistance(OnePort):
    """Laminar (Hagen-Poiseuille) resistance of a round line (D-type).

    Law
    ---
    ``P_a - P_b = R Q``: give ``R`` [Pa s/m^3] directly, or the line's viscosity, length and
    diameter for ``R = 128 mu L/(pi d^4)`` (``pi`` is evaluated when the values are numbers;
    symbolic values keep it). Valid for fully developed laminar flow, Reynolds number
    ``Re = 4 rho |Q|/(pi d mu)`` below about 2300.

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b``; a positive pressure drop ``P_a - P_b`` drives it.

    Examples
    --------
    >>> from lgraph.components.hydraulic import LaminarResistance
    >>> R = LaminarResistance("R1", ("a", "b"), mu=0.02784, L=1.0, d=0.016)
    >>> f"{float(R.value):.4g}"
    '1.731e+07'
    >>> LaminarResistance("R2", ("a", "b"), mu="mu", L="L_1", d="d_1").value
    128*L_1*mu/(pi*d_1**4)
    >>> LaminarResistance("R3", ("a", "b"), R="R_L1").value
    R_L1
    """

    kind = "hydraulic.LaminarResistance"
    domain = "hydraulic"
    element_kind = Kind.D
    parameters = (
        Parameter("R", "resistance, instead of mu, L, d", "Pa s/m^3", default=None,
                  constraint="positive"),
        Parameter("mu", "dynamic viscosity", "Pa s", default=None, constraint="positive"),
        Parameter("L", "line length", "m", default=None, constraint="positive"),
        Parameter("d", "inner diameter", "m", default=None, constraint="positive"),
    )
    alternatives = ((("R",), ("mu", "L", "d")),)
    example_nodes = ("a", "b")
    example_values = params(mu=0.02784, L=1.0, d=0.016)

    @property
    def value(self):
        if self.given("R"):
            return self.R
        return numeric(128 * self.mu * self.L / (sp.pi * self.d**4))


class Leakage(OnePort):
    """Internal (laminar) leakage through a clearance, e.g. across a piston seal (D-type).

    Law
    ---
    ``Q = G_lk (P_a - P_b)`` with leakage conductance ``G_lk`` [m^3/(s Pa)], i.e. a linear
    resistance ``R = 1/G_lk``. Both forms are given to the graph, the admittance
    ``Q = G_lk dp`` and the impedance ``dp = Q/G_lk``, so the normal tree places the leak as it
    would a resistance; as a link (between two chambers, say) only the admittance is used,
    which stays finite for a conductance that vanishes.

    Sign convention
    ---------------
    ``Q`` leaks from ``a`` to ``b`` when ``P_a > P_b``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import Leakage
    >>> Leakage("Lk", ("A", "B"), G_lk=1e-13).admittance
    1.0e-13*across
    """

    kind = "hydraulic.Leakage"
    domain = "hydraulic"
    element_kind = Kind.D
    parameters = (Parameter("G_lk", "leakage conductance", "m^3/(s Pa)", constraint="positive"),)
    example_nodes = ("A", "B")
    example_values = params(G_lk=1.0e-13)

    @property
    def law(self):
        return through / self.G_lk

    @property
    def admittance(self):
        return self.G_lk * across
