"""The derived servo as the paper comparison sees it: equations, extra quantities, values.

The land conductances are read from the element laws of the built graph (the flow of each
square-root land at a 1 Pa drop), the valve's inlet and outlet pressures from the element
variables around the bridge; nothing here restates a law.
"""

from __future__ import annotations

import sympy as sp

from lgraph.systems.servo.compare import ModelView
from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.plant import servo_graph, symbolic_equations

__all__ = ["model_views"]


def _lands(graph) -> dict[str, sp.Expr]:
    defs = {d.symbol: d.expr for d in graph.definitions}
    out = {}
    for k in (1, 2, 3, 4):
        el = graph.element(f"SV_R{k}")
        own = el.edges[0].across
        g = el.admittance.xreplace({own: sp.S.One})
        for _ in range(4):
            g = g.xreplace(defs)
        out[f"G_R{k}"] = g
    out["G_PA"], out["G_PB"] = out["G_R1"], out["G_R2"]  # R1 = P->A, R2 = P->B
    return out


def _ranges(p: ServoParameters) -> dict[str, tuple[float, float]]:
    ps, qn = p.P_s, p.Q_N
    return {"P_CL1": (0.9 * ps, ps), "Q_L1": (-qn, qn), "P_1": (0.1 * ps, 0.9 * ps),
            "P_2": (0.1 * ps, 0.9 * ps), "Q_L2": (-qn, qn), "P_CL2": (0.0, 0.1 * ps),
            "v_p": (-0.1, 0.1), "F_Ks": (-1e4, 1e4), "v_L": (-0.1, 0.1),
            "x_p": (0.1 * p.stroke, 0.9 * p.stroke), "i_sv": (-p.i_N, p.i_N),
            "P_s": (ps, ps)}


def model_views(params: ServoParameters | None = None, *,
                variant: str = "servo") -> dict[str, ModelView]:
    """``{"full": ..., "ideal": ...}``: the servo with lines and its controller's view.

    Parameters
    ----------
    params : ServoParameters, optional
        Values around which random points are drawn (nominal by default). A zero cross-port
        leakage is replaced by a small one, so that the leakage terms are tested too.
    variant : {"servo", "servo-constrained"}

    Examples
    --------
    >>> views = model_views()
    >>> sorted(views), views["ideal"].equations.order
    (['full', 'ideal'], 6)
    """
    p = params or ServoParameters()
    values = p.symbol_values()
    if not values["G_in"]:
        values["G_in"] = 1e-12
    out = {}
    for name, ideal in (("full", False), ("ideal", True)):
        eqs = symbolic_equations(variant, ideal_supply=ideal).expand()
        extra = _lands(servo_graph(variant, ideal_supply=ideal))
        if ideal:
            extra.update(P_p=sp.Symbol("P_s"), P_T=sp.S.Zero)
        else:  # node pressures: chamber pressure plus the drop of the land above / below it
            extra.update(P_p=eqs.output("P_1") + eqs.output("P_R1"),
                         P_T=eqs.output("P_2") - eqs.output("P_R3"))
        out[name] = ModelView(name, eqs, extra, values, _ranges(p))
    return out
