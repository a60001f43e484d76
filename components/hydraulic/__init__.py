"""Hydraulic components: sources, capacitances, resistances, orifices, valves and macros.

Pressures ``P`` [Pa] are gauge pressures relative to the hydraulic reference node
``"ground"`` (tank / atmosphere); flows ``Q`` [m^3/s].
"""

from lgraph.components.hydraulic.capacitance import Capacitance, Chamber
from lgraph.components.hydraulic.cylinder import Cylinder, Piston
from lgraph.components.hydraulic.inertance import Inertance
from lgraph.components.hydraulic.line import Line
from lgraph.components.hydraulic.orifice import (
    LinearOrifice,
    Orifice,
    PolynomialOrifice,
    TableOrifice,
    VariableOrifice,
)
from lgraph.components.hydraulic.resistance import LaminarResistance, Leakage
from lgraph.components.hydraulic.servovalve import Servovalve
from lgraph.components.hydraulic.sources import FlowSource, PressureSource, Tank
from lgraph.components.hydraulic.valves import CheckValve, ReliefValve

__all__ = [
    "Capacitance",
    "Chamber",
    "CheckValve",
    "Cylinder",
    "FlowSource",
    "Inertance",
    "LaminarResistance",
    "Leakage",
    "Line",
    "LinearOrifice",
    "Orifice",
    "Piston",
    "PolynomialOrifice",
    "PressureSource",
    "ReliefValve",
    "Servovalve",
    "TableOrifice",
    "Tank",
    "VariableOrifice",
]
