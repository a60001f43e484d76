"""``lgraph sweep``: a parameter study of a netlist or prebuilt system from the command line.

``lgraph sweep SYSTEM_OR_FILE --grid NAME=a:b:n ... --metric KIND:SIGNAL ... --t-end T
--out FILE`` simulates every point of a full-factorial grid (``a:b:n``: ``n`` evenly spaced
values from ``a`` to ``b``; or a list ``v1,v2,...``), or ``--samples N`` points of a Latin
hypercube (``--method lhs``, default) or random sample (``--method random``) in the box of
the ``--range NAME=a:b`` options. Names are parameters of the netlist (its ``[parameters]``)
or settings of the system (``lgraph systems``), or inputs (held constant). Each point runs as
``lgraph simulate`` would (a prebuilt system starts at its nominal operating point, a netlist
from rest), then the metrics are computed (see :mod:`lgraph.sweeps.metrics`).

``--out`` writes ``.csv``, ``.json`` (SI values, a ``units`` map of each column's SI unit
and, with ``--units``, ``display_units``), ``.parquet`` (pandas and pyarrow) or ``.sqlite``; a
``.sqlite`` output (or ``--store FILE``) is also the study's store: run the same command
again after an interruption and only the missing points are computed.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from lgraph.cli.common import LIMITS, CLIError, check_points, writable, write_text
from lgraph.cli.target import Target, TargetError, name_values

__all__ = ["add_parser", "cmd_sweep", "parse_grid", "parse_ranges"]

STORE_SUFFIXES = (".sqlite", ".sqlite3", ".db")
OUT_SUFFIXES = (".csv", ".json", ".parquet", *STORE_SUFFIXES)


def _float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(text)
    return v


def parse_grid(pairs: Sequence[str]) -> dict[str, list[float]]:
    """``["M_L=50:500:4", "u=0,1"]`` -> ``{"M_L": [50, 200, 350, 500], "u": [0, 1]}``;
    every bad pair named at once."""
    out: dict[str, list[float]] = {}
    problems = []
    for p in pairs:
        name, sep, spec = p.partition("=")
        name = name.strip()
        try:
            if not sep or not name:
                raise ValueError
            if ":" in spec:
                a, b, n = spec.split(":")
                count = int(n)
                if count < 1:
                    raise ValueError

                if count > LIMITS["sweep_points"]:
                    problems.append(f"--grid {name}: {count} values; the limit is "
                                    f"{LIMITS['sweep_points']} points in all "
                                    "(lgraph.cli.common.LIMITS['sweep_points'])")
                    continue
                import numpy as np

                values = np.linspace(_float(a), _float(b), count).tolist()
            else:
                values = [_float(v) for v in spec.split(",")]
            if name in out:
                problems.append(f"--grid {name}: given twice")
            out[name] = values
        except ValueError:
            problems.append(f"--grid {p!r}: write NAME=START:STOP:COUNT (e.g. M_L=50:500:10) "
                            "or NAME=V1,V2,... with finite numbers")
    if problems:
        raise TargetError(problems)
    return out


def parse_ranges(pairs: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["M_L=50:500"]`` -> ``{"M_L": (50.0, 500.0)}``."""
    out: dict[str, tuple[float, float]] = {}
    problems = []
    for p in pairs:
        name, sep, spec = p.partition("=")
        try:
            a, b = spec.split(":")
            if not sep or not name.strip():
                raise ValueError
            out[name.strip()] = (_float(a), _float(b))
        except ValueError:
            problems.append(f"--range {p!r}: write NAME=LOW:HIGH, e.g. M_L=50:500")
    if problems:
        raise TargetError(problems)
    return out


def _study_target(args, metrics, options):
    from lgraph.cli.inputs import model_input_units, parse_inputs
    from lgraph.cli.system_target import SystemTarget
    from lgraph.sweeps.metrics import metric_table
    from lgraph.sweeps.targets import ModelTarget

    sets = name_values(args.set, "--set", "M_L=250", quantities=True)  # units as everywhere
    target = Target.open(args.file, sets)
    du = _display(args)
    table = metric_table(metrics)
    eqs, model = target.compile(backend=args.backend)  # parameters a runtime vector: swappable
    # constant inputs, with units as for lgraph simulate (a swept input is held constant)
    given = parse_inputs(args.input, model_input_units(eqs, model),
                         signals=False).constants
    if target.system is not None:
        steady = args.x0 != "zero"
        return (SystemTarget(target, model, table, args.t_end, given, steady, options),
                du, _column_units(target, eqs, table))
    inputs = target.inputs(eqs, given)
    opts = dict(options)
    if args.x0 == "steady":
        opts["x0"] = "steady"
    return ModelTarget(model, table, args.t_end, inputs, opts), du, _column_units(target, eqs,
                                                                                  table)


def _display(args):
    """``--units`` of a sweep: ``None`` when not given (the CSV keeps its plain SI columns,
    also for a prebuilt system with display units of its own)."""
    from lgraph.cli.units import chosen

    return None if args.units is None else chosen(args)


def _column_units(target, eqs, metrics) -> dict[str, str]:
    """SI unit of each column a sweep may have: parameters, inputs, metrics, wall time."""
    from lgraph.cli.units import variable_units
    from lgraph.sweeps.metrics import SettlingTime

    signals = variable_units(eqs)
    units = dict(signals)
    if target.system is not None:
        units.update({p.name: p.unit for p in target.system.parameters})
    else:
        units.update(target.netlist.units)
    for name, f in metrics.items():
        if isinstance(f, SettlingTime):
            units[name] = "s"
        elif isinstance(getattr(f, "signal", None), str):
            units[name] = signals.get(f.signal, "")
    units["wall_time"] = "s"
    return units


def cmd_sweep(args) -> int:
    """Run ``lgraph sweep``."""
    from pathlib import Path

    from lgraph.sweeps import sweep

    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise CLIError(f"--t-end must be a positive number, got {args.t_end}")
    check_points(args.points)
    most = LIMITS["sweep_points"]
    if args.samples is not None and not 1 <= args.samples <= most:
        raise CLIError(f"--samples must be from 1 to {most} "
                       f"(lgraph.cli.common.LIMITS['sweep_points']), got {args.samples}")
    if bool(args.grid) == (args.samples is not None):
        raise CLIError("give --grid NAME=START:STOP:COUNT (repeatable), or --samples N with "
                       "--range NAME=LOW:HIGH (repeatable)")
    if args.range and args.samples is None:
        raise CLIError("--range is for --samples; a grid gives its values with --grid")
    if not args.metric:
        raise CLIError("give at least one --metric KIND:SIGNAL, e.g. --metric peak:x_p")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers must be at least 1, got {args.workers}")
    for opt, path in (("--out", args.out), ("--store", args.store)):
        writable(path, opt)
    suffix = Path(args.out).suffix.lower() if args.out else ""
    if args.out and suffix not in OUT_SUFFIXES:
        raise CLIError(f"--out {args.out!r}: write .csv, .json, .parquet or .sqlite")
    if args.units is not None and suffix in (".parquet", *STORE_SUFFIXES):
        raise CLIError(f"--units {args.units!r}: a {suffix} output keeps SI values (its "
                       "columns are the store's); --units applies to CSV (standard output "
                       "or .csv) and JSON (its display_units map): leave --units out or "
                       "write .csv or .json")
    store = args.store or (args.out if suffix in STORE_SUFFIXES else None)
    options = {"t_eval": args.points, "rtol": args.rtol, "atol": args.atol,
               "method": None if args.integrator == "odeint" else args.integrator}
    if args.engine != "scipy":  # only when asked: the options of a study stay as they were
        options["engine"] = args.engine
    tgt, du, units = _study_target(args, args.metric, options)
    executor: Any = "serial" if args.workers == 1 else None
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise CLIError("--scheduler needs dask.distributed: pip install "
                           "'lgraph-dynamics[distributed]'") from None
        try:
            client = Client(args.scheduler)
        except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
            raise CLIError(f"--scheduler {args.scheduler!r}: cannot connect to a Dask scheduler "
                           f"({type(exc).__name__}: {exc}); give the address the scheduler "
                           "prints (tcp://HOST:8786) and check that it runs, or drop "
                           "--scheduler to run on this machine") from None
        executor = client.get_executor()
    try:
        if args.grid:
            grid = parse_grid(args.grid)
            if math.prod(len(v) for v in grid.values()) > most:
                raise CLIError(f"the grid has {math.prod(len(v) for v in grid.values())} points "
                               f"({' x '.join(str(len(v)) for v in grid.values())}); the limit "
                               f"is {most} (lgraph.cli.common.LIMITS['sweep_points']): use fewer "
                               "values per name, or --samples")
            table = sweep(tgt, grid=grid, executor=executor,
                          workers=args.workers, store=store)
        else:
            table = sweep(tgt, samples=args.samples, ranges=parse_ranges(args.range),
                          method=args.method, seed=args.seed, executor=executor,
                          workers=args.workers, store=store)
    finally:
        if client is not None:
            client.close()
    _output(table, args.out, suffix, du, units)
    failed = len(table.failed)
    where = args.out or "standard output"
    print(f"lgraph: {len(table)} points ({table.computed} computed, {failed} failed) to "
          f"{where}", file=sys.stderr)
    for r in table.failed[:5]:
        shown = ", ".join(f"{k} = {r[k]:.6g}" for k in table.parameters)
        print(f"lgraph: failed at {shown}: {r['error']}", file=sys.stderr)
    return 0


def _output(table, out: str | None, suffix: str, du=None, units=None) -> None:
    csv_text = table.to_csv() if du is None else _csv_in_units(table, du, units or {})
    if out is None:
        sys.stdout.write(csv_text)
    elif suffix == ".csv":
        write_text(out, csv_text, "--out")
    elif suffix == ".json":
        si = units or {}
        data = {"parameters": list(table.parameters), "metrics": list(table.metrics),
                "units": {c: si.get(c, "") for c in table.columns},
                "rows": [{k: (None if isinstance(v, float) and math.isnan(v) else v)
                          for k, v in r.items()} for r in table.rows]}
        if du is not None:  # the values stay SI; this names the unit --units shows them in
            data["display_units"] = {c: du.unit_of(si.get(c, ""), name=c)
                                     for c in table.columns}
        write_text(out, json.dumps(data, indent=1) + "\n", "--out")
    elif suffix == ".parquet":
        try:
            table.to_parquet(out)
        except ImportError as exc:
            raise CLIError(f"--out {out!r}: Parquet needs pandas and pyarrow ({exc}); write "
                           ".csv or .sqlite instead") from None


def _csv_in_units(table, du, units) -> str:
    """The table's CSV with ``name [unit]`` headers and the values in display units (exact
    text, :meth:`lgraph.expressions.display_units.DisplayUnits.text`)."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([du.label(c, units.get(c, "")) for c in table.columns])
    for r in table.rows:
        row = []
        for c in table.columns:
            v = r.get(c, math.nan)
            if isinstance(v, float):
                row.append("" if math.isnan(v) else du.text(v, units.get(c, ""), name=c))
            else:
                row.append(str(v))
        w.writerow(row)
    return buf.getvalue()


def add_parser(sub, file_help: str, add_set) -> None:
    """The ``sweep`` subcommand."""
    s = sub.add_parser("sweep", help="a parameter study: a grid or a sample of simulations "
                       "with metrics per point")
    s.add_argument("file", help=file_help)
    add_set(s)
    s.add_argument("--grid", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="values of a parameter, setting or input (repeatable; every "
                   "combination runs); or NAME=V1,V2,...")
    s.add_argument("--samples", type=int, metavar="N", help="N sampled points instead of a "
                   "grid, in the box of the --range options")
    s.add_argument("--range", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="sampled interval of a name (repeatable; with --samples)")
    s.add_argument("--method", choices=("lhs", "random"), default="lhs",
                   help="sampling: Latin hypercube (default) or independent uniform")
    s.add_argument("--seed", type=int, help="seed of the sample (default: drawn, and kept "
                   "in the store)")
    s.add_argument("--metric", action="append", default=[], metavar="KIND:SIGNAL",
                   help="rms_error:SIGNAL[:REFERENCE], peak:SIGNAL, settling_time:SIGNAL or "
                   "final:SIGNAL (repeatable)")
    s.add_argument("--t-end", type=float, required=True, help="simulated time per point [s]")
    s.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                   help="constant input value (repeatable), in SI or with a unit "
                   "(P_s=\"70 bar\"); time-varying inputs are for lgraph simulate")
    s.add_argument("--out", metavar="FILE", help=".csv, .json, .parquet or .sqlite (the "
                   "store; default: CSV on standard output)")
    s.add_argument("--store", metavar="FILE", help="SQLite store: rerun to resume")
    s.add_argument("--workers", type=int, help="local processes (default: the number of "
                   "CPUs; 1 runs in this process)")
    s.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler "
                   "(tcp://host:8786; needs lgraph-dynamics[distributed])")
    s.add_argument("--points", type=int, default=1001, help="output times per simulation")
    s.add_argument("--integrator", default="odeint",
                   choices=("odeint", "LSODA", "BDF", "Radau", "RK45", "RK23", "DOP853"),
                   help="integrator (default odeint: LSODA with the analytic Jacobian)")
    s.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance")
    s.add_argument("--atol", type=float, default=1e-9, help="absolute tolerance")
    s.add_argument("--x0", choices=("zero", "steady"), default=None,
                   help="initial state: zero (netlist default) or the operating point "
                   "(system default)")
    s.add_argument("--backend", choices=("auto", "python", "numba"), default="auto",
                   help="right-hand side backend, as for lgraph simulate")
    s.add_argument("--units", metavar="LIST", default=None,
                   help="CSV output in display units, headed 'name [unit]' (e.g. --units "
                   "bar,mm; 'si': SI with units in the headers); without it the CSV has plain "
                   "SI columns; JSON stays SI, with a 'units' map and, with --units, a "
                   "'display_units' map; Parquet and the store stay SI (--units refused)")
    s.add_argument("--engine", choices=("scipy", "compiled", "cvode"), default="scipy",
                   help="integration path, as for lgraph simulate")
    s.set_defaults(func=cmd_sweep)
