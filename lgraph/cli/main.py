"""The ``lgraph`` command line: equations, linearize, simulate, sweep, export, draw, components,
example.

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
from pathlib import Path

from lgraph.cli.common import (
    CLIError,
    cannot_write,
    check_points,
    how_to_fix,
    writable,
    write_text,
)
from lgraph.errors import LGraphError

__all__ = ["main"]

EXIT_INPUT = 2
EXIT_INTERNAL = 3
#: Bounds on what one command may ask for (raise them here if a study needs more): output
#: times of one simulation, and points of one sweep (a grid's product, or --samples).


def _target(args):
    from lgraph.cli.target import open_target

    return open_target(args)


def cmd_equations(args) -> int:
    from lgraph.cli.units import chosen, values_markdown, values_text

    target = _target(args)
    du = chosen(args, target)
    if args.format == "latex" and getattr(args, "units", None) is not None:
        raise CLIError(f"--units {args.units!r} with --format latex: the LaTeX equations "
                       "carry no values to convert (their numbers stay SI); --units applies "
                       "to text and markdown (the parameter list) and to json (a "
                       "display_units map): leave --units out or choose another --format")
    eqs = target.equations(symbolic=args.symbolic)
    values = {}  # --symbolic on a netlist: the numbers the numeric commands substitute
    if args.symbolic and target.netlist is not None:
        values = target.netlist.parametric()[1]
    if args.format == "json":
        from lgraph.cli.units import variable_units

        out = eqs.to_dict()
        out.setdefault("units", variable_units(eqs))  # SI unit of each state, input, output
        if values:
            out["parameter_values"] = values
            out["parameter_units"] = {k: target.netlist.units.get(k, "") for k in values}
        if not du.is_si:  # the values stay SI; these name the units --units shows them in
            out["display_units"] = {n: du.unit_of(u, name=n) for n, u in out["units"].items()}
            if values:
                out["parameter_display_units"] = {
                    k: du.unit_of(u, name=k) for k, u in out["parameter_units"].items()}
        print(json.dumps(out, indent=2))
    elif args.format == "latex":
        print(eqs.latex())
    elif args.format == "markdown":
        print(eqs.report())
        print(values_markdown(target, du))
    else:
        print(eqs)
        print(values_text(target, du))
    return 0


def _numeric_model(args):
    """Target, equations, compiled model, the constant ``--input`` values and display units
    (``--units`` is checked before anything is compiled)."""
    from lgraph.cli.inputs import model_input_units, parse_inputs
    from lgraph.cli.units import chosen

    target = _target(args)
    du = chosen(args, target)
    eqs, model = target.compile(backend=getattr(args, "backend", "auto"))
    units = model_input_units(eqs, model)
    return target, eqs, model, parse_inputs(args.input, units, signals=False).constants, du


def cmd_linearize(args) -> int:
    import numpy as np

    from lgraph import numerics
    from lgraph.cli.units import operating_lines, scaled_text, variable_units

    specs = _tf_specs(getattr(args, "tf", None) or [])
    target, eqs, model, given, du = _numeric_model(args)
    units = variable_units(eqs)
    op = target.operating_point(model, eqs, given)
    inputs = dict(op.u)
    lin = numerics.linearize(model, op, inputs)
    tfs = _transfer_functions(lin, specs)
    a = np.asarray(lin.A, dtype=float).reshape(len(lin.states), len(lin.states))
    eig = np.linalg.eigvals(a) if eqs.order else np.array([])
    out = {
        "states": list(lin.states),
        "inputs": dict(op.u),
        "operating_point": {k: float(v) for k, v in op.x.items()},
        "A": a.tolist(),
        "B": np.asarray(lin.B, dtype=float).tolist(),
        "C": np.asarray(lin.C, dtype=float).tolist(),
        "D": np.asarray(lin.D, dtype=float).tolist(),
        "outputs": list(lin.outputs),
        "eigenvalues": [[float(z.real), float(z.imag)] for z in sorted(eig, key=_eig_key)],
    }
    if op.undetermined:
        out["undetermined"] = list(op.undetermined)
    solved = list(getattr(op, "solved", ()) or ())
    if solved:
        out["solved_inputs"] = solved
    from lgraph.numerics.modes import modes

    found = modes(a, list(lin.states)) if eqs.order else []
    out["modes"] = [m.to_dict() for m in found]
    if tfs:
        out["transfer_functions"] = [_tf_dict(tf) for tf in tfs]
    out["units"] = {n: units.get(n, "") for n in (*lin.states, *lin.inputs, *lin.outputs)}
    if not du.is_si:
        out["display_units"] = {n: du.unit_of(u, name=n) for n, u in out["units"].items()}
    if args.format == "json":
        print(json.dumps(out, indent=2))
        return 0
    print(f"operating point of {eqs.name!r}:")
    print("\n".join(operating_lines(out["operating_point"], units, du)))
    print("inputs:" if inputs else "inputs: none")
    if inputs:
        print("\n".join(operating_lines(inputs, units, du)))
    if solved:
        print("solved inputs: " + ", ".join(
            f"{k} = {du.show(inputs[k], units.get(k, ''), digits=6)}" for k in solved))
    print("eigenvalues [1/s]:")
    for re_, im in out["eigenvalues"]:
        print(f"  {re_:.6g} {'+' if im >= 0 else '-'} {abs(im):.6g}j")
    from lgraph.cli.text import mode_table

    print(mode_table(found))
    labels = {"A": (lin.states, lin.states), "B": (lin.states, lin.inputs),
              "C": (lin.outputs, lin.states), "D": (lin.outputs, lin.inputs)}
    print("states: " + (", ".join(lin.states) or "none"))
    print("inputs: " + (", ".join(lin.inputs) or "none"))
    print("outputs: " + (", ".join(lin.outputs) or "none"))
    if not du.is_si:
        print(f"matrices for the variables in display units ({du}; quantities of other "
              "dimensions in SI)")
    for k, (rows, cols) in labels.items():
        print(scaled_text(out[k], rows, cols, k, units, du))
    for tf, d in zip(tfs, out.get("transfer_functions", ()), strict=True):
        print(f"transfer function {tf.input} -> {tf.output} at the operating point (SI: "
              f"{tf.input} in {units.get(tf.input) or '1'}, {tf.output} in "
              f"{units.get(tf.output) or '1'}):")
        num, den = (_short(e) for e in (tf.numerator, tf.denominator))
        print(f"  G(s) = ({num}) / ({den})")
        for what in ("poles", "zeros"):
            roots = ", ".join(f"{re_:.6g} {'+' if im >= 0 else '-'} {abs(im):.6g}j"
                              for re_, im in d[what])
            print(f"  {what} [1/s]: {roots or 'none'}")
    return 0


def _tf_specs(specs: Sequence[str]) -> list[tuple[str, str]]:
    """``--tf IN:OUT`` options as (input, output) pairs."""
    pairs = []
    for spec in specs:
        inp, sep, out = spec.partition(":")
        if not sep or not inp.strip() or not out.strip():
            raise CLIError(f"--tf expects IN:OUT (an input and an output or state name, "
                           f"e.g. --tf P_s:P_Ctank), got {spec!r}")
        pairs.append((inp.strip(), out.strip()))
    return pairs


def _transfer_functions(lin, specs):
    if not specs:
        return []
    from lgraph.equations.transfer import transfer_function

    return [transfer_function(lin, inp, out) for inp, out in specs]


def _short(expr) -> str:
    """A numeric polynomial with six significant digits."""
    import sympy as sp

    return sp.sstr(expr.evalf(6))


def _tf_dict(tf) -> dict:
    import sympy as sp

    def coeffs(p):
        return [float(c) for c in sp.Poly(p, tf.s).all_coeffs()]

    def roots(rs):
        zs = sorted((complex(r) for r in rs), key=_eig_key)
        return [[z.real, z.imag] for z in zs]

    return {"input": tf.input, "output": tf.output, "expr": str(tf.expr),
            "numerator": coeffs(tf.numerator), "denominator": coeffs(tf.denominator),
            "poles": roots(tf.poles()), "zeros": roots(tf.zeros())}


def _eig_key(z):
    return (round(float(z.real), 12), float(z.imag))


def cmd_simulate(args) -> int:
    from lgraph import numerics

    for opt, v in (("--t-end", args.t_end), ("--rtol", args.rtol), ("--atol", args.atol)):
        if not (math.isfinite(v) and v > 0):
            raise CLIError(f"{opt} must be a positive number, got {v}")
    check_points(args.points)
    writable(args.output, "--output")
    writable(args.plot, "--plot")
    if args.plot:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise CLIError("--plot needs matplotlib, which is not installed: "
                           "pip install 'lgraph-dynamics[plot]'") from None
    from lgraph.cli.inputs import model_input_units, parse_inputs, simulation_start
    from lgraph.cli.units import chosen

    target = _target(args)
    du = chosen(args, target)
    eqs, model = target.compile(backend=args.backend)
    given = parse_inputs(args.input, model_input_units(eqs, model))
    # a prebuilt system starts at its operating point unless told otherwise
    steady = args.x0 == "steady" or (args.x0 is None and target.system is not None)
    x0, inputs, notes = simulation_start(target, model, eqs, given, steady=steady, units=du)
    for line in notes:
        print(f"lgraph: {line}", file=sys.stderr)
    res = numerics.simulate(model, (0.0, args.t_end), inputs=inputs, x0=x0,
                            method=None if args.method == "odeint" else args.method,
                            rtol=args.rtol, atol=args.atol, t_eval=args.points,
                            engine=args.engine)
    text = (json.dumps(res.to_dict(units=None if du.is_si else du), indent=1) + "\n"
            if args.format == "json" else res.to_csv(units=True if du.is_si else du))
    if args.output:
        write_text(args.output, text, "--output")
        print(f"wrote {len(res.t)} rows to {args.output} ({res.solver})", file=sys.stderr)
        from lgraph.cli.units import state_summary

        print(state_summary(res, du), file=sys.stderr)
    else:
        sys.stdout.write(text)
    if args.plot:
        fig = res.plot(*res.states, *[k for k in given.signals if k not in res.states],
                       units=du)
        try:
            fig.savefig(args.plot)
        except OSError as exc:
            raise cannot_write("--plot", args.plot, exc) from None
        except ValueError as exc:  # a format matplotlib cannot write
            raise CLIError(f"--plot {args.plot!r}: cannot write: {exc}") from None
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)
        print(f"wrote the plot of the states{' and the time-varying inputs' * bool(given.signals)}"
              f" to {args.plot}", file=sys.stderr)
    return 0


def cmd_systems(args) -> int:
    from lgraph.io.prebuilt import systems

    found = systems()
    if not found:
        print("no prebuilt systems installed")
    width = max(map(len, found), default=0)
    for name, system in found.items():
        print(f"{name:<{width}}  {system.description}")
    return 0


def cmd_system_command(args) -> int:
    target = _target(args)
    if target.system is None:
        raise CLIError(f"lgraph {args.command} works on a prebuilt system (lgraph systems "
                       f"lists them), not on the file {args.file!r}")
    text = target.point.command(args.command, args.format)
    if args.output:
        write_text(args.output, text, "--output")
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def cmd_parameters(args) -> int:
    """Run ``lgraph parameters``."""
    from lgraph.cli.parameters import render, sheet
    from lgraph.cli.units import chosen

    target = _target(args)
    sys.stdout.write(render(sheet(target), args.format, units=chosen(args, target)))
    return 0


def cmd_components(args) -> int:
    from lgraph.cli.text import component_detail, component_list
    from lgraph.io.netlist import component_kinds

    kinds = component_kinds()
    if args.kind in kinds:
        print(component_detail(args.kind, kinds[args.kind].load()))
        return 0
    prefix = (args.kind or "").rstrip(".")
    chosen = {k: ep for k, ep in kinds.items() if not prefix or k.split(".")[0] == prefix}
    if not chosen:
        domains = sorted({k.split(".")[0] for k in kinds})
        close = [k for k in kinds if k.lower() == prefix.lower()
                 or k.split(".")[-1].lower() == prefix.lower()]
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise CLIError(f"no component kind or domain {args.kind!r}{hint}; domains: "
                       f"{', '.join(domains) or 'none installed'} (`lgraph components` lists "
                       "every kind)")
    print(component_list({k: ep.load() for k, ep in chosen.items()}))
    return 0


def cmd_example(args) -> int:
    from lgraph.io import gallery

    if args.name is None:
        width = max(map(len, gallery.names()), default=0)
        for n in gallery.names():
            print(f"{n:<{width}}  {gallery.filename(n):<{width + 5}}  {gallery.describe(n)}")
        return 0
    dest = gallery.write(args.name, args.out, force=args.force)
    print(f"wrote {dest}", file=sys.stderr)
    return 0


_FILE_HELP = "a netlist file (TOML) or the name of a prebuilt system (lgraph systems)"


def cmd_reproduce(args) -> int:
    from lgraph.cli.reproduce import run

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise CLIError(f"--out {args.out!r} is a file, not a folder: give a folder to write "
                       "the figures into (it is created if it does not exist)")
    try:
        return run(args.figure, args.out, fmt=args.format)
    except OSError as exc:
        raise cannot_write("--out", exc.filename or args.out, exc) from None


def _add_set(parser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="change a parameter (repeatable): a [parameters] value of the "
                        "netlist or a setting of the prebuilt system; in SI or with a "
                        "unit, e.g. P_s=\"70 bar\"")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``lgraph`` command."""
    p = argparse.ArgumentParser(
        prog="lgraph",
        description="Derive, linearise and simulate the state equations of a linear-graph "
                    "netlist (TOML, see docs/netlist.md).",
    )
    from lgraph.cli.units import add_units
    from lgraph.version import __version__

    p.add_argument("--version", action="version", version=f"lgraph {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("equations", help="derive and print the state equations")
    e.add_argument("file", help=_FILE_HELP)
    _add_set(e)
    e.add_argument("--format", choices=("text", "latex", "json", "markdown"), default="text",
                   help="markdown prints the step-by-step derivation report")
    e.add_argument("--symbolic", action="store_true",
                   help="keep the netlist's [parameters] as symbols instead of substituting "
                   "their numbers (text and json also list the values, --set ones included); "
                   "a prebuilt system's equations are symbolic already")
    add_units(e)
    e.set_defaults(func=cmd_equations)
    for name, func, hlp in (
        ("linearize", cmd_linearize, "operating point, linear matrices and eigenvalues"),
        ("simulate", cmd_simulate, "simulate and write CSV"),
    ):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("file", help=_FILE_HELP)
        _add_set(s)
        if name == "linearize":
            s.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                           help="constant input value (repeatable), in SI or with a unit "
                           "(P_s=\"70 bar\"); inputs not given are zero (a system: nominal)")
        else:
            s.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                           help="input value (repeatable): a constant in SI or with a unit "
                           "(P_s=\"70 bar\"), or a signal: step(t0, before, after), "
                           "ramp(t0, t1, before, after), pulse(t0, width, before, after), "
                           "sine(amplitude, frequency[, offset[, phase]]), table(FILE[, "
                           "COLUMN]) (CSV: time and value columns, linear interpolation; units "
                           "in the header as 'i_sv [mA]'), e.g. 'i_sv=step(0.01, 0, 2 mA)'; "
                           "arguments may carry units. Inputs not given are zero (a system: "
                           "nominal)")
        add_units(s)
        if name == "linearize":
            s.add_argument("--format", choices=("text", "json"), default="text")
            s.add_argument("--tf", action="append", default=[], metavar="IN:OUT",
                           help="also print the transfer function G(s) from input IN to output "
                           "or state OUT of the linearisation, with its poles and zeros "
                           "(repeatable)")
        else:
            s.add_argument("--t-end", type=float, required=True, help="end time [s]")
            s.add_argument("--output", metavar="FILE",
                           help="file to write (default: standard output)")
            s.add_argument("--format", choices=("csv", "json"), default="csv",
                           help="csv (default): a time column and one column per signal, "
                           "headed 'name [unit]'; "
                           "json: time, signals, units and the solver record")
            s.add_argument("--points", type=int, default=1001,
                           help="number of evenly spaced output times (default 1001)")
            s.add_argument("--method", default="odeint",
                           choices=("odeint", "LSODA", "BDF", "Radau", "RK45", "RK23", "DOP853"),
                           help="integrator: odeint (LSODA with the analytic Jacobian, default) "
                           "or a scipy solve_ivp method")
            s.add_argument("--rtol", type=float, default=1e-6,
                           help="relative tolerance (default 1e-6)")
            s.add_argument("--atol", type=float, default=1e-9,
                           help="absolute tolerance in SI units of the states (default 1e-9)")
            s.add_argument("--plot", metavar="FILE",
                           help="also plot the states and the time-varying inputs, one "
                           "panel per unit, into FILE (.png, .svg, .pdf by its suffix; needs "
                           "matplotlib: pip install 'lgraph-dynamics[plot]')")
            s.add_argument("--x0", choices=("zero", "steady"), default=None,
                           help="initial state: all zero (the default for a netlist) or the "
                           "operating point (the default for a prebuilt system: its nominal "
                           "trim)")
            s.add_argument("--backend", choices=("auto", "python", "numba"), default="auto",
                           help="right-hand side: auto (default: Python unless "
                           "LGRAPH_BACKEND says numba), python, or numba")
            s.add_argument("--engine", choices=("scipy", "compiled", "cvode"),
                           default="scipy",
                           help="integration path: scipy (default), compiled (numbalsoda's "
                           "LSODA over the model's C kernel where a C compiler is found, else "
                           "over the numba kernel of --backend numba; no Python between "
                           "steps; needs lgraph-dynamics[compiled]) or cvode "
                           "(SUNDIALS CVODE compiled with the model's C code; needs a C "
                           "compiler and SUNDIALS, e.g. apt install libsundials-dev)")
        s.set_defaults(func=func)
    from lgraph.cli.sweep import add_parser as add_sweep

    add_sweep(sub, _FILE_HELP, _add_set)
    from lgraph.cli.export import add_parser as add_export

    add_export(sub, _FILE_HELP, _add_set)
    from lgraph.cli.draw import add_parser as add_draw

    add_draw(sub, _FILE_HELP, _add_set)
    y = sub.add_parser("systems", help="list the prebuilt systems, one line each")
    y.set_defaults(func=cmd_systems)
    cp = sub.add_parser("compare-paper", help="hold a prebuilt system's printed equations "
                        "(its paper) against the derived ones")
    cp.add_argument("file", metavar="SYSTEM", help="a prebuilt system (lgraph systems)")
    _add_set(cp)
    cp.add_argument("--format", choices=("text", "json", "markdown"), default="text",
                    help="text (default), json ({system, findings: [...]}) or markdown (the "
                    "whole document: derived beside printed equations, findings explained)")
    cp.add_argument("--output", metavar="FILE", help="file to write (default: standard output)")
    cp.set_defaults(func=cmd_system_command)
    ps = sub.add_parser("parameters", help="the parameter sheet: every parameter with value, "
                        "unit, description, source (and the formula of a derived value)")
    ps.add_argument("file", help=_FILE_HELP)
    _add_set(ps)
    ps.add_argument("--format", choices=("text", "json", "markdown", "csv"), default="text",
                    help="text (default), markdown and csv in display units (--units); json "
                    "in SI with each row's unit")
    add_units(ps)
    ps.set_defaults(func=cmd_parameters)
    c = sub.add_parser("components", help="list the component kinds, or show one's parameters")
    c.add_argument("kind", nargs="?",
                   help="a kind (hydraulic.Orifice) for its ports and parameters, or a domain "
                   "(hydraulic) to list only its kinds")
    c.set_defaults(func=cmd_components)
    x = sub.add_parser("example", help="list the shipped examples, or write one out")
    x.add_argument("name", nargs="?", help="example to write (omit to list them)")
    x.add_argument("--out", default=".", metavar="FOLDER",
                   help="folder to write into (default: the current folder)")
    x.add_argument("--force", action="store_true",
                   help="overwrite a file of the same name that differs")
    x.set_defaults(func=cmd_example)
    r = sub.add_parser("reproduce", help="regenerate a paper's figures (PNG and JSON of "
                       "metrics), e.g. fig5a or all")
    r.add_argument("figure", help="a figure name (fig5a, fig5b, fig5c, fig6a, fig6b, "
                   "effects) or all")
    r.add_argument("--out", required=True, metavar="DIR", help="folder to write into")
    r.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="image format of the figures (default png, 150 dpi)")
    r.set_defaults(func=cmd_reproduce)
    return p


def _log_to_stderr() -> None:
    """Show the library's progress messages (logger ``lgraph``, INFO) on stderr."""
    import logging

    class Stderr(logging.StreamHandler):
        """Writes to the current ``sys.stderr`` (which may be replaced after start-up)."""

        @property
        def stream(self):
            return sys.stderr

        @stream.setter
        def stream(self, _value) -> None:
            pass

    log = logging.getLogger("lgraph")
    if not any(getattr(h, "_lgraph_cli", False) for h in log.handlers):
        handler = Stderr()
        handler.setFormatter(logging.Formatter("lgraph: %(message)s"))
        handler._lgraph_cli = True  # type: ignore[attr-defined]
        log.addHandler(handler)
        log.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    args = build_parser().parse_args(argv)
    _log_to_stderr()
    try:
        return args.func(args)
    except LGraphError as exc:
        print(f"lgraph: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # pragma: no cover - e.g. piped into head
        return 0
    except OSError as exc:  # the file system or the network: the user's environment
        where = repr(exc.filename) if exc.filename else type(exc).__name__
        print(f"lgraph: {where}: {exc.strerror or exc}; {how_to_fix(exc)} (a problem of the "
              "environment, not of lgraph)", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's code for SIGINT
        print("lgraph: interrupted (a sweep with a store keeps its finished points: run "
              "the same command again to resume)", file=sys.stderr)
        return 130
    except Exception as exc:  # no traceback for users; LGRAPH_DEBUG=1 shows it
        if os.environ.get("LGRAPH_DEBUG"):
            traceback.print_exc()
        print(f"lgraph: internal error: {type(exc).__name__}: {exc} "
              "(please report it; LGRAPH_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
