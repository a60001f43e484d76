"""``lgraph export``: a netlist or prebuilt system for other tools.

``lgraph export fmu TARGET --out FILE.fmu [--set NAME=VALUE ...] [--fmi 2] [--kind
me|cs|both]`` writes an FMI 2.0 FMU (:func:`lgraph.export.export_fmu`): Model Exchange
(default), Co-Simulation with an embedded ROS2 solver, or both. It starts where ``lgraph
simulate`` starts: a prebuilt system at its operating point (its nominal trim), a netlist at
rest (``--x0 steady``: its steady state; ``--input`` sets input start values). Every
parameter stays tunable in the FMU. Without a C compiler the FMU carries its sources only and
the command says so in one line (exit 0).

``lgraph export c TARGET [--controller NAME ...] --out DIR [--set NAME=VALUE ...]`` writes the
controllers a prebuilt system declares as C99, one header and source each
(:func:`lgraph.export.export_c`): without ``--controller``, every declared one. ``--set`` takes
the system's settings (the controller's model, e.g. ``M_L``) and the controllers' parameters
(the default values in the generated struct initialiser, e.g. ``K_F``).

Each kind of export is one subcommand of ``export`` (:data:`EXPORTS`).
"""

from __future__ import annotations

from collections.abc import Callable

from lgraph.cli.common import CLIError, writable

__all__ = ["EXPORTS", "add_parser", "cmd_export_c", "cmd_export_fmu"]


def _units_and_descriptions(target) -> tuple[dict[str, str], dict[str, str]]:
    """Parameter units and descriptions: the parameter sheet, then the graph's elements whose
    value is one parameter (a one-port's value unit, the element named)."""
    import sympy as sp

    from lgraph.cli.parameters import sheet
    from lgraph.expressions.units import element_value_unit

    units: dict[str, str] = {}
    descs: dict[str, str] = {}
    elements = target.graph().elements
    for el in (elements.values() if hasattr(elements, "values") else elements):
        if isinstance(el.value, sp.Symbol) and len(el.edges) == 1:
            unit = element_value_unit(el.kind, el.edges[0].domain.name)
            if unit:
                units.setdefault(el.value.name, unit)
            descs.setdefault(el.value.name, f"value of element {el.name!r} ({el.kind}, "
                                            f"{el.edges[0].domain.name})")
    for row in sheet(target):
        if row.get("unit"):
            units[row["name"]] = row["unit"]
        if row.get("description"):
            descs[row["name"]] = row["description"]
    return units, descs


def cmd_export_fmu(args) -> int:
    """``lgraph export fmu``."""
    from lgraph.cli.inputs import model_input_units, parse_inputs
    from lgraph.cli.target import Target, name_values
    from lgraph.export import export_fmu

    if not args.out.lower().endswith(".fmu"):
        raise CLIError(f"--out {args.out!r}: the file name must end in .fmu")
    writable(args.out, "--out")
    target = Target.open(args.file, name_values(args.set, "--set", "M_L=250", quantities=True))
    eqs, model = target.compile(backend="python")
    # constant inputs, with units as for simulate (an FMU's inputs come from its importer)
    given = parse_inputs(args.input, model_input_units(eqs, model),
                         signals=False).constants
    if args.x0 == "steady" or (args.x0 is None and target.system is not None):
        op = target.operating_point(model, eqs, given)
        start, inputs = dict(op.x), {**dict(op.u), **given}
    else:
        start, inputs = None, target.inputs(eqs, given)
    units, descs = _units_and_descriptions(target)
    out = export_fmu(model, args.out, start=start, inputs=inputs, kind=args.kind, fmi=args.fmi,
                     parameter_units=units, parameter_descriptions=descs)
    print(out.message)
    return 0


def cmd_export_c(args) -> int:
    """``lgraph export c``."""
    import os

    from lgraph.cli.target import Target, name_values
    from lgraph.export import export_c

    sets = name_values(args.set, "--set", "K_F=200", quantities=True)
    target = None
    if not (os.path.exists(args.file) or args.file.endswith((".toml", ".TOML"))
            or os.sep in args.file):
        from lgraph.io.prebuilt import get_system

        system = get_system(args.file)
        own = {p.name for p in system.parameters}
        target = Target.open(args.file, {k: v for k, v in sets.items() if k in own})
        defaults = {k: v for k, v in sets.items() if k not in own}
    if target is None or target.system is None:
        from lgraph.io.prebuilt import systems

        have = "; ".join(f"{n} ({', '.join(s.controllers)})" for n, s in systems().items()
                         if s.controllers) or "none installed"
        raise CLIError(f"{args.file!r}: a netlist declares no controllers; the prebuilt "
                       f"systems that do: {have}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CLIError(f"--out {args.out!r}: not a folder; give the folder to write the "
                       "headers and sources into")
    out = export_c(target.system, args.out, controllers=args.controller,
                   settings=target.settings, defaults=defaults)
    print(out.message)
    return 0


#: export subcommand -> (function, help)
EXPORTS: dict[str, tuple[Callable, str]] = {
    "fmu": (cmd_export_fmu, "an FMI 2.0 FMU (Model Exchange and/or Co-Simulation) with C "
                            "sources and a binary for this platform"),
    "c": (cmd_export_c, "a prebuilt system's controllers as C99 (one header and source each, "
                        "only <math.h>)"),
}


def add_parser(sub, file_help: str, add_set: Callable) -> None:
    """Add ``export`` and its subcommands to the ``lgraph`` parser's ``sub``."""
    e = sub.add_parser("export", help="export a netlist or prebuilt system for other tools "
                       "(an FMU, C controllers)")
    kinds = e.add_subparsers(dest="export", required=True, metavar="{fmu,c}")
    f = kinds.add_parser("fmu", help=EXPORTS["fmu"][1])
    f.add_argument("file", help=file_help)
    add_set(f)
    f.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    f.add_argument("--fmi", type=int, choices=(2,), default=2, help="FMI version (default 2)")
    f.add_argument("--kind", choices=("me", "cs", "both"), default="me",
                   help="me: Model Exchange (default), cs: Co-Simulation (embedded ROS2 "
                   "solver), both")
    f.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                   help="start value of an input (repeatable)")
    f.add_argument("--x0", choices=("zero", "steady"), default=None,
                   help="initial state: zero (a netlist's default) or the operating point (a "
                   "prebuilt system's default: its nominal trim)")
    f.set_defaults(func=EXPORTS["fmu"][0])
    c = kinds.add_parser("c", help=EXPORTS["c"][1])
    c.add_argument("file", help="a prebuilt system's name (a system that declares controllers)")
    add_set(c)
    c.add_argument("--controller", action="append", default=None, metavar="NAME",
                   help="a declared controller (repeatable; default: every one)")
    c.add_argument("--out", required=True, metavar="DIR", help="the folder to write into")
    c.set_defaults(func=EXPORTS["c"][0])
