"""Display units: the one place that turns SI values into the units an engineer reads.

lgraph computes in SI. A :class:`DisplayUnits` is a choice of units for showing values, read
from a list such as ``"bar,L/min,mm,kN,mA"``: each entry is a unit name of
:func:`lgraph.expressions.units.known_units` (the one table of unit names; nothing here adds
another), applied to every quantity of that unit's dimension. A pressure in ``Pa`` shows in
``bar``, a flow in ``m^3/s`` in ``L/min``; a velocity (``m/s``) stays in ``m/s`` unless the list
names a velocity unit (``mm/s``). ``"si"`` shows SI. A torque (``N m``) and an energy
(``J``) share a dimension and are told apart by the unit's names, as angles are.

Every place that shows a value goes through here: the command line's ``--units`` (text, CSV),
``SimulationResult.to_csv`` / ``to_pandas`` / ``plot`` / its Jupyter table, the parameter
sheets. JSON output stays in SI and says which unit each key is in.

Text written by :meth:`DisplayUnits.text` is exact: it is the shortest decimal whose value,
read back with :meth:`DisplayUnits.to_si`, gives the SI number it came from bit for bit (the
conversion uses exact rational arithmetic on the unit factors sympy gives).

Examples
--------
>>> du = display_units("bar,L/min,mm")
>>> du.unit_of("Pa"), du.unit_of("m^3/s"), du.unit_of("m/s")
('bar', 'L/min', 'm/s')
>>> du.show(2537914.667954642, "Pa")
'25.38 bar'
>>> du.text(2537914.667954642, "Pa")
'25.37914667954642'
>>> du.to_si("25.37914667954642", "Pa") == 2537914.667954642
True
>>> display_units("bar,MPa")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
lgraph.expressions.units.UnitProblem: display units 'bar,MPa': 'MPa' is a second unit of ...
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache
from typing import TYPE_CHECKING, Union

import sympy as sp

from lgraph.expressions.units import (
    Unit,
    UnitProblem,
    check_compatible,
    display_factors,
    format_dimension,
    known_units,
    parse_unit,
)

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

__all__ = ["SI", "DisplayUnits", "UnitsSpec", "display_units", "quantity_name"]

#: What ``units=`` and ``--units`` accept: ``None`` (the default of the caller), ``"si"``
#: (or ``True``: SI with the units said), a
#: comma-separated list, a sequence of unit names, a :class:`DisplayUnits`, or (as before) a
#: mapping of signal names or SI units to display units.
UnitsSpec = Union[None, bool, str, Sequence[str], Mapping[str, str], "DisplayUnits"]

#: Names of the quantities lgraph's variables are in, by their SI unit (axis labels:
#: ``pressure P_1 [bar]``). Quantity names, not unit names: the units come from the parser.
_QUANTITIES = {
    "Pa": "pressure", "m^3/s": "flow rate", "m/s": "velocity", "N": "force",
    "rad/s": "angular velocity", "N m": "torque", "V": "voltage", "A": "current",
    "m": "position", "rad": "angle", "s": "time", "Pa s": "pressure momentum",
    "Wb": "flux linkage", "W": "power", "m^3": "volume", "m/s^2": "acceleration",
    "J": "energy", "kg": "mass", "K": "temperature",
}


def quantity_name(si_unit: str) -> str:
    """The name of the quantity measured in ``si_unit`` (``"Pa"`` -> ``"pressure"``; ``""``
    when lgraph does not name it).

    Examples
    --------
    >>> quantity_name("m^3/s"), quantity_name("m^3/Pa")
    ('flow rate', '')
    """
    return _QUANTITIES.get(_key(si_unit), "")


@cache
def _key(si_unit: str) -> str:
    """``si_unit`` in the spelling of :data:`_QUANTITIES` when it is one of them."""
    if si_unit in _QUANTITIES:
        return si_unit
    try:
        u = parse_unit(si_unit)
    except UnitProblem:
        return si_unit
    same = [k for k in _QUANTITIES if _kind(parse_unit(k)) == _kind(u)
            and parse_unit(k).factor == u.factor]
    exact = [k for k in same if parse_unit(k).names == u.names]
    if exact or same:
        return (exact or same)[0]
    return si_unit


def _fraction(factor: sp.Expr) -> Fraction:
    """An exact fraction of a rational sympy factor (a float one, ``psi``, or an irrational
    one, ``deg``, as the fraction of its nearest float)."""
    if isinstance(factor, sp.Rational):
        return Fraction(int(factor.p), int(factor.q))
    return Fraction(float(factor))


@dataclass(frozen=True)
class DisplayUnits:
    """A choice of display units, one per dimension (see the module notes).

    Build it with :func:`display_units`. An empty one shows SI.

    Attributes
    ----------
    entries : tuple of Unit
        The chosen units, as read by :func:`lgraph.expressions.units.parse_unit`.
    by_name : dict
        Display units by signal name or SI unit (the older ``{"P_1": "bar"}`` /
        ``{"Pa": "bar"}`` form), checked where they are used.

    Examples
    --------
    >>> du = display_units(["kN", "mA"])
    >>> du.convert("N"), du.convert("A")
    (('kN', 0.001), ('mA', 1000.0))
    """

    entries: tuple[Unit, ...] = ()
    by_name: Mapping[str, str] = field(default_factory=dict)

    @property
    def is_si(self) -> bool:
        """True when nothing is converted."""
        return not self.entries and not self.by_name

    @property
    def names(self) -> list[str]:
        """The entries as written (``["bar", "L/min"]``)."""
        return [u.text for u in self.entries]

    def __str__(self) -> str:
        return ",".join(self.names) if self.entries else "si"

    def _entry(self, si_unit: str, name: str = "") -> Unit | None:
        if not si_unit:
            return None
        if self.by_name:
            return self._mapped(si_unit, name)
        if not self.entries:
            return None
        try:
            si = parse_unit(si_unit)
        except UnitProblem:
            return None
        for u in self.entries:
            if _kind(u) == _kind(si) and _kind(si)[:2] != ((), False):
                try:
                    check_compatible(u, si, "")
                except UnitProblem:  # Hz and rad/s share a dimension, not a meaning
                    continue
                return u
        return None

    def _mapped(self, si_unit: str, name: str) -> Unit | None:
        """The ``by_name`` unit of signal ``name`` (its own entry first, then its SI
        unit's), checked against ``si_unit``."""
        shown = self.by_name.get(name) if name else None
        key = name
        if shown is None:
            key = next((k for k in self.by_name if k == si_unit or _same(k, si_unit)), "")
            shown = self.by_name.get(key) if key else None
        if shown is None:
            return None
        u = parse_unit(shown)
        check_compatible(u, parse_unit(si_unit), f"display unit {shown!r} of {key!r} "
                         f"(a value in {si_unit})")
        return u

    def unit_of(self, si_unit: str, *, name: str = "") -> str:
        """The unit a value in ``si_unit`` is shown in (``si_unit`` itself when no entry has
        its dimension); ``name``: the signal's name, for the mapping form.

        Examples
        --------
        >>> display_units({"P_s": "bar"}).unit_of("Pa", name="P_s")
        'bar'
        """
        u = self._entry(si_unit, name)
        return si_unit if u is None else u.text

    def ratio(self, si_unit: str, *, name: str = "") -> Fraction:
        """Exact factor from ``si_unit`` to its display unit (display = SI x ratio).

        Examples
        --------
        >>> display_units("bar").ratio("Pa"), display_units({"Pa": "mbar"}).ratio("Pa")
        (Fraction(1, 100000), Fraction(1, 100))
        """
        u = self._entry(si_unit, name)
        if u is None:
            return Fraction(1)
        return _fraction(parse_unit(si_unit).factor) / _fraction(u.factor)

    def convert(self, si_unit: str, *, name: str = "") -> tuple[str, float]:
        """Display unit and SI-to-display factor of values in ``si_unit``."""
        return (self.unit_of(si_unit, name=name),
                float(self.ratio(si_unit, name=name)))

    def signals(self, si_units: Mapping[str, str]) -> dict[str, tuple[str, float]]:
        """Display unit and factor of each named signal (``{name: SI unit}``); the
        ``by_name`` form is checked by :func:`lgraph.expressions.units.display_factors`.

        Raises
        ------
        UnitProblem
            A ``by_name`` key that is no signal and no SI unit, or of the wrong dimension.
        """
        if self.by_name:
            return display_factors(si_units, self.by_name)
        return {n: self.convert(u) if u else ("", 1.0) for n, u in si_units.items()}

    def values(self, values: Iterable[float], si_unit: str, *,
               name: str = "") -> np.ndarray:
        """``values`` (SI, an array) in the display unit of ``si_unit`` (floats: for plots and
        tables; :meth:`text` for exact text).

        Examples
        --------
        >>> display_units("mm").values([0.001, 0.02], "m").tolist()
        [1.0, 20.0]
        """
        import numpy as np

        v = np.asarray(values, dtype=float)
        r = self.ratio(si_unit, name=name)
        return v if r == 1 else v * float(r)

    def value(self, value: float, si_unit: str, *, name: str = "") -> float:
        """One SI value in the display unit of ``si_unit``.

        Examples
        --------
        >>> display_units("kN").value(4000.0, "N")
        4.0
        """
        r = self.ratio(si_unit, name=name)
        return float(value) if r == 1 else float(Fraction(float(value)) * r)

    def text(self, value: float, si_unit: str, *, name: str = "") -> str:
        """The shortest decimal text of ``value`` (SI) in the display unit of ``si_unit`` that
        :meth:`to_si` reads back to exactly ``value``."""
        x = float(value)
        r = self.ratio(si_unit, name=name)
        if r == 1 or not math.isfinite(x) or x == 0.0:
            return repr(x)
        # first the float nearest to the exact display value (four times in five its repr
        # reads back exactly), then more digits of the exact value until one does
        inv = 1 / r
        near = (x / float(inv) if inv.denominator == 1 and inv < 2**53 else
                x * float(r) if r.denominator == 1 and r < 2**53 else float(Fraction(x) * r))
        quick = repr(near)
        if _back(quick, r) == x:
            return quick
        exact = Fraction(x) * r
        for digits in range(17, 40):
            s = _digits(exact, digits)
            if _back(s, r) == x:
                return s
        return _digits(exact, 60)  # pragma: no cover - 40 digits always suffice

    def texts(self, values: Iterable[float], si_unit: str, *, name: str = "") -> list[str]:
        """:meth:`text` of each value (a repeated value is converted once).

        Examples
        --------
        >>> display_units("mA").texts([0.04, 0.04, -0.0], "A")
        ['40.0', '40.0', '-0.0']
        """
        seen: dict[float, str] = {}
        out = []
        for v in values:
            x = float(v)
            t = seen.get(x)
            if t is None:
                t = seen[x] = self.text(x, si_unit, name=name)
            out.append(t)
        return out

    def to_si(self, text: str | float, si_unit: str, *, name: str = "") -> float:
        """A value shown in the display unit of ``si_unit`` (as :meth:`text` wrote it) back
        in SI, exactly (the sign of a zero kept)."""
        r = self.ratio(si_unit, name=name)
        if r == 1:
            return float(text)
        return _back(str(text).strip(), r)

    def show(self, value: float, si_unit: str, *, digits: int = 4, name: str = "") -> str:
        """``value`` (SI) with its display unit, rounded for reading: ``"25.38 bar"``."""
        unit = self.unit_of(si_unit, name=name)
        v = self.value(value, si_unit, name=name)
        return f"{v:.{digits}g} {unit}".rstrip() if unit not in ("", "1") else f"{v:.{digits}g}"

    def label(self, name: str, si_unit: str) -> str:
        """A column head: ``"P_1 [bar]"`` (the name alone when the unit is not known).

        Examples
        --------
        >>> display_units("bar").label("P_1", "Pa"), display_units("si").label("t", "s")
        ('P_1 [bar]', 't [s]')
        """
        unit = self.unit_of(si_unit, name=name)
        return f"{name} [{unit}]" if unit else name


def _back(text: str, r: Fraction) -> float:
    """The decimal ``text`` divided by ``r``, correctly rounded to a float (integer
    arithmetic: Python's int division rounds correctly; ``Fraction`` for other text)."""
    mant, _, exp = text.lower().partition("e")
    whole, _, frac = mant.partition(".")
    digits = (whole + frac).lstrip("+")
    if not digits.lstrip("-").isdigit():
        return float(Fraction(text) / r)
    e = (int(exp) if exp else 0) - len(frac)
    num, den = int(digits) * r.denominator, r.numerator
    x = num * 10**e / den if e >= 0 else num / (den * 10**-e)
    return -0.0 if x == 0 and digits.startswith("-") else x


def _digits(q: Fraction, digits: int) -> str:
    """``q`` rounded to ``digits`` significant decimal digits, exactly (no float on the way)."""
    from decimal import Context, Decimal

    ctx = Context(prec=digits)
    return format(ctx.divide(Decimal(q.numerator), Decimal(q.denominator)), "g")


#: Show SI: nothing converted.
SI = DisplayUnits()


def display_units(spec: UnitsSpec = None, *, default: UnitsSpec = None,
                  what: str = "display units") -> DisplayUnits:
    """Read a choice of display units.

    Parameters
    ----------
    spec : str, sequence of str, mapping, DisplayUnits or None
        ``"bar,L/min,mm"`` or ``["bar", "L/min"]``: each a unit name, applied to every
        quantity of its dimension; ``"si"`` or ``True``: SI (an empty list or entry is
        refused);
        ``None``: ``default``; a mapping ``{"P_1": "bar"}`` / ``{"Pa": "bar"}``: by signal
        name or SI unit (checked where used).
    default : same as spec, optional
        Used when ``spec`` is ``None`` (a prebuilt system's own units).
    what : str, keyword-only
        How the caller names the option in messages (``"--units"``).

    Raises
    ------
    UnitProblem
        Listing every entry that is not a known unit, is dimensionless, or is a second unit
        of a dimension already chosen, with the valid choices.

    Examples
    --------
    >>> str(display_units(None, default="bar,mm")), str(display_units("si", default="bar"))
    ('bar,mm', 'si')
    """
    if spec is None:
        return SI if default is None else display_units(default, what=what)
    if isinstance(spec, bool):  # SI (``True``: with the units said, as ``to_csv`` does)
        return SI
    if isinstance(spec, DisplayUnits):
        return spec
    if isinstance(spec, Mapping):
        return DisplayUnits(by_name=dict(spec))
    if isinstance(spec, str):
        shown = spec
        entries = [e.strip() for e in spec.split(",")]
    elif isinstance(spec, Sequence):
        bad = [e for e in spec if not isinstance(e, str)]
        if bad:
            raise UnitProblem(f"{what}: each entry is a unit name (text), got {bad[0]!r}")
        shown = ",".join(spec)
        entries = [e.strip() for e in spec]
    else:
        raise UnitProblem(f"{what}: give a list of units such as 'bar,L/min,mm', 'si' or a "
                          f"mapping, got {type(spec).__name__}")
    if not entries or any(not e for e in entries):
        raise UnitProblem(f"{what} {shown!r}: an empty entry (nothing between commas, or "
                          "nothing at all) is no unit; give unit names such as "
                          "'bar,L/min,mm', or 'si' for SI")
    if [e.lower() for e in entries] == ["si"]:
        return SI
    return DisplayUnits(tuple(_read(entries, shown, what)))


#: Unit names that measure an angle: the dimension check cannot see them (an angle is
#: dimensionless), so an angular unit (deg, rpm) shows angular quantities (rad, rad/s) only.
_ANGULAR = frozenset({"rad", "deg", "rpm"})


def _kind(u: Unit) -> tuple:
    """What a unit measures: its dimension, whether it is angular, and whether it is a
    torque (a force unit times a length, ``N m``, ``mN m``) rather than an energy (``J``)."""
    return u.dimension, bool(u.names & _ANGULAR), _torque(u)


@cache
def _force_dimension() -> tuple:
    return parse_unit("N").dimension


def _torque(u: Unit) -> bool:
    """True for a unit of energy's dimension written as a force times a length."""
    if u.dimension != parse_unit("J").dimension:
        return False
    return any(parse_unit(n).dimension == _force_dimension() for n in u.names)


def _same(a: str, b: str) -> bool:
    """True when unit texts ``a`` and ``b`` name the same unit (same kind and factor)."""
    try:
        ua, ub = parse_unit(a), parse_unit(b)
    except UnitProblem:
        return False
    return _kind(ua) == _kind(ub) and ua.factor == ub.factor


def _read(entries: list[str], shown: str, what: str) -> list[Unit]:
    problems: list[str] = []
    units: list[Unit] = []
    taken: dict[tuple, str] = {}
    for e in entries:
        if e.lower() == "si":
            problems.append("'si' (SI for everything) stands alone; give it without other "
                            "units")
            continue
        try:
            u = parse_unit(e)
        except UnitProblem as exc:
            problems.append(f"{e!r}: {_plain(exc)}")
            continue
        if _kind(u)[:2] == ((), False):
            problems.append(f"{e!r} is dimensionless: a display unit needs a dimension "
                            "(bar, L/min, mm, kN, mA...) or an angle (deg)")
            continue
        if _kind(u) in taken and _same(taken[_kind(u)], e):
            problems.append(f"{e!r} is given twice; give each unit once")
            continue
        if _kind(u) in taken:
            angle = " angular" if _kind(u)[1] else ""
            problems.append(f"{e!r} is a second{angle} unit of dimension "
                            f"{format_dimension(u.dimension)} (after {taken[_kind(u)]!r}); "
                            "give one unit per dimension")
            continue
        taken[_kind(u)] = e
        units.append(u)
    if problems:
        problems.append("valid units: " + ", ".join(known_units()) + ", combined with '*', '/'"
                        " and powers (mm/s, kN m); or 'si'")
        raise UnitProblem(f"{what} {shown!r}: " + "; ".join(problems))
    return units


def _plain(exc: UnitProblem) -> str:
    """The message of ``exc`` without its list of known units (said once, at the end)."""
    return str(exc).split("; known units:")[0]
