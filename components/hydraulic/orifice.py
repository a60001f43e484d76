"""Turbulent orifices: fixed, and modulated by an input (linear, polynomial, table)."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import sympy as sp

from lgraph import Kind, across, through
from lgraph.components.base import OnePort, Parameter, params
from lgraph.components.parameters import as_expr
from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt, signed_square

__all__ = ["LinearOrifice", "ModulatedOrifice", "Orifice", "PolynomialOrifice", "TableOrifice",
           "VariableOrifice"]

_G_UNIT = "m^3/(s Pa^0.5)"
_P_TR = Parameter("p_tr", "transition pressure of an explicitly regularised law (absent: exact "
                  "law; the numeric layer regularises it when compiling)", "Pa", default=None,
                  constraint="positive")


def _root(G, dp, p_tr):
    return G * (signed_sqrt(dp) if p_tr is None else reg_signed_sqrt(dp, p_tr))


class Orifice(OnePort):
    """Fixed turbulent orifice (sharp-edged, D-type), paper Eqs. (1)-(2).

    Law
    ---
    ``P_a - P_b = C_R Q |Q|`` (impedance), equivalently ``Q = G sign(dp) sqrt(|dp|)`` with
    ``G = C_R^(-1/2)`` [m^3/(s Pa^0.5)] (admittance); both forms are given to the graph. Give
    ``C_R`` [Pa s^2/m^6] directly or the discharge coefficient, area and density:
    ``C_R = rho/(2 C_d^2 A^2)``, i.e. ``Q = C_d A sqrt(2 dp/rho)``.

    The exact law has an infinite slope ``dQ/d dp`` at zero drop. It is kept for symbolic work;
    :func:`lgraph.numerics.compile` regularises it by default (a laminar band of
    ``lgraph.numerics.DEFAULT_TRANSITION`` Pa). Give ``p_tr`` to put the regularised law
    ``Q = G reg_signed_sqrt(dp, p_tr)`` (exact above ``p_tr``, C2 odd quintic below) in the
    equations themselves; the impedance form is then omitted.

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b`` when ``P_a > P_b`` and reverses with the drop.

    Examples
    --------
    >>> from lgraph.components.hydraulic import Orifice
    >>> R = Orifice("R1", ("a", "b"), C_d=0.61, A=5.8e-6, rho=870.0)
    >>> q = R.flow(35e5)          # at 35 bar, in m^3/s
    >>> round(q * 60e3, 1)        # l/min
    19.0
    >>> Orifice("R2", ("a", "b"), C_R=3.49e13).law
    34900000000000.0*signed_square(through)
    """

    kind = "hydraulic.Orifice"
    domain = "hydraulic"
    element_kind = Kind.D
    parameters = (
        Parameter("C_R", "turbulent resistance coefficient", "Pa s^2/m^6", default=None,
                  constraint="positive"),
        Parameter("C_d", "discharge coefficient", "1", default=None, constraint="fraction"),
        Parameter("A", "orifice area", "m^2", default=None, constraint="positive"),
        Parameter("rho", "fluid density", "kg/m^3", default=None, constraint="positive"),
        _P_TR,
    )
    alternatives = ((("C_R",), ("C_d", "A", "rho")),)
    example_nodes = ("a", "b")
    example_values = params(C_d=0.61, A=5.8e-6, rho=870.0)

    @property
    def resistance_coefficient(self) -> sp.Expr:
        """``C_R`` [Pa s^2/m^6] (given, or ``rho/(2 C_d^2 A^2)``)."""
        if self.given("C_R"):
            return self.C_R
        return self.rho / (2 * self.C_d**2 * self.A**2)

    @property
    def conductance(self) -> sp.Expr:
        """``G = C_R^(-1/2)`` [m^3/(s Pa^0.5)]."""
        if self.given("C_R"):
            return 1 / sp.sqrt(self.C_R)
        return self.C_d * self.A * sp.sqrt(2 / self.rho)

    @property
    def law(self):
        if self.p_tr is not None:
            return None
        return self.resistance_coefficient * signed_square(through)

    @property
    def admittance(self):
        return _root(self.conductance, across, self.p_tr)

    def flow(self, dp: float) -> float:
        """Flow [m^3/s] at a pressure drop ``dp`` [Pa] (numeric parameters only)."""
        return float(self.admittance.subs(across, dp))


class ModulatedOrifice(OnePort):
    """Partial base of orifices modulated by an input ``u``: leaves define
    :attr:`conductance` ``G(u)``; the law is ``Q = G(u) sign(dp) sqrt(|dp|)``."""

    domain = "hydraulic"
    element_kind = Kind.D
    example_nodes = ("p", "a")

    @property
    def conductance(self) -> sp.Expr:  # pragma: no cover - abstract
        """``G(u)`` [m^3/(s Pa^0.5)]."""
        raise NotImplementedError

    @property
    def admittance(self):
        return _root(self.conductance, across, self.p_tr)

    def flow(self, dp: float, u: float) -> float:
        """Flow [m^3/s] at drop ``dp`` [Pa] and input value ``u`` (numeric parameters only)."""
        if self.u is None:
            raise ValueError(f"{self.label}: flow() needs the modulating input u; this "
                             "orifice was made without it")
        e = self.admittance.subs(across, dp)
        return float(e.subs({s: u for s in as_expr(self.u).free_symbols}))


class VariableOrifice(ModulatedOrifice):
    """Turbulent orifice whose conductance is a given function of an input.

    Law
    ---
    ``Q = G(u) sign(dp) sqrt(|dp|)``, ``dp = P_a - P_b``, with ``G`` [m^3/(s Pa^0.5)] any
    expression of the modulating input ``u`` (a valve current, a spool position). Only the
    admittance form is given (its inverse ``dp = Q|Q|/G^2`` is singular where ``G = 0``). Keep
    ``G >= 0`` over the input range: a negative conductance is not physical. See ``p_tr`` in
    :class:`Orifice` for the regularisation.

    ``u`` may be left out when ``G`` is modulated by a symbol that is declared elsewhere
    (a macro's named conductance, a displacement state): nothing is then declared, or
    checked, for it.

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b`` when ``P_a > P_b``. A bare-symbol ``u`` is declared as a
    model input (unless it names a displacement state of the graph).

    Examples
    --------
    >>> from lgraph.components.hydraulic import VariableOrifice
    >>> VariableOrifice("R1", ("p", "a"), G="G_0 + K_m*i_sv", u="i_sv").admittance
    (G_0 + K_m*i_sv)*signed_sqrt(across)
    """

    kind = "hydraulic.VariableOrifice"
    parameters = (
        Parameter("G", "conductance as an expression of the input", _G_UNIT),
        Parameter("u", "modulating input (a symbol or expression; absent: declared "
                  "elsewhere)", "", default=None, type="input"),
        _P_TR,
    )
    example_values = params(G="G_0 + K_m*i_sv", u="i_sv")

    def check(self) -> list[str]:
        if self.u is not None and not (as_expr(self.u).free_symbols
                                       <= as_expr(self.G).free_symbols):
            return [f"conductance G = {self.G} does not depend on the input u = {self.u}"]
        return []

    @property
    def conductance(self) -> sp.Expr:
        """``G(u)`` [m^3/(s Pa^0.5)]."""
        return self.G


_U = Parameter("u", "modulating input (a symbol or expression)", "", type="input")


class LinearOrifice(ModulatedOrifice):
    """Orifice with a conductance linear in the input: the paper's Eq. (17).

    Law
    ---
    ``Q = G(u) sign(dp) sqrt(|dp|)`` with ``G(u) = G_0 + K u`` [m^3/(s Pa^0.5)]: ``G_0 =
    C_R,o^(-1/2)`` the conductance at null (the leakage of a closed land), ``K`` the gain
    (``K_m > 0`` for an opening land, ``-K_l`` for a closing one). Keep ``G(u) >= 0`` over the
    input range (a servovalve saturates the current; see
    :class:`~lgraph.components.hydraulic.Servovalve`).

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b`` when ``P_a > P_b``; ``K > 0`` opens the orifice for
    ``u > 0``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import LinearOrifice
    >>> R = LinearOrifice("R1", ("p", "a"), G_0=2.227e-9, K=4.176e-6, u="i_sv")
    >>> R.conductance
    4.176e-6*i_sv + 2.227e-9
    >>> round(R.flow(35e5, 0.04) * 60e3, 2)    # l/min at 35 bar and 40 mA
    19.0
    """

    kind = "hydraulic.LinearOrifice"
    parameters = (
        Parameter("G_0", "conductance at u = 0", _G_UNIT, constraint="nonnegative"),
        Parameter("K", "conductance gain dG/du", f"{_G_UNIT} per unit of u"),
        _U,
        _P_TR,
    )
    example_values = params(G_0=2.227e-9, K=4.176e-6, u="i_sv")

    @property
    def conductance(self):
        return self.G_0 + self.K * self.u


class PolynomialOrifice(ModulatedOrifice):
    """Orifice with a polynomial conductance, e.g. fitted to measured data (paper, [16-17]).

    Law
    ---
    ``Q = G(u) sign(dp) sqrt(|dp|)`` with ``G(u) = c_0 + c_1 u + ... + c_n u^n``
    [m^3/(s Pa^0.5)]. :meth:`fit` makes one from measured ``(u, G)`` pairs by least squares
    (measure ``G = Q/sqrt(dp)`` at several inputs). Keep ``G(u) >= 0`` over the input range.

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b`` when ``P_a > P_b``.

    Examples
    --------
    >>> from lgraph.components.hydraulic import PolynomialOrifice
    >>> u = [0.0, 0.01, 0.02, 0.03, 0.04]
    >>> G = [2.0e-9 + 4.0e-6 * x + 1.0e-5 * x**2 for x in u]
    >>> R = PolynomialOrifice.fit("R1", ("p", "a"), u=u, G=G, degree=2, input="i_sv")
    >>> [f"{c:.3g}" for c in R.to_netlist()["coefficients"]]
    ['2e-09', '4e-06', '1e-05']
    """

    kind = "hydraulic.PolynomialOrifice"
    parameters = (
        Parameter("coefficients", "polynomial coefficients c_0, c_1, ... (lowest power first)",
                  f"{_G_UNIT} per unit of u^k", type="vector"),
        _U,
        _P_TR,
    )
    example_values = params(coefficients=[2.227e-9, 4.176e-6, 1.0e-5], u="i_sv")

    @property
    def conductance(self):
        return sum((c * self.u**k for k, c in enumerate(self.coefficients)), sp.S.Zero)

    @classmethod
    def fit(cls, name: str, nodes, *, u: Sequence[float], G: Sequence[float], degree: int,
            input: str = "u", p_tr: float | None = None) -> PolynomialOrifice:
        """Least-squares polynomial fit of measured conductances ``G`` [m^3/(s Pa^0.5)] at
        inputs ``u`` (``numpy.polynomial.polynomial.polyfit``)."""
        import numpy as np  # here, not at the top: importing a component stays numpy-free

        uu, gg = np.asarray(u, dtype=float), np.asarray(G, dtype=float)
        if uu.shape != gg.shape or uu.size <= degree:
            raise ValueError(f"{cls.kind} {name!r}: need more than degree = {degree} points "
                             f"and as many u as G values, got {uu.size} and {gg.size}")
        coeffs = np.polynomial.polynomial.polyfit(uu, gg, degree)
        return cls(name, nodes, coefficients=[float(c) for c in coeffs], u=input, p_tr=p_tr)


class TableOrifice(ModulatedOrifice):
    """Orifice with a tabulated conductance, interpolated linearly.

    Law
    ---
    ``Q = G(u) sign(dp) sqrt(|dp|)`` with ``G(u)`` [m^3/(s Pa^0.5)] the piecewise-linear
    interpolation of the table ``(u_points, G_points)``, held constant beyond its ends
    (a sympy ``Piecewise``; continuous, kinks at the points).

    Sign convention
    ---------------
    ``Q`` flows from ``a`` to ``b`` when ``P_a > P_b``. ``u_points`` must increase strictly.

    Examples
    --------
    >>> from lgraph.components.hydraulic import TableOrifice
    >>> R = TableOrifice("R1", ("p", "a"), u_points=[0, 0.04], G_points=[2e-9, 1.69e-7],
    ...                  u="i_sv")
    >>> float(R.conductance.subs("i_sv", 0.02))
    8.55e-08
    """

    kind = "hydraulic.TableOrifice"
    parameters = (
        Parameter("u_points", "input values, strictly increasing", "unit of u", type="vector",
                  min_length=2),
        Parameter("G_points", "conductances at u_points", _G_UNIT, type="vector", min_length=2,
                  constraint="nonnegative"),
        _U,
        _P_TR,
    )
    example_values = params(u_points=[-0.04, 0.0, 0.04], G_points=[1.1e-9, 2.227e-9, 1.69e-7],
                      u="i_sv")

    def check(self) -> list[str]:
        us, gs = self.u_points, self.G_points
        out = []
        if len(us) != len(gs):
            out.append(f"u_points and G_points need the same length, got {len(us)} and "
                       f"{len(gs)}")
        if all(x.is_number for x in us) and any(
            not float(b) > float(a) for a, b in pairwise(us)
        ):
            out.append(f"parameter 'u_points' must increase strictly, got {list(map(float, us))}")
        return out

    @property
    def conductance(self):
        us, gs, u = self.u_points, self.G_points, self.u
        pieces = [(gs[0], u < us[0])]
        for k in range(len(us) - 1):
            slope = (gs[k + 1] - gs[k]) / (us[k + 1] - us[k])
            pieces.append((gs[k] + slope * (u - us[k]), u < us[k + 1]))
        pieces.append((gs[-1], True))
        return sp.Piecewise(*pieces)
