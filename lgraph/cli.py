"""The ``lgraph`` command line: equations, linearize, simulate, report.

Every error caused by input (a bad netlist, a missing parameter value, an unknown input, a
solver failure) ends with a non-zero exit and the collected message on stderr, never a
traceback. Set ``LGRAPH_DEBUG=1`` to see tracebacks of internal errors.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import traceback
from collections.abc import Sequence

from .errors import LGraphError

__all__ = ["main"]

EXIT_INPUT = 2
EXIT_INTERNAL = 3


class CLIError(LGraphError):
    """A command-line usage problem (unknown input name, bad NAME=VALUE...)."""


def _inputs(pairs: Sequence[str]) -> dict[str, float]:
    out, problems = {}, []
    for p in pairs or ():
        name, sep, value = p.partition("=")
        try:
            v = float(value)
            if not sep or not name.strip() or not math.isfinite(v):
                raise ValueError
            out[name.strip()] = v
        except ValueError:
            problems.append(f"--input {p!r}: write NAME=VALUE with a finite number, e.g. P_s=7e6")
    if problems:
        raise CLIError(problems)
    return out


def _load(path: str):
    from . import netlist

    nl = netlist.load(path)
    n = len(nl.graph.elements)
    if n >= _LARGE:  # formulation takes about 7 ms per element: say so before the wait
        print(f"lgraph: {nl.name!r} has {n} elements; deriving its equations takes about "
              f"{max(1, round(n * 0.007))} s", file=sys.stderr, flush=True)
    return nl, nl.formulate()


#: Element count from which the command says how long the derivation will take.
_LARGE = 1000


def _need_numbers(eqs, what: str) -> None:
    if eqs.parameters:
        names = ", ".join(p.name for p in eqs.parameters)
        raise CLIError(f"{what} needs a number for every parameter; missing: {names}. "
                       "Add them to the netlist's [parameters] table")


def _check_inputs(eqs, given: dict[str, float]) -> dict[str, float]:
    names = [u.name for u in eqs.inputs]
    unknown = [k for k in given if k not in names]
    if unknown:
        raise CLIError(f"unknown input(s) {', '.join(unknown)}; the model's inputs are "
                       f"{', '.join(names) or 'none'}")
    return {n: given.get(n, 0.0) for n in names}


def cmd_equations(args) -> int:
    _, eqs = _load(args.file)
    if args.format == "json":
        print(json.dumps(eqs.to_dict(), indent=2))
    elif args.format == "latex":
        print(eqs.latex())
    elif args.format == "markdown":
        print(eqs.report())
    else:
        print(eqs)
    return 0


def _numeric_model(args):
    from . import numerics

    _, eqs = _load(args.file)
    _need_numbers(eqs, f"lgraph {args.command}")
    inputs = _check_inputs(eqs, _inputs(args.input))
    model = numerics.compile(eqs, backend=getattr(args, "backend", "auto"))
    return eqs, model, inputs


def cmd_linearize(args) -> int:
    import numpy as np

    from . import numerics

    eqs, model, inputs = _numeric_model(args)
    op = numerics.steady_state(model, inputs) if model.n_states else None  # else nothing to solve
    lin = numerics.linearize(model, op, inputs)
    a = np.asarray(lin.A, dtype=float).reshape(len(lin.states), len(lin.states))
    eig = np.linalg.eigvals(a) if eqs.order else np.array([])
    out = {
        "states": list(lin.states),
        "inputs": dict(op.u) if op else {u: float(inputs.get(u, 0.0)) for u in model.inputs},
        "operating_point": {k: float(v) for k, v in op.x.items()} if op else {},
        "A": a.tolist(),
        "B": np.asarray(lin.B, dtype=float).tolist(),
        "C": np.asarray(lin.C, dtype=float).tolist(),
        "D": np.asarray(lin.D, dtype=float).tolist(),
        "outputs": list(lin.outputs),
        "eigenvalues": [[float(z.real), float(z.imag)] for z in sorted(eig, key=_eig_key)],
    }
    if op and op.undetermined:
        out["undetermined"] = list(op.undetermined)
    if args.format == "json":
        print(json.dumps(out, indent=2))
        return 0
    print(f"operating point of {eqs.name!r} (inputs {inputs or 'none'}):")
    for k, v in out["operating_point"].items():
        print(f"  {k} = {v:.6g}")
    print("eigenvalues [1/s]:")
    for re_, im in out["eigenvalues"]:
        print(f"  {re_:.6g} {'+' if im >= 0 else '-'} {abs(im):.6g}j")
    with np.printoptions(precision=4, linewidth=120):
        for k in ("A", "B", "C", "D"):
            print(f"{k} =\n{np.asarray(out[k])}")
    return 0


def _eig_key(z):
    return (round(float(z.real), 12), float(z.imag))


def cmd_simulate(args) -> int:
    from . import numerics

    _, model, inputs = _numeric_model(args)
    if not args.t_end > 0:
        raise CLIError(f"--t-end must be positive, got {args.t_end}")
    res = numerics.simulate(model, (0.0, args.t_end), inputs=inputs, x0=args.x0)
    if args.output:
        res.to_csv(args.output)
        print(f"wrote {len(res.t)} rows to {args.output} ({res.solver})", file=sys.stderr)
    else:
        sys.stdout.write(res.to_csv())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``lgraph`` command."""
    p = argparse.ArgumentParser(
        prog="lgraph",
        description="Derive, linearise and simulate the state equations of a linear-graph "
                    "netlist (TOML, see docs/netlist.md).",
    )
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("equations", help="derive and print the state equations")
    e.add_argument("file")
    e.add_argument("--format", choices=("text", "latex", "json", "markdown"), default="text",
                   help="markdown prints the step-by-step derivation report")
    e.set_defaults(func=cmd_equations)
    for name, func, hlp in (
        ("linearize", cmd_linearize, "operating point, linear matrices and eigenvalues"),
        ("simulate", cmd_simulate, "simulate and write CSV"),
    ):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("file")
        s.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                       help="constant input value (repeatable); inputs not given are zero")
        if name == "linearize":
            s.add_argument("--format", choices=("text", "json"), default="text")
        else:
            s.add_argument("--t-end", type=float, required=True, help="end time [s]")
            s.add_argument("--output", help="CSV file (default: standard output)")
            s.add_argument("--x0", choices=("zero", "steady"), default="zero",
                           help="initial state: all zero (default) or the operating point")
            s.add_argument("--backend", choices=("auto", "python", "numba"), default="auto",
                           help="right-hand side: numba if installed (auto, default), the "
                           "generated Python code, or numba")
        s.set_defaults(func=func)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "x0", None) == "zero":
            args.x0 = None
        return args.func(args)
    except LGraphError as exc:
        print(f"lgraph: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # pragma: no cover - e.g. piped into head
        return 0
    except Exception as exc:  # no traceback for users; LGRAPH_DEBUG=1 shows it
        if os.environ.get("LGRAPH_DEBUG"):
            traceback.print_exc()
        print(f"lgraph: internal error: {type(exc).__name__}: {exc} "
              "(please report it; LGRAPH_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
