"""The points of a study: a full-factorial grid, or random / Latin-hypercube samples."""

from __future__ import annotations

import itertools
import math
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lgraph.errors import LGraphError

__all__ = ["METHODS", "Design", "SweepError", "grid_design", "sample_design"]

#: Sampling methods: scipy.stats.qmc's Latin hypercube, or independent uniform draws.
METHODS = ("lhs", "random")


class SweepError(LGraphError):
    """A study that cannot run as asked (a bad grid, an unknown parameter, a foreign store)."""


@dataclass(frozen=True)
class Design:
    """The points of a study, in order, and how they were made.

    Attributes
    ----------
    names : tuple of str
        Parameter names (the table's first columns).
    points : tuple of tuple of float
        One value per name, per point.
    spec : dict
        What made the points (JSON-serialisable; a store compares it to resume).
    """

    names: tuple[str, ...]
    points: tuple[tuple[float, ...], ...]
    spec: dict[str, Any]

    def point(self, i: int) -> dict[str, float]:
        """Point ``i`` as ``{name: value}``."""
        return dict(zip(self.names, self.points[i], strict=True))


def _number(name: str, v: Any, problems: list[str]) -> float | None:
    if isinstance(v, bool):
        problems.append(f"{name}: {v!r} is not a number")
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        problems.append(f"{name}: {v!r} is not a number")
        return None
    if not math.isfinite(x):
        problems.append(f"{name}: {v!r} is not finite")
        return None
    return x


def grid_design(grid: Mapping[str, Sequence[float]]) -> Design:
    """Every combination of the values (the last name varies fastest).

    Examples
    --------
    >>> d = grid_design({"R": [1.0, 2.0], "C": [1e-6, 2e-6, 3e-6]})
    >>> len(d.points), d.point(1)
    (6, {'R': 1.0, 'C': 2e-06})
    """
    if not isinstance(grid, Mapping) or not grid:
        raise SweepError("grid: give a mapping of parameter name -> sequence of values, e.g. "
                         "{'M_L': [50, 250, 500]}")
    problems: list[str] = []
    axes: dict[str, list[float]] = {}
    for name, values in grid.items():
        if not isinstance(name, str) or not name:
            problems.append(f"grid: parameter names are strings, got {name!r}")
            continue
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
            problems.append(f"grid {name}: give a sequence of values, got {values!r}")
            continue
        vals = [_number(f"grid {name}", v, problems) for v in np.ravel(np.asarray(values,
                                                                              dtype=object))]
        if not vals:
            problems.append(f"grid {name}: no values")
        axes[name] = [v for v in vals if v is not None]
    if problems:
        raise SweepError(problems)
    names = tuple(axes)
    points = tuple(itertools.product(*axes.values()))
    return Design(names, points, {"kind": "grid", "axes": axes})


def sample_design(n: int, ranges: Mapping[str, tuple[float, float]], *, method: str = "lhs",
                  seed: int | None = None) -> Design:
    """``n`` points in the box ``ranges``: a Latin hypercube (``method="lhs"``,
    :class:`scipy.stats.qmc.LatinHypercube`) or independent uniform draws (``"random"``).

    ``seed=None`` draws a seed (recorded in :attr:`Design.spec`, so a store can resume).

    Examples
    --------
    >>> d = sample_design(4, {"M": (50, 500)}, seed=1)
    >>> sorted(int((v - 50) // 112.5) for (v,) in d.points)  # one point per quarter
    [0, 1, 2, 3]
    """
    problems: list[str] = []
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        problems.append(f"samples: give a number of points >= 1, got {n!r}")
    if method not in METHODS:
        problems.append(f"method {method!r}: use one of {', '.join(METHODS)}")
    if not isinstance(ranges, Mapping) or not ranges:
        problems.append("samples need ranges: a mapping of parameter name -> (low, high), e.g. "
                        "ranges={'M_L': (50, 500)}")
        ranges = {}
    lows, highs = [], []
    for name, r in ranges.items():
        try:
            lo, hi = r
        except (TypeError, ValueError):
            problems.append(f"range {name}: give (low, high), got {r!r}")
            continue
        lo = _number(f"range {name}", lo, problems)
        hi = _number(f"range {name}", hi, problems)
        if lo is not None and hi is not None and not lo < hi:
            problems.append(f"range {name}: low {lo:g} must be below high {hi:g}")
        lows.append(lo)
        highs.append(hi)
    if problems:
        raise SweepError(problems)
    if seed is None:
        seed = secrets.randbits(32)
    if method == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(ranges), seed=np.random.default_rng(seed)).random(n)
    else:
        unit = np.random.default_rng(seed).random((n, len(ranges)))
    lo_, hi_ = np.array(lows), np.array(highs)
    values = lo_ + unit * (hi_ - lo_)
    spec = {"kind": "samples", "n": int(n), "method": method, "seed": int(seed),
            "ranges": {k: [float(a), float(b)] for k, a, b in zip(ranges, lows, highs,
                                                                   strict=True)}}
    return Design(tuple(ranges), tuple(tuple(float(v) for v in row) for row in values), spec)
