"""Range constraints on values: checked wherever a value enters, not only on literals.

An element's value (a capacitance, a ratio) or a component's parameter may be a symbol whose
number comes later: from a netlist's ``[parameters]``, from ``StateEquations.subs`` or from
``compile(..., parameters=...)`` and ``simulate(..., parameters=...)``. A
:class:`Constraint` says what the quantity must satisfy and who asked; it travels from the
graph to the state equations, and every place a number is given checks the constraints whose
quantity it makes numeric. The core knows the mathematical kinds of constraint only; which
quantity needs which is declared by the element kinds (a capacitance is positive) and by the
components (a line length is positive).

Examples
--------
>>> import sympy as sp
>>> c = Constraint(sp.Symbol("C"), "positive", "element 'C1': capacitance")
>>> violations([c], {"C": -1e-6})
["element 'C1': capacitance must be positive, got C = -1e-06"]
>>> violations([c], {"C": 2e-6})
[]
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import sympy as sp

__all__ = ["CONSTRAINTS", "Constraint", "violations"]

#: Constraint name -> (test on a float, phrase used in the error message).
CONSTRAINTS = {
    "positive": (lambda v: v > 0, "must be positive"),
    "nonnegative": (lambda v: v >= 0, "must be zero or positive"),
    "nonzero": (lambda v: v != 0, "must not be zero"),
    "fraction": (lambda v: 0 < v <= 1, "must be in (0, 1]"),
}


@dataclass(frozen=True)
class Constraint:
    """A quantity that must satisfy a range constraint once its symbols have numbers.

    Attributes
    ----------
    expr : sympy.Expr
        The quantity (a symbol or an expression of parameters).
    kind : str
        A key of :data:`CONSTRAINTS`.
    what : str
        Who asks and for what, used at the start of the message
        (``"element 'C1': capacitance"``).
    owner : str
        Name of the element the constraint belongs to (removed with it).
    hint : str
        How to fix a violation, appended to the message.
    """

    expr: sp.Expr
    kind: str
    what: str
    owner: str = ""
    hint: str = ""

    def __post_init__(self):
        if self.kind not in CONSTRAINTS:
            raise ValueError(f"unknown constraint {self.kind!r}; use one of "
                             f"{', '.join(CONSTRAINTS)}")

    def check(self, values: Mapping[str, float] | None = None) -> str | None:
        """The problem (a message) if the quantity is numeric after substituting ``values``
        (by symbol name) and violates the constraint; ``None`` otherwise."""
        e = self.expr
        given = ""
        plain = values.get(e.name) if values and e.is_Symbol else None
        if isinstance(plain, float):  # one symbol given a float: no substitution needed
            return self._judge(float(plain), f"{e} = {plain!r}")
        if values:
            rep = {s: values[s.name] for s in e.free_symbols if s.name in values}
            if not rep:
                return None
            given = ", ".join(f"{s} = {v!r}" for s, v in sorted(rep.items(), key=str))
            e = e.xreplace({s: sp.Float(v) if isinstance(v, float) else v
                            for s, v in rep.items()})
        if not e.is_number:
            return None
        try:
            v = float(e)
        except (TypeError, ValueError, OverflowError):
            return f"{self.what} is not a real number ({given or e})"
        return self._judge(v, given)

    def _judge(self, v: float, given: str) -> str | None:
        """The problem with the value ``v`` of the quantity (``given``: the substitution
        that gave it, for the message), or ``None``."""
        if not math.isfinite(v):
            return f"{self.what} must be finite, got {given or v}"
        test, phrase = CONSTRAINTS[self.kind]
        if test(v):
            return None
        if not given:
            shown = repr(v)
        else:
            shown = given if self.expr.is_Symbol else f"{given} (so {self.expr} = {v!r})"
        return f"{self.what} {phrase}, got {shown}{'; ' + self.hint if self.hint else ''}"


def violations(constraints: Iterable[Constraint],
               values: Mapping[str, float] | None = None) -> list[str]:
    """Messages of every constraint violated once ``values`` (by name) are substituted."""
    out = []
    for c in constraints:
        msg = c.check(values)
        if msg is not None and msg not in out:
            out.append(msg)
    return out
