"""``lgraph.sweep``: run a study over a grid or samples, on any executor, resumable."""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from lgraph.progress import Progress
from lgraph.sweeps.design import Design, SweepError, grid_design, sample_design
from lgraph.sweeps.fingerprint import fingerprint
from lgraph.sweeps.store import open_store
from lgraph.sweeps.table import SweepTable
from lgraph.sweeps.targets import evaluate, install_worker, make_target, pack, run_chunk

__all__ = ["sweep"]

log = logging.getLogger("lgraph")

#: Chunks per worker when the chunk size is not given (smaller chunks: finer progress and
#: resumption; larger: less scheduling per point).
CHUNKS_PER_WORKER = 4
MAX_CHUNK = 16


def sweep(
    target: Any,
    *,
    grid: Mapping[str, Sequence[float]] | None = None,
    samples: int | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    method: str = "lhs",
    seed: int | None = None,
    metrics: Any = None,
    t_span: Any = None,
    inputs: Mapping[str, Any] | None = None,
    simulate: Mapping[str, Any] | None = None,
    executor: Executor | str | None = None,
    workers: int | None = None,
    chunksize: int | None = None,
    store: Any = None,
    retry_failed: bool = False,
    progress: bool | str = True,
) -> SweepTable:
    """Run a parameter study: every point of a grid or of a sample, with its metrics.

    Parameters
    ----------
    target : NumericModel, ClosedLoopModel or callable
        A compiled model (:func:`lgraph.compile`) or closed loop (``ClosedLoop.compile``):
        each point swaps its parameter values (no recompilation; names may also be inputs,
        held constant), simulates over ``t_span`` and computes ``metrics``. Or a function,
        called with one point's parameters as keyword arguments, returning a mapping of
        metric names to numbers.
    grid : mapping, optional
        ``{name: values}``: every combination (full factorial, the last name fastest).
    samples : int, optional
        Number of points drawn in the box ``ranges`` by ``method``.
    ranges : mapping
        ``{name: (low, high)}`` for ``samples``.
    method : {"lhs", "random"}
        Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`) or independent uniform.
    seed : int, optional
        Seed of the sample (``None``: a drawn one, recorded in the store so a resumed study
        gets the same points).
    metrics : sequence or mapping
        For a model or closed-loop target: callables on the
        :class:`~lgraph.numerics.SimulationResult`, or standard metric names
        (``"rms_error:x_p:x_ref"``, ``"peak:P_A"``, ``"settling_time:x_p"``, ``"final:x_p"``;
        see :mod:`lgraph.sweeps.metrics`); a mapping names the columns.
    t_span : float or (float, float)
        Simulated time of each point (model and closed-loop targets).
    inputs : mapping, optional
        Input values of each simulation (numbers, callables of t, signals).
    simulate : mapping, optional
        Further simulation options: ``x0``, ``t_eval``, ``method``, ``rtol``, ``atol``,
        ``max_step``, ``first_step``.
    executor : concurrent.futures.Executor or "serial", optional
        Where points run. Default: a process pool of ``workers`` processes that receives
        the target once per process. Any executor works (a Dask client's
        ``client.get_executor()`` runs the study on a cluster); ``"serial"`` runs in this
        process.
    workers : int, optional
        Processes of the default pool (default: the number of CPUs).
    chunksize : int, optional
        Points per task (default: about four tasks per worker, at most 16 points each).
    store : str or Path, optional
        An SQLite results file. Each finished point is committed; run the same study with
        the same file again and only the points not yet finished are computed.
    retry_failed : bool
        With a store: compute failed points again too.
    progress : bool or {"auto", "tqdm", "plain", "off"}
        A progress bar on standard error (tqdm if installed, else plain lines) for studies
        longer than two seconds.

    Returns
    -------
    SweepTable
        One row per point, in design order, failed points included with their error.

    Raises
    ------
    SweepError
        For a bad design, names that are not parameters of the target, metrics that are not
        callables or standard names, or a store that holds another study.

    Examples
    --------
    >>> import lgraph
    >>> def rc(R, C):
    ...     return {"tau": R * C}
    >>> table = lgraph.sweep(rc, grid={"R": [1e3, 2e3], "C": [1e-6]}, executor="serial")
    >>> table["tau"].tolist(), table["status"].tolist()
    ([0.001, 0.002], ['ok', 'ok'])
    """
    tgt = make_target(target, metrics=metrics, t_span=t_span, inputs=inputs, options=simulate)
    db = open_store(store)
    design = _design(grid, samples, ranges, method, seed, db)
    tgt.check(design.names)
    _check_names(design.names, list(getattr(tgt, "metrics", None) or {}))
    if executor is not None and executor != "serial" and not isinstance(executor, Executor):
        raise SweepError(f"executor: a concurrent.futures.Executor or 'serial', got "
                         f"{executor!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise SweepError(f"workers: a number of processes >= 1, got {workers!r}")
    if chunksize is not None and (isinstance(chunksize, bool) or not isinstance(chunksize, int)
                                  or chunksize < 1):
        raise SweepError(f"chunksize: a number of points >= 1, got {chunksize!r}")
    done: dict[int, tuple] = {}
    try:
        if db is not None:
            done = db.open(design, fingerprint(tgt, design.names))
            if retry_failed:
                done = {i: r for i, r in done.items() if r[0] == "ok"}
        todo = [i for i in range(len(design.points)) if i not in done]
        if done:
            log.info("sweep: %d of %d points already in %s; computing %d", len(done),
                     len(design.points), db.path, len(todo))
        results: dict[int, tuple] = dict(done)

        seen: set[str] = set(getattr(tgt, "metrics", None) or {})

        def finish(rows: list[tuple]) -> None:
            new = {m for r in rows for m in r[3]} - seen
            if new:  # a function target's metrics are known when it returns them
                _check_names(design.names, sorted(new))
                seen.update(new)
            if db is not None:
                db.record(rows)
            for i, *rest in rows:
                results[i] = tuple(rest)
            bar.update(len(rows))

        backend = progress if isinstance(progress, str) else ("auto" if progress else "off")
        with Progress(len(design.points), "sweep", unit="points", initial=len(done),
                      backend=backend) as bar:
            if todo:
                _run(tgt, design, todo, executor, workers, chunksize, finish)
    finally:
        if db is not None:
            db.close()
    return _table(design, tgt, results, computed=len(todo))


def _check_names(parameters: Sequence[str], metrics: Sequence[str]) -> None:
    """Refuse parameter and metric names that are the table's own columns, and metrics named
    as parameters (each would silently overwrite the other); every clash at once."""
    problems = []
    own = SweepTable.OWN
    problems += [f"parameter {n!r} has the name of the table's column {n!r}; rename the "
                 "parameter" for n in parameters if n in own]
    problems += [f"metric {m!r} has the name of the table's column {m!r} "
                 f"({', '.join(own)} are the table's own); rename the metric"
                 for m in metrics if m in own]
    problems += [f"metric {m!r} has the name of a parameter; rename the metric"
                 for m in metrics if m in parameters]
    if problems:
        raise SweepError(problems)


def _design(grid, samples, ranges, method, seed, db) -> Design:
    if (grid is None) == (samples is None):
        raise SweepError("give either grid={name: values} (every combination) or samples=N "
                         "with ranges={name: (low, high)}")
    if grid is not None:
        if ranges is not None:
            raise SweepError("ranges= is for samples=; a grid lists its values")
        return grid_design(grid)
    if seed is None and db is not None:  # resume a sample drawn with a random seed
        stored = db.stored_design()
        if stored and stored.get("kind") == "samples":
            probe = sample_design(samples, ranges, method=method, seed=0).spec
            if {k: v for k, v in stored.items() if k != "seed"} == \
                    {k: v for k, v in probe.items() if k != "seed"}:
                seed = stored["seed"]
    return sample_design(samples, ranges, method=method, seed=seed)


def _chunks(todo: list[int], size: int) -> list[list[int]]:
    return [todo[k:k + size] for k in range(0, len(todo), size)]


def _run(tgt, design: Design, todo: list[int], executor, workers, chunksize,
         finish: Callable[[list[tuple]], None]) -> None:
    if executor == "serial":
        for i in todo:
            finish([(i, *evaluate(tgt, design.point(i)))])
        return
    _warm(tgt)
    token, blob = pack(tgt)
    own = executor is None
    n = workers or os.cpu_count() or 1
    if not own:
        n = getattr(executor, "_max_workers", None) or os.cpu_count() or 1
    size = chunksize or max(1, min(MAX_CHUNK, math.ceil(len(todo) / (n * CHUNKS_PER_WORKER))))
    chunks = _chunks(todo, size)
    log.debug("sweep: %d points in %d tasks on %s", len(todo), len(chunks),
             f"{n} local processes" if own else type(executor).__name__)
    if own:
        pool = ProcessPoolExecutor(max_workers=n, initializer=install_worker,
                                   initargs=(token, blob))
        hung = False
        try:
            lost, hung = _submit(pool, token, None, design, chunks, finish, own=True)
            if lost:
                _isolate(token, blob, design, lost, finish)
        except BaseException:  # Ctrl-C, or a store that cannot be written: stop at once
            _terminate(pool)
            raise
        finally:
            pool.shutdown(wait=not hung, cancel_futures=True)
    else:
        _submit(executor, token, blob, design, chunks, finish, own=False)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """End the workers of our own pool now: its queued tasks fail as a broken pool and
    are never run (their points stay pending for the next run)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        if proc.is_alive():
            proc.terminate()
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.join(timeout=5)


def _warm(tgt) -> None:
    """Compile a numba right-hand side once here, so workers load it from the disk cache
    instead of compiling it each."""
    model = getattr(tgt, "model", None)
    model = getattr(model, "model", model)  # a closed loop holds its NumericModel
    resolve = getattr(model, "_resolve_backend", None)
    if resolve is not None:
        resolve()


def _submit(ex: Executor, token, blob, design: Design, chunks, finish, *, own: bool
            ) -> tuple[list[int], bool]:
    """Run every chunk; return the points of chunks lost to a broken pool (own pool), and
    whether the pool hung (its workers gone without it noticing: do not wait for it)."""
    futures: dict[Future, list[int]] = {}
    for c in chunks:
        items = [(i, design.points[i]) for i in c]
        futures[ex.submit(run_chunk, token, blob, design.names, items)] = c
    lost: list[int] = []
    hung = False
    pending = set(futures)
    try:
        while pending:
            try:
                for fut in as_completed(pending, timeout=WATCHDOG if own else None):
                    pending.discard(fut)
                    rows = _rows(fut, futures[fut], own, lost)
                    if rows is not None:
                        finish(rows)
            except TimeoutError:
                if not multiprocessing.active_children():
                    # every worker of our pool is gone but the pool never said so (a
                    # worker that died while the pool's queue was being fed can leave
                    # concurrent.futures waiting forever): the pending tasks are lost
                    log.warning("sweep: the process pool's workers are gone with %d tasks "
                                "pending; running their points one by one", len(pending))
                    for fut in pending:
                        fut.cancel()
                        lost += futures[fut]
                    pending.clear()
                    hung = True
    except BaseException:
        if not own:  # our own pool is ended by _terminate (a cancelled future there trips
            for f in futures:  # the pool's own clean-up when its workers are ended)
                f.cancel()
        raise
    return sorted(lost), hung


#: Seconds between checks that an own pool still has living workers.
WATCHDOG = 5.0


def _rows(fut: Future, points: list[int], own: bool, lost: list[int]) -> list[tuple] | None:
    """One finished task's rows; ``None`` (its points added to ``lost``) for a broken pool."""
    try:
        return fut.result()
    except BrokenProcessPool:
        if not own:
            raise SweepError("the executor's process pool broke (a worker process "
                             "died); finished points are kept in the store, run "
                             "again to resume") from None
        lost += points
        return None
    except Exception as exc:  # the executor lost the task (e.g. Dask's KilledWorker)
        msg = f"{type(exc).__name__}: {exc}"
        return [(i, "failed", f"the executor lost this point's task: {msg}", {}, 0.0)
                for i in points]


def _isolate(token, blob, design: Design, lost: list[int], finish) -> None:
    """After a worker died: run each point of the lost tasks alone, so only the point that
    kills its worker is lost (recorded as failed)."""
    log.warning("sweep: a worker process died; running the %d points of its tasks one by one",
             len(lost))
    pool = None
    try:
        for i in lost:
            if pool is None:
                pool = ProcessPoolExecutor(max_workers=1, initializer=install_worker,
                                           initargs=(token, blob))
            try:
                rows = pool.submit(run_chunk, token, None, design.names,
                                   [(i, design.points[i])]).result()
            except BrokenProcessPool:
                pool.shutdown(wait=True)
                pool = None
                rows = [(i, "failed", "the worker process died while running this point "
                         "(a crash in native code, out of memory, or killed)", {}, 0.0)]
            finish(rows)
    except BaseException:
        if pool is not None:
            _terminate(pool)
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _table(design: Design, tgt, results: dict[int, tuple], computed: int) -> SweepTable:
    expected = list(getattr(tgt, "metrics", {}) or {})
    names = list(expected)
    for i in range(len(design.points)):
        r = results.get(i)
        if r is not None:
            for m in r[2]:
                if m not in names:
                    names.append(m)
    rows = []
    for i, values in enumerate(design.points):
        status, error, metrics, wall = results.get(i, ("failed", "not run", {}, math.nan))
        row: dict[str, Any] = dict(zip(design.names, values, strict=True))
        missing = [m for m in expected if m not in metrics]
        if status == "ok" and missing:  # a metric that was not computed is never ok
            status = "failed"
            error = (f"metrics {', '.join(missing)} were not computed for this point; run "
                     "the study again with a new store")
        row.update({m: metrics.get(m, math.nan) for m in names})
        row.update(status=status, error=error, wall_time=wall)
        rows.append(row)
    return SweepTable(design.names, names, rows, computed=computed)
