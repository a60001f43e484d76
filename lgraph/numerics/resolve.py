"""Parameter values for :func:`~lgraph.numerics.compile`: every parameter given, each a
number (strings through the safe parser), range constraints met, and the numbers in the
equations representable in double precision; every problem collected, raised once."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import sympy as sp

from lgraph.constraints import violations
from lgraph.equations.state_equations import StateEquations
from lgraph.expressions.parser import ValueProblem, parse_number
from lgraph.numerics.errors import ParameterError

__all__ = ["out_of_range", "parameter_values", "resolve_parameters"]


def parameter_values(given: Mapping[str, Any]) -> tuple[dict[str, float], list[str]]:
    """The one check of parameter values, for every path that takes them (``compile``,
    ``NumericModel.with_parameters``, ``ClosedLoop.compile``, netlists, prebuilt systems,
    sweeps): each value a finite number, a sympy number or a string read by the safe
    expression parser (``"1/10"``, ``"2*pi"``; a unit is read where the expected unit is
    known, before this check: ``--set``, netlist parameters, component parameters).

    Parameters
    ----------
    given : mapping
        Parameter name -> value.

    Returns
    -------
    values : dict
        Name -> float, for the values that passed.
    problems : list of str
        One line per value that did not, naming the parameter.

    Examples
    --------
    >>> parameter_values({"R": "1/10", "C": 2e-6})
    ({'R': 0.1, 'C': 2e-06}, [])
    >>> for problem in parameter_values({"R": "x+", "C": float("nan")})[1]:
    ...     print(problem)
    parameter R = 'x+': cannot read 'x+': not a valid expression (invalid syntax)
    parameter C = nan: nan is not finite
    """
    values: dict[str, float] = {}
    problems: list[str] = []
    for n, v in given.items():
        try:
            values[n] = parse_number(v)
        except ValueProblem as exc:
            problems.append(f"parameter {n} = {_shown(v)}: {exc}")
    return values, problems


def resolve_parameters(
    eqs: StateEquations, parameters: Mapping | None, ignore_unknown: bool
) -> dict[str, float]:
    given: dict[str, Any] = {}
    for k, v in (parameters or {}).items():
        given[k.name if isinstance(k, sp.Symbol) else str(k)] = v
    names = [p.name for p in eqs.parameters]
    missing = [n for n in names if n not in given]
    unknown = sorted(set(given) - set(names))
    problems = []
    if missing:
        problems.append(
            f"parameters without a value in {eqs.name!r}: {', '.join(missing)}; give them with "
            f"compile(eqs, parameters={{{', '.join(repr(m) + ': ...' for m in missing[:3])}}})"
        )
    special = {s.name: f"a state of {eqs.name!r}" for s in eqs.state_symbols}
    special.update({u.name: f"an input of {eqs.name!r}" for u in eqs.inputs})
    special.update({d.name: "an input derivative" for d in eqs.input_derivatives.values()})
    special[eqs.time.name] = "time"
    for n in [u for u in unknown if u in special]:
        problems.append(f"{n!r} is {special[n]}, not a parameter; give inputs to simulate() "
                        "and initial states as x0")
    unknown = [u for u in unknown if u not in special]
    if unknown and not ignore_unknown:
        problems.append(
            f"not parameters of {eqs.name!r}: {', '.join(unknown)} (parameters are "
            f"{', '.join(names) or 'none'}); pass ignore_unknown=True to allow extra names"
        )
    values, bad = parameter_values({n: given[n] for n in names if n in given})
    problems += bad
    problems += violations(eqs.constraints, values)
    if problems:
        raise ParameterError(problems)
    return values


def out_of_range(eqs: StateEquations) -> list[str]:
    """Numbers in the equations that a double cannot hold (a product of tiny or huge
    parameter values): they would become 0 or infinity in the generated code."""
    out = []
    named = [(f"d{s.name}/dt", f) for s, f in zip(eqs.states, eqs.rhs, strict=True)]
    named += [(f"residual of block {b}", r) for b, blk in enumerate(eqs.algebraic)
              for r in blk.residuals]
    named += [(o.symbol.name, o.expr) for o in eqs.outputs]
    for name, e in named:
        for num in e.atoms(sp.Number):
            try:
                v = float(num)
            except (TypeError, ValueError, OverflowError):
                v = float("inf")
            if not math.isfinite(v) or (v == 0.0 and not num.is_zero):
                kind = "overflows" if not math.isfinite(v) else "underflows to 0"
                out.append(f"{name}: the number {sp.Float(num, 4)} {kind} in double precision "
                           "(a product of very large or very small parameter values); express "
                           "the parameters in other units so that the coefficients stay "
                           "between 1e-300 and 1e300")
                break
    return out


def _shown(v: object) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:60] + "..."
