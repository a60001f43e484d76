"""Export a compiled model as an FMI 2.0 FMU (:func:`export_fmu`).

The FMU holds ``modelDescription.xml`` (:mod:`lgraph.export.model_description`), the C
sources (the model's generated C99 code, ``model.c_source()``, with its start
values and GUID; the FMI 2 function set ``lgraph_fmu2.c`` and, for co-simulation, the ROS2
solver ``lgraph_ros2.c``; the standard's headers with their BSD licence) and, when a C
compiler is found (``cc``, else ``gcc``), a binary for this platform. Without a compiler the
FMU carries the sources only (:attr:`ExportedFMU.compiled` is False and
:attr:`ExportedFMU.message` says how to build it).

Example
-------
>>> import lgraph, tempfile, os
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> model = lgraph.compile(g.formulate(), {"R": 1e3, "C": 1e-6})
>>> path = os.path.join(tempfile.mkdtemp(), "rc.fmu")
>>> export_fmu(model, path, inputs={"V_s": 1.0}).kinds
('me',)
"""

from __future__ import annotations

import hashlib
import os
import re
import struct
import subprocess
import sys
import tempfile
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any

from lgraph.errors import LGraphError
from lgraph.numerics.cbuild import find_compiler

__all__ = ["KINDS", "ExportError", "ExportedFMU", "export_fmu", "find_compiler", "platform_dir"]

#: ``kind`` -> the FMI interfaces the FMU provides
KINDS = {"me": ("me",), "cs": ("cs",), "both": ("me", "cs")}
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "LICENSE.txt")
_WRAPPER = ("lgraph_fmu2.c", "lgraph_ros2.c")


class ExportError(LGraphError):
    """Bad export options or a model that cannot be exported (every problem at once)."""


@dataclass(frozen=True)
class ExportedFMU:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    path : pathlib.Path
        The ``.fmu`` file.
    kinds : tuple of str
        ``"me"`` (Model Exchange) and/or ``"cs"`` (Co-Simulation).
    identifier : str
        The FMU's model identifier (the binary's name).
    compiled : bool
        True if the FMU holds a binary for this platform.
    message : str
        One line: what was written (and, without a compiler, how to build the binary).
    """

    path: Path
    kinds: tuple[str, ...]
    identifier: str
    compiled: bool
    message: str


def platform_dir() -> tuple[str, str] | None:
    """``(binaries folder, library suffix)`` of this platform in an FMU, or None.

    Examples
    --------
    >>> platform_dir() in (("linux64", ".so"), ("darwin64", ".dylib"), ("win64", ".dll"),
    ...                    ("linux32", ".so"), None)
    True
    """
    bits = struct.calcsize("P") * 8
    if sys.platform.startswith("linux"):
        return f"linux{bits}", ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    if sys.platform == "win32":
        return f"win{bits}", ".dll"
    return None


def _identifier(name: str) -> str:
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_")[:60] or "model"
    return ident if ident[0].isalpha() else f"m_{ident}"


def _model(model_or_equations, parameters):
    from lgraph import numerics
    from lgraph.equations.state_equations import StateEquations

    if isinstance(model_or_equations, StateEquations):
        return numerics.compile(model_or_equations, dict(parameters or {}), sparse=False)
    if not isinstance(model_or_equations, numerics.NumericModel):
        raise ExportError(f"export_fmu needs a NumericModel or StateEquations, not "
                          f"{type(model_or_equations).__name__}")
    model = model_or_equations
    if model.linear_split is not None:  # the C flavour is generated from the dense form
        model = numerics.compile(model.equations, model.parameters, sparse=False)
    if parameters:
        model = model.with_parameters(dict(parameters))
    return model


def _values(what: str, given, names, problems) -> list[float]:
    given = dict(given or {})
    unknown = sorted(set(given) - set(names))
    if unknown:
        problems.append(f"{what}: {', '.join(unknown)} not in the model (it has "
                        f"{', '.join(names) or 'none'})")
    out = []
    for n in names:
        v = given.get(n, 0.0)
        try:
            v = float(v)
        except (TypeError, ValueError):
            problems.append(f"{what} {n}: {v!r} is not a number")
            v = 0.0
        if v - v != 0.0:
            problems.append(f"{what} {n}: {v!r} is not finite")
        out.append(v)
    return out


def export_fmu(model_or_equations: Any, path: str | os.PathLike, *,
               parameters: Mapping[str, float] | None = None,
               start: Any = None, inputs: Mapping[str, float] | None = None,
               kind: str = "me", fmi: int = 2, compiler: str | None = "auto",
               parameter_units: Mapping[str, str] | None = None,
               parameter_descriptions: Mapping[str, str] | None = None,
               description: str | None = None) -> ExportedFMU:
    """Write ``model_or_equations`` as an FMI 2.0 FMU at ``path``.

    Parameters
    ----------
    model_or_equations : NumericModel or StateEquations
        A compiled model, or equations compiled here with ``parameters``.
    path : str or path-like
        The ``.fmu`` file to write.
    parameters : mapping, optional
        Parameter values (the FMU's start values; all stay tunable in the FMU).
    start : mapping or OperatingPoint, optional
        Initial states (default zero); an operating point also gives the inputs' start values.
    inputs : mapping, optional
        Start values of the inputs (default zero, or the operating point's).
    kind : {"me", "cs", "both"}
        Model Exchange, Co-Simulation (embedded ROS2 solver), or both.
    fmi : int
        The FMI version; only 2.
    compiler : str or None
        ``"auto"`` (``cc``, else ``gcc``), a compiler's name or path, or None for sources only.
    parameter_units, parameter_descriptions : mapping, optional
        Units (SI) and descriptions of the parameters, for the model description.
    description : str, optional
        The FMU's description (default: the model's name).

    Returns
    -------
    ExportedFMU

    Examples
    --------
    See the module docstring; ``lgraph export fmu servo --out servo.fmu`` from the command line.
    """
    from lgraph.export.model_description import Variables, model_description, per_second
    from lgraph.numerics.printer import ScalarPrinter

    problems = []
    if kind not in KINDS:
        problems.append(f"kind {kind!r}: use 'me' (Model Exchange), 'cs' (Co-Simulation) or "
                        "'both'")
    if fmi != 2:
        problems.append(f"fmi {fmi!r}: only FMI 2.0 is exported (fmi=2)")
    path = Path(path)
    if path.suffix.lower() != ".fmu":
        problems.append(f"{str(path)!r}: the file name must end in .fmu")
    if problems:
        raise ExportError(problems)
    model = _model(model_or_equations, parameters)
    src = model.c_source()
    x0, u0 = start, inputs
    if start is not None and hasattr(start, "x") and hasattr(start, "u"):
        x0, u0 = dict(start.x), {**dict(start.u), **dict(inputs or {})}
    xs = _values("start", x0, src.states, problems)
    us = _values("inputs", u0, src.inputs, problems)
    if problems:
        raise ExportError(problems)
    n_in = len(src.inputs) - len(src.derivative_of)
    values = model.parameters
    ps = [float(values[p]) for p in src.parameters]
    units = dict(parameter_units or {})
    descs = dict(parameter_descriptions or {})
    state_units = dict(zip(model.states, model.state_units, strict=True))
    input_units = dict(getattr(model.equations, "input_units", None) or {})
    out_units = {o.symbol.name: o.unit for o in model.output_info}
    taken = set(src.states) | set(src.inputs) | set(src.parameters)
    outputs = [(n, out_units.get(n, ""), k) for k, n in enumerate(src.outputs) if n not in taken]
    seen: set[str] = set()
    outputs = [o for o in outputs if not (o[0] in seen or seen.add(o[0]))]
    variables = Variables(
        states=[(n, state_units.get(n, ""), v) for n, v in zip(src.states, xs, strict=True)],
        inputs=[(n, str(input_units.get(n, "") or ""), v, "input")
                for n, v in zip(src.inputs[:n_in], us, strict=False)]
        + [(n, per_second(str(input_units.get(of, "") or "")), v,
            f"time derivative of the input {of}: FMI 2 passes no input derivatives, give it "
            "with the input") for n, of, v in zip(src.inputs[n_in:], src.derivative_of,
                                                 us[n_in:], strict=True)],
        parameters=[(n, units.get(n, ""), v, descs.get(n, ""))
                    for n, v in zip(src.parameters, ps, strict=True)],
        outputs=outputs, state_outputs=frozenset(set(src.outputs) & set(src.states)))
    kinds = KINDS[kind]
    identifier = _identifier(model.name)
    num = ScalarPrinter({}).number

    def array(name, vals):
        return f"static const double {name}[{max(1, len(vals))}] = " \
               f"{{{', '.join(num(v) for v in vals) or '0.0'}}};"

    body = src.text + "\n".join([
        "",
        array("lgm_x_start", xs), array("lgm_u_start", us), array("lgm_p_start", ps),
        f"#define LGM_N_XML_OUTPUTS {len(outputs)}",
        f"static const int lgm_out_index[{max(1, len(outputs))}] = "
        f"{{{', '.join(str(k) for _, _, k in outputs) or '0'}}};", ""])
    guid = "{" + str(uuid.UUID(bytes=hashlib.sha256(
        (body + repr(variables) + identifier + kind).encode()).digest()[:16])) + "}"
    body += f'#define LGM_GUID "{guid}"\n'
    xml = model_description(variables, model_name=model.name, identifier=identifier,
                            guid=guid, description=description or f"lgraph model {model.name}",
                            kinds=kinds)
    here = files("lgraph.export.fmi2")
    sources = {"model.c": body.encode("ascii")}
    for f in (*_HEADERS, *_WRAPPER):
        sources[f] = (here / f).read_bytes()
    cc = find_compiler(compiler)
    plat = platform_dir()
    binary, message = None, ""
    if cc is not None and plat is not None:
        binary = _compile(cc, sources, identifier, plat[1], cosim="cs" in kinds)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", xml)
        for f, data in sources.items():
            zf.writestr(f"sources/{f}", data)
        if binary is not None and plat is not None:
            zf.writestr(f"binaries/{plat[0]}/{identifier}{plat[1]}", binary)
    what = " and ".join({"me": "Model Exchange", "cs": "Co-Simulation"}[k] for k in kinds)
    if binary is None:
        why = "no C compiler (cc or gcc) was found" if cc is None else \
            "this platform has no FMI binaries folder"
        message = (f"{path}: FMI 2.0 {what} FMU with C sources only ({why}); build it by "
                   f"compiling sources/lgraph_fmu2.c{' -DLGM_COSIMULATION' * ('cs' in kinds)} "
                   f"into binaries/<platform>/{identifier}.<so|dylib|dll>")
    else:
        message = f"{path}: FMI 2.0 {what} FMU ({identifier}, binary for {plat[0]})"
    return ExportedFMU(path, kinds, identifier, binary is not None, message)


def _compile(cc: str, sources: Mapping[str, bytes], identifier: str, suffix: str, *,
             cosim: bool) -> bytes:
    """The shared library built from ``sources`` with ``cc``."""
    with tempfile.TemporaryDirectory(prefix="lgraph-fmu-") as tmp:
        for f, data in sources.items():
            (Path(tmp) / f).write_bytes(data)
        out = Path(tmp) / f"{identifier}{suffix}"
        cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=default",
               *(["-DLGM_COSIMULATION"] if cosim else []), "-I", tmp, "-o", str(out),
               str(Path(tmp) / "lgraph_fmu2.c"), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if r.returncode != 0:
            raise ExportError(f"the C compiler {cc!r} failed on the generated FMU sources "
                              f"(please report it): {r.stderr.strip()[:2000]}")
        return out.read_bytes()
