"""The plot of a :class:`~lgraph.numerics.result.SimulationResult`: one panel per unit, each
axis naming its quantity and display unit (matplotlib, imported when a plot is made)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["plot_result"]


def plot_result(res, names: Sequence[str], *, ax=None, title: str | None = None, units=None):
    """The figure of :meth:`lgraph.numerics.result.SimulationResult.plot` (see there)."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plot() needs matplotlib: pip install "
                          "'lgraph-dynamics[plot]'") from exc
    from matplotlib.figure import Figure

    from lgraph.expressions.display_units import quantity_name

    for n in names:  # an unknown name raises here, naming the known ones
        res[n]
    shown = res._display([*names, "time"], units)
    groups: dict[str, list[str]] = {}
    for n in names:  # a signal of unknown unit gets an axis of its own
        groups.setdefault(shown[n][0] or f"?{n}", []).append(n)
    if ax is not None:
        axes: Mapping[str, Any] = dict.fromkeys(groups, ax)
        fig = ax.figure
    else:
        fig = plt.figure(FigureClass=_figure_class(Figure),
                         figsize=(7, 2.2 + 1.8 * len(groups)), layout="constrained")
        axs = fig.subplots(len(groups), 1, sharex=True, squeeze=False)
        axes = {u: a for u, a in zip(groups, axs[:, 0], strict=True)}
    labels: dict[Any, list[str]] = {}
    for unit, ns in groups.items():
        a = axes[unit]
        for n in ns:
            a.plot(res.t * shown["time"][1], res[n] * shown[n][1], label=n)
        labels.setdefault(a, []).append(_axis_label(
            quantity_name(res.unit(ns[0])), ns, "" if unit.startswith("?") else unit))
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    for a, texts in labels.items():
        a.set_ylabel("; ".join(texts))
    last = list(axes.values())[-1]
    last.set_xlabel(f"time [{shown['time'][0]}]")
    fig.suptitle(title or res.model_name)
    return fig


def _axis_label(quantity: str, names: Sequence[str], unit: str) -> str:
    """``pressure P_1, P_2 [bar]`` (up to two names; with more, ``pressure [bar]``: the
    legend names them, and a longer label would not fit its panel)."""
    if len(names) > 2:
        head = quantity or f"{len(names)} signals"
    else:
        who = ", ".join(names)
        head = f"{quantity} {who}" if quantity else who
    return f"{head} [{unit}]" if unit else head


_FIGURE: Any = None


def _figure_class(base: type) -> type:
    """``matplotlib.figure.Figure`` that Jupyter shows once as the cell's value: its
    ``_ipython_display_`` (which IPython asks before any printer registered by type) shows the
    PNG and closes the figure in pyplot, so the inline backend does not show it again at the
    end of the cell; ``_repr_png_`` serves other front ends."""
    global _FIGURE
    if _FIGURE is None:
        class PlotFigure(base):  # type: ignore[misc, valid-type]
            def _repr_png_(self) -> bytes:
                buf = io.BytesIO()
                self.savefig(buf, format="png")
                return buf.getvalue()

            def _ipython_display_(self) -> None:
                # shown here, as the cell's value, and then released from pyplot, so that
                # the inline backend does not show it a second time at the end of the cell
                from IPython.display import Image, display

                display(Image(self._repr_png_()))
                import matplotlib.pyplot as plt

                plt.close(self)

        _FIGURE = PlotFigure
    return _FIGURE
