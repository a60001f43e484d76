"""``lgraph parameters``: the parameter sheet of a netlist or a prebuilt system.

One row per parameter: ``name``, ``value`` (SI), ``unit`` (SI), ``description``, ``source``
(where the value comes from: the system's stated source, the netlist, ``--set``, or
``derived``) and, for derived values, the ``formula`` they come from. ``--format json`` prints
that list of objects; ``markdown`` and ``csv`` the same columns; ``text`` an aligned table.

Examples
--------
>>> from lgraph.cli.parameters import render
>>> rows = [{"name": "R", "value": 1000.0, "unit": "Ohm", "description": "resistance",
...          "source": "netlist"}]
>>> print(render(rows, "csv").strip())
name,value,unit,description,source,formula
R,1000.0,Ohm,resistance,netlist,
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from lgraph.display.tables import PARAMETER_COLUMNS as COLUMNS

__all__ = ["COLUMNS", "render", "sheet"]


def sheet(target: Any) -> list[dict[str, Any]]:
    """The rows of a :class:`lgraph.cli.target.Target` (a netlist or a prebuilt system)."""
    changed = set(target.settings or {})
    if target.point is not None:
        return target.point.sheet(changed)
    return target.netlist.parameter_rows(changed)


def render(rows: Sequence[Mapping[str, Any]], fmt: str, *, units: Any = None,
           default: Any = None) -> str:
    """The sheet as ``text``, ``json``, ``markdown`` or ``csv``.

    ``json`` keeps SI (each row's ``unit`` says which); the others show the values in display
    units (``units``, or ``default`` when it is ``None``; see
    :func:`lgraph.expressions.display_units.display_units`), CSV as exact text.
    """
    from lgraph.display.tables import parameter_table

    if fmt == "json":
        return json.dumps([dict(r) for r in rows], indent=1) + "\n"
    table = parameter_table(rows, units=units, default=default, exact=fmt == "csv")
    if fmt == "csv":
        return table.csv()
    return (table.markdown() if fmt == "markdown" else table.text()) + "\n"
