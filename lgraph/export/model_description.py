"""``modelDescription.xml`` of an FMI 2.0 FMU exported by lgraph (:func:`model_description`).

The variables, in the order of their value references (the C wrapper
``lgraph/export/fmi2/lgraph_fmu2.c`` reads the same ranges): the states (``initial="exact"``,
start: the export's initial state), their derivatives ``der(x)``, the inputs, the parameters
(``causality="parameter" variability="tunable"``), then the outputs, every element's across
and through variable not already listed (a state that is also an element variable is an
output itself). Units are declared once each in ``UnitDefinitions`` with their exponents of
the SI base units (kg, m, s, A, K, mol, cd); a unit with a fractional exponent has no base
units declared. Names, units and descriptions reach the XML only through ElementTree, which
escapes them.

Example
-------
>>> base_units("Pa s/m^3")
{'kg': 1, 'm': -4, 's': -1}
"""

from __future__ import annotations

import datetime as _dt
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

from lgraph.version import __version__

__all__ = ["Variables", "base_units", "model_description", "per_second"]

_BASE = {"mass": "kg", "length": "m", "time": "s", "current": "A", "temperature": "K",
         "amount_of_substance": "mol", "luminous_intensity": "cd"}


def base_units(unit: str) -> dict[str, int] | None:
    """The exponents of the SI base units of ``unit`` (``{}``: dimensionless), or None when
    it cannot be read or has a fractional exponent (FMI 2 base units are integers)."""
    from lgraph.expressions.units import UnitProblem, parse_unit

    try:
        dim = parse_unit(unit).dimension
    except (UnitProblem, ValueError):
        return None
    got = dict(dim)
    if any(name not in _BASE or not exp.is_integer for name, exp in dim):
        return None
    return {sym: int(got[name]) for name, sym in _BASE.items() if name in got}


def per_second(unit: str) -> str:
    """The unit of a time derivative of a quantity in ``unit`` (``"Pa"`` -> ``"Pa/s"``)."""
    from lgraph.expressions.units import canonical

    if not unit or unit == "1":
        return "1/s"
    try:
        return canonical(f"({unit})/s")
    except ValueError:
        return f"({unit})/s"


@dataclass(frozen=True)
class Variables:
    """What the XML lists, in value-reference order (names are lgraph's)."""

    states: Sequence[tuple[str, str, float]]  # name, unit, start
    inputs: Sequence[tuple[str, str, float, str]]  # name, unit, start, description
    parameters: Sequence[tuple[str, str, float, str]]  # name, unit, start, description
    outputs: Sequence[tuple[str, str, int]]  # name, unit, index into the C output vector
    state_outputs: frozenset[str]  # states that are element variables too


def _unit_attr(attrs: dict, unit: str, units: dict[str, dict | None]) -> None:
    if unit and unit != "1" and unit.strip():
        attrs["unit"] = unit
        units.setdefault(unit, base_units(unit))


def model_description(v: Variables, *, model_name: str, identifier: str, guid: str,
                      description: str, kinds: Sequence[str]) -> bytes:
    """The XML text (UTF-8) of an FMU of ``kinds`` (``"me"``, ``"cs"``)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid,
        "description": description, "generationTool": f"lgraph {__version__}",
        "generationDateAndTime": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    common = {"modelIdentifier": identifier, "canNotUseMemoryManagementFunctions": "false",
              "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false",
              "providesDirectionalDerivative": "false"}
    if "me" in kinds:
        ET.SubElement(root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "true"})
    if "cs" in kinds:
        ET.SubElement(root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize":
                                             "true", "canInterpolateInputs": "false",
                                             "maxOutputDerivativeOrder": "0"})
    units: dict[str, dict | None] = {}
    udefs = ET.SubElement(root, "UnitDefinitions")
    cats = ET.SubElement(root, "LogCategories")
    for cat, text in (("logStatusError", "errors: non-finite values, math errors, bad calls"),
                      ("logStatusDiscard", "an algebraic block whose Newton iteration failed")):
        ET.SubElement(cats, "Category", {"name": cat, "description": text})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "tolerance": "1e-06"})
    mv = ET.SubElement(root, "ModelVariables")
    index = 0
    der_index: list[int] = []
    state_index: list[int] = []
    out_index: list[int] = []
    vr = 0

    def var(name, attrs, real, desc=""):
        nonlocal index, vr
        a = {"name": name, "valueReference": str(vr), **attrs}
        if desc:
            a["description"] = desc
        sv = ET.SubElement(mv, "ScalarVariable", a)
        ET.SubElement(sv, "Real", real)
        index += 1
        vr += 1
        return index

    for name, unit, start in v.states:
        real = {"start": repr(float(start))}
        _unit_attr(real, unit, units)
        out = name in v.state_outputs
        k = var(name, {"causality": "output" if out else "local",
                       "variability": "continuous", "initial": "exact"}, real,
                "state" + (" (an element variable)" if out else ""))
        state_index.append(k)
        if out:
            out_index.append(k)
    for i, (name, unit, _) in enumerate(v.states):
        real = {"derivative": str(state_index[i])}
        _unit_attr(real, per_second(unit), units)
        der_index.append(var(f"der({name})", {"causality": "local", "variability": "continuous",
                                              "initial": "calculated"}, real,
                             f"time derivative of {name}"))
    for name, unit, start, desc in v.inputs:
        real = {"start": repr(float(start))}
        _unit_attr(real, unit, units)
        var(name, {"causality": "input", "variability": "continuous"}, real, desc)
    for name, unit, start, desc in v.parameters:
        real = {"start": repr(float(start))}
        _unit_attr(real, unit, units)
        var(name, {"causality": "parameter", "variability": "tunable", "initial": "exact"},
            real, desc or "parameter")
    for name, unit, _ in v.outputs:
        real: dict = {}
        _unit_attr(real, unit, units)
        out_index.append(var(name, {"causality": "output", "variability": "continuous",
                                    "initial": "calculated"}, real, "element variable"))
    for unit in sorted(units):
        u = ET.SubElement(udefs, "Unit", {"name": unit})
        exps = units[unit]
        if exps is not None:
            ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items() if e})
    if not units:
        root.remove(udefs)
    ms = ET.SubElement(root, "ModelStructure")
    if out_index:
        outs = ET.SubElement(ms, "Outputs")
        for k in sorted(out_index):
            ET.SubElement(outs, "Unknown", {"index": str(k)})
    if der_index:
        ders = ET.SubElement(ms, "Derivatives")
        for k in der_index:
            ET.SubElement(ders, "Unknown", {"index": str(k)})
    initial = sorted(set(der_index) | {k for k in out_index if k not in state_index})
    if initial:
        ini = ET.SubElement(ms, "InitialUnknowns")
        for k in initial:
            ET.SubElement(ini, "Unknown", {"index": str(k)})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)

