"""Controllers a prebuilt system declares: control laws as sympy expressions, ready for export.

A :class:`~lgraph.io.prebuilt.PrebuiltSystem` lists its controllers in ``controllers`` (name
-> :class:`Controller`); ``lgraph export c SYSTEM`` writes each one as C99
(:func:`lgraph.export.export_c`). A controller builds its :class:`ControllerLaw` from the
system's settings (``--set``), so the law's model numbers follow the settings.

Examples
--------
>>> import sympy as sp
>>> K_F, F_d, F_s = sp.symbols("K_F F_d F_s")
>>> law = ControllerLaw(
...     "first-order force law", outputs=(LawVariable("i", "A", "valve current",
...                                                    expression=K_F * (F_d - F_s)),),
...     inputs=(LawVariable("F_d", "N", "desired force"), LawVariable("F_s", "N", "load cell")),
...     parameters=(LawVariable("K_F", "1/s", "force gain", default=100.0),))
>>> law.check()
>>> [v.name for v in law.inputs]
['F_d', 'F_s']
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import sympy as sp

from lgraph.errors import LGraphError

__all__ = ["Controller", "ControllerError", "ControllerLaw", "LawVariable"]


class ControllerError(LGraphError):
    """A controller law that is not complete (every problem at once)."""


@dataclass(frozen=True)
class LawVariable:
    """One input, parameter or output of a control law.

    Attributes
    ----------
    name : str
        lgraph's name (``P_1``, ``K_F``).
    unit : str
        SI unit (``"Pa"``, ``"1"`` for none).
    description : str
    default : float or None
        A parameter's default value (SI).
    expression : sympy.Expr or None
        An output's law, in the symbols of the inputs and parameters (by name).
    """

    name: str
    unit: str
    description: str
    default: float | None = None
    expression: Any = None


@dataclass(frozen=True)
class ControllerLaw:
    """A control law: outputs as expressions of inputs and parameters.

    Attributes
    ----------
    description : str
        The law and where it comes from (shown in the exported header).
    outputs, inputs, parameters : tuple of LawVariable
    """

    description: str
    outputs: tuple[LawVariable, ...]
    inputs: tuple[LawVariable, ...] = ()
    parameters: tuple[LawVariable, ...] = ()

    def check(self) -> None:
        """Every output has an expression in the declared names only; every parameter has a
        finite default; no name twice.

        Raises
        ------
        ControllerError
            Listing every problem.
        """
        problems = []
        declared = [v.name for v in (*self.inputs, *self.parameters)]
        names = [*declared, *(v.name for v in self.outputs)]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            problems.append(f"names declared more than once: {', '.join(twice)}")
        if not self.outputs:
            problems.append("a law needs at least one output")
        for p in self.parameters:
            if p.default is None or not math.isfinite(float(p.default)):
                problems.append(f"parameter {p.name!r} needs a finite default value")
        for o in self.outputs:
            if not isinstance(o.expression, sp.Expr):
                problems.append(f"output {o.name!r} needs a sympy expression")
                continue
            free = sorted({s.name for s in o.expression.free_symbols} - set(declared))
            if free:
                problems.append(f"output {o.name!r} uses undeclared names {', '.join(free)}; "
                                "declare them as inputs or parameters")
        if problems:
            raise ControllerError(problems)


@dataclass(frozen=True)
class Controller:
    """A controller a prebuilt system declares.

    Attributes
    ----------
    name : str
        What ``--controller`` takes.
    description : str
        One line.
    law : callable
        ``law(settings) -> ControllerLaw`` (the system's settings, ``--set`` applied).
    """

    name: str
    description: str
    law: Callable[[Mapping[str, float]], ControllerLaw]
