"""Hydraulic actuators: a piston (one gyrator) and the double-acting single-rod cylinder."""

from __future__ import annotations

import sympy as sp

from lgraph import Kind, across
from lgraph.components.base import Macro, Parameter, Port, TwoPort, params
from lgraph.components.hydraulic.capacitance import Chamber
from lgraph.components.hydraulic.resistance import Leakage
from lgraph.components.mechanical import Damper, ForceSource, Friction, Mass
from lgraph.components.parameters import as_expr, numeric
from lgraph.components.smooth import ramp, step

__all__ = ["Cylinder", "Piston"]


class Piston(TwoPort):
    """Piston area: the hydraulic-translational gyrator (paper Eq. 3).

    Law
    ---
    ``F = A P`` and ``v = Q/A`` (gyrator modulus ``A`` [m^2]): port 1 hydraulic
    ``(a1, b1)``, port 2 translational ``(a2, b2)``; ``through2 = -A across1``,
    ``across2 = through1/A``.

    Sign convention
    ---------------
    Flow ``Q`` into ``a1`` moves ``a2`` relative to ``b2`` at ``v = Q/A`` and pushes node
    ``a2`` with ``F = A P``. For a rod-side area (paper Eq. 4) swap the translational nodes:
    ``(("B", "ground"), ("ground", "rod"))``.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.hydraulic import Piston
    >>> g = lgraph.LinearGraph()
    >>> _ = Piston("pist", (("A", "ground"), ("rod", "ground")), A=1.9635e-3).add_to(g)
    >>> g.element("pist").value
    0.00196350000000000
    """

    kind = "hydraulic.Piston"
    domains = ("hydraulic", "translational")
    element_kind = Kind.GYRATOR
    parameters = (Parameter("A", "piston area", "m^2", constraint="positive"),)
    example_nodes = (("A", "ground"), ("rod", "ground"))
    example_values = params(A=1.9635e-3)

    @property
    def value(self):
        return self.A


class Cylinder(Macro):
    """Double-acting single-rod cylinder with chambers, friction and end stops (macro).

    Law
    ---
    Position ``x`` of the rod relative to the frame (0 = fully retracted, ``L`` = full
    stroke) is a displacement state, ``x' = v_rod - v_frame``. Parts (each law is the leaf
    component's: :class:`Chamber`, :class:`Piston`, :class:`~lgraph.components.mechanical.Mass`,
    :class:`~lgraph.components.mechanical.Damper`, :class:`~lgraph.components.mechanical.Friction`,
    :class:`Leakage`, :class:`~lgraph.components.mechanical.ForceSource`):

    - head chamber ``C1(x) = (V_01 + A_1 x)/beta`` and rod chamber
      ``C2(x) = (V_02 + A_2 (L - x))/beta`` [m^3/Pa], each ``Q_C = C(x) dP/dt`` to ground;
    - gyrators ``F = A_1 P_1``, ``v = Q_1/A_1`` (Eq. 3) and, with the rod-side orientation,
      ``F = -A_2 P_2``, ``v = -Q_2/A_2`` (Eq. 4), so that at rest
      ``A_1 P_1 - A_2 P_2 = F_load`` and ``C1 P_1' = Q_A - A_1 v``, ``C2 P_2' = Q_B + A_2 v``
      (Eqs. 8-9);
    - piston mass ``M_p`` [kg] (to the inertial reference); viscous friction ``B_p v``
      [N s/m]; Coulomb friction ``F_c tanh(v/v_s)`` [N] (an admittance, a link of the normal
      tree); optional cross-port leakage ``Q = G_cp (P_1 - P_2)`` [m^3/(s Pa)];
    - optional smooth end stops: a force ``K_stop (ramp(-x) - ramp(x - L))`` with
      ``ramp(z) = z (1 + tanh(z/x_tr))/2`` [N], plus damping ``B_stop v`` weighted by the
      smooth contact indicator ``step(-x) + step(x - L)`` (the cylinder's own law, an
      admittance).

    Give the areas ``A_1``, ``A_2`` [m^2] or the bore and rod diameters ``D``, ``d`` [m]
    (``A_1 = pi D^2/4``, ``A_2 = pi (D^2 - d^2)/4``, evaluated when the diameters are numbers).

    Sign convention
    ---------------
    Flow into port ``A`` (head side) extends the rod (``v > 0``, ``x`` grows); flow into
    ``B`` retracts it. The piston pushes the ``rod`` node with ``A_1 P_1 - A_2 P_2``.
    Internal names ``<name>_C1``, ``<name>_C2``, ``<name>_A1``, ``<name>_A2``, ``<name>_M``,
    ``<name>_Bp``, ``<name>_Fc``, ``<name>_leak``, ``<name>_stop``, ``<name>_stopB``; the
    position state is ``x`` (default ``<name>_x``).

    Examples
    --------
    >>> from lgraph.components.hydraulic import Cylinder
    >>> cyl = Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2,
    ...                V_01=3e-5, V_02=3e-5, beta=1e9, M_p=5.0, B_p=1000.0, F_c=50.0,
    ...                x="x_p")
    >>> round(float(cyl.area_ratio), 3)
    1.961
    >>> [el.name for el in cyl.graph().elements]
    ['cyl_C1', 'cyl_C2', 'cyl_A1', 'cyl_A2', 'cyl_M', 'cyl_Bp', 'cyl_Fc']
    """

    kind = "hydraulic.Cylinder"
    ports = (
        Port("A", "hydraulic", "head-side (cap) chamber port"),
        Port("B", "hydraulic", "rod-side (annulus) chamber port"),
        Port("rod", "translational", "rod / piston node"),
        Port("frame", "translational", "cylinder body", default="ground"),
    )
    parameters = (
        Parameter("A_1", "head-side piston area", "m^2", default=None, constraint="positive"),
        Parameter("A_2", "rod-side annulus area", "m^2", default=None, constraint="positive"),
        Parameter("D", "bore diameter", "m", default=None, constraint="positive"),
        Parameter("d", "rod diameter", "m", default=None, constraint="positive"),
        Parameter("L", "stroke", "m", constraint="positive"),
        Parameter("V_01", "head-side dead volume (at x = 0)", "m^3", constraint="positive"),
        Parameter("V_02", "rod-side dead volume (at x = L)", "m^3", constraint="positive"),
        Parameter("beta", "effective bulk modulus", "Pa", constraint="positive"),
        Parameter("M_p", "piston and rod mass", "kg", constraint="positive"),
        Parameter("B_p", "viscous friction coefficient", "N s/m", default=0.0,
                  constraint="nonnegative"),
        Parameter("F_c", "Coulomb friction force", "N", default=0.0, constraint="nonnegative"),
        Parameter("v_s", "Coulomb smoothing velocity", "m/s", default=1.0e-3,
                  constraint="positive"),
        Parameter("G_cp", "cross-port leakage conductance", "m^3/(s Pa)", default=0.0,
                  constraint="nonnegative"),
        Parameter("K_stop", "end-stop stiffness (0: no stops)", "N/m", default=0.0,
                  constraint="nonnegative"),
        Parameter("B_stop", "end-stop damping", "N s/m", default=0.0, constraint="nonnegative"),
        Parameter("x_tr", "end-stop smoothing length", "m", default=1.0e-4,
                  constraint="positive"),
        Parameter("x", "name of the position state (absent: <name>_x)", "", default=None,
                  type="name"),
    )
    alternatives = ((("A_1", "A_2"), ("D", "d")),)
    example_nodes = params(A="a", B="b", rod="r")
    example_values = params(D=0.05, d=0.035, L=0.2, V_01=3.0e-5, V_02=3.0e-5,
                      beta=1.0e9, M_p=5.0, B_p=1000.0, F_c=50.0)

    def check(self) -> list[str]:
        out = []
        if self.given("D"):
            gap = as_expr(self.D - self.d)
            if gap.is_number and not gap > 0:
                out.append(f"rod diameter d = {float(self.d)} must be smaller than the bore "
                           f"D = {float(self.D)}")
        else:
            gap = as_expr(self.A_1 - self.A_2)
            if gap.is_number and not gap > 0:
                out.append(f"annulus area A_2 = {float(self.A_2)} must be smaller than the "
                           f"piston area A_1 = {float(self.A_1)} (single-rod cylinder)")
        return out

    # ------------------------------------------------------------- properties
    @property
    def head_area(self) -> sp.Expr:
        """``A_1`` [m^2]."""
        return self.A_1 if self.given("A_1") else numeric(sp.pi * self.D**2 / 4)

    @property
    def annulus_area(self) -> sp.Expr:
        """``A_2`` [m^2]."""
        return self.A_2 if self.given("A_2") else numeric(sp.pi * (self.D**2 - self.d**2) / 4)

    @property
    def area_ratio(self) -> sp.Expr:
        """``alpha = A_1/A_2``."""
        return self.head_area / self.annulus_area

    @property
    def position(self) -> sp.Symbol:
        """The position state symbol."""
        return sp.Symbol(self.x if self.given("x") else self.internal("x"))

    # ------------------------------------------------------------------ build
    def build(self, b) -> None:
        n, x = self.nodes, self.position
        rod, frame = n["rod"], n["frame"]
        a1, a2 = self.head_area, self.annulus_area
        b.displacement(x.name, "translational", (rod, frame))
        b.add(Chamber(self.internal("C1"), (n["A"], "ground"), V0=self.V_01, A=a1, x=x,
                      beta=self.beta))
        b.add(Chamber(self.internal("C2"), (n["B"], "ground"), V0=self.V_02, A=a2,
                      x=self.L - x, beta=self.beta))
        stops = ("the piston left its stroke [0, L]" + (
            "; the end stops are too soft (raise K_stop)" if self.active("K_stop") else
            ": there are no end stops, give K_stop (and B_stop) to keep it inside"))
        b.constraint("C1", self.V_01 + a1 * x, "positive",
                     f"head-chamber volume V_01 + A_1*{x}", hint=stops)
        b.constraint("C2", self.V_02 + a2 * (self.L - x), "positive",
                     f"rod-chamber volume V_02 + A_2*(L - {x})", hint=stops)
        b.add(Piston(self.internal("A1"), ((n["A"], "ground"), (rod, frame)), A=a1))
        b.add(Piston(self.internal("A2"), ((n["B"], "ground"), (frame, rod)), A=a2))
        b.add(Mass(self.internal("M"), [rod], M=self.M_p))
        if self.active("B_p"):
            b.add(Damper(self.internal("Bp"), (rod, frame), B=self.B_p))
        if self.active("F_c"):
            b.add(Friction(self.internal("Fc"), (rod, frame), F_c=self.F_c, v_s=self.v_s))
        if self.active("G_cp"):
            b.add(Leakage(self.internal("leak"), (n["A"], n["B"]), G_lk=self.G_cp))
        if self.active("K_stop"):
            force = self.K_stop * (ramp(-x, self.x_tr) - ramp(x - self.L, self.x_tr))
            b.add(ForceSource(self.internal("stop"), (frame, rod), F=force))
        if self.active("B_stop"):  # a damper engaged by contact: a law of the cylinder's own
            contact = step(-x, self.x_tr) + step(x - self.L, self.x_tr)
            b.element("stopB", Kind.D, "translational", (rod, frame),
                      admittance=self.B_stop * contact * across)
