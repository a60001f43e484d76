"""Export a model to the tools engineers already use: FMI 2.0 FMUs (:func:`export_fmu`) and
standalone C99 of the controllers a prebuilt system declares (:func:`export_c`).

The wing sits above the numerics (it compiles a model and generates its C flavour,
:mod:`lgraph.numerics.ccode`) and below the command line (``lgraph export fmu``).

Example
-------
>>> from lgraph.export import KINDS
>>> sorted(KINDS)
['both', 'cs', 'me']
"""

from __future__ import annotations

from lgraph.export.ccontroller import CController, ExportedC, c_controller, export_c
from lgraph.export.fmu import KINDS, ExportedFMU, ExportError, export_fmu

__all__ = ["KINDS", "CController", "ExportError", "ExportedC", "ExportedFMU", "c_controller",
           "export_c", "export_fmu"]
