"""A control law as standalone C99 for a real-time target (``lgraph export c``).

:func:`c_controller` writes one header and one source for a
:class:`~lgraph.io.controllers.ControllerLaw`: the parameters, inputs and outputs as structs of
``double`` (``<prefix>_params``, ``<prefix>_inputs``, ``<prefix>_outputs``), a function that
returns the default parameters (from a ``static const`` initialiser) and the law::

    int <prefix>_law(const <prefix>_params *prm, const <prefix>_inputs *in,
                     <prefix>_outputs *out);

returning ``0`` (outputs written), ``-1`` (a non-finite parameter, input or output) or
``-2`` (a math domain error: a root of a negative number, a division by zero); ``out`` is
written only on ``0``. No
dependency beyond ``<math.h>``, no allocation, no globals. The law's expressions are printed
by the C flavour's :class:`~lgraph.numerics.flavours.c99.CPrinter` (its checked helpers, those
the law calls, as ``static`` functions of the source), after common subexpressions are named
(:func:`sympy.cse`); every identifier comes from :class:`~lgraph.numerics.ccode.CNamer`, and the
documentation comments carry only a safe subset of ASCII.

:func:`export_c` exports the controllers a prebuilt system declares
(:attr:`lgraph.io.prebuilt.PrebuiltSystem.controllers`) or one law, one pair of files each.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from lgraph.export.fmu import ExportError
from lgraph.io.controllers import ControllerLaw
from lgraph.numerics.ccode import CNamer
from lgraph.numerics.codegen import temporaries
from lgraph.numerics.flavours.c99 import CPrinter, c_ident
from lgraph.numerics.flavours.c99_runtime import RUNTIME
from lgraph.version import __version__

__all__ = ["CController", "ExportedC", "c_controller", "export_c", "runtime_subset"]

_ARGS = ("prm", "in", "out")


@dataclass(frozen=True)
class CController:
    """One exported law.

    Attributes
    ----------
    prefix : str
        The C prefix of its types and functions.
    header, source : str
        The texts of ``<prefix>.h`` and ``<prefix>.c``.
    parameters, inputs, outputs : tuple of (str, str)
        ``(lgraph name, C field)`` in the order of each struct's fields.
    defaults : tuple of float
        The parameters' default values, in field order.
    """

    prefix: str
    header: str
    source: str
    parameters: tuple[tuple[str, str], ...]
    inputs: tuple[tuple[str, str], ...]
    outputs: tuple[tuple[str, str], ...]
    defaults: tuple[float, ...]


@dataclass(frozen=True)
class ExportedC:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    controllers : dict
        Controller name -> :class:`CController`.
    files : tuple of pathlib.Path
        The headers and sources, in pairs.
    message : str
        The command's one line.
    """

    controllers: dict[str, CController]
    files: tuple[Path, ...]
    message: str


def _split() -> list[str]:
    """The runtime's top-level definitions, each with the comment before it."""
    out: list[str] = []
    for chunk in RUNTIME.strip().split("\n\n"):
        if chunk.lstrip().startswith(("#include", "#ifndef LG_API")):
            continue
        piece: list[str] = []
        for line in chunk.splitlines():
            if line.startswith(("static ", "typedef ", "#define ")) and any(
                    p.startswith(("static ", "typedef ", "#define ")) for p in piece):
                out.append("\n".join(piece))
                piece = []
            piece.append(line)
        out.append("\n".join(piece))
    return out


def _pieces() -> list[tuple[set[str], set[str], str]]:
    """The runtime as ``(defines, uses, text)`` pieces."""
    out = []
    for chunk in _split():
        defines = set(re.findall(r"^static [\w *]+?\b(lg_\w+)\(", chunk, re.M))
        defines |= set(re.findall(r"^#define (LG_\w+)", chunk, re.M))
        defines |= set(re.findall(r"\} (lg_\w+);", chunk))
        defines |= set(re.findall(r"\(\*(lg_\w+)\)", chunk))
        uses = set(re.findall(r"\b(lg_\w+|LG_\w+)\b", chunk)) - defines
        out.append((defines, uses, chunk))
    return out


def runtime_subset(text: str) -> str:
    """The runtime helpers (:data:`~lgraph.numerics.flavours.c99_runtime.RUNTIME`) that
    ``text`` calls, with those they call, in the runtime's order (so ``-Wall`` finds no unused
    static function).

    Examples
    --------
    >>> sub = runtime_subset("y = lg_ssqrt(x);")
    >>> "lg_ssqrt" in sub, "lg_two_root" in sub
    (True, False)
    """
    pieces = _pieces()
    wanted = set(re.findall(r"\b(lg_\w+|LG_\w+)\b", text))
    grew = True
    while grew:
        grew = False
        for defines, uses, _ in pieces:
            if defines & wanted and not uses <= wanted:
                wanted |= uses
                grew = True
    return "\n".join(chunk for defines, _, chunk in pieces if defines & wanted)


def _comment(text: str) -> str:
    """Text for a C comment: printable ASCII without ``?``, ``\\``, ``"`` and without a
    comment's start or end."""
    s = re.sub(r"[^A-Za-z0-9 _.,;:()+\-=/'^<>|%*\[\]#]", "_", str(text))
    while "*/" in s or "/*" in s:
        s = s.replace("*/", "* /").replace("/*", "/ *")
    return s


def _wrapped(text: str, indent: str = " * ") -> list[str]:
    return [indent + ln for ln in textwrap.wrap(_comment(text), 92 - len(indent))] or [indent]


def _struct(kind: str, prefix: str, rows: list[tuple[str, str, str, str]]) -> list[str]:
    """``typedef struct {...} <prefix>_<kind>;``, each field under its comment."""
    lines = ["typedef struct {"]
    for name, field, unit, desc in rows:
        text = _wrapped(f"{name} [{unit}]: {desc}", "     * ")
        text[0] = "    /* " + text[0][7:]
        lines += [*text[:-1], text[-1] + " */", f"    double {field};"]
    return [*lines, f"}} {prefix}_{kind};", ""]


def c_controller(law: ControllerLaw, prefix: str, *, origin: str = "") -> CController:
    """The C99 header and source of one control law.

    Parameters
    ----------
    law : ControllerLaw
        Checked first (:meth:`ControllerLaw.check`).
    prefix : str
        The stem of the types and functions (mangled by :class:`CNamer`: ``servo-force`` ->
        ``servo_force``).
    origin : str
        What made it (shown in the comments, e.g. the command).

    Returns
    -------
    CController

    Examples
    --------
    >>> import sympy as sp
    >>> from lgraph.io.controllers import ControllerLaw, LawVariable
    >>> k, e = sp.symbols("k e")
    >>> law = ControllerLaw("u = k e", (LawVariable("u", "A", "command",
    ...                     expression=k * e),), (LawVariable("e", "N", "error"),),
    ...                     (LawVariable("k", "A/N", "gain", default=2.0),))
    >>> c = c_controller(law, "demo")
    >>> print(c.header.splitlines()[-7])
    int demo_law(const demo_params *prm, const demo_inputs *in, demo_outputs *out);
    """
    law.check()
    stem = CNamer().add(sp.Dummy("prefix"), "", prefix)
    types = [f"{stem}_{k}" for k in ("params", "inputs", "outputs", "law", "params_default")]
    namer = CNamer([*_ARGS, stem, *types])
    ids = {v.name: namer.add(sp.Symbol(v.name), "", v.name)
           for v in (*law.parameters, *law.inputs, *law.outputs)}
    exprs = [o.expression for o in law.outputs]
    names: dict[sp.Symbol, str] = {}
    for e in exprs:
        for s in e.free_symbols:
            names[s] = ids[s.name]
    reps, red = sp.cse(exprs, symbols=temporaries(namer, "_q"), order="none")
    names.update({d: namer.names[d] for d, _ in reps})
    pr = CPrinter(names)
    body = ["    int _e = 0;"]
    body += [f"    const double {ids[v.name]} = prm->{ids[v.name]};" for v in law.parameters]
    body += [f"    const double {ids[v.name]} = in->{ids[v.name]};" for v in law.inputs]
    given = [ids[v.name] for v in (*law.parameters, *law.inputs)]
    if given:  # a NaN would pass the limiter (Python's min and max keep the first argument)
        body += [f"    if (!({' && '.join(f'lg_finite({g})' for g in given)})) "
                 "return LG_NONFINITE;"]
    body += [f"    const double {c_ident(names[s])} = {pr.doprint(e)};" for s, e in reps]
    ys = [namer.add(sp.Dummy(f"y{i}"), "_y", str(i)) for i in range(len(red))]
    body += [f"    const double {y} = {pr.doprint(e)};" for y, e in zip(ys, red, strict=True)]
    body += ["    if (_e) return LG_MATH;",
             f"    if (!({' && '.join(f'lg_finite({y})' for y in ys)})) return LG_NONFINITE;"]
    body += [f"    out->{ids[o.name]} = {y};" for o, y in zip(law.outputs, ys, strict=True)]
    body += ["    return 0;"]
    prm_t, in_t, out_t, _, dflt = types
    defaults = tuple(float(v.default) for v in law.parameters)
    init = ", ".join(pr.number(v) for v in defaults) or "0.0"
    guard = f"LGRAPH_{stem.upper()}_H"
    made = _comment(origin or "lgraph.export_c")
    api = (f"Units SI. Standard C99, no dependency beyond <math.h>, no allocation, no globals. "
           f"{dflt}() returns the default parameters; {stem}_law() computes the outputs from "
           "the parameters and the inputs and returns 0, -1 if a parameter, an input or an "
           "output is not finite, or -2 on a math domain error (a root of a negative number, a "
           "division by zero); out is written only when it returns 0.")
    header = [
        f"/* {stem}.h: generated by lgraph {_comment(__version__)}. Do not edit.",
        *_wrapped(f"Made by {made}."), " *", *_wrapped(law.description), " *", *_wrapped(api),
        " */",
        f"#ifndef {guard}", f"#define {guard}", "",
        "#ifdef __cplusplus", 'extern "C" {', "#endif", "",
    ]
    rows = {"params": law.parameters, "inputs": law.inputs, "outputs": law.outputs}
    for kind, vs in rows.items():
        if not vs:  # an empty struct is not C99: one unused field
            header += [f"typedef struct {{ double unused; }} {stem}_{kind};", ""]
            continue
        header += _struct(kind, stem, [(v.name, ids[v.name], v.unit, v.description)
                                       for v in vs])
    header += [f"{prm_t} {dflt}(void);",
               f"int {stem}_law(const {prm_t} *prm, const {in_t} *in, {out_t} *out);",
               "", "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]
    fn = [f"{prm_t} {dflt}(void) {{", f"    static const {prm_t} d = {{{init}}};", "    return d;",
          "}", "", f"int {stem}_law(const {prm_t} *prm, const {in_t} *in, {out_t} *out) {{",
          *body, "}", ""]
    helpers = runtime_subset("\n".join(fn))
    source = [f"/* {stem}.c: generated by lgraph {_comment(__version__)}. Do not edit.",
              *_wrapped(f"Made by {made}. The law and its interface: {stem}.h."), " */",
              "#include <math.h>", f'#include "{stem}.h"', "", helpers, "", *fn]
    return CController(
        stem, "\n".join(header), "\n".join(source),
        tuple((v.name, ids[v.name]) for v in law.parameters),
        tuple((v.name, ids[v.name]) for v in law.inputs),
        tuple((v.name, ids[v.name]) for v in law.outputs), defaults)


def _with_defaults(laws: Mapping[str, ControllerLaw], defaults: Mapping[str, float],
                   also: Sequence[str] = ()) -> dict[str, ControllerLaw]:
    """The laws with parameter defaults replaced; an unknown name is an error."""
    import dataclasses
    import math

    from lgraph.expressions.parser import ValueProblem, parse_number

    units = {p.name: p.unit for law in laws.values() for p in law.parameters}
    problems = []
    defaults = dict(defaults)
    for k, v in list(defaults.items()):
        if k not in units:
            problems.append(f"--set {k}: not a parameter of the exported controllers "
                            f"({', '.join(sorted(units)) or 'none'})"
                            + (f" nor a setting of the system ({', '.join(also)})" if also
                               else ""))
            continue
        if isinstance(v, str):  # a number with a unit, checked against the parameter's
            try:
                v = defaults[k] = parse_number(v, unit=units[k] if units[k] != "1" else "")
            except ValueProblem as exc:
                problems.append(f"--set {k}: {exc}")
                continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            problems.append(f"--set {k}={v!r}: a controller parameter takes a finite number "
                            "(in SI units, or with a unit)")
    if problems:
        raise ExportError(problems)
    return {n: dataclasses.replace(law, parameters=tuple(
        dataclasses.replace(p, default=float(defaults.get(p.name, p.default)))
        for p in law.parameters)) for n, law in laws.items()}


def export_c(target, out: str | Path, *, controllers: Sequence[str] | None = None,
             settings: Mapping[str, float] | None = None,
             defaults: Mapping[str, float] | None = None,
             name: str | None = None) -> ExportedC:
    """Write control laws as C99 headers and sources into the folder ``out``.

    Parameters
    ----------
    target : str, PrebuiltSystem or ControllerLaw
        A prebuilt system (or its name): its declared controllers; or one law.
    out : str or Path
        The folder (created if missing); ``<prefix>.h`` and ``<prefix>.c`` per controller,
        ``<prefix>`` being ``<system>_<controller>`` (or ``name`` for a law).
    controllers : sequence of str, optional
        Which declared controllers (default: every one).
    settings : mapping, optional
        The system's settings (``--set`` of a system parameter, e.g. ``M_L``).
    defaults : mapping, optional
        New default values of the laws' parameters (``K_F``).
    name : str, optional
        The prefix of a law given directly (default ``"controller"``).

    Returns
    -------
    ExportedC

    Raises
    ------
    ExportError
        A netlist or a system without controllers, an unknown controller (the message lists
        the declared ones), an unknown parameter.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:  # doctest: +SKIP
    ...     print(export_c("servo", d, controllers=["force"]).message)
    """
    from lgraph.io.prebuilt import PrebuiltSystem, get_system

    if isinstance(target, ControllerLaw):
        given = [o for o, v in (("controllers", controllers), ("settings", settings)) if v]
        if given:
            raise ExportError(f"export_c: {' and '.join(given)} apply to a prebuilt system's "
                              "controllers, not to a ControllerLaw given directly (its "
                              "parameters' defaults: defaults=)")
        laws = {name or "controller": target}
        prefixes = {n: n for n in laws}
        what, also = "a control law", ()
    else:
        system = get_system(target) if isinstance(target, str) else target
        if not isinstance(system, PrebuiltSystem):
            raise ExportError(f"export_c: target must be a prebuilt system, its name or a "
                              f"ControllerLaw, got {type(target).__name__}")
        if name is not None:
            raise ExportError("export_c: name= names a ControllerLaw given directly; a "
                              "system's controllers are named <system>_<controller>")
        declared = system.controllers
        if not declared:
            raise ExportError(f"system {system.name!r} declares no controllers")
        chosen = list(controllers) if controllers else list(declared)
        unknown = [c for c in chosen if c not in declared]
        if unknown:
            raise ExportError(f"system {system.name!r} has no controller "
                              f"{', '.join(map(repr, unknown))}; declared controllers: "
                              f"{', '.join(declared)}")
        point = system.at(settings)
        laws = {c: point.controller(c) for c in chosen}
        prefixes = {c: f"{system.name}_{c}" for c in chosen}
        what, also = f"system {system.name!r}", tuple(s.name for s in system.parameters)
    laws = _with_defaults(laws, dict(defaults or {}), also)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    made: dict[str, CController] = {}
    files: list[Path] = []
    for c, law in laws.items():
        cc = c_controller(law, prefixes[c], origin=f"lgraph export c, {what}, controller {c}")
        for ext, text in ((".h", cc.header), (".c", cc.source)):
            path = folder / f"{cc.prefix}{ext}"
            path.write_text(text, encoding="ascii")
            files.append(path)
        made[c] = cc
    listing = ", ".join(f"{cc.prefix}.h/.c" for cc in made.values())
    message = f"{folder}: C99 controller{'s' if len(made) > 1 else ''} {listing} ({what})"
    return ExportedC(made, tuple(files), message)
