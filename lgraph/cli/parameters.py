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
R,1000,Ohm,resistance,netlist,
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["COLUMNS", "render", "sheet"]

#: The columns of the sheet (``formula`` empty for primary values).
COLUMNS = ("name", "value", "unit", "description", "source", "formula")


def sheet(target: Any) -> list[dict[str, Any]]:
    """The rows of a :class:`lgraph.cli.target.Target` (a netlist or a prebuilt system)."""
    changed = set(target.settings or {})
    if target.point is not None:
        return target.point.sheet(changed)
    nl = target.netlist
    return [{"name": k, "value": float(v), "unit": nl.units.get(k, ""), "description": "",
             "source": "--set" if k in changed else f"netlist {nl.name!r}"}
            for k, v in nl.parameters.items()]


def render(rows: Sequence[Mapping[str, Any]], fmt: str) -> str:
    """The sheet as ``text``, ``json``, ``markdown`` or ``csv``."""
    if fmt == "json":
        return json.dumps([dict(r) for r in rows], indent=1) + "\n"
    cells = [[_cell(r.get(c, "")) for c in COLUMNS] for r in rows]
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(cells)
        return buf.getvalue()
    if fmt == "markdown":
        lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
        return "\n".join(lines) + "\n"
    widths = [max(len(c) for c in col) for col in zip(COLUMNS, *cells, strict=False)]
    out = ["  ".join(h.ljust(w) for h, w in zip(COLUMNS, widths, strict=True)).rstrip()]
    out += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
            for row in cells]
    return "\n".join(out) + "\n"


def _cell(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)
