"""``SimulationResult``: every signal of a run by name, plus the solver's record."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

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
        >>> resp = lgraph.simulate(m, 5e-3, inputs={"V_s": 1.0}).to_control()  # doctest: +SKIP
        >>> resp.state_labels, resp.input_labels  # doctest: +SKIP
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
        from lgraph.expressions.units import display_factors

        si = {n: self.info[n].unit if n in self.info else "" for n in names}
        return display_factors(si, None if units is True else units)

    def to_csv(self, path: str | Path | None = None, *, columns: Sequence[str] | None = None,
               delimiter: str = ",", units: bool | Mapping[str, str] | None = None
               ) -> str | None:
        """Write ``time`` then one column per state and per element variable.

        ``units=True`` writes the unit in each header (``P_1 [Pa]``, ``time [s]``; a name
        without brackets has no known unit; the name is the text before `` [``); a mapping
        also converts to display units (``{"P_1": "bar"}`` or ``{"Pa": "bar"}``, see
        :func:`lgraph.expressions.units.display_factors`). Returns the text when ``path`` is
        ``None``.
        """
        cols = list(columns) if columns is not None else self.columns()
        buf = io.StringIO()
        w = csv.writer(buf, delimiter=delimiter, lineterminator="\n")
        shown = self._display(cols, units) if units else {c: ("", 1.0) for c in cols}
        w.writerow(["time [s]" if units else "time",
                    *(f"{c} [{shown[c][0]}]" if shown[c][0] else c for c in cols)])
        arrays = [self.t, *(self[c] * shown[c][1] if shown[c][1] != 1.0 else self[c]
                            for c in cols)]
        for row in zip(*arrays, strict=True):
            w.writerow([repr(float(v)) for v in row])
        text = buf.getvalue()
        if path is None:
            return text
        Path(path).write_text(text)
        return None

    def to_pandas(self, columns: Sequence[str] | None = None):
        """A ``pandas.DataFrame`` indexed by time (needs the optional pandas extra)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_pandas() needs pandas: pip install 'lgraph-dynamics[pandas]'"
            ) from exc
        cols = list(columns) if columns is not None else self.columns()
        df = pd.DataFrame({c: self[c] for c in cols}, index=pd.Index(self.t, name="time"))
        df.attrs["units"] = {c: self.info[c].unit for c in cols if c in self.info}
        return df

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready payload: time, signals, units and the solver record."""
        return {
            "model": self.model_name,
            "time": self.t.tolist(),
            "signals": {c: self[c].tolist() for c in self.columns()},
            "units": {c: self.info[c].unit for c in self.columns() if c in self.info},
            "solver": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self.solver.__dict__.items()
            },
        }

    def plot(self, *names: str, ax=None, title: str | None = None,
             units: Mapping[str, str] | None = None):
        """Plot signals against time; one subplot per unit (matplotlib, imported lazily).

        Parameters
        ----------
        *names : str
            Signal names; default: every state.
        ax : matplotlib Axes, optional
            Draw everything there instead of one subplot per unit.
        title : str, optional
            Figure title (default: the model's name).
        units : mapping, optional
            Display units by signal name or SI unit, e.g. ``{"P_1": "bar"}`` or
            ``{"Pa": "bar", "m^3/s": "L/min", "m": "mm"}`` (checked and converted by
            :func:`lgraph.expressions.units.display_factors`).

        Returns
        -------
        matplotlib.figure.Figure
            Without ``ax``, a figure that pyplot does not manage: Jupyter shows it once (as
            the cell's value), ``fig.savefig(...)`` writes it; to show it in a pyplot window,
            pass ``ax`` from ``plt.subplots()``.
        """
        try:
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("plot() needs matplotlib: pip install "
                              "'lgraph-dynamics[plot]'") from exc
        names = names or self.states
        for n in names:
            self[n]
        shown = self._display(names, units or {})
        groups: dict[str, list[str]] = {}
        for n in names:  # a signal of unknown unit gets an axis of its own
            groups.setdefault(shown[n][0] or f"?{n}", []).append(n)
        if ax is not None:
            axes: Mapping[str, Any] = dict.fromkeys(groups, ax)
            fig = ax.figure
        else:
            fig = _figure_class(Figure)(figsize=(7, 2.2 + 1.8 * len(groups)),
                                        layout="constrained")
            axs = fig.subplots(len(groups), 1, sharex=True, squeeze=False)
            axes = {u: a for u, a in zip(groups, axs[:, 0], strict=True)}
        for unit, ns in groups.items():
            a = axes[unit]
            for n in ns:
                a.plot(self.t, self[n] * shown[n][1], label=n)
            a.set_ylabel("" if unit.startswith("?") else f"[{unit}]")
            a.legend(loc="best", fontsize="small")
            a.grid(True, alpha=0.3)
        last = list(axes.values())[-1]
        last.set_xlabel("time [s]")
        fig.suptitle(title or self.model_name)
        return fig


_FIGURE: Any = None


def _figure_class(base: type) -> type:
    """``matplotlib.figure.Figure`` with ``_repr_png_``: Jupyter shows it once, as the cell's
    value, also in a kernel where no pyplot backend has registered a display for figures (a
    fresh kernel that never imported pyplot); where one has, IPython uses that one (its
    printers registered by type come before ``_repr_png_``), so never twice."""
    global _FIGURE
    if _FIGURE is None:
        class PlotFigure(base):  # type: ignore[misc, valid-type]
            def _repr_png_(self) -> bytes:
                buf = io.BytesIO()
                self.savefig(buf, format="png")
                return buf.getvalue()

        _FIGURE = PlotFigure
    return _FIGURE
