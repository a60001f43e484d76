"""How the paper figures look and are written: size and resolution, legends beside the axes,
one colour per case, and the file formats of ``lgraph reproduce --format``.

- :data:`DPI` and :data:`WIDTH` give a raster of at least 1,200 px across (8 in at 150 dpi);
- :func:`legend_outside` puts a legend to the right of its axes, so it never covers data
  (Fig. 6a's twelve entries included); the figure's constrained layout makes room for it;
- :func:`case_colours` gives every case of a figure its own colour (``tab10``, then
  ``tab20``), where matplotlib's default cycle repeats after ten lines;
- :func:`save` writes ``<name>.<format>`` (:data:`FORMATS`) and ``<name>.json``.

Examples
--------
>>> from lgraph.systems.servo.figure_style import case_colours
>>> len(set(case_colours(6)))
6
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["DPI", "FORMATS", "WIDTH", "case_colours", "figure", "legend_outside", "save"]

#: Image formats ``lgraph reproduce --format`` writes (matplotlib's writers, chosen by name).
FORMATS = ("png", "svg", "pdf")
#: Resolution of the raster format [dots per inch].
DPI = 150
#: Figure width [in]: ``WIDTH * DPI`` = 1,200 px.
WIDTH = 8.0


def figure(rows: int, *, height: float = 2.4):
    """A figure of ``rows`` axes sharing the time axis (matplotlib's Agg backend, constrained
    layout); ``(fig, axes)``."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH, height * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)
    return fig, axes[:, 0]


def legend_outside(ax, *, columns: int = 1, fontsize: float = 8):
    """The axes' legend to the right of it, top-aligned (never over the data)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     fontsize=fontsize, ncol=columns, frameon=False)


def case_colours(n: int) -> list:
    """``n`` distinct colours (RGBA): ``tab10`` up to ten cases, ``tab20`` up to twenty.

    Raises
    ------
    ValueError
        For more than twenty cases.
    """
    from matplotlib import colormaps

    if n > 20:
        raise ValueError(f"{n} cases: at most 20 distinct colours (tab20)")
    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(k) for k in range(n)]


def save(out: Path | str | None, name: str, metrics: dict, fig, *, fmt: str = "png") -> None:
    """Write ``<name>.<fmt>`` and ``<name>.json`` (the metrics) into ``out`` (created);
    nothing when ``out`` is None."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r}: use one of {', '.join(FORMATS)}")
    if out is None:
        return
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.{fmt}", format=fmt, dpi=DPI)
    (out / f"{name}.json").write_text(json.dumps(metrics, indent=2) + "\n")
