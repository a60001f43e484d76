"""A study's results file: SQLite (the standard library's :mod:`sqlite3`), one row per point.

Layout, readable by any SQLite client:

- table ``study (key TEXT PRIMARY KEY, value TEXT)``: ``format_version`` (1), ``parameters``
  (JSON list of names), ``design`` (JSON: the grid axes, or the sample count, method, ranges
  and seed), ``target`` (a description);
- table ``points``: ``point`` (the index in the design, primary key), one REAL column per
  parameter, ``status`` (``pending``, ``ok`` or ``failed``), ``error`` (text), ``wall_time``
  (seconds), then one REAL column per metric (added as metrics appear).

Every finished point is committed as it arrives (write-ahead log), so a study killed at any
moment keeps every finished point, and a new run with the same design computes only the
points still ``pending``. Nothing is pickled into the file.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from lgraph.sweeps.design import Design, SweepError

__all__ = ["FORMAT_VERSION", "RESERVED", "SQLiteStore", "open_store"]

FORMAT_VERSION = 1
#: Column names a parameter or metric may not take.
RESERVED = ("point", "status", "error", "wall_time")


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def open_store(store: Any) -> SQLiteStore | None:
    """A store from ``store=``: ``None``, a :class:`SQLiteStore` or a path."""
    if store is None or isinstance(store, SQLiteStore):
        return store
    if not isinstance(store, (str, Path)):
        raise SweepError(f"store: give a file path (.sqlite), got {type(store).__name__}")
    path = Path(store)
    if path.suffix.lower() in (".parquet", ".pq", ".csv"):
        raise SweepError(f"store {str(path)!r}: a store is written point by point, which "
                         f"{path.suffix} files cannot do; use a .sqlite file and export the "
                         "table with .to_parquet() or .to_csv()")
    if path.is_dir():
        raise SweepError(f"store {str(path)!r} is a folder; give a file name (.sqlite)")
    if not path.parent.is_dir():
        raise SweepError(f"store {str(path)!r}: folder {str(path.parent)!r} does not exist")
    return SQLiteStore(path)


class SQLiteStore:
    """Results of one study in an SQLite file (see the module docstring for the layout).

    Parameters
    ----------
    path : str or Path
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._db: sqlite3.Connection | None = None
        self._metrics: list[str] = []
        self._names: tuple[str, ...] = ()

    # ------------------------------------------------------------------ opening
    def _connect(self) -> sqlite3.Connection:
        if self._db is None:
            try:
                self._db = sqlite3.connect(self.path)
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA synchronous=NORMAL")
            except sqlite3.DatabaseError as exc:
                raise SweepError(f"store {str(self.path)!r} is not an SQLite file ({exc}); "
                                 "give a new file name") from None
        return self._db

    def stored_design(self) -> dict[str, Any] | None:
        """The design spec already in the file, or ``None`` for a new file."""
        if not self.path.exists():
            return None
        db = self._connect()
        try:
            row = db.execute("SELECT value FROM study WHERE key='design'").fetchone()
        except sqlite3.DatabaseError:
            return None
        return json.loads(row[0]) if row else None

    def open(self, design: Design, description: str) -> dict[int, tuple]:
        """Create the file for ``design``, or check that it holds this design; return the
        finished points ``{index: (status, error, metrics, wall_time)}``."""
        db = self._connect()
        self._names = design.names
        try:
            have = dict(db.execute("SELECT key, value FROM study").fetchall())
        except sqlite3.OperationalError:
            have = {}
        except sqlite3.DatabaseError as exc:
            raise SweepError(f"store {str(self.path)!r} is not an SQLite file ({exc}); "
                             "give a new file name") from None
        if not have:
            self._create(design, description)
            return {}
        problems = []
        if have.get("format_version") != str(FORMAT_VERSION):
            problems.append(f"format version {have.get('format_version')!r}, this lgraph "
                            f"writes {FORMAT_VERSION}")
        if json.loads(have.get("parameters", "[]")) != list(design.names):
            problems.append(f"parameters {have.get('parameters')}, this study "
                            f"{json.dumps(list(design.names))}")
        elif json.loads(have.get("design", "{}")) != design.spec:
            problems.append(f"design {have.get('design')}, this study {json.dumps(design.spec)}")
        if have.get("target") != description:
            problems.append(f"target {have.get('target')!r}, this study {description!r}")
        if problems:
            raise SweepError([f"store {str(self.path)!r} holds another study:", *problems,
                              "give another file, or delete this one to start afresh"])
        cols = [r[1] for r in db.execute("PRAGMA table_info(points)").fetchall()]
        fixed = 4 + len(design.names)
        self._metrics = cols[fixed:]
        return self.finished()

    def _create(self, design: Design, description: str) -> None:
        db = self._connect()
        bad = [n for n in design.names if n in RESERVED]
        if bad:
            raise SweepError(f"parameter names {bad} are reserved for the table's columns "
                             f"({', '.join(RESERVED)}); rename them")
        params = "".join(f", {_q(n)} REAL" for n in design.names)
        with db:
            db.execute("CREATE TABLE study (key TEXT PRIMARY KEY, value TEXT)")
            db.executemany("INSERT INTO study VALUES (?, ?)", [
                ("format_version", str(FORMAT_VERSION)),
                ("parameters", json.dumps(list(design.names))),
                ("design", json.dumps(design.spec)),
                ("target", description),
            ])
            db.execute(f"CREATE TABLE points (point INTEGER PRIMARY KEY{params}, "
                       "status TEXT NOT NULL, error TEXT, wall_time REAL)")
            marks = ", ".join("?" * (len(design.names) + 2))
            db.executemany(f"INSERT INTO points (point{''.join(', ' + _q(n) for n in design.names)}"
                           f", status) VALUES ({marks})",
                           [(i, *p, "pending") for i, p in enumerate(design.points)])

    # ----------------------------------------------------------------- records
    def finished(self) -> dict[int, tuple]:
        """Every point that is not pending: ``{index: (status, error, metrics, wall)}``."""
        db = self._connect()
        cols = ", ".join(["point", "status", "error", "wall_time", *map(_q, self._metrics)])
        out = {}
        for row in db.execute(f"SELECT {cols} FROM points WHERE status != 'pending'"):
            metrics = {m: (math.nan if v is None else float(v))
                       for m, v in zip(self._metrics, row[4:], strict=True)
                       if v is not None or row[1] == "ok"}
            out[int(row[0])] = (row[1], row[2] or "", metrics, float(row[3] or 0.0))
        return out

    def record(self, rows: Iterable[tuple]) -> None:
        """Write finished points ``(index, status, error, metrics, wall_time)`` and commit."""
        db = self._connect()
        rows = list(rows)
        with db:
            for i, status, error, metrics, wall in rows:
                for m in metrics:
                    if m not in self._metrics:
                        if m in RESERVED or m in self._names:
                            raise SweepError(f"metric name {m!r} is taken by a column of the "
                                             "table (a parameter or one of "
                                             f"{', '.join(RESERVED)}); rename it")
                        db.execute(f"ALTER TABLE points ADD COLUMN {_q(m)} REAL")
                        self._metrics.append(m)
                names = ["status", "error", "wall_time", *metrics]
                sets = ", ".join(f"{_q(n)} = ?" for n in names)
                vals = [status, error or None, wall,
                        *[None if not math.isfinite(v) else v for v in metrics.values()]]
                db.execute(f"UPDATE points SET {sets} WHERE point = ?", [*vals, i])

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None
