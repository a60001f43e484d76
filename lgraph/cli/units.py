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
    """Add ``--units LIST`` to a subcommand's parser.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_units(p)
    >>> p.parse_args(["--units", "bar,mm"]).units, p.parse_args([]).units
    ('bar,mm', None)
    """
    parser.add_argument("--units", metavar="LIST", default=None, help=HELP)


def chosen(args, target: Any = None) -> DisplayUnits:
    """The display units of a command: ``--units``, else the prebuilt system's defaults.

    Raises
    ------
    CLIError
        A list :func:`lgraph.expressions.display_units.display_units` refuses.

    Examples
    --------
    >>> import argparse
    >>> str(chosen(argparse.Namespace(units="bar,mm"))), chosen(argparse.Namespace()).is_si
    ('bar,mm', True)
    """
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
    """SI unit of every state, input and output of ``eqs`` by name.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> eqs = NS(outputs=(NS(symbol=NS(name="Q_1"), unit="m^3/s"),),
    ...          input_units={"P_s": "Pa"}, states=[NS(name="x_p", unit="m")])
    >>> variable_units(eqs)
    {'Q_1': 'm^3/s', 'P_s': 'Pa', 'x_p': 'm'}
    """
    out = {o.symbol.name: o.unit for o in getattr(eqs, "outputs", ())}
    out.update(dict(getattr(eqs, "input_units", {}) or {}))
    out.update({s.name: s.unit for s in eqs.states})
    return out


def operating_lines(values: Mapping[str, float], units: Mapping[str, str],
                    du: DisplayUnits) -> list[str]:
    """``P_1 = 25.38 bar`` lines (six significant digits).

    Examples
    --------
    >>> from lgraph.expressions.display_units import display_units
    >>> operating_lines({"P_1": 2537914.667954642}, {"P_1": "Pa"}, display_units("bar"))
    ['  P_1 = 25.3791 bar']
    """
    return [f"  {k} = {du.show(v, units.get(k, ''), digits=6, name=k)}"
            for k, v in values.items()]


def scaled(matrix: Any, rows: Sequence[str], cols: Sequence[str], units: Mapping[str, str],
           du: DisplayUnits):
    """``matrix`` (SI) for variables in display units: entry (i, j) times the display ratio
    of row variable i over that of column variable j (``R_rows M R_cols^-1``; the
    eigenvalues of ``A`` are unchanged).

    Examples
    --------
    >>> from lgraph.expressions.display_units import display_units
    >>> scaled([[0.0, 1.0], [-4.0, -0.5]], ["x", "v"], ["x", "v"], {"x": "m", "v": "m/s"},
    ...        display_units("mm")).tolist()
    [[0.0, 1000.0], [-0.004, -0.5]]
    """
    import numpy as np

    m = np.asarray(matrix, dtype=float).reshape(len(rows), len(cols))
    r = np.array([float(du.ratio(units.get(n, ""), name=n)) for n in rows])
    c = np.array([float(du.ratio(units.get(n, ""), name=n)) for n in cols])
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
    lines += [f"  {r['name']} = "
              f"{du.show(r['value'], r.get('unit', ''), digits=6, name=r['name'])}"
              for r in rows]
    return "\n".join(lines)


def values_markdown(target: Any, du: DisplayUnits) -> str:
    """A ``## Parameter values`` section (a Markdown table in display units)."""
    from lgraph.display.tables import parameter_table

    rows = parameter_values(target)
    return ("\n## Parameter values\n\n" + parameter_table(rows, units=du).markdown()
            if rows else "")


def state_summary(res: Any, du: DisplayUnits) -> str:
    """The states at the start and the end of a run, in display units.

    Examples
    --------
    >>> import numpy as np
    >>> from lgraph.expressions.display_units import display_units
    >>> from lgraph.numerics.result import SimulationResult, VariableInfo
    >>> r = SimulationResult(np.array([0.0, 0.5]), {"x": np.array([0.1, 0.1049])},
    ...                      {"x": VariableInfo("x", "state", "m")}, None, states=("x",))
    >>> print(state_summary(r, display_units("mm")))
    states from t = 0 s to 0.5 s:
      x: 100 mm -> 104.9 mm
    """
    lines = [f"states from t = {res.t[0]:g} s to {res.t[-1]:g} s:"]
    for n in res.states:
        u = res.unit(n)
        lines.append(f"  {n}: {du.show(res[n][0], u, digits=6, name=n)} -> "
                     f"{du.show(res[n][-1], u, digits=6, name=n)}")
    return "\n".join(lines)
