"""Parameter studies: grids and samples of simulations on one core, a process pool or Dask.

:func:`sweep` runs a compiled model, a closed loop or a function at every point of a
full-factorial grid or a random / Latin-hypercube sample, on any
:class:`concurrent.futures.Executor`, optionally into an SQLite store that lets an interrupted
study resume. See ``docs/sweeps.md``.

Examples
--------
>>> import lgraph
>>> t = lgraph.sweep(lambda k: {"k2": k * k}, grid={"k": [1, 2, 3]}, executor="serial")
>>> t["k2"].tolist()
[1.0, 4.0, 9.0]
"""

from lgraph.sweeps.design import METHODS, Design, SweepError, grid_design, sample_design
from lgraph.sweeps.metrics import KINDS, Final, Peak, RmsError, SettlingTime, parse_metric
from lgraph.sweeps.run import sweep
from lgraph.sweeps.store import SQLiteStore
from lgraph.sweeps.table import SweepTable

__all__ = [
    "KINDS",
    "METHODS",
    "Design",
    "Final",
    "Peak",
    "RmsError",
    "SQLiteStore",
    "SettlingTime",
    "SweepError",
    "SweepTable",
    "grid_design",
    "parse_metric",
    "sample_design",
    "sweep",
]
