"""Pressure-controlled valves with smooth laws: check valve and pressure-relief valve."""

from __future__ import annotations

import sympy as sp

from lgraph import Kind, across
from lgraph.components.base import OnePort, Parameter, params
from lgraph.components.smooth import opening

__all__ = ["CheckValve", "PressureControlledValve", "ReliefValve"]

_G_UNIT = "m^3/(s Pa^0.5)"


class PressureControlledValve(OnePort):
    """Partial base: a poppet opened by its own pressure drop, with a smooth opening.

    ``Q = G f(dp) sqrt(r(dp)) + G_lk dp`` with the opening fraction
    ``f(dp) = (1 + tanh(4 (dp - p_crack)/p_open - 2))/2`` (2 % at ``p_crack``, 98 % at
    ``p_crack + p_open``), the smooth ramp ``r(dp) = (dp + sqrt(dp^2 + eps^2))/2`` with
    ``eps = p_open/20`` (so no reverse flow through the poppet and a finite slope at zero) and
    a laminar leakage ``G_lk``. Both terms increase with ``dp``, so the law is strictly
    monotone (a well-posed resistive law). Leaves name the cracking-pressure parameter.
    """

    domain = "hydraulic"
    element_kind = Kind.D
    example_nodes = ("a", "b")
    crack: str = "p_crack"

    @property
    def admittance(self):
        p_crack = getattr(self, self.crack)
        f = opening(across, p_crack, self.p_open)
        eps = self.p_open / 20
        q = self.G * f * sp.sqrt((across + sp.sqrt(across**2 + eps**2)) / 2)
        return q + self.G_lk * across if self.active("G_lk") else q

    def flow(self, dp: float) -> float:
        """Flow [m^3/s] at a pressure drop ``dp`` [Pa] (numeric parameters only)."""
        law = self.admittance
        symbolic = sorted(str(f) for f in law.free_symbols - {across})
        if symbolic:
            raise TypeError(f"{self.name}.flow() needs numeric parameters; {symbolic} are "
                            "symbolic")
        fn = self.__dict__.get("_flow_fn")
        if fn is None or fn[0] != law:  # the law is compiled once (parameters may change)
            fn = self.__dict__["_flow_fn"] = (law, sp.lambdify(across, law, "math"))
        return float(fn[1](dp))


def _common(G_lk_default: float) -> tuple[Parameter, ...]:
    return (
        Parameter("G", "conductance when fully open", _G_UNIT, constraint="positive"),
        Parameter("p_open", "pressure rise from cracking to fully open", "Pa",
                  constraint="positive"),
        Parameter("G_lk", "leakage conductance when closed", "m^3/(s Pa)",
                  default=G_lk_default, constraint="nonnegative"),
    )


class CheckValve(PressureControlledValve):
    """Check (non-return) valve with a smooth opening (D-type, admittance).

    Law
    ---
    ``Q = G f(dp) sqrt(r(dp)) + G_lk dp``, ``dp = P_a - P_b``, with the opening fraction
    ``f(dp) = (1 + tanh(4 (dp - p_crack)/p_open - 2))/2``: closed (2 %) at the cracking
    pressure ``p_crack``, fully open (98 %) at ``p_crack + p_open``, where the flow is the
    turbulent ``G sqrt(dp)``. ``r(dp) = (dp + sqrt(dp^2 + (p_open/20)^2))/2`` is a smooth ramp:
    no reverse flow through the poppet, only the laminar leakage ``G_lk``. Analytic and
    strictly increasing everywhere (finite slope at zero drop, no regularisation needed).

    Sign convention
    ---------------
    Free flow from ``a`` to ``b`` (``P_a > P_b + p_crack``); blocks ``b`` to ``a``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import CheckValve
    >>> v = CheckValve("CV", ("a", "b"), G=1e-7, p_crack=1e5, p_open=2e5)
    >>> v.flow(-50e5) < 1e-9 < v.flow(50e5)
    True
    """

    kind = "hydraulic.CheckValve"
    parameters = (
        Parameter("p_crack", "cracking pressure", "Pa", default=0.0, constraint="nonnegative"),
        *_common(1.0e-14),
    )
    example_values = params(G=1.0e-7, p_crack=1.0e5, p_open=2.0e5)


class ReliefValve(PressureControlledValve):
    """Pressure-relief valve (direct operated), smooth law (D-type, admittance).

    Law
    ---
    ``Q = G f(dp) sqrt(r(dp)) + G_lk dp``, ``dp = P_a - P_b``, with
    ``f(dp) = (1 + tanh(4 (dp - p_set)/p_open - 2))/2``: the valve cracks at ``p_set``
    (2 % open) and is fully open (98 %) at ``p_set + p_open`` (the override pressure), where
    the flow is ``G sqrt(dp)``; ``r`` is the smooth ramp of
    :class:`~lgraph.components.hydraulic.CheckValve`. Below the setting only the leakage ``G_lk dp``
    passes. Strictly increasing in ``dp``.

    Sign convention
    ---------------
    Relieves from ``a`` (the protected line) to ``b`` (tank) when ``P_a - P_b`` exceeds
    ``p_set``; blocks reverse flow.

    Examples
    --------
    >>> from lgraph.components.hydraulic import ReliefValve
    >>> v = ReliefValve("RV", ("p", "ground"), G=2e-7, p_set=100e5, p_open=10e5)
    >>> v.flow(90e5) < 1e-6 < v.flow(115e5)
    True
    """

    kind = "hydraulic.ReliefValve"
    crack = "p_set"
    parameters = (
        Parameter("p_set", "cracking (set) pressure", "Pa", constraint="positive"),
        *_common(1.0e-14),
    )
    example_nodes = ("p", "ground")
    example_values = params(G=2.0e-7, p_set=1.0e7, p_open=1.0e6)
