"""The result of a study: one row per point, in design order."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SweepTable"]


class SweepTable:
    """Parameters, metrics, status, error text and wall time of every point of a study.

    Columns, in order: one per parameter, one per metric, ``status`` (``"ok"`` or
    ``"failed"``), ``error`` (empty for a point that ran) and ``wall_time`` (seconds spent on
    the point in its worker). A failed point has NaN metrics.

    Attributes
    ----------
    parameters, metrics : tuple of str
        Column names.
    rows : list of dict
        One dict per point, keyed by column.
    computed : int
        Points computed by this call (the others came from the store).

    Examples
    --------
    >>> t = SweepTable(("R",), ("y",), [{"R": 1.0, "y": 2.0, "status": "ok", "error": "",
    ...                                 "wall_time": 0.1}])
    >>> t["y"], t.columns
    (array([2.]), ['R', 'y', 'status', 'error', 'wall_time'])
    """

    #: The table's own columns, after the parameters and metrics.
    OWN = ("status", "error", "wall_time")

    def __init__(self, parameters: Sequence[str], metrics: Sequence[str],
                 rows: list[dict[str, Any]], *, computed: int | None = None):
        self.parameters, self.metrics = tuple(parameters), tuple(metrics)
        self.rows = rows
        self.computed = len(rows) if computed is None else computed

    @property
    def columns(self) -> list[str]:
        return [*self.parameters, *self.metrics, *self.OWN]

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, column: str) -> np.ndarray:
        """A column as an array (numbers as floats, status and error as strings)."""
        if column not in self.columns:
            raise KeyError(f"no column {column!r}; columns: {', '.join(self.columns)}")
        vals = [r.get(column, math.nan) for r in self.rows]
        if column in ("status", "error"):
            return np.array(vals, dtype=object)
        return np.array(vals, dtype=float)

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows of failed points."""
        return [r for r in self.rows if r["status"] != "ok"]

    def __repr__(self) -> str:
        return (f"<SweepTable {len(self)} points ({len(self.failed)} failed), parameters "
                f"{list(self.parameters)}, metrics {list(self.metrics)}>")

    def to_pandas(self):
        """A :class:`pandas.DataFrame` (optional extra ``pandas``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SweepTable.to_pandas needs pandas: pip install "
                              "'lgraph-dynamics[pandas]'") from None
        return pd.DataFrame({c: self[c] for c in self.columns}, columns=self.columns)

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV text (header row, one row per point); written to ``path`` when given."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([_cell(r.get(c, math.nan)) for c in self.columns])
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    def to_parquet(self, path: str | Path) -> None:
        """Write a Parquet file (needs pandas and pyarrow)."""
        self.to_pandas().to_parquet(path, index=False)


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)
