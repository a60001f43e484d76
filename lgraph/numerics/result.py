"""``SimulationResult``: every signal of a run by name, plus the solver's record."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.expressions.display_units import UnitsSpec

__all__ = ["ElementSignals", "SimulationResult", "SolverRecord", "VariableInfo"]


@dataclass(frozen=True)
class SolverRecord:
    """What the integrator did.

    Attributes
    ----------
    method : str
        ``"odeint"`` (LSODA, Fortran loop) or the ``solve_ivp`` method name.
    success : bool
    message : str
    n_steps, n_rhs, n_jac, n_lu : int
        Accepted steps, right-hand-side calls, Jacobian evaluations, LU factorisations
        (-1 when the method does not report it).
    wall_time : float
        Seconds spent in the integrator (outputs excluded).
    output_time : float
        Seconds spent evaluating algebraic unknowns and element variables on the grid.
    rtol, atol : float or array
    stiff_fraction : float or None
        Share of steps LSODA took with its stiff (BDF) method.
    """

    method: str
    success: bool
    message: str
    n_steps: int
    n_rhs: int
    n_jac: int
    n_lu: int
    wall_time: float
    output_time: float
    rtol: Any
    atol: Any
    stiff_fraction: float | None = None

    def __str__(self) -> str:
        stiff = "" if self.stiff_fraction is None else f", {self.stiff_fraction:.0%} stiff steps"
        return (
            f"{self.method}: {'ok' if self.success else 'FAILED'}, {self.n_steps} steps, "
            f"{self.n_rhs} rhs calls, {self.n_jac} Jacobians{stiff}, "
            f"{self.wall_time * 1e3:.1f} ms (+{self.output_time * 1e3:.1f} ms outputs)"
        )


@dataclass(frozen=True)
class VariableInfo:
    """Where a result column comes from."""

    name: str
    kind: str  # "state" | "algebraic" | "output" | "input"
    unit: str = ""
    element: str | None = None
    variable: str | None = None  # "across" | "through" | "displacement"
    port: int | None = None


@dataclass(frozen=True)
class ElementSignals:
    """An element's across and through variables over time (one port of a two-port)."""

    element: str
    port: int | None
    across: np.ndarray
    through: np.ndarray
    across_name: str
    through_name: str
    across_unit: str = ""
    through_unit: str = ""

    @property
    def power(self) -> np.ndarray:
        """Power into the element, ``across * through`` [W]."""
        return self.across * self.through


@dataclass(frozen=True)
class SimulationResult:
    """Time history of every state, algebraic unknown, input and element variable.

    ``res["P_C1"]`` is an array over ``res.t``; ``res.element("Orifice1").through`` the flow
    through an element. ``res.solver`` records the integrator's work. A result is built once
    and not changed afterwards: :meth:`with_signals` returns a new one with more columns.
    """

    t: np.ndarray
    data: dict[str, np.ndarray]
    info: dict[str, VariableInfo]
    solver: SolverRecord
    model_name: str = ""
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    algebraic: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    parameters: dict[str, float] = field(default_factory=dict)

    # ------------------------------------------------------------------ access
    @property
    def time(self) -> np.ndarray:
        return self.t

    def __getitem__(self, name: str) -> np.ndarray:
        if name in ("t", "time"):
            return self.t
        try:
            return self.data[name]
        except KeyError:
            close = [n for n in self.data if n.lower() == str(name).lower()]
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise KeyError(
                f"no signal {name!r} in the result{hint}; states are {list(self.states)}, "
                "see .names for all"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.data or name in ("t", "time")

    @property
    def names(self) -> list[str]:
        """Every signal name: states, algebraic unknowns, inputs, element variables."""
        return list(self.data)

    @property
    def x(self) -> np.ndarray:
        """States as an array (n_t x n_states)."""
        return np.column_stack([self.data[s] for s in self.states]) if self.states else (
            np.zeros((len(self.t), 0))
        )

    def final(self) -> dict[str, float]:
        """Final value of every state."""
        return {s: float(self.data[s][-1]) for s in self.states}

    def at(self, time: float) -> dict[str, float]:
        """Every signal linearly interpolated at ``time``."""
        return {n: float(np.interp(time, self.t, v)) for n, v in self.data.items()}

    def element(self, name: str, port: int | None = None) -> ElementSignals:
        """Across and through variables of element ``name`` (``port`` 1/2 for a two-port)."""
        found: dict[tuple[int | None, str], VariableInfo] = {}
        for v in self.info.values():
            if v.element == name and v.variable in ("across", "through"):
                found[(v.port, v.variable)] = v
        if not found:
            elements = sorted({v.element for v in self.info.values() if v.element})
            raise KeyError(f"no element {name!r}; elements are {elements}")
        ports = sorted({p for p, _ in found}, key=lambda p: -1 if p is None else p)
        if port is None and None not in ports:
            raise KeyError(f"element {name!r} is a two-port: give port=1 or port=2")
        if port not in ports:
            raise KeyError(f"element {name!r} has ports {ports}, not {port}")
        a, th = found.get((port, "across")), found.get((port, "through"))
        if a is None or th is None:
            raise KeyError(f"element {name!r} lacks an across or through variable")
        return ElementSignals(
            name, port, self.data[a.name], self.data[th.name], a.name, th.name, a.unit, th.unit
        )

    @property
    def elements(self) -> list[str]:
        """Names of the elements whose variables are in the result."""
        seen: dict[str, None] = {}
        for v in self.info.values():
            if v.element and v.variable in ("across", "through"):
                seen[v.element] = None
        return list(seen)

    def __repr__(self) -> str:
        return (
            f"<SimulationResult {self.model_name!r}: {len(self.t)} points, "
            f"t = {self.t[0]:g}..{self.t[-1]:g} s, {len(self.states)} states, "
            f"{len(self.data)} signals; {self.solver}>"
        )

    def with_signals(self, signals: Mapping[str, Any],
                     info: Mapping[str, VariableInfo] | None = None) -> SimulationResult:
        """A new result with the columns ``signals`` added (a column of the same name is
        replaced); this one is left as it is.

        Parameters
        ----------
        signals : mapping
            Name -> values on :attr:`t` (converted to a float array of the same length).
        info : mapping, optional
            Name -> :class:`VariableInfo` of the new columns (default: an output of no
            unit, of the element named before the first ``.``).

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(t=np.array([0.0, 1.0]), data={}, info={}, solver=None)
        >>> r2 = r.with_signals({"c.y": [1.0, 2.0]})
        >>> r2["c.y"], r2.info["c.y"].element, "c.y" in r
        (array([1., 2.]), 'c', False)
        """
        info = dict(info or {})
        data, meta = dict(self.data), dict(self.info)
        for name, values in signals.items():
            v = np.asarray(values, dtype=float)
            if v.shape != self.t.shape:
                raise ValueError(f"signal {name!r} has shape {v.shape}, the times "
                                 f"{self.t.shape}")
            data[name] = v
            meta[name] = info.get(name) or VariableInfo(name, "output", "",
                                                        str(name).split(".")[0])
        return replace(self, data=data, info=meta)

    # ------------------------------------------------------------------ export
    def to_control(self, *, outputs: Sequence[str] | None = None):
        """The run as a python-control ``TimeResponseData`` (optional extra ``control``).

        Parameters
        ----------
        outputs : sequence of str, optional
            The output signals (default: every element variable, :attr:`outputs`; the
            states when there are none).

        Returns
        -------
        control.TimeResponseData
            Time, outputs, states and inputs (one row per signal), labelled with lgraph's
            names; ``sysname`` the model's name, ``params`` its parameter values.

        Examples
        --------
        >>> import lgraph
        >>> g = lgraph.LinearGraph("RC")
        >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
        >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
        >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
        >>> m = lgraph.compile(g.formulate(), {"R": 1e3, "C": 1e-6})
        >>> resp = lgraph.simulate(m, 5e-3, inputs={"V_s": 1.0}).to_control()
        >>> resp.state_labels, resp.input_labels
        (['V_C'], ['V_s'])
        """
        try:
            import control
        except ImportError:
            raise ImportError("to_control needs python-control: pip install "
                              "'lgraph-dynamics[control]' (or control)") from None
        names = list(outputs) if outputs is not None else list(self.outputs or self.states)
        missing = [n for n in names if n not in self.data]
        if missing:
            raise KeyError(f"to_control: no signal {', '.join(map(repr, missing))} in the "
                           f"result; see .names")

        def rows(keys):
            return np.array([self.data[k] for k in keys], dtype=float).reshape(
                len(keys), len(self.t))

        return control.TimeResponseData(
            np.asarray(self.t, dtype=float), rows(names),
            states=rows(list(self.states)), inputs=rows(list(self.inputs)),
            output_labels=names, state_labels=list(self.states),
            input_labels=list(self.inputs), sysname=self.model_name or None,
            params=dict(self.parameters), success=bool(getattr(self.solver, "success", True)),
            message=getattr(self.solver, "message", None))

    def columns(self) -> list[str]:
        """CSV column order: states, then element variables (not repeated), then algebraic
        unknowns and inputs that are not element variables."""
        cols: dict[str, None] = dict.fromkeys(self.states)
        for n in [*self.outputs, *self.algebraic, *self.inputs]:
            cols.setdefault(n, None)
        return list(cols)

    def _display(self, names: Sequence[str], units) -> dict[str, tuple[str, float]]:
        from lgraph.expressions.display_units import display_units

        si = {n: self.unit(n) for n in names}
        return display_units(units).signals(si)

    def unit(self, name: str) -> str:
        """The SI unit of signal ``name`` (``"s"`` for time, ``""`` if unknown).

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0]), {"P": np.array([2.5e6])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> r.unit("P"), r.unit("time")
        ('Pa', 's')
        """
        if name in ("t", "time"):
            return "s"
        return self.info[name].unit if name in self.info else ""

    def to_csv(self, path: str | Path | None = None, *, columns: Sequence[str] | None = None,
               delimiter: str = ",", units: bool | UnitsSpec = None) -> str | None:
        """Write ``time`` then one column per state and per element variable.

        Parameters
        ----------
        path : str or Path, optional
            File to write; ``None`` returns the text.
        columns : sequence of str, optional
            Signals to write (default :meth:`columns`).
        delimiter : str
        units : bool, str, sequence, mapping or DisplayUnits, optional
            ``True``: the SI unit in each header (``P_1 [Pa]``, ``time [s]``; a name without
            brackets has no known unit; the name is the text before `` [``). A list of units
            (``"bar,L/min,mm"`` or ``["bar", "L/min"]``, see
            :func:`lgraph.expressions.display_units.display_units`) converts every signal of
            a listed unit's dimension and heads it with that unit; the values are written as
            the shortest decimals that read back to the SI values exactly
            (:meth:`DisplayUnits.text <lgraph.expressions.display_units.DisplayUnits.text>`);
            a time unit in the list (``"ms,bar"``) heads and converts the time column
            (``time [ms]``), which stays ``time [s]`` otherwise. ``"si"``: as ``True``. A
            mapping ``{"P_1": "bar"}`` / ``{"Pa": "bar"}`` converts by signal name or SI unit
            (:func:`lgraph.expressions.units.display_factors`).

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0]), {"P": np.array([2.5e6])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> print(r.to_csv(units="bar").strip())
        time [s],P [bar]
        0.0,25.0
        """
        from lgraph.expressions.display_units import SI, DisplayUnits, display_units

        cols = list(columns) if columns is not None else self.columns()
        for c in cols:
            self[c]
        buf = io.StringIO()
        w = csv.writer(buf, delimiter=delimiter, lineterminator="\n")
        du = SI if units is True or not units else display_units(units)
        if isinstance(du, DisplayUnits) and du.by_name:
            shown = self._display([*cols, "time"], du)
            heads = [f"{c} [{shown[c][0]}]" if shown[c][0] else c for c in [*cols, "time"]]
            arrays = [self[c] * shown[c][1] if shown[c][1] != 1.0 else self[c] for c in cols]
            cells = [[repr(float(v)) for v in a] for a in arrays]
            tf = shown["time"][1]
            time_head, heads = heads[-1], heads[:-1]
            times = [repr(float(v)) for v in (self.t * tf if tf != 1.0 else self.t)]
        else:
            heads = [du.label(c, self.unit(c)) if units else c for c in cols]
            cells = [_column_text(du, self[c], self.unit(c)) for c in cols]
            time_head = du.label("time", "s") if units else "time"
            times = _column_text(du, self.t, "s")
        w.writerow([time_head, *heads])
        for row in zip(times, *cells, strict=True):
            w.writerow(row)
        text = buf.getvalue()
        if path is None:
            return text
        Path(path).write_text(text)
        return None

    def to_pandas(self, columns: Sequence[str] | None = None, *, units: UnitsSpec = None):
        """A ``pandas.DataFrame`` indexed by time (needs the optional pandas extra).

        ``units`` as in :meth:`to_csv` (a list such as ``"bar,L/min,mm"``, ``"si"``,
        ``True`` (SI, as ``"si"``) or a mapping) converts the columns; ``df.attrs["units"]``
        names the unit of each column. The index is the time in s.

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0]), {"P": np.array([2.5e6])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> df = r.to_pandas(units="bar")
        >>> round(float(df["P"].iloc[0]), 12), df.attrs["units"]
        (25.0, {'P': 'bar'})
        """
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_pandas() needs pandas: pip install 'lgraph-dynamics[pandas]'"
            ) from exc
        cols = list(columns) if columns is not None else self.columns()
        shown = self._display(cols, units)
        df = pd.DataFrame({c: self[c] * shown[c][1] if shown[c][1] != 1.0 else self[c]
                           for c in cols}, index=pd.Index(self.t, name="time"))
        df.attrs["units"] = {c: shown[c][0] for c in cols if c in self.info}
        return df

    def to_dict(self, *, units: UnitsSpec = None) -> dict[str, Any]:
        """JSON-ready payload: time, signals, units and the solver record.

        The values are SI and ``units`` names the SI unit of each signal (``time`` is in s);
        with display units given (``units="bar,mm"``), ``display_units`` also names the unit
        each signal is shown in elsewhere (CSV, plots), so a reader can convert the same way.

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0]), {"P": np.array([2.5e6])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> d = r.to_dict(units="bar")
        >>> d["signals"], d["units"], d["display_units"]
        ({'P': [2500000.0]}, {'P': 'Pa'}, {'P': 'bar'})
        """
        cols = self.columns()
        out = {
            "model": self.model_name,
            "time": self.t.tolist(),
            "signals": {c: self[c].tolist() for c in cols},
            "units": {c: self.info[c].unit for c in cols if c in self.info},
            "solver": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in (self.solver.__dict__.items() if self.solver else ())
            },
        }
        if units is not None:
            shown = self._display(cols, units)
            out["display_units"] = {c: shown[c][0] for c in cols if c in self.info}
        return out

    def plot(self, *names: str, ax=None, title: str | None = None, units: UnitsSpec = None):
        """Plot signals against time; one subplot per unit (matplotlib, imported lazily).

        Parameters
        ----------
        *names : str
            Signal names; default: every state.
        ax : matplotlib Axes, optional
            Draw everything there instead of one subplot per unit.
        title : str, optional
            Figure title (default: the model's name).
        units : str, sequence, mapping or DisplayUnits, optional
            Display units as in :meth:`to_csv`: ``"bar,L/min,mm"`` for every signal of those
            dimensions, or ``{"P_1": "bar"}`` / ``{"Pa": "bar"}``.

        Returns
        -------
        matplotlib.figure.Figure
            A figure pyplot manages (``plt.show()`` shows it; ``fig.savefig(...)`` writes it;
            ``plt.close(fig)`` frees it). Each y axis names the quantity, the signals and the
            unit (``pressure P_1, P_2 [bar]``; with more than two signals ``pressure [bar]``,
            the legend naming them), the x axis ``time [s]`` (or the display unit of time
            given in ``units``, ``time [ms]``). In Jupyter it shows
            once, as the cell's value.

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0, 1.0]), {"P": np.array([1e5, 2e5])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> fig = r.plot(units="bar")
        >>> fig.axes[0].get_ylabel(), fig.axes[0].get_xlabel()
        ('pressure P [bar]', 'time [s]')
        """
        from lgraph.numerics.result_plot import plot_result

        return plot_result(self, names or self.states, ax=ax, title=title, units=units)

    def summary(self, *, units: UnitsSpec = None) -> list[dict[str, Any]]:
        """One row per column (:meth:`columns`): ``name``, ``kind``, ``unit`` and the
        ``initial``, ``final``, ``min`` and ``max`` values, in display units (``units`` as
        in :meth:`to_csv`).

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0, 1.0]), {"P": np.array([1e5, 2e5])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> row = r.summary(units="bar")[0]
        >>> row["unit"], row["initial"], row["max"]
        ('bar', 1.0, 2.0)
        """
        cols = self.columns()
        shown = self._display(cols, units)
        rows = []
        for c in cols:
            v = self[c] * shown[c][1]
            rows.append({"name": c, "kind": self.info[c].kind if c in self.info else "",
                         "unit": shown[c][0], "initial": float(v[0]), "final": float(v[-1]),
                         "min": float(v.min()), "max": float(v.max())})
        return rows

    def table(self, *, units: UnitsSpec = None):
        """The :meth:`summary` as a table that Jupyter shows (HTML or Markdown).

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult(np.array([0.0, 1.0]), {"P": np.array([1e5, 2e5])},
        ...                      {"P": VariableInfo("P", "state", "Pa")}, None, states=("P",))
        >>> print(r.table(units="bar").text())
        name  kind   unit  initial  final  min  max
        P     state  bar   1        2      1    2
        """
        from lgraph.display.tables import Table

        return Table(self.summary(units=units),
                     ("name", "kind", "unit", "initial", "final", "min", "max"),
                     title=f"{self.model_name or 'result'}: {len(self.t)} points, t = "
                           f"{self.t[0]:g}..{self.t[-1]:g} s")

    def _repr_html_(self) -> str:
        return self.table()._repr_html_()

    def _repr_markdown_(self) -> str:
        return self.table()._repr_markdown_()


def _column_text(du, values: np.ndarray, si_unit: str) -> list[str]:
    """A column's values as text in its display unit (exact round trip to SI)."""
    if du.ratio(si_unit) == 1:
        return [repr(float(v)) for v in values]
    return du.texts(values, si_unit)
