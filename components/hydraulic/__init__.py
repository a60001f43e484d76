"""Hydraulic components: sources, capacitances, resistances, orifices, valves and macros.

Pressures ``P`` [Pa] are gauge pressures relative to the hydraulic reference node
``"ground"`` (tank / atmosphere); flows ``Q`` [m^3/s].
"""

from .capacitance import Capacitance, Chamber
from .cylinder import Cylinder, Piston
from .inertance import Inertance
from .line import Line
from .orifice import LinearOrifice, Orifice, PolynomialOrifice, TableOrifice, VariableOrifice
from .resistance import LaminarResistance, Leakage
from .servovalve import Servovalve
from .sources import FlowSource, PressureSource, Tank
from .valves import CheckValve, ReliefValve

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
