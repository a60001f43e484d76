"""Generated derivative functions of a compiled model (for linearisation and trim).

``derivative_code(spec, key)`` generates, once per compiled equations, a function
``_d_<key>(t, x, u, W)`` that solves the algebraic blocks (warm-started from ``W``, like the
right-hand side) and returns a matrix of derivatives through them (implicit-function
derivatives of the blocks included):

``"lin"``
    ``d[x'; y] / d[x, u, u']`` of the right-hand side and every output.
``"linz"``
    ``dz / d[x, u, u']`` of the algebraic unknowns.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from lgraph.numerics.codegen import CodeModule, Hoister, Newton

__all__ = ["KINDS", "derivative_code"]


def _lin(sy) -> tuple[list, list]:
    return ([*sy["real"].rhs, *(o.expr for o in sy["real"].outputs)],
            [*sy["x"], *sy["u"], *sy["ud"]])


def _linz(sy) -> tuple[list, list]:
    return list(sy["z"]), [*sy["x"], *sy["u"], *sy["ud"]]


#: what each key differentiates: ``(targets, variables)`` from the spec's symbol table
KINDS = {"lin": _lin, "linz": _linz}


def derivative_code(spec, key: str) -> tuple[Any, tuple[str, ...]]:
    """``(code object, names of its hoisted constants)`` of ``_d_<key>`` and
    ``_prepare_d_<key>(p)`` (the constants from the parameter vector); cached on the spec."""
    hit = spec.cache.get(key)
    if hit is not None:
        return hit
    from lgraph.numerics.symbolic import implicit_derivative
    from lgraph.numerics.symbolic import residual_scale as _scale

    name = f"_d_{key}"
    sy = spec.symbols
    num = sy["real"]
    hoister = Hoister(sy["p"], spec.namer)
    mod = CodeModule(spec.namer, hoister, layout=spec.warm_layout)
    newton, earlier = [], []
    for b, blk in enumerate(num.algebraic):
        newton.append(Newton(b, list(blk.unknowns), list(blk.residuals),
                             [[sp.diff(r, z) for z in blk.unknowns] for r in blk.residuals],
                             [_scale(r) for r in blk.residuals], list(earlier)))
        earlier += list(blk.unknowns)
    blocks = [(blk.unknowns, blk.residuals) for blk in num.algebraic]
    tg, vs = KINDS[key](sy)
    steps, rows = implicit_derivative(blocks, list(tg), list(vs))
    mod.add_function(name, "t, x, u, W", sy["prologue"], [*newton, *steps],
                     [e for r in rows for e in r], shape=(len(tg), len(vs)))
    mod.add_prepare(sy["p"], name=f"_prepare{name}")
    code = compile(mod.source(), f"<lgraph generated: {key}>", "exec")
    hit = (code, tuple(spec.namer.names[s] for s, _ in hoister.constants))
    return spec.cache.setdefault(key, hit)
