"""Four-land servovalve: the paper's hydraulic Wheatstone bridge of modulated orifices."""

from __future__ import annotations

import math

import sympy as sp

from lgraph import parse_value
from lgraph.components.base import Macro, Parameter, Port, params
from lgraph.components.hydraulic.orifice import VariableOrifice
from lgraph.components.mechanical import Damper, ForceSource, Mass
from lgraph.components.parameters import as_expr
from lgraph.components.smooth import clip, ramp

__all__ = ["Servovalve"]

_G_UNIT = "m^3/(s Pa^0.5)"


class Servovalve(Macro):
    """Four-way, four-land servovalve as a bridge of current-modulated orifices (macro).

    Law
    ---
    Orifices (paper numbering, Eqs. 5, 16): ``R1 = P->A``, ``R2 = P->B``, ``R3 = B->T``,
    ``R4 = A->T``, each a :class:`VariableOrifice` ``Q = G sign(dp) sqrt(|dp|)``. With the
    spool signal ``s``
    (the saturated current ``clip(i, -i_max, i_max)``, or the spool position in current units
    when spool dynamics are on) the land conductances [m^3/(s Pa^0.5)] are

    - ``G_R1 = G_R3 = G_PA(s) = G_0 + K_m ramp(s) - K_l ramp(-s)``,
    - ``G_R2 = G_R4 = G_PB(s) = G_PA(-s) = G_0 + K_m ramp(-s) - K_l ramp(s)``,

    i.e. the paper's Eq. (17): for ``s > 0`` ``G_PA = K_m s + G_0`` (opening, main path) and
    ``G_PB = -K_l s + G_0`` (closing towards leakage), roles swapped for ``s < 0``
    (``C_R2(i) = C_R1(-i)``, Eq. 5). ``G_0 = C_R,o^(-1/2)`` is the null conductance, so the
    null leakage (ports blocked) is ``2 G_0 sqrt(P_s/2)``. ``K_l i_max < G_0`` keeps every land
    open, so no clipping of G is needed. ``i_N`` [A] is the rated current; ``i_max`` defaults
    to it and the smoothing width ``i_eps`` to ``i_N/200``.

    Switching (``switching``): ``"smooth"`` (default) uses ``ramp(s) = s (1 + tanh(s/i_eps))/2``
    and a smooth ``clip``, analytic everywhere (exact to ``exp(-2|s|/i_eps)``);
    ``"piecewise"`` uses the exact ``Max``/``Min`` of Eq. (17) (kinked at ``s = 0`` and at
    ``±i_max``; compiled and simulated like any other law, the integrator takes more steps at
    the kinks). Either way the null pressure gain ``dP_L/di = P_s (K_m + K_l)/G_0`` holds on
    each side of null outside the smoothing band. Near null the two differ: a load held at
    rest needs a current of the order of the smoothing band, and the smooth form moves that
    holding current by a few percent (about 5 % for a G761-class valve holding 500 N); use
    ``"piecewise"`` where the valve must be the paper's Eq. (17) exactly.

    Spool dynamics (optional, ``f_n`` given): ``s'' + 2 zeta w s' + w^2 s = w^2 clip(i)``,
    ``w = 2 pi f_n``, modelled as a normalised translational
    :class:`~lgraph.components.mechanical.Mass` (1, in units of current) with a
    :class:`~lgraph.components.mechanical.Damper` ``2 zeta w`` and a
    :class:`~lgraph.components.mechanical.ForceSource` ``w^2 (clip(i) - s)``; states
    ``v_<name>_spool``
    and the displacement ``<name>_xs`` (spool position in A, 1 A of position = the opening of
    1 A of steady current); the conductances then use ``clip(s)``. Without ``f_n`` the valve
    is static, as in the paper.

    Named intermediates (``intermediates = "named"``): the land conductances are kept as
    ``<name>_G_PA`` and ``<name>_G_PB`` [m^3/(s Pa^0.5)] and the four land flows as
    ``Q_<name>_R1`` ... ``Q_<name>_R4`` [m^3/s] in the derived equations (printed once,
    computed once; ``StateEquations.expand()`` gives the inlined form). The default
    ``"inline"`` writes the conductance functions into every law.

    Sign convention
    ---------------
    Positive current connects ``P`` to ``A`` and ``B`` to ``T`` (extends a cylinder whose head
    side is on ``A``). A bare-symbol current (default ``i_sv``) is declared as a model input.
    Internal elements ``<name>_R1`` ... ``<name>_R4`` (and ``<name>_spool``, ``<name>_damp``,
    ``<name>_drive`` with dynamics).

    Examples
    --------
    A MOOG G761-class valve from its datasheet (19 l/min at 70 bar, 0.5 l/min null leakage):

    >>> from lgraph.components.hydraulic import Servovalve
    >>> sv = Servovalve.from_datasheet("SV", {"P": "p", "T": "ground", "A": "a", "B": "b"},
    ...                                Q_N=19/60e3, dp_N=70e5, Q_lk=0.5/60e3, P_s=70e5,
    ...                                i_N=0.04)
    >>> [f"{float(v):.4g}" for v in (sv.G_0, sv.K_m, sv.K_l)]
    ['2.227e-09', '4.176e-06', '2.784e-08']
    >>> [el.name for el in sv.graph().elements]
    ['SV_R1', 'SV_R2', 'SV_R3', 'SV_R4']
    """

    kind = "hydraulic.Servovalve"
    ports = (Port("P", "hydraulic", "supply port"), Port("T", "hydraulic", "return (tank) port"),
             Port("A", "hydraulic", "load port A"), Port("B", "hydraulic", "load port B"))
    parameters = (
        Parameter("i", "valve current (a model input)", "A", default="i_sv", type="input"),
        Parameter("i_N", "rated current", "A", constraint="positive"),
        Parameter("G_0", "land conductance at null", _G_UNIT, constraint="positive"),
        Parameter("K_m", "opening (main path) land gain", f"{_G_UNIT}/A",
                  constraint="nonnegative"),
        Parameter("K_l", "closing (leakage path) land gain", f"{_G_UNIT}/A",
                  constraint="nonnegative"),
        Parameter("i_max", "saturation current (absent: i_N)", "A", default=None,
                  constraint="positive"),
        Parameter("switching", "form of the conductance functions", "", default="smooth",
                  type="choice", choices=("smooth", "piecewise")),
        Parameter("i_eps", "smoothing width (absent: i_N/200)", "A", default=None,
                  constraint="positive"),
        Parameter("f_n", "spool natural frequency (absent: static valve)", "Hz", default=None,
                  constraint="positive"),
        Parameter("zeta", "spool damping ratio", "1", default=0.7, constraint="nonnegative"),
        Parameter("p_tr", "transition pressure of an explicitly regularised orifice law "
                  "(absent: exact law)", "Pa", default=None, constraint="positive"),
        Parameter("intermediates", "conductances and land flows inline in every use, or "
                  "named", "", default="inline", type="choice", choices=("inline", "named")),
    )
    example_nodes = params(P="p", T="t", A="a", B="b")
    example_values = params(i_N=0.04, G_0=2.227e-9, K_m=4.176e-6, K_l=2.784e-8)

    @classmethod
    def from_datasheet(cls, name: str, nodes, *, Q_N: float, dp_N: float, Q_lk: float,
                       P_s: float, i_N: float, closing_fraction: float = 0.5,
                       **options) -> Servovalve:
        """Parameters from catalogue data (as in :class:`lgraph.systems.servo.ServoParameters`).

        Parameters
        ----------
        Q_N : float
            Rated flow [m^3/s] at rated current with the total valve drop ``dp_N`` (two lands).
        dp_N : float
            Total valve pressure drop of the rating [Pa] (70 bar for MOOG: 35 bar per land).
        Q_lk : float
            Null leakage [m^3/s] at supply ``P_s``, ports blocked.
        P_s : float
            Supply pressure of the leakage figure [Pa].
        i_N : float
            Rated current [A].
        closing_fraction : float
            Fraction of ``G_0`` left on a closing land at rated current (0.5).
        **options
            Other parameters (``i``, ``i_max``, ``switching``, ``f_n``, ``zeta``...).

        Notes
        -----
        ``G_max = Q_N/sqrt(dp_N/2)``, ``G_0 = (Q_lk/2)/sqrt(P_s/2)``,
        ``K_m = (G_max - G_0)/i_N``, ``K_l = (1 - closing_fraction) G_0/i_N``.
        """
        problems = [f"{k} must be positive, got {v!r}" for k, v in
                    (("Q_N", Q_N), ("dp_N", dp_N), ("Q_lk", Q_lk), ("P_s", P_s), ("i_N", i_N))
                    if not v > 0]
        if not 0 < closing_fraction <= 1:
            problems.append(f"closing_fraction must be in (0, 1], got {closing_fraction!r}")
        if problems:
            from lgraph import ElementError

            raise ElementError([f"element {name!r} ({cls.kind}): {p}" for p in problems])
        g_max = Q_N / math.sqrt(dp_N / 2)
        g_0 = (Q_lk / 2) / math.sqrt(P_s / 2)
        return cls(name, nodes, i_N=i_N, G_0=g_0, K_m=(g_max - g_0) / i_N,
                   K_l=(1 - closing_fraction) * g_0 / i_N, **options)

    def check(self) -> list[str]:
        worst = as_expr(self.K_l * self.current_limit - self.G_0)
        if worst.is_number and not worst < 0:
            return [f"K_l i_max = {float(self.K_l * self.current_limit):.4g} reaches G_0 = "
                    f"{float(self.G_0):.4g}: a closing land would shut completely (lower K_l "
                    "or i_max)"]
        return []

    # ------------------------------------------------------------- properties
    @property
    def current_limit(self) -> sp.Expr:
        """``i_max`` [A] (``i_N`` if not given)."""
        return self.i_max if self.given("i_max") else self.i_N

    @property
    def smoothing(self):
        """Smoothing width [A], or ``None`` for piecewise switching."""
        if self.switching == "piecewise":
            return None
        return self.i_eps if self.given("i_eps") else self.i_N / 200

    def spool_signal(self) -> sp.Expr:
        """The spool signal ``s`` used by the land conductances."""
        lim, eps = self.current_limit, self.smoothing
        if self.given("f_n"):
            return clip(sp.Symbol(self.internal("xs")), -lim, lim, eps)
        return clip(self.i, -lim, lim, eps)

    def conductance_PA(self, s=None) -> sp.Expr:
        """``G_PA(s)`` of lands R1 (P->A) and R3 (B->T) [m^3/(s Pa^0.5)]."""
        s = self.spool_signal() if s is None else parse_value(s)
        eps = self.smoothing
        return self.G_0 + self.K_m * ramp(s, eps) - self.K_l * ramp(-s, eps)

    def conductance_PB(self, s=None) -> sp.Expr:
        """``G_PB(s) = G_PA(-s)`` of lands R2 (P->B) and R4 (A->T) [m^3/(s Pa^0.5)]."""
        s = self.spool_signal() if s is None else parse_value(s)
        return self.conductance_PA(-s)

    # ------------------------------------------------------------------ build
    def build(self, b) -> None:
        n = self.nodes
        if self.given("f_n"):
            self._spool(b)
        g_pa, g_pb = self.conductance_PA(), self.conductance_PB()
        if self.intermediates == "named":
            g_pa = b.define("G_PA", g_pa, unit=_G_UNIT,
                            description="land conductance of R1 (P->A) and R3 (B->T)")
            g_pb = b.define("G_PB", g_pb, unit=_G_UNIT,
                            description="land conductance of R2 (P->B) and R4 (A->T)")
        for local, nodes, g in (("R1", (n["P"], n["A"]), g_pa), ("R2", (n["P"], n["B"]), g_pb),
                                ("R3", (n["B"], n["T"]), g_pa), ("R4", (n["A"], n["T"]), g_pb)):
            # the valve declares its current itself (parameter i); the spool position is a
            # displacement, and a named conductance a definition of the valve
            land = b.add(VariableOrifice(self.internal(local), nodes, G=g, p_tr=self.p_tr))
            if self.intermediates == "named":
                b.keep(f"Q_{land.name}")

    def _spool(self, b) -> None:
        w = 2 * sp.pi * self.f_n
        node = self.internal("spool")
        xs = b.displacement(self.internal("xs"), "translational", (node, "ground"))
        b.add(Mass(node, [node], M=1))
        if self.active("zeta"):
            b.add(Damper(self.internal("damp"), (node, "ground"), B=2 * self.zeta * w))
        lim = self.current_limit
        drive = w**2 * (clip(self.i, -lim, lim, self.smoothing) - sp.Symbol(xs))
        b.add(ForceSource(self.internal("drive"), ("ground", node), F=drive))
