"""lgraph component library: physical elements and macro-components by domain.

Each component is a small class stating its law, sign convention, parameters (with units) and
an example; see ``docs/components.md`` (generated from the docstrings). Use them from Python::

    import lgraph
    from lgraph.components.hydraulic import Orifice
    g = lgraph.LinearGraph()
    Orifice("R1", ("a", "b"), C_R=3.49e13).add_to(g)

or from a netlist (``kind = "hydraulic.Orifice"`` with the parameters as fields): the loader
finds the class through the ``lgraph.components`` entry-point group.

Examples
--------
>>> sorted(catalog())[:3]
['electrical.Capacitor', 'electrical.CurrentSource', 'electrical.DCMotor']
"""

from __future__ import annotations

import importlib
import sys

from lgraph.components.base import REGISTRY, Component, GroundedPort, Macro, OnePort, TwoPort
from lgraph.components.parameters import REQUIRED, Parameter, Port

__all__ = ["MODULES", "REQUIRED", "Component", "GroundedPort", "Macro", "OnePort", "Parameter",
           "Port", "TwoPort", "catalog"]

#: Modules that define the library's components.
MODULES = (
    "lgraph.components.hydraulic.sources",
    "lgraph.components.hydraulic.capacitance",
    "lgraph.components.hydraulic.inertance",
    "lgraph.components.hydraulic.resistance",
    "lgraph.components.hydraulic.orifice",
    "lgraph.components.hydraulic.valves",
    "lgraph.components.hydraulic.line",
    "lgraph.components.hydraulic.servovalve",
    "lgraph.components.hydraulic.cylinder",
    "lgraph.components.mechanical.translational",
    "lgraph.components.mechanical.rotational",
    "lgraph.components.electrical",
)


def catalog() -> dict[str, type[Component]]:
    """The library's component classes by netlist kind (``"hydraulic.Orifice"``), sorted."""
    for m in MODULES:
        importlib.import_module(m)
    out = {}
    for kind, cls in REGISTRY.items():
        mod = sys.modules.get(cls.__module__)
        if cls.__module__ in MODULES and getattr(mod, cls.__name__, None) is cls:
            out[kind] = cls
    return dict(sorted(out.items()))
