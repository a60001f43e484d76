"""Units a user writes: ``"70 bar"``, ``"19 L/min"``, ``"1 GPa"``, checked and converted to SI.

lgraph computes in SI. Where a value has a declared unit (a component parameter, an element's
value, a netlist parameter used there, ``--set``), it may be written as a quantity: a number
expression, a space, and a unit (see :func:`lgraph.parse_value`). The unit is read by the safe
expression parser; its names must be in :func:`known_units`, an explicit set of names mapped onto
:mod:`sympy.physics.units` (the library supplies every scale factor and dimension; nothing is
tabulated here by hand). The quantity is converted to SI after its dimension has been checked
against the expected unit. The same machinery converts results to display units
(:func:`from_si`).

Unit text: names joined by ``*``, ``/``, a space (multiplication, as in ``"N m"``) and powers
``^``/``**`` with a numeric exponent (``"m^3/(s Pa)"``). ``"1"`` or ``""`` is dimensionless.

Rules, so that a name means what the user meant:

- a unit is only read after a number (``"2 L"`` is two litres; ``"2*L"`` is twice the
  parameter ``L``); a name in the number part is never a unit and a name in the unit part is
  never a parameter;
- degrees Celsius and Fahrenheit are not offered (an offset, not a factor): write kelvin;
- ``Hz`` (cycles per second) is refused where an angular unit (``rad/s``) is expected and
  ``rad``, ``deg`` or ``rpm`` where ``Hz`` is expected: 1 Hz is 2 pi rad/s, and a dimension check
  cannot tell them apart;
- ``l`` is not offered (it reads like ``1``): write ``L``.

Examples
--------
>>> to_si("70 bar", "Pa")
7000000.0
>>> round(to_si("19 L/min", "m^3/s"), 12)
0.000316666667
>>> to_si("2 m", "Pa")  # doctest: +NORMALIZE_WHITESPACE
Traceback (most recent call last):
...
lgraph.expressions.units.UnitProblem: '2 m' is in m (dimension m),
but the expected unit is Pa (dimension kg m^-1 s^-2)
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import sympy as sp

from lgraph.expressions.parser import ValueProblem

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

__all__ = ["Unit", "UnitProblem", "canonical", "display_factors", "element_value_unit", "from_si",
           "known_units", "parse_unit", "to_si"]


class UnitProblem(ValueProblem):
    """A unit could not be read, is not allowed here, or has the wrong dimension."""


@cache
def _library() -> dict[str, object]:
    """The allowed unit names and their :mod:`sympy.physics.units` expressions (imported on
    first use: the library takes a noticeable time to load)."""
    from sympy.physics import units as u

    table = {"u": u.micro, **{p: u.prefixes.PREFIXES[p] for p in ("G", "M", "k", "c", "m",
                                                                  "n", "p")}}

    def prefixed(base: str, quantity, prefixes: str) -> dict[str, object]:
        return {p + base: table[p] * quantity for p in prefixes.split()}

    return {
        # length, area, volume
        "m": u.meter, **prefixed("m", u.meter, "k c m u n"), "inch": u.inch, "ft": u.foot,
        "L": u.liter, "mL": u.milliliter,
        # mass, time, frequency, angle ("t" is time in expressions: no tonne)
        "kg": u.kilogram, "g": u.gram, "mg": u.milli * u.gram,
        "s": u.second, "ms": u.millisecond, "us": u.microsecond, "min": u.minute, "h": u.hour,
        "Hz": u.hertz, **prefixed("Hz", u.hertz, "k M"),
        "rad": u.radian, "deg": u.degree, "rpm": 2 * sp.pi * u.radian / u.minute,
        # pressure, force, energy, power
        "Pa": u.pascal, **prefixed("Pa", u.pascal, "k M G"), "bar": u.bar,
        "mbar": u.milli * u.bar, "psi": u.psi, "atm": u.atmosphere,
        "N": u.newton, **prefixed("N", u.newton, "k m"),
        "J": u.joule, **prefixed("J", u.joule, "k"), "W": u.watt,
        **prefixed("W", u.watt, "k m"),
        # electrical, magnetic
        "V": u.volt, **prefixed("V", u.volt, "k m"), "A": u.ampere,
        **prefixed("A", u.ampere, "m u"), "Ohm": u.ohm, **prefixed("Ohm", u.ohm, "k M m"),
        "S": u.siemens, "F": u.farad, **prefixed("F", u.farad, "m u n p"), "H": u.henry,
        **prefixed("H", u.henry, "m u"), "C": u.coulomb, "Wb": u.weber, "T": u.tesla,
        # thermodynamic, amount, light
        "K": u.kelvin, "mol": u.mole, "cd": u.candela,
    }


def known_units() -> dict[str, object]:
    """Every unit name a user may write, with its :mod:`sympy.physics.units` expression.

    Examples
    --------
    >>> "bar" in known_units() and "degC" not in known_units()
    True
    """
    return dict(_library())


_ANGLE = frozenset({"rad", "deg", "rpm"})
_CYCLES = frozenset({"Hz", "kHz", "MHz"})
_BASE = ("mass", "length", "time", "current", "temperature", "amount_of_substance",
         "luminous_intensity")
#: Largest power of a unit name (``m^10``): bounds the scale factors a unit can produce.
MAX_EXPONENT = 10
#: Longest unit text read after a number.
MAX_CHARACTERS = 100
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_CODE = "unit_"
_JUXTAPOSED = re.compile(r"(?<=[A-Za-z0-9_)])\s+(?=[A-Za-z(])")

Dim = tuple[tuple[str, sp.Rational], ...]


@dataclass(frozen=True)
class Unit:
    """A unit read from text.

    Attributes
    ----------
    text : str
        As written.
    factor : sympy.Expr
        Value of one of this unit in SI (``bar`` -> 100000).
    dimension : tuple
        Base dimensions, e.g. ``(("length", 3), ("time", -1))``.
    names : frozenset of str
        The unit names used.
    """

    text: str
    factor: sp.Expr
    dimension: Dim
    names: frozenset[str]

    @property
    def is_dimensionless(self) -> bool:
        return not self.dimension


@cache
def _si():
    """sympy's SI unit system, its dimension system and the SI base units (with rad)."""
    from sympy.physics import units as u
    from sympy.physics.units.systems.si import SI, dimsys_SI

    return SI, dimsys_SI, (u.kilogram, u.meter, u.second, u.ampere, u.kelvin, u.mole,
                           u.candela, u.radian)


def _dimension(q) -> Dim:
    SI, dimsys_SI, _ = _si()
    deps = dimsys_SI.get_dimensional_dependencies(SI.get_dimensional_expr(q))
    out = {}
    for k, v in deps.items():
        name = str(k.name) if hasattr(k, "name") else str(k)
        name = name.replace("Dimension(", "").rstrip(")").split(",")[0].strip()
        if v != 0:
            out[name] = sp.Rational(v)
    return tuple(sorted(out.items()))


def _scale(q) -> sp.Expr:
    from sympy.physics.units import convert_to

    base = _si()[2]
    return convert_to(q, list(base)).xreplace({b: sp.Integer(1) for b in base})


def _check_structure(e, text: str) -> None:
    if e.is_Symbol:
        return
    if e.is_Number:
        if e != 1:
            raise UnitProblem(f"unit {text!r}: a unit is made of unit names, '*', '/', "
                              f"spaces and powers; a number ({e}) is not allowed in it")
        return
    if e.is_Mul:
        for a in e.args:
            _check_structure(a, text)
        return
    if e.is_Pow:
        base, ex = e.args
        if not ex.is_Rational or not base.is_Symbol:
            raise UnitProblem(f"unit {text!r}: a power needs a unit name and a number, as in "
                              "m^3 or Pa^(1/2)")
        if abs(ex) > MAX_EXPONENT:
            raise UnitProblem(f"unit {text!r}: the power {ex} is too large (the limit is "
                              f"{MAX_EXPONENT} in magnitude)")
        return
    raise UnitProblem(f"unit {text!r}: a unit is made of unit names, '*', '/', spaces and "
                      "powers (no sums, functions or constants)")


@cache
def parse_unit(text: str) -> Unit:
    """Read a unit string.

    Parameters
    ----------
    text : str
        Unit names joined by ``*``, ``/``, spaces and powers (``"m^3/(s Pa)"``); ``""`` or
        ``"1"`` for dimensionless.

    Raises
    ------
    UnitProblem
        If the text is not a unit, names a unit not in :func:`known_units` or uses too high a power.

    Examples
    --------
    >>> parse_unit("L/min").factor
    1/60000
    >>> parse_unit("N m").dimension == parse_unit("J").dimension
    True
    """
    from lgraph.expressions.parser import parse_value

    if not isinstance(text, str):
        raise UnitProblem(f"a unit is text, got {type(text).__name__}")
    shown = text.strip()
    if shown in ("", "1"):
        return Unit(shown, sp.Integer(1), (), frozenset())
    if len(shown) > MAX_CHARACTERS:
        raise UnitProblem(f"unit {shown[:40]!r}...: too long ({len(shown)} characters; the "
                          f"limit is {MAX_CHARACTERS})")
    # unit names such as "min" are function names to the expression parser: it reads
    # placeholders, mapped back to the units afterwards
    coded = _NAME.sub(lambda m: _CODE + m.group(0), _JUXTAPOSED.sub("*", shown))
    try:
        e = parse_value(coded)
    except ValueProblem as exc:
        msg = str(exc).split(": ", 1)[-1].replace(_CODE, "")
        if "function" in msg:  # the parser's list of functions means nothing here
            msg = "a unit is made of unit names, '*', '/', spaces and powers; calls are not allowed"
        raise UnitProblem(f"unit {shown!r}: {msg}") from None
    names = sorted(s.name[len(_CODE):] for s in e.free_symbols)
    units = _name_table()
    unknown = [n for n in names if n not in units]
    if unknown:
        close = [n for n in units if n.lower() == unknown[0].lower()] or \
            difflib.get_close_matches(unknown[0], list(units), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UnitProblem(f"unknown unit {', '.join(map(repr, unknown))} in {shown!r}{hint}; "
                          f"known units: {', '.join(units)}")
    e = e.replace(lambda x: x.is_Pow and x.exp.is_Float,
                  lambda x: sp.Pow(x.base, sp.Rational(str(x.exp))))
    _check_structure(e, shown)
    # a unit's SI factor and dimension follow from its names' (factor: a product of powers,
    # dimension: a sum of multiples), so the names' table is all this needs
    factor = e.xreplace({s: units[s.name[len(_CODE):]][0] for s in e.free_symbols})
    dims: dict[str, sp.Rational] = {}
    for base, ex in e.as_powers_dict().items():
        if base.is_Symbol:
            for d, v in units[base.name[len(_CODE):]][1]:
                dims[d] = dims.get(d, sp.Integer(0)) + v * ex
    dimension = tuple(sorted((d, sp.Rational(v)) for d, v in dims.items() if v != 0))
    return Unit(shown, factor, dimension, frozenset(names))


@cache
def _name_table() -> dict[str, tuple[sp.Expr, Dim]]:
    """Each unit name's SI factor and dimension (:func:`unit_table`), from the derived-data
    cache where an earlier process stored it (:func:`lgraph.memo.remember`): importing
    :mod:`sympy.physics.units` to compute it takes longer than the rest of most commands."""
    from lgraph import memo

    return memo.remember("unit table", (sp.__version__,), unit_table, expect=dict)


def unit_table() -> dict[str, tuple[sp.Expr, Dim]]:
    """Each unit name of :func:`known_units` with its SI factor and its dimension, computed
    with :mod:`sympy.physics.units`.

    Examples
    --------
    >>> factor, dimension = unit_table()["bar"]
    >>> factor, dimension
    (100000, (('length', -1), ('mass', 1), ('time', -2)))
    """
    return {n: (_scale(q), _dimension(q)) for n, q in _library().items()}


def format_dimension(dim: Dim) -> str:
    """``kg m^-1 s^-2`` style text (``1`` for a dimensionless quantity)."""
    if not dim:
        return "1"
    short = {"mass": "kg", "length": "m", "time": "s", "current": "A", "temperature": "K",
             "amount_of_substance": "mol", "luminous_intensity": "cd"}
    order = {n: i for i, n in enumerate(_BASE)}
    parts = []
    for name, v in sorted(dim, key=lambda nv: order.get(nv[0], 99)):
        parts.append(short.get(name, name) + ("" if v == 1 else f"^{v}"))
    return " ".join(parts)


def check_compatible(given: Unit, expected: Unit, what: str) -> None:
    """Raise a :class:`UnitProblem` unless ``given`` can stand where ``expected`` is asked."""
    if given.dimension != expected.dimension:
        raise UnitProblem(f"{what} is in {given.text} (dimension "
                          f"{format_dimension(given.dimension)}), but the expected unit is "
                          f"{expected.text or '1'} (dimension "
                          f"{format_dimension(expected.dimension)})")
    for a, b in ((given, expected), (expected, given)):
        if a.names & _CYCLES and b.names & _ANGLE:
            raise UnitProblem(f"{what} is in {given.text}, but the expected unit is "
                              f"{expected.text}: Hz counts cycles and rad/s angle (1 Hz = "
                              "2 pi rad/s), so lgraph does not convert one into the other; "
                              f"write the value in {expected.text}")


def _expected(unit: str) -> Unit:
    try:
        return parse_unit(unit)
    except UnitProblem:
        raise UnitProblem(f"this value has no fixed unit ({unit!r}); write it without a "
                          "unit, in SI") from None


def quantity_to_si(number: float, unit: str, *, expected: str, shown: str) -> float:
    """``number`` in ``unit`` converted to SI after checking it against ``expected``."""
    given = parse_unit(unit)
    check_compatible(given, _expected(expected), repr(shown))
    v = float(number) * float(given.factor)
    if not math.isfinite(v):
        raise UnitProblem(f"{shown!r} is beyond floating-point range in SI")
    if v == 0.0 and number != 0:
        raise UnitProblem(f"{shown!r} is below floating-point range in SI")
    return v


def sympy_quantity_to_si(value: sp.Expr, *, expected: str) -> float:
    """A :mod:`sympy.physics.units` expression (``19*u.liter/u.minute``) in SI."""
    from sympy.physics.units.quantities import Quantity

    qs = value.atoms(Quantity)
    number = value.xreplace({q: sp.Integer(1) for q in qs})
    if not number.is_number:
        raise UnitProblem(f"{value} mixes symbols and units; give a number with a unit")
    unit_expr = sp.simplify(value / number) if number != 0 else value.xreplace(
        {q: q for q in qs})
    dim = _dimension(unit_expr)
    exp_unit = _expected(expected)
    if dim != exp_unit.dimension:
        raise UnitProblem(f"{value} has dimension {format_dimension(dim)}, but the expected "
                          f"unit is {expected} (dimension {format_dimension(exp_unit.dimension)})")
    v = float(_scale(value))
    if not math.isfinite(v):
        raise UnitProblem(f"{value} is beyond floating-point range in SI")
    return v


def to_si(text: str, unit: str) -> float:
    """A quantity written as text (``"70 bar"``) in SI, checked against ``unit``.

    Text without a unit is taken as SI. Goes through :func:`lgraph.parse_number`.

    Raises
    ------
    UnitProblem
        On a wrong dimension or an unknown unit; :class:`lgraph.expressions.ValueProblem` if
        the text is not a number.
    """
    from lgraph.expressions.parser import parse_number

    return parse_number(text, unit=unit)


def from_si(values, si_unit: str, display_unit: str) -> np.ndarray:
    """SI values converted for display in ``display_unit`` (``Pa`` -> ``bar``).

    Examples
    --------
    >>> from_si([1e5, 2e5], "Pa", "bar")
    array([1., 2.])
    """
    import numpy as np  # only here: importing a component needs no numpy

    given, shown = parse_unit(si_unit), parse_unit(display_unit)
    check_compatible(shown, given, f"display unit {display_unit!r}")
    return np.asarray(values, dtype=float) * (float(given.factor) / float(shown.factor))


def canonical(unit: str) -> str:
    """A unit string in a simple canonical form (``"(m^3/s) s/(Pa)"`` -> ``"m^3/Pa"``); the
    names are not checked (see :func:`parse_unit`).

    Examples
    --------
    >>> canonical("(m^3/s) s/(Pa)")
    'm^3/Pa'
    """
    from lgraph.expressions.parser import parse_value

    coded = _NAME.sub(lambda m: _CODE + m.group(0), _JUXTAPOSED.sub("*", unit.strip() or "1"))
    return str(parse_value(coded)).replace(_CODE, "").replace("**", "^")


def element_value_unit(kind: str, domain: str) -> str | None:
    """SI unit of the ``value`` of a one-port element of ``kind`` in ``domain`` (``None`` for
    two-ports and unknown domains): a capacitance is through x time / across, an inertance
    across x time / through, a resistance across / through, a source its variable's unit.

    Examples
    --------
    >>> element_value_unit("A", "hydraulic")
    'm^3/Pa'
    """
    from lgraph.domains import DOMAINS

    d = DOMAINS.get(domain) if isinstance(domain, str) else None
    if d is None:
        return None
    return _value_unit(kind, d.across_unit, d.through_unit)


@cache
def _value_unit(kind: str, across_unit: str, through_unit: str) -> str | None:
    """The unit of :func:`element_value_unit`, computed once per kind and units (a graph of
    thousands of elements asks for the same few)."""
    a, t = f"({across_unit})", f"({through_unit})"
    text = {"A": f"{t} s/{a}", "T": f"{a} s/{t}", "D": f"{a}/{t}", "across_source": a,
            "through_source": t}.get(kind)
    return None if text is None else canonical(text)


def display_factors(si_units: Mapping[str, str], wanted: Mapping[str, str] | None
                    ) -> dict[str, tuple[str, float]]:
    """Display unit and SI-to-display factor of each signal.

    Parameters
    ----------
    si_units : mapping
        Signal name -> its SI unit (``""`` if unknown).
    wanted : mapping, optional
        Signal name or SI unit -> display unit: ``{"P_1": "bar"}`` for one signal,
        ``{"Pa": "bar", "m^3/s": "L/min"}`` for every signal in that unit. A signal's own
        entry wins over its unit's. A key that is both a signal's name and another shown
        signal's unit is refused (it would mean two things), as is a key that is neither.

    Raises
    ------
    UnitProblem
        Listing the key, the signal and the units.

    Examples
    --------
    >>> display_factors({"P_1": "Pa", "x": "m"}, {"Pa": "bar", "x": "mm"})
    {'P_1': ('bar', 1e-05), 'x': ('mm', 1000.0)}
    """
    wanted = dict(wanted or {})
    units = set(si_units.values())
    for k in wanted:
        if k in si_units and k in units:
            raise UnitProblem(f"display unit key {k!r} is both a signal and a unit; give the "
                              "signal's units by its name only, or rename the signal")
        if k not in si_units and k not in units:
            raise UnitProblem(f"display unit key {k!r} is neither a shown signal nor the SI "
                              f"unit of one; signals: {', '.join(si_units)}; units: "
                              f"{', '.join(sorted(u for u in units if u))}")
    out = {}
    for name, si in si_units.items():
        shown = wanted.get(name, wanted.get(si))
        if shown is None:
            out[name] = (si, 1.0)
            continue
        if not si:
            raise UnitProblem(f"{name!r} has no known unit, so it cannot be shown in {shown}")
        check_compatible(parse_unit(shown), parse_unit(si), f"display unit {shown!r} of {name!r}")
        out[name] = (shown, float(parse_unit(si).factor) / float(parse_unit(shown).factor))
    return out
