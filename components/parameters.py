"""Declared parameters and ports of components (Hopsan style: name, description, unit, default).

A :class:`Parameter` says what a component needs; :func:`read_parameter` turns what a user gave
into a value and the list of problems with it. Values of ``real`` parameters may be numbers,
strings (parsed with :func:`lgraph.parse_value`) or sympy expressions; only numeric ones are
range-checked, so a component stays usable symbolically. A number may carry a unit
(``"19 L/min"``, ``"1 GPa"``; see :mod:`lgraph.expressions.units`): it is checked against the
declared unit
and converted to SI; a bare number is in the declared SI unit.

Examples
--------
>>> p = Parameter("L", "line length", "m", constraint="positive")
>>> read_parameter(p, -1.0)
(-1.00000000000000, ['must be positive, got -1.0'])
>>> read_parameter(p, "L_1")
(L_1, [])
>>> read_parameter(p, "250 mm")
(0.250000000000000, [])
>>> read_parameter(p, "3 bar")[1]
["'3 bar' is in bar (dimension kg m^-1 s^-2), but the expected unit is m (dimension m)"]
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import sympy as sp

from lgraph import parse_value
from lgraph.constraints import CONSTRAINTS as CORE_CONSTRAINTS
from lgraph.expressions.parser import ACROSS, THROUGH, ValueProblem

__all__ = [
    "CONSTRAINTS",
    "REQUIRED",
    "TYPES",
    "Parameter",
    "Port",
    "as_expr",
    "describe_constraint",
    "numeric",
    "read_parameter",
    "to_plain",
]


class _Required:
    """Marker of a parameter without default (the user must give it)."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: Default of a parameter that must be given.
REQUIRED = _Required()

#: Constraint name -> (test on a float, phrase used in the error message); the core's table,
#: so a symbolic value's constraint is checked by the core when the symbol gets a number.
CONSTRAINTS = CORE_CONSTRAINTS

#: Parameter types: ``real`` (number or expression), ``input`` (an expression of model inputs;
#: a bare symbol is declared as an input), ``integer``, ``choice`` (one of ``choices``),
#: ``vector`` (a list of reals), ``name`` (an identifier, e.g. the name of a state).
TYPES = ("real", "input", "integer", "choice", "vector", "name")


@dataclass(frozen=True)
class Parameter:
    """A declared component parameter.

    Attributes
    ----------
    name : str
        Field name in Python and in netlists (``C_R``, ``rho``).
    description : str
        One line, lower case, used in errors and in the component reference.
    unit : str
        SI unit (``"m^3/s"``; ``"1"`` for dimensionless, ``""`` for non-numeric parameters).
    default : object
        :data:`REQUIRED`, ``None`` (optional: absent unless given) or a default value.
    constraint : str or None
        A key of :data:`CONSTRAINTS`; checked for numeric values (every entry of a vector).
    type : str
        One of :data:`TYPES`.
    choices : tuple of str
        Allowed values of a ``choice`` parameter.
    min_length : int
        Minimum number of entries of a ``vector``.
    maximum : float or None
        Largest accepted numeric value (bounds the work a value can cause, e.g. the number of
        sections of a line).
    """

    name: str
    description: str
    unit: str = "1"
    default: object = REQUIRED
    constraint: str | None = None
    type: str = "real"
    choices: tuple[str, ...] = field(default=())
    min_length: int = 1
    maximum: float | None = None

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"parameter {self.name!r}: unknown type {self.type!r}")
        if self.constraint is not None and self.constraint not in CONSTRAINTS:
            raise ValueError(f"parameter {self.name!r}: unknown constraint {self.constraint!r}")

    @property
    def required(self) -> bool:
        """True if the parameter has no default."""
        return self.default is REQUIRED

    @property
    def label(self) -> str:
        """``'name' (description [unit])`` for error messages."""
        unit = f" [{self.unit}]" if self.unit and self.unit != "1" else ""
        return f"{self.name!r} ({self.description}{unit})"


@dataclass(frozen=True)
class Port:
    """A named terminal of a component: a node in a domain.

    Attributes
    ----------
    name : str
        Port name (``"a"``, ``"P"``, ``"rod"``).
    domain : str
        ``"hydraulic"``, ``"translational"``, ``"rotational"`` or ``"electrical"``.
    description : str
    default : str or None
        Node used when the port is not given (``"ground"`` for a cylinder's frame), or ``None``
        if the port must be connected explicitly.
    """

    name: str
    domain: str
    description: str = ""
    default: str | None = None


def describe_constraint(p: Parameter) -> str:
    """Short text of a parameter's constraint for the reference tables (``> 0``)."""
    return {"positive": "> 0", "nonnegative": ">= 0", "nonzero": "!= 0",
            "fraction": "in (0, 1]", None: ""}[p.constraint]


def _real(raw: object, unit: str | None = None) -> tuple[sp.Expr | None, str | None]:
    if isinstance(raw, bool):
        return None, f"must be a number or an expression, got {raw!r}"
    try:
        e = parse_value(raw, unit=unit)
    except ValueProblem as exc:
        return None, str(exc)
    if e.free_symbols & {ACROSS, THROUGH}:
        return None, ("cannot use 'across'/'through' (a parameter is not an element law), "
                      f"got {raw!r}")
    return e, None


def _check_number(p: Parameter, e: sp.Expr) -> str | None:
    if not e.is_number:
        return None
    v = float(e)
    if p.maximum is not None and v > p.maximum:
        return f"must be at most {p.maximum:g}, got {v!r}"
    if p.constraint is None:
        return None
    test, phrase = CONSTRAINTS[p.constraint]
    return None if test(v) else f"{phrase}, got {v!r}"


def read_parameter(p: Parameter, raw: object) -> tuple[object, list[str]]:
    """Read the value ``raw`` given for ``p``.

    Returns
    -------
    value, problems
        The value (a sympy expression for ``real``/``input``, a tuple of them for ``vector``,
        ``int``/``str`` otherwise) and the list of problems (phrases without the parameter name).
    """
    if p.type in ("real", "input"):
        e, err = _real(raw, p.unit or None)
        if err:
            return None, [err]
        err = _check_number(p, e)
        return e, [err] if err else []
    if p.type == "integer":
        if isinstance(raw, bool) or not isinstance(raw, numbers.Integral):
            return None, [f"must be an integer, got {raw!r}"]
        err = _check_number(p, sp.Integer(raw))
        return int(raw), [err] if err else []
    if p.type == "choice":
        if raw not in p.choices:
            return None, [f"must be one of {', '.join(map(repr, p.choices))}, got {raw!r}"]
        return raw, []
    if p.type == "name":
        if not isinstance(raw, str) or not raw.isidentifier():
            return None, [f"must be an identifier (letters, digits, '_'), got {raw!r}"]
        return raw, []
    # vector
    if isinstance(raw, str | bytes) or not hasattr(raw, "__iter__"):
        return None, [f"must be a list of numbers or expressions, got {raw!r}"]
    items = list(raw)
    problems = []
    if len(items) < p.min_length:
        problems.append(f"needs at least {p.min_length} entries, got {len(items)}")
    out = []
    for k, r in enumerate(items):
        e, err = _real(r, p.unit or None)
        err = err or (_check_number(p, e) if e is not None else None)
        if err:
            problems.append(f"entry {k}: {err}")
        out.append(e)
    return (tuple(out) if not problems else None), problems


def to_plain(value: object) -> object:
    """A netlist (TOML) form of a parameter value: int, float, str or list of those."""
    if isinstance(value, tuple | list):
        return [to_plain(v) for v in value]
    if isinstance(value, sp.Basic):
        if value.is_Integer:
            return int(value)
        if value.is_Number:
            return float(value)
        return str(value)
    return value


def as_expr(value: object) -> sp.Expr:
    """An already-read parameter value (or arithmetic on such values) as a sympy expression.

    Numbers become sympy numbers; text is refused: it must go through the safe parser first
    (:func:`read_parameter`).

    Examples
    --------
    >>> as_expr(2.5) - as_expr(sp.Symbol("F_c"))
    2.5 - F_c
    """
    if isinstance(value, sp.Basic):
        return value
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return sp.Integer(value)
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return sp.Float(value)
    raise TypeError(f"expected a parsed value (a number or a sympy expression), got "
                    f"{type(value).__name__}: parse text with read_parameter first")


def numeric(expr: object) -> sp.Expr:
    """``expr`` evaluated to a float when it has no free symbols (so a derived value such as
    ``128 mu L/(pi d^4)`` of numbers prints as a number, not with a symbolic ``pi``);
    expressions with symbols are returned unchanged.

    Examples
    --------
    >>> numeric(sp.pi / 4)
    0.785398163397448
    >>> numeric(sp.pi * sp.Symbol("d") ** 2 / 4)
    pi*d**2/4
    """
    expr = as_expr(expr)
    return expr.evalf() if expr.is_number else expr
