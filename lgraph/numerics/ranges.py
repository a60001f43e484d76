"""Range constraints checked along a run (a chamber volume that must stay positive)."""

from __future__ import annotations

from collections.abc import Set
from typing import Any

import numpy as np

from lgraph.constraints import CONSTRAINTS
from lgraph.numerics.errors import RangeError

__all__ = ["check_constraints", "check_rows", "constraint_functions"]


def constraint_functions(spec, parameters: Set[str]) -> tuple[Any, ...]:
    """Constraints of ``spec``'s equations that depend on the run (states, inputs, time), each
    as ``(constraint, variable names, numpy function of them)``; built once per spec."""
    hit = spec.cache.get("constraints")
    if hit is None:
        import sympy as sp

        out = []
        for c in spec.equations.constraints:
            names = sorted(s.name for s in c.expr.free_symbols)
            if not names or set(names) <= parameters:
                continue  # constant: checked when the parameters were given
            args = [sp.Symbol(n) for n in names]
            out.append((c, names, sp.lambdify(args, c.expr.xreplace(
                {s: sp.Symbol(s.name) for s in c.expr.free_symbols}), "numpy")))
        hit = spec.cache.setdefault("constraints", tuple(out))
    return hit


def check_constraints(model, result) -> None:
    """Refuse a run along which a declared range constraint fails (a chamber volume that
    reaches zero), naming the element, the quantity and the first output time."""
    problems, owners, first = [], set(), None
    pvals = model.parameters
    for c, names, fn in model.run_constraints:
        if c.owner in owners:
            continue
        cols = []
        for n in names:
            if n == "t":
                cols.append(result.time)
            elif n in result:
                cols.append(result[n])
            elif n in pvals:
                cols.append(np.full(len(result.time), pvals[n]))
            else:
                break
        else:
            try:
                with np.errstate(all="ignore"):
                    vals = np.broadcast_to(np.asarray(fn(*cols), dtype=float),
                                           result.time.shape)
            except (NameError, TypeError, ValueError):  # a function numpy does not know
                continue
            test, phrase = CONSTRAINTS[c.kind]
            bad = _failing(vals, test)
            if bad:
                k = bad[0]
                owners.add(c.owner)
                t_k = float(result.time[k])
                first = t_k if first is None else min(first, t_k)
                problems.append(f"{c.what} {phrase}, but it is {vals[k]:.6g} at "
                                f"t = {result.time[k]:.6g} s (the first output time where it "
                                "fails); the run is refused from there on"
                                + (f"; {c.hint}" if c.hint else ""))
    if problems:
        raise RangeError(problems, time=first)


class _Rows:
    """States on some output times, looked up by name as a result is (for
    :func:`check_constraints`)."""

    def __init__(self, t, Y, names):
        self.time = np.asarray(t, dtype=float)
        self._cols = dict(zip(names, Y.T, strict=False))

    def __contains__(self, name) -> bool:
        return name in self._cols

    def __getitem__(self, name):
        return self._cols[name]


def check_rows(model, t, Y, names) -> None:
    """:func:`check_constraints` on the states ``Y`` (one row per time of ``t``, one column
    per name of ``names``) of a run that has not finished: the :class:`RangeError` of the
    constraints of states, parameters and time that fail there (the others need the
    result's other variables and are skipped).

    Examples
    --------
    >>> import lgraph, numpy as np
    >>> g = lgraph.LinearGraph("lag")
    >>> _ = g.add_through_source("Q", "hydraulic", ("ground", "a"), "Q_in")
    >>> _ = g.add_A("C", "hydraulic", ("a", "ground"), "C")
    >>> g.add_constraint("P_C", "positive", "pressure P_C", owner="C")
    >>> m = lgraph.compile(g.formulate(), {"C": 1.0})
    >>> try:
    ...     check_rows(m, [0.0, 1.0], np.array([[1.0], [-1.0]]), m.states)
    ... except RangeError as exc:
    ...     print(exc.time)
    1.0
    """
    check_constraints(model, _Rows(t, np.asarray(Y, dtype=float).reshape(len(t), -1), names))


def _failing(vals: np.ndarray, test) -> list[int]:
    """Indices where ``vals`` is not finite or fails ``test`` (applied to the whole array
    when it is a plain comparison, else value by value)."""
    finite = np.isfinite(vals)
    try:
        with np.errstate(all="ignore"):
            ok = np.asarray(test(vals))
    except (TypeError, ValueError):  # a chained comparison: not for arrays
        ok = None
    if ok is None or ok.shape != vals.shape or ok.dtype != bool:
        return [k for k, v in enumerate(vals) if not (finite[k] and test(float(v)))]
    return np.flatnonzero(~(finite & ok)).tolist()
