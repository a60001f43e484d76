"""Tables of values for people: aligned text, Markdown, HTML (Jupyter), CSV.

One :class:`Table` renders rows of named cells in every format lgraph prints them: the
parameter sheets (``lgraph parameters``, ``ServoParameters`` and a netlist's parameters in
Jupyter) and the summary of a simulation result. Numbers are shown with six significant
digits in text, Markdown and HTML, and in full (``repr``) in CSV; the values are whatever the
caller put in the rows (display units are applied before, by
:mod:`lgraph.expressions.display_units`).

Examples
--------
>>> t = Table([{"name": "P_s", "value": 70.0, "unit": "bar"}], ("name", "value", "unit"))
>>> print(t.text())
name  value  unit
P_s   70     bar
>>> print(t.markdown())
| name | value | unit |
|---|---|---|
| P_s | 70 | bar |
"""

from __future__ import annotations

import csv
import html
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["PARAMETER_COLUMNS", "Table", "cell", "parameter_table"]

#: The columns of a parameter sheet (``formula`` empty for primary values).
PARAMETER_COLUMNS = ("name", "value", "unit", "description", "source", "formula")


def cell(v: Any, *, exact: bool = False) -> str:
    """A cell's text: floats with six significant digits (``exact``: ``repr``), others
    ``str``, ``None`` empty.

    Examples
    --------
    >>> cell(1 / 3), cell(1 / 3, exact=True), cell(None), cell(4)
    ('0.333333', '0.3333333333333333', '', '4')
    """
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if exact else f"{v:.6g}"
    return str(v)


@dataclass(frozen=True)
class Table:
    """Rows of named cells and the columns to show.

    Parameters
    ----------
    rows : sequence of mapping
        One mapping per row (a missing column is an empty cell).
    columns : sequence of str
        Column names, in order.
    title : str, optional
        A caption (HTML and Markdown show it above the table).
    """

    rows: Sequence[Mapping[str, Any]]
    columns: Sequence[str]
    title: str = ""

    def _cells(self, exact: bool = False) -> list[list[str]]:
        return [[cell(r.get(c), exact=exact) for c in self.columns] for r in self.rows]

    def text(self) -> str:
        """Aligned columns, a header line first.

        Examples
        --------
        >>> print(Table([{"a": 1.5, "b": "x"}], ("a", "b")).text())
        a    b
        1.5  x
        """
        cells = self._cells()
        widths = [max(len(c) for c in col) for col in zip(self.columns, *cells, strict=False)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(self.columns, widths, strict=True))]
        lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True))
                  for row in cells]
        return "\n".join(line.rstrip() for line in lines)

    def markdown(self) -> str:
        """A Markdown table (``|`` in cells escaped).

        Examples
        --------
        >>> print(Table([{"a": "x|y"}], ("a",)).markdown())
        | a |
        |---|
        | x\\|y |
        """
        lines = ["| " + " | ".join(self.columns) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |"
                  for row in self._cells()]
        return "\n".join(lines)

    def csv(self) -> str:
        """CSV with a header row; floats in full.

        Examples
        --------
        >>> print(Table([{"a": 0.1 + 0.2, "b": None}], ("a", "b")).csv(), end="")
        a,b
        0.30000000000000004,
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        w.writerows(self._cells(exact=True))
        return buf.getvalue()

    def html(self) -> str:
        """An HTML table (every cell escaped).

        Examples
        --------
        >>> Table([{"a": "<b>"}], ("a",), title="T").html()
        '<table><caption>T</caption><thead><tr><th>a</th></tr></thead><tbody><tr><td>&lt;b&gt;</td></tr></tbody></table>'
        """
        head = "".join(f"<th>{html.escape(c)}</th>" for c in self.columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                       for row in self._cells())
        cap = f"<caption>{html.escape(self.title)}</caption>" if self.title else ""
        return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    def _repr_html_(self) -> str:
        return self.html()

    def _repr_markdown_(self) -> str:
        return (f"**{self.title}**\n\n" if self.title else "") + self.markdown()

    def __str__(self) -> str:
        return (self.title + "\n" if self.title else "") + self.text()


def parameter_table(rows: Sequence[Mapping[str, Any]], *, units: Any = None,
                    default: Any = None, exact: bool = False, title: str = "") -> Table:
    """A parameter sheet (rows with ``name``, ``value`` in SI, ``unit`` (SI),
    ``description``, ``source``, ``formula``) as a :class:`Table` in display units.

    Parameters
    ----------
    rows : sequence of mapping
    units, default : optional
        Display units and the default used when ``units`` is ``None`` (see
        :func:`lgraph.expressions.display_units.display_units`; ``"si"`` shows SI).
    exact : bool, keyword-only
        Values as the exact text of
        :meth:`~lgraph.expressions.display_units.DisplayUnits.text` (CSV) instead of floats.
    title : str, keyword-only

    Examples
    --------
    >>> rows = [{"name": "P_s", "value": 7e6, "unit": "Pa", "description": "supply",
    ...          "source": "catalogue"}]
    >>> print(parameter_table(rows, units="bar").text())
    name  value  unit  description  source     formula
    P_s   70     bar   supply       catalogue
    >>> print(parameter_table(rows, units={"Pa": "MPa"}).text())
    name  value  unit  description  source     formula
    P_s   7      MPa   supply       catalogue
    """
    from lgraph.expressions.display_units import display_units

    du = display_units(units, default=default)
    if du.by_name:  # the mapping form: every key a parameter or an SI unit, of its dimension
        du.signals({str(r.get("name", "")): r.get("unit", "") or "" for r in rows})
    out = []
    for r in rows:
        si = r.get("unit", "") or ""
        n = str(r.get("name", ""))
        v = r.get("value")
        shown = ((du.text(v, si, name=n) if exact else du.value(v, si, name=n))
                 if isinstance(v, float) else v)
        out.append({**r, "value": shown, "unit": du.unit_of(si, name=n)})
    return Table(out, PARAMETER_COLUMNS, title=title)
