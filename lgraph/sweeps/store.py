"""A study's results file: SQLite (the standard library's :mod:`sqlite3`), one row per point.

Layout (format 2), readable by any SQLite client:

- ``PRAGMA application_id`` is :data:`APPLICATION_ID` (``lgsw``): a file without it is not
  an lgraph store and is never written to (an empty or new file becomes one);
- table ``study (key TEXT PRIMARY KEY, value TEXT)``: ``format_version`` (2), ``parameters``
  (JSON list of names), ``design`` (JSON: the grid axes, or the sample count, method, ranges
  and seed);
- table ``fingerprint (field TEXT PRIMARY KEY, value TEXT)``: what decides a point's result
  (:mod:`lgraph.sweeps.fingerprint`); a study with another fingerprint is refused;
- table ``columns (position INTEGER PRIMARY KEY, role TEXT, name TEXT, col TEXT)``: the
  column of ``points`` that holds each parameter (``role`` ``parameter``) and metric
  (``metric``). A column is named as its parameter or metric unless that clashes (SQLite
  names are case-insensitive: ``R`` and ``r``, or a metric ``Status``); then it gets a
  suffix (``r_2``). The user's names never enter SQL text;
- table ``points``: ``point`` (the index in the design, primary key), one REAL column per
  parameter, ``status`` (``pending``, ``ok`` or ``failed``), ``error`` (text), ``wall_time``
  (seconds), then one REAL column per metric (added as metrics appear).

The layout is created in one transaction (``BEGIN IMMEDIATE``), so two studies starting
together on a new file both work. Every finished point is committed as it arrives
(write-ahead log), so a study killed at any moment keeps every finished point, and a new run
of the same study computes only the points still ``pending``. Nothing is pickled into the
file. An unreadable, damaged or full store raises :class:`SweepError` with what to do.
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from lgraph.sweeps.design import Design, SweepError
from lgraph.sweeps.fingerprint import differences

__all__ = ["APPLICATION_ID", "FORMAT_VERSION", "RESERVED", "SQLiteStore", "open_store"]

FORMAT_VERSION = 2
#: ``PRAGMA application_id`` of an lgraph store (the bytes ``lgsw``).
APPLICATION_ID = int.from_bytes(b"lgsw", "big")
#: The fixed columns of ``points``.
RESERVED = ("point", "status", "error", "wall_time")
#: Seconds a store waits for another process's write before it gives up.
BUSY_TIMEOUT = 60.0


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


def _columns(names: Iterable[str], taken: set[str]) -> list[str]:
    """A column name per user name, unique without regard to case (``taken`` holds the
    lower-cased names in use and is updated)."""
    out = []
    for name in names:
        base = name if name.isprintable() and 0 < len(name) <= 64 else f"c{len(taken)}"
        col, k = base, 2
        while col.lower() in taken:
            col, k = f"{base}_{k}", k + 1
        taken.add(col.lower())
        out.append(col)
    return out


class SQLiteStore:
    """Results of one study in an SQLite file (see the module docstring for the layout).

    Parameters
    ----------
    path : str or Path
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._db: sqlite3.Connection | None = None
        self._metrics: dict[str, str] = {}   # metric name -> column
        self._params: dict[str, str] = {}    # parameter name -> column

    # ------------------------------------------------------------------ errors
    @contextlib.contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        """Turn an SQLite or file-system error into a :class:`SweepError` that says what
        to do."""
        try:
            yield
        except sqlite3.Error as exc:
            raise SweepError(self._advice(doing, exc)) from None
        except OSError as exc:
            raise SweepError(f"store {str(self.path)!r}: {doing} failed: {exc.strerror or exc}"
                             f"; check the file and its folder, or give another store "
                             "file") from None

    def _advice(self, doing: str, exc: sqlite3.Error) -> str:
        code = getattr(exc, "sqlite_errorname", "") or ""
        text = str(exc)
        where = f"store {str(self.path)!r}: {doing} failed ({text})"
        kept = "; the points finished before are kept in the store"
        if code.startswith("SQLITE_FULL") or "disk is full" in text:
            return (f"{where}: the disk is full; free space in {str(self.path.parent)!r} or "
                    f"give a store on another disk, then run again to resume{kept}")
        if code.startswith(("SQLITE_CORRUPT", "SQLITE_NOTADB")) or \
                "malformed" in text or "not a database" in text:
            return (f"{where}: the file is damaged or not an SQLite database; move it away "
                    "or delete it and run the study again, or give another store file")
        if code.startswith("SQLITE_READONLY") or "readonly" in text:
            return (f"{where}: the file or its folder is read-only; make both writable or "
                    "give a store in a writable folder")
        if code.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in text:
            return (f"{where}: another process held the store for over {BUSY_TIMEOUT:g} s; "
                    f"wait for it or give another store file{kept}")
        if code.startswith(("SQLITE_CANTOPEN", "SQLITE_IOERR", "SQLITE_PERM")):
            return (f"{where}: check that the file and its folder exist and are readable and "
                    "writable, or give another store file")
        return f"{where}; give another store file, or delete this one to start afresh"

    # ------------------------------------------------------------------ opening
    def _connect(self) -> sqlite3.Connection:
        if self._db is None:
            with self._guard("opening"):
                # autocommit: every transaction is explicit (see _transaction)
                self._db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT,
                                           isolation_level=None)
        return self._db

    @contextlib.contextmanager
    def _transaction(self, doing: str) -> Iterator[sqlite3.Connection]:
        db = self._connect()
        with self._guard(doing):
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                with contextlib.suppress(sqlite3.Error):
                    db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")

    def _kind(self) -> str:
        """``"new"`` (no file, an empty file or an empty database), ``"store"`` (an lgraph
        store), else the reason the file is not one. Reads only."""
        if not self.path.exists():  # (an empty file reads as an empty database)
            return "new"
        db = self._connect()
        with self._guard("reading"):
            app = db.execute("PRAGMA application_id").fetchone()[0]
            tables = sorted(r[0] for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type='table'"))
        if app == APPLICATION_ID:
            return "store"
        if app != 0:
            return f"it is an SQLite database of another application (application_id {app})"
        if not tables:
            return "new"
        if {"study", "points"} <= set(tables):
            return ("it was written by an older lgraph (store format 1), which did not "
                    "record what decides the results, so they cannot be checked")
        shown = ", ".join(tables[:8]) + (", ..." if len(tables) > 8 else "")
        return f"it is an SQLite database with other tables ({shown})"

    def _refuse_foreign(self) -> bool:
        """Refuse a file that is not an lgraph store; ``True`` for a store, ``False`` for a
        new file."""
        kind = self._kind()
        if kind not in ("new", "store"):
            raise SweepError(f"store {str(self.path)!r} is not an lgraph sweep store: {kind}; "
                             "nothing was written to it. Give a new file name (or delete "
                             "this file if it is an old store you no longer need)")
        return kind == "store"

    def stored_design(self) -> dict[str, Any] | None:
        """The design spec already in the file, or ``None`` for a new file (or one that is
        not a store: :meth:`open` refuses it)."""
        try:
            if not self._refuse_foreign():
                return None
        except SweepError:
            return None
        with self._guard("reading the design"):
            row = self._connect().execute(
                "SELECT value FROM study WHERE key='design'").fetchone()
        return json.loads(row[0]) if row else None

    def open(self, design: Design, fingerprint: Mapping[str, str]) -> dict[int, tuple]:
        """Create the file for ``design``, or check that it holds this study (the same
        design and fingerprint); return the finished points
        ``{index: (status, error, metrics, wall_time)}``."""
        self._refuse_foreign()  # before any write
        db = self._connect()
        with self._guard("switching to the write-ahead log"):
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
        with self._transaction("creating the layout") as db:
            # checked again under the write lock: another sweep may have just created it
            if self._kind() != "store":
                self._create(db, design, fingerprint)
                return {}
        self._check(design, fingerprint)
        return self.finished()

    def _check(self, design: Design, fingerprint: Mapping[str, str]) -> None:
        db = self._connect()
        with self._guard("reading the study"):
            have = dict(db.execute("SELECT key, value FROM study").fetchall())
            stored = dict(db.execute("SELECT field, value FROM fingerprint").fetchall())
        problems = []
        if have.get("format_version") != str(FORMAT_VERSION):
            problems.append(f"format version: stored {have.get('format_version')}, this "
                            f"lgraph writes {FORMAT_VERSION}")
        if json.loads(have.get("parameters", "[]")) != list(design.names):
            problems.append(f"parameters: stored {have.get('parameters')}, this study "
                            f"{json.dumps(list(design.names))}")
        elif json.loads(have.get("design", "{}")) != design.spec:
            problems.append(f"design: stored {have.get('design')}, this study "
                            f"{json.dumps(design.spec)}")
        problems += differences(stored, fingerprint)
        if problems:
            raise SweepError("\n".join([
                f"store {str(self.path)!r} holds another study; it differs in:",
                *(f"  - {p}" for p in problems),
                "give another store file (--store), or delete this one to start afresh"]))
        self._load_columns()

    def _create(self, db: sqlite3.Connection, design: Design,
                fingerprint: Mapping[str, str]) -> None:
        db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
        db.execute("CREATE TABLE study (key TEXT PRIMARY KEY, value TEXT)")
        db.executemany("INSERT INTO study VALUES (?, ?)", [
            ("format_version", str(FORMAT_VERSION)),
            ("parameters", json.dumps(list(design.names))),
            ("design", json.dumps(design.spec)),
        ])
        db.execute("CREATE TABLE fingerprint (field TEXT PRIMARY KEY, value TEXT)")
        db.executemany("INSERT INTO fingerprint VALUES (?, ?)", list(fingerprint.items()))
        db.execute("CREATE TABLE columns (position INTEGER PRIMARY KEY, role TEXT NOT NULL, "
                   "name TEXT NOT NULL, col TEXT NOT NULL UNIQUE)")
        cols = _columns(design.names, set(RESERVED))
        db.executemany("INSERT INTO columns VALUES (?, 'parameter', ?, ?)",
                       [(k, n, c) for k, (n, c) in enumerate(zip(design.names, cols,
                                                                   strict=True))])
        params = "".join(f", {_q(c)} REAL" for c in cols)
        db.execute(f"CREATE TABLE points (point INTEGER PRIMARY KEY{params}, "
                   "status TEXT NOT NULL, error TEXT, wall_time REAL)")
        marks = ", ".join("?" * (len(cols) + 2))
        db.executemany(f"INSERT INTO points (point{''.join(', ' + _q(c) for c in cols)}"
                       f", status) VALUES ({marks})",
                       [(i, *p, "pending") for i, p in enumerate(design.points)])
        self._params = dict(zip(design.names, cols, strict=True))
        self._metrics = {}

    def _load_columns(self) -> None:
        db = self._connect()
        rows = db.execute("SELECT role, name, col FROM columns ORDER BY position").fetchall()
        self._params = {n: c for r, n, c in rows if r == "parameter"}
        self._metrics = {n: c for r, n, c in rows if r == "metric"}

    # ----------------------------------------------------------------- records
    def finished(self) -> dict[int, tuple]:
        """Every point that is not pending: ``{index: (status, error, metrics, wall)}``."""
        db = self._connect()
        names = list(self._metrics)
        cols = ", ".join(["point", "status", "error", "wall_time",
                          *(_q(self._metrics[m]) for m in names)])
        out = {}
        with self._guard("reading the finished points"):
            for row in db.execute(f"SELECT {cols} FROM points WHERE status != 'pending'"):
                metrics = {m: (math.nan if v is None else float(v))
                           for m, v in zip(names, row[4:], strict=True)
                           if v is not None or row[1] == "ok"}
                out[int(row[0])] = (row[1], row[2] or "", metrics, float(row[3] or 0.0))
        return out

    def record(self, rows: Iterable[tuple]) -> None:
        """Write finished points ``(index, status, error, metrics, wall_time)`` and commit."""
        rows = list(rows)
        with self._transaction("recording finished points") as db:
            new = [m for _, _, _, metrics, _ in rows for m in metrics if m not in self._metrics]
            if new:
                self._load_columns()  # another sweep on this file may have added some
                self._add_metrics(db, dict.fromkeys(m for m in new if m not in self._metrics))
            for i, status, error, metrics, wall in rows:
                names = ["status", "error", "wall_time", *(self._metrics[m] for m in metrics)]
                sets = ", ".join(f"{_q(n)} = ?" for n in names)
                vals = [status, error or None, wall,
                        *[None if not math.isfinite(v) else v for v in metrics.values()]]
                db.execute(f"UPDATE points SET {sets} WHERE point = ?", [*vals, i])

    def _add_metrics(self, db: sqlite3.Connection, names: Iterable[str]) -> None:
        taken = {c.lower() for c in (*RESERVED, *self._params.values(),
                                     *self._metrics.values())}
        names = list(names)
        start = db.execute("SELECT coalesce(max(position) + 1, 0) FROM columns").fetchone()[0]
        for k, (m, c) in enumerate(zip(names, _columns(names, taken), strict=True)):
            db.execute(f"ALTER TABLE points ADD COLUMN {_q(c)} REAL")
            db.execute("INSERT INTO columns VALUES (?, 'metric', ?, ?)", (start + k, m, c))
            self._metrics[m] = c

    def close(self) -> None:
        """Close the connection (the file stays)."""
        if self._db is not None:
            with contextlib.suppress(sqlite3.Error):
                self._db.close()
            self._db = None
