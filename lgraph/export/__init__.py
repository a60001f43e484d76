"""Export a model to the tools engineers already use: FMI 2.0 FMUs (:func:`export_fmu`).

The wing sits above the numerics (it compiles a model and generates its C flavour,
:mod:`lgraph.numerics.ccode`) and below the command line (``lgraph export fmu``).

Example
-------
>>> from lgraph.export import KINDS
>>> sorted(KINDS)
['both', 'cs', 'me']
"""

from __future__ import annotations

from lgraph.export.fmu import KINDS, ExportedFMU, ExportError, export_fmu

__all__ = ["KINDS", "ExportError", "ExportedFMU", "export_fmu"]
