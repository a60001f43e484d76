"""``--input NAME=VALUE`` of ``lgraph simulate``: constants and time-varying inputs.

A value is a constant (a number in SI, or a quantity with a unit: ``P_s="70 bar"``) or one of
a small set of signals, each mapped onto a signal source of :mod:`lgraph.blocks` (no second
implementation of a signal):

==========================================  =====================================================
``step(t0, before, after)``                 ``before`` until ``t0``, ``after`` from ``t0`` on
                                            (:class:`lgraph.blocks.Step`)
``ramp(t0, t1, before, after)``             ``before`` until ``t0``, a straight line to ``after``
                                            at ``t1``, held after (:class:`lgraph.blocks.Ramp`)
``pulse(t0, width, before, after)``         ``after`` from ``t0`` for ``width`` seconds, else
                                            ``before`` (a :class:`lgraph.blocks.Source`)
``sine(amplitude, frequency[, offset[,      ``offset + amplitude sin(2 pi frequency t + phase)``
phase]])``                                  (:class:`lgraph.blocks.Sine`; frequency in Hz)
``table(FILE[, COLUMN])``                   linear interpolation in a CSV table: a time column
                                            and a value column (the second, or the one headed
                                            ``COLUMN``); values held outside the table
                                            (:class:`lgraph.blocks.TableSource`)
==========================================  =====================================================

Every argument but the table's file is read by the one safe expression parser
(:func:`lgraph.expressions.parser.parse_number`, never evaluated as Python): a number in SI or a
quantity with a unit, checked against the dimension it must have (times in ``s``, values in the
input's unit, frequency in ``Hz`` or ``1/s``, phase in ``rad`` or ``deg``): ``step(10 ms, 0,
2 mA)``. A table's header may give units the same way (``time [ms],i_sv [mA]``, as ``lgraph
simulate`` writes them); without a header its columns are in SI.

Every problem of every ``--input`` (an unknown input, an unknown signal kind, a wrong number of
arguments, a value of the wrong dimension) is collected and raised once.

Examples
--------
>>> from lgraph.cli.inputs import parse_inputs
>>> given = parse_inputs(["i_sv=step(10 ms, 0, 2 mA)", "P_s=70 bar"],
...                      {"i_sv": "A", "P_s": "Pa"})
>>> given.constants
{'P_s': 7000000.0}
>>> s = given.signals["i_sv"]
>>> s.value(0.0), s.value(0.01), s.breakpoints
(0.0, 0.002, (0.01,))
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lgraph.cli.target import TargetError
from lgraph.expressions.display_units import SI, DisplayUnits

__all__ = ["KINDS", "GivenInputs", "parse_inputs", "simulation_start"]

#: Signal kinds: name -> (argument names, how many are required, a usage example).
KINDS: dict[str, tuple[tuple[str, ...], int, str]] = {
    "step": (("t0", "before", "after"), 3, "step(0.01, 0, 2 mA)"),
    "ramp": (("t0", "t1", "before", "after"), 4, "ramp(0.01, 0.05, 0, 2 mA)"),
    "pulse": (("t0", "width", "before", "after"), 4, "pulse(0.01, 5 ms, 0, 2 mA)"),
    "sine": (("amplitude", "frequency", "offset", "phase"), 2, "sine(1 mA, 5 Hz)"),
    "table": (("file", "column"), 1, "table(current.csv)"),
}

#: The unit each argument is checked against; ``None``: the input's own unit.
_ARGUMENT_UNITS = {"t0": "s", "t1": "s", "width": "s", "frequency": "1/s", "phase": "rad"}

_CALL = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)\s*\Z", re.S)


@dataclass
class GivenInputs:
    """The ``--input`` values of one command.

    Attributes
    ----------
    constants : dict of str to float
        Constant inputs in SI.
    signals : dict of str to signal
        Time-varying inputs: sources of :mod:`lgraph.blocks`, each a
        :class:`lgraph.numerics.Signal` (``value(t)``, ``derivative(t)``, ``breakpoints``).
    texts : dict of str to str
        What was written for each signal (for messages).
    """

    constants: dict[str, float] = field(default_factory=dict)
    signals: dict[str, Any] = field(default_factory=dict)
    texts: dict[str, str] = field(default_factory=dict)

    def at(self, time: float) -> dict[str, float]:
        """Every given input's value at ``time`` (constants and signals)."""
        return {**self.constants, **{k: float(s.value(time)) for k, s in self.signals.items()}}

    def before(self, time: float) -> dict[str, float]:
        """Every given input's value just before ``time``: a signal that jumps at ``time``
        (one of its breakpoints) gives its left limit, so ``step(0, before, after)`` gives
        ``before``."""
        left = time - 1e-9 * max(1.0, abs(time))
        return {**self.constants,
                **{k: float(s.value(left if time in tuple(s.breakpoints) else time))
                   for k, s in self.signals.items()}}

    def inputs(self) -> dict[str, Any]:
        """Constants and signals together, as :func:`lgraph.simulate` takes them."""
        return {**self.constants, **self.signals}


def _split(text: str) -> list[str]:
    """The comma-separated arguments of a call, commas inside parentheses kept."""
    parts, depth, cur = [], 0, []
    for c in text:
        if c == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        depth += (c == "(") - (c == ")")
        cur.append(c)
    parts.append("".join(cur).strip())
    return [] if parts == [""] else parts


def model_input_units(eqs: Any, model: Any) -> dict[str, str]:
    """Every input of ``model`` with the SI unit its equations ``eqs`` declare (``""``
    where none is known): the ``units`` of :func:`parse_inputs`."""
    return {u: eqs.input_units.get(u, "") for u in model.inputs}


def parse_inputs(pairs: Sequence[str] | None, units: Mapping[str, str], *,
                 option: str = "--input", signals: bool = True) -> GivenInputs:
    """Read ``NAME=VALUE`` options into constants and signals; every problem raised at once.

    Parameters
    ----------
    pairs : sequence of str
        The options as given (``["i_sv=step(0.01, 0, 2 mA)", "P_s=7e6"]``).
    units : mapping of str to str
        Every input of the model and its SI unit (``""`` where none is known: then only plain
        numbers are accepted).
    option : str
        The option's name, for messages.
    signals : bool
        Whether time-varying inputs are accepted (``lgraph simulate``); otherwise a signal is
        refused with what to write instead.

    Returns
    -------
    GivenInputs

    Raises
    ------
    lgraph.cli.target.TargetError
        Naming every bad entry and how to write it.

    Examples
    --------
    >>> parse_inputs(["P_s=sine(1 bar, 2 Hz, 70 bar)"], {"P_s": "Pa"}).signals["P_s"].value(0.125)
    7100000.0
    """
    from lgraph.expressions.parser import LIMITS, ValueProblem, parse_number

    out, problems, seen = GivenInputs(), [], set()
    names = ", ".join(units) or "none"
    for p in pairs or ():
        if len(p) > LIMITS["characters"]:  # first: a long value is never echoed in full
            head = p.partition("=")[0].strip()[:40] if "=" in p[:41] else p[:40]
            problems.append(f"{option} {head!r}...: the value is too long ({len(p)} "
                            f"characters; the limit is {LIMITS['characters']})")
            continue
        name, sep, value = p.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or not value:
            problems.append(f"{option} {p!r}: write NAME=VALUE, e.g. {option} P_s=7e6 or "
                            f"{option} 'i_sv=step(0.01, 0, 2 mA)'")
            continue
        if name not in units:
            problems.append(f"{option} {p!r}: unknown input {name!r}; the model's inputs are "
                            f"{names}")
            continue
        if name in seen:
            problems.append(f"{option} {p!r}: {name} is given twice; give each input once")
            continue
        seen.add(name)
        unit = units[name] or None
        call = _CALL.match(value)
        if call and call.group(1).lower() in KINDS:
            kind = call.group(1).lower()
            if not signals:
                problems.append(f"{option} {p!r}: a time-varying input is for lgraph "
                                f"simulate; here give a constant, e.g. {option} {name}=0")
                continue
            try:
                out.signals[name] = _signal(name, kind, _split(call.group(2)), unit)
                out.texts[name] = value
            except _Bad as exc:
                problems += [f"{option} {p!r}: {m}" for m in exc.args[0]]
            continue
        if call and not _known_function(call.group(1)):
            problems.append(f"{option} {p!r}: unknown signal kind {call.group(1)!r}; the kinds "
                            "are " + ", ".join(f"{k}({', '.join(_usage(k))})" for k in KINDS)
                            + " (docs: lgraph simulate --help)")
            continue
        try:
            out.constants[name] = parse_number(value, unit=unit)
        except ValueProblem as exc:
            hint = "" if unit else (f" ({name} has no known unit: give it in SI)")
            problems.append(f"{option} {p!r}: {exc}{hint}; write a finite number, a quantity "
                            f"such as {option} P_s=\"70 bar\", or a signal such as "
                            f"{option} '{name}=step(0.01, 0, 1)'")
    if problems:
        raise TargetError(problems)
    return out


def _usage(kind: str) -> list[str]:
    args, required, _ = KINDS[kind]
    return [a if k < required else f"[{a}]" for k, a in enumerate(args)]


def _known_function(name: str) -> bool:
    from lgraph.expressions.builder import known_functions

    return name in known_functions()


class _Bad(Exception):
    """Problems of one signal (a list of messages)."""


def _signal(name: str, kind: str, args: list[str], unit: str | None):
    """The source of ``kind(args)`` for the input ``name`` of SI unit ``unit``."""
    from lgraph.expressions.parser import ValueProblem, parse_number

    arg_names, required, example = KINDS[kind]
    if not required <= len(args) <= len(arg_names) or any(not a for a in args):
        count = (str(required) if required == len(arg_names)
                 else f"{required} to {len(arg_names)}")
        raise _Bad([f"{kind} takes {count} arguments ({', '.join(_usage(kind))}), got "
                    f"{len(args)}; e.g. {name}={example}"])
    if kind == "table":
        return _table(name, args, unit)
    values, problems = {}, []
    for arg_name, text in zip(arg_names, args, strict=False):
        expected = _ARGUMENT_UNITS.get(arg_name, unit)
        try:
            values[arg_name] = parse_number(text, unit=expected)
        except ValueProblem as exc:
            what = (f"in {expected}" if expected else
                    f"in SI ({name} has no known unit)")
            problems.append(f"{kind} argument {arg_name} = {text!r}: {exc} (give it {what})")
    if not problems:
        problems = _check(kind, values)
    if problems:
        raise _Bad(problems)
    return _source(name, kind, values, unit or "")


def _check(kind: str, v: Mapping[str, float]) -> list[str]:
    if kind == "ramp" and not v["t1"] > v["t0"]:
        return [f"ramp: t1 ({v['t1']:g} s) must come after t0 ({v['t0']:g} s)"]
    if kind == "pulse" and not v["width"] > 0:
        return [f"pulse: width must be positive, got {v['width']:g} s"]
    if kind == "sine" and not v["frequency"] > 0:
        return [f"sine: frequency must be positive, got {v['frequency']:g} Hz"]
    return []


def _source(name: str, kind: str, v: Mapping[str, float], unit: str):
    import sympy as sp

    from lgraph.blocks import Ramp, Sine, Source, Step
    from lgraph.equations.state_equations import t as T

    if kind == "step":
        return Step(name, v["after"] - v["before"], time=v["t0"], initial=v["before"],
                    unit=unit)
    if kind == "ramp":
        slope = (v["after"] - v["before"]) / (v["t1"] - v["t0"])
        return Ramp(name, slope, start=v["t0"], stop=v["t1"], initial=v["before"], unit=unit)
    if kind == "pulse":
        t0, t1 = v["t0"], v["t0"] + v["width"]
        expr = sp.Piecewise((v["before"], T < t0), (v["after"], T < t1), (v["before"], True))
        return Source(name, expr, breakpoints=(t0, t1), unit=unit)
    return Sine(name, v["amplitude"], v["frequency"], offset=v.get("offset", 0.0),
                phase=v.get("phase", 0.0), unit=unit)


def _table(name: str, args: list[str], unit: str | None):
    """``table(FILE[, COLUMN])``: the file's time column (the first) and value column."""
    from lgraph.blocks import BlockError, TableSource

    path = Path(args[0].strip().strip("'\""))
    column = args[1].strip().strip("'\"") if len(args) > 1 else None
    try:
        first = next((r for r in csv.reader(path.read_text().splitlines())
                      if r and any(c.strip() for c in r)
                      and not r[0].lstrip().startswith("#")), [])
    except OSError as exc:
        raise _Bad([f"table: cannot read {str(path)!r}: {exc.strerror or exc}; give the path "
                    "of a CSV file with a time column and a value column"]) from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise _Bad([f"table: {str(path)!r} is not a CSV file ({exc})"]) from None
    header = [] if _numeric(first) else [c.strip() for c in first]
    heads = [_head(h) for h in header]
    if column is None:
        index = 1
    elif column in [h for h, _ in heads]:
        index = [h for h, _ in heads].index(column)
    else:
        shown = ", ".join(h for h, _ in heads) or "none (no header)"
        raise _Bad([f"table: {str(path)!r} has no column {column!r}; its columns are {shown}"])
    try:
        src = TableSource.from_csv(name, path, time=0, value=index, unit=unit or "")
    except BlockError as exc:
        raise _Bad([str(exc)]) from None
    if not heads:
        return src
    scale, problems = [], []
    for (head, shown), expected, what in ((heads[0], "s", "time"),
                                          (heads[index], unit, "value")):
        try:
            scale.append(_factor(shown, expected))
        except ValueError as exc:
            problems.append(f"table: {str(path)!r} {what} column {head!r}: {exc}")
    if problems:
        raise _Bad(problems)
    if scale == [1.0, 1.0]:
        return src
    return TableSource(name, src.times * scale[0], src.values * scale[1], unit=unit or "")


def _numeric(row: Sequence[str]) -> bool:
    try:
        [float(c) for c in row]
    except ValueError:
        return False
    return True


def _head(text: str) -> tuple[str, str]:
    """``"i_sv [mA]"`` -> ``("i_sv", "mA")``; no brackets: ``(text, "")``."""
    m = re.fullmatch(r"(.*?)\s*\[([^\]]*)\]\s*", text)
    return (m.group(1), m.group(2).strip()) if m else (text, "")


def _factor(shown: str, expected: str | None) -> float:
    """The factor from the column's unit ``shown`` to the SI unit ``expected`` (1 without a
    unit), read by the safe parser."""
    from lgraph.expressions.parser import ValueProblem, parse_number

    if not shown or shown == expected or shown == "1":
        return 1.0
    if not expected:
        raise ValueError(f"the input has no known unit, so the column must be in SI "
                         f"without a unit (got [{shown}])")
    try:
        return parse_number(f"1 {shown}", unit=expected)
    except ValueProblem as exc:
        raise ValueError(str(exc)) from None


def simulation_start(target: Any, model: Any, eqs: Any, given: GivenInputs, *,
                     steady: bool, units: DisplayUnits | None = None
                     ) -> tuple[Any, dict[str, Any], list[str]]:
    """The initial state, the inputs and notes for ``lgraph simulate``.

    With ``steady`` the run starts at an operating point computed with every input at its
    value just before ``t = 0`` (:meth:`GivenInputs.before`: a step at ``t0 = 0`` starts from
    its ``before`` value). A prebuilt system whose solved input (the servo's bias current
    ``i_sv``) is given as a signal starts at its nominal trim, as without it, and the signal
    drives it from ``t = 0``; a note says so when the signal's value at ``t = 0`` is not the
    trimmed one, with its values in the display ``units`` (``lgraph simulate --units``;
    SI when ``None``). Without ``steady`` the state starts at zero.

    Returns
    -------
    (x0, inputs, notes)
        ``x0`` an operating point or ``None``; ``inputs`` for :func:`lgraph.simulate`;
        ``notes`` lines for standard error.
    """
    if not steady:
        return None, target.inputs(eqs, given.inputs()), []
    solved = set()
    if target.system is not None and target.point.nominal is not None:
        solved = set(target.point.nominal.solve_for) & set(given.signals)
    at0 = {k: v for k, v in given.before(0.0).items() if k not in solved}
    op = target.operating_point(model, eqs, at0)
    notes = []
    du = SI if units is None else units
    for k in sorted(solved):
        trimmed, start = float(op.u[k]), given.before(0.0)[k]
        if abs(start - trimmed) > 1e-9 * max(1.0, abs(trimmed)):
            unit = eqs.input_units.get(k, "")
            notes.append(f"{k}: the run starts at the nominal operating point, where {k} = "
                         f"{du.show(trimmed, unit, digits=6, name=k)} holds it at rest; the "
                         f"given {k} = {given.texts[k]} is "
                         f"{du.show(start, unit, digits=6, name=k)} at t = 0, so the state "
                         "moves from t = 0 on")
    return op, {**dict(op.u), **given.inputs()}, notes
