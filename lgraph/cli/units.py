"""``--units LIST``: display units on every command that prints or writes values.

Each entry of the list is a unit (``--units bar,L/min,mm,kN,mA``) applied to every quantity of
its dimension (:mod:`lgraph.expressions.display_units`). A prebuilt system may declare its own
defaults (:attr:`lgraph.io.prebuilt.PrebuiltSystem.display_units`; the servo: bar, L/min, mm,
N, mA); ``--units si`` turns them off. JSON output stays SI and names each key's unit.

Examples
--------
>>> from lgraph.expressions.display_units import display_units
>>> print(scaled_text([[0.0, 1.0], [-4.0, -0.5]], ["x", "v"], ["x", "v"], "A",
...                   {"x": "m", "v": "m/s"}, display_units("mm")))
A (rows: d/dt of states; columns: states)
        x     v
x       0  1000
v  -0.004  -0.5
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.expressions.display_units import DisplayUnits

__all__ = ["add_units", "chosen", "operating_lines", "parameter_values", "scaled",
           "scaled_text", "state_summary", "values_markdown", "values_text", "variable_units"]

HELP = ("display units, a comma-separated list applied to every quantity of each unit's "
        "dimension, e.g. --units bar,L/min,mm,kN,mA; 'si' for SI (a prebuilt system shows "
        "its own units by default: the servo bar, L/min, mm, N, mA); JSON stays SI")


def add_units(parser) -> None:
    """Add ``--units LIST`` to a subcommand's parser."""
    parser.add_argument("--units", metavar="LIST", default=None, help=HELP)


def chosen(args, target: Any = None) -> DisplayUnits:
    """The display units of a command: ``--units``, else the prebuilt system's defaults."""
    default = None
    system = getattr(target, "system", None)
    if system is not None and getattr(system, "display_units", ()):
        default = list(system.display_units)
    from lgraph.cli.common import CLIError
    from lgraph.expressions.display_units import display_units
    from lgraph.expressions.units import UnitProblem

    try:
        return display_units(getattr(args, "units", None), default=default, what="--units")
    except UnitProblem as exc:
        raise CLIError(str(exc)) from None


def variable_units(eqs: Any) -> dict[str, str]:
    """SI unit of every state, input and output of ``eqs`` by name."""
    out = {o.symbol.name: o.unit for o in getattr(eqs, "outputs", ())}
    out.update(dict(getattr(eqs, "input_units", {}) or {}))
    out.update({s.name: s.unit for s in eqs.states})
    return out


def operating_lines(values: Mapping[str, float], units: Mapping[str, str],
                    du: DisplayUnits) -> list[str]:
    """``P_1 = 25.38 bar`` lines (six significant digits)."""
    return [f"  {k} = {du.show(v, units.get(k, ''), digits=6)}" for k, v in values.items()]


def scaled(matrix: Any, rows: Sequence[str], cols: Sequence[str], units: Mapping[str, str],
           du: DisplayUnits):
    """``matrix`` (SI) for variables in display units: entry (i, j) times the display ratio
    of row variable i over that of column variable j (``R_rows M R_cols^-1``; the
    eigenvalues of ``A`` are unchanged)."""
    import numpy as np

    m = np.asarray(matrix, dtype=float).reshape(len(rows), len(cols))
    r = np.array([float(du.ratio(units.get(n, ""))) for n in rows])
    c = np.array([float(du.ratio(units.get(n, ""))) for n in cols])
    return m * r[:, None] / c[None, :] if len(rows) and len(cols) else m


def scaled_text(matrix: Any, rows: Sequence[str], cols: Sequence[str], name: str,
                units: Mapping[str, str], du: DisplayUnits) -> str:
    """:func:`lgraph.cli.text.labelled_matrix` of the matrix in display units."""
    from lgraph.cli.text import labelled_matrix

    return labelled_matrix(name, scaled(matrix, rows, cols, units, du), rows, cols)


def parameter_values(target: Any) -> list[dict]:
    """The parameter values the equations use (a netlist's: those it substituted), as sheet
    rows."""
    from lgraph.cli.parameters import sheet

    rows = sheet(target)
    if target.system is not None:
        by = {r["name"]: r for r in rows}
        return [{**by.get(k, {"name": k, "unit": "", "description": "", "source": ""}),
                 "value": float(v)} for k, v in target.point.values.items()]
    return rows


def values_text(target: Any, du: DisplayUnits) -> str:
    """``parameter values (...):`` and one ``name = value unit`` line per value."""
    rows = parameter_values(target)
    if not rows:
        return "parameter values: none"
    lines = [f"parameter values ({'SI' if du.is_si else 'display units ' + str(du)}):"]
    lines += [f"  {r['name']} = {du.show(r['value'], r.get('unit', ''), digits=6)}"
              for r in rows]
    return "\n".join(lines)


def values_markdown(target: Any, du: DisplayUnits) -> str:
    """A ``## Parameter values`` section (a Markdown table in display units)."""
    from lgraph.display.tables import parameter_table

    rows = parameter_values(target)
    return ("\n## Parameter values\n\n" + parameter_table(rows, units=du).markdown()
            if rows else "")


def state_summary(res: Any, du: DisplayUnits) -> str:
    """The states at the start and the end of a run, in display units."""
    lines = [f"states from t = {res.t[0]:g} s to {res.t[-1]:g} s:"]
    for n in res.states:
        u = res.unit(n)
        lines.append(f"  {n}: {du.show(res[n][0], u, digits=6)} -> "
                     f"{du.show(res[n][-1], u, digits=6)}")
    return "\n".join(lines)
