"""A derived model as the paper comparison sees it, and random points of it."""

from __future__ import annotations

import hashlib
import random
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from lgraph.systems.servo.reading import NotComparable

__all__ = ["ModelView"]


@dataclass
class ModelView:
    """A derived model as the comparison sees it.

    Attributes
    ----------
    name : str
        ``"full"`` or ``"ideal"`` (supply and return ideal, lines removed).
    equations : lgraph.StateEquations
        Symbolic, with the paper's names.
    extra : mapping
        Model quantities that are not element variables: land conductances ``G_R1`` ...
        ``G_R4``, ``G_PA``, ``G_PB`` as functions of ``i_sv``, node pressures ``P_p``, ``P_T``.
    values : mapping
        A numeric value for every parameter (random points scatter around them).
    ranges : mapping
        Name -> (low, high) for the random states and inputs.
    """

    name: str
    equations: Any
    extra: Mapping[str, sp.Expr]
    values: Mapping[str, float]
    ranges: Mapping[str, tuple[float, float]]
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ content
    def fingerprint(self) -> str:
        """A hash of what the comparison sees: every expression of the equations (``srepr``),
        the extra quantities, the values and the ranges (a key for caching what is derived
        from this view)."""
        if "fingerprint" not in self._cache:
            eqs = self.equations
            h = hashlib.sha256(self.name.encode())
            h.update(sp.srepr((eqs.state_symbols, eqs.inputs, eqs.parameters,
                               eqs.algebraic_symbols, eqs.expressions())).encode())
            h.update(sp.srepr(tuple(sorted(self.extra.items()))).encode())
            h.update(repr((sorted(self.values.items()), sorted(self.ranges.items()))).encode())
            self._cache["fingerprint"] = h.hexdigest()
        return self._cache["fingerprint"]

    # ------------------------------------------------------------------ symbols
    def symbols(self) -> dict[str, sp.Expr]:
        """Model name -> expression in states, algebraic unknowns, inputs and parameters."""
        if "symbols" not in self._cache:
            eqs = self.equations
            out: dict[str, sp.Expr] = {o.symbol.name: o.expr for o in eqs.outputs}
            for s in (*eqs.state_symbols, *eqs.algebraic_symbols, *eqs.inputs, *eqs.parameters):
                out[s.name] = s
            out.update(self.extra)
            self._cache["symbols"] = out
        return self._cache["symbols"]

    def derivative(self, expr: sp.Expr) -> sp.Expr:
        """Time derivative along the state equations (``expr`` free of algebraic unknowns)."""
        eqs = self.equations
        z = set(eqs.algebraic_symbols)
        if expr.free_symbols & z:
            raise NotComparable(f"{expr} depends on algebraic unknowns; its derivative is not "
                                 "a state equation")
        return sum((sp.diff(expr, s) * f for s, f in zip(eqs.state_symbols, eqs.rhs,
                                                          strict=True)), sp.S.Zero)

    # ------------------------------------------------------------------ points
    def points(self, n: int, *, branch: tuple[float, float] | None, seed: int,
               keep: Mapping[str, float] = ()) -> list[dict[sp.Symbol, float]]:
        """``n`` random points: states, inputs, parameters, with algebraic unknowns solved."""
        from scipy.optimize import brentq, fsolve

        key = ("points", n, branch, seed, tuple(sorted(keep.items())))
        if key in self._cache:
            return self._cache[key]
        rng = random.Random(seed)
        eqs = self.equations
        pts = []
        while len(pts) < n:
            p: dict[sp.Symbol, float] = {}
            for s in eqs.parameters:
                v = self.values[s.name]
                p[s] = keep.get(s.name, v * rng.uniform(0.7, 1.3) if v else
                                rng.uniform(0.5, 1.5) * self.ranges.get(s.name, (0, 1))[1])
            for s in (*eqs.state_symbols, *eqs.inputs):
                lo, hi = self.ranges[s.name]
                if s.name == "i_sv" and branch is not None:
                    lo, hi = branch
                p[s] = rng.uniform(lo, hi)
            ok = True
            for b, (args, fn) in zip(eqs.algebraic, self._residuals(), strict=True):
                known = [p[a] for a in args]
                if len(b.unknowns) == 1:
                    def f(z, known=known, fn=fn):
                        return fn(z, *known)[0]
                    lo, hi = -1.0, 1.0
                    for _ in range(80):
                        if np.sign(f(lo)) != np.sign(f(hi)):
                            break
                        lo, hi = 2 * lo, 2 * hi
                    else:
                        ok = False
                        break
                    p[b.unknowns[0]] = brentq(f, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=500)
                else:  # pragma: no cover - the servo's blocks are scalar
                    sol = fsolve(lambda v, known=known, fn=fn: fn(*v, *known), [0.0] * b.size)
                    p.update(dict(zip(b.unknowns, sol, strict=True)))
            if ok:
                pts.append(p)
        self._cache[key] = pts
        return pts


    def _residuals(self):
        """Per algebraic block: (other symbols, ``f(unknowns..., others...)``), made once."""
        if "residuals" not in self._cache:
            out = []
            for b in self.equations.algebraic:
                others = sorted(set().union(*(r.free_symbols for r in b.residuals))
                                - set(b.unknowns), key=lambda x: x.name)
                out.append((others, sp.lambdify([*b.unknowns, *others], list(b.residuals),
                                                "numpy")))
            self._cache["residuals"] = out
        return self._cache["residuals"]
