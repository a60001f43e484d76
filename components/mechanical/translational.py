"""Translational mechanics: velocity ``v`` [m/s] across, force ``F`` [N] through."""

from __future__ import annotations

import sympy as sp

from lgraph import Kind, across
from lgraph.components.base import GroundedPort, Macro, OnePort, Parameter, Port, TwoPort, params
from lgraph.components.parameters import as_expr

__all__ = ["Damper", "ForceSensor", "ForceSource", "Friction", "Gravity", "Lever", "Mass",
           "Spring", "VelocitySource"]

_D = "translational"


class Mass(GroundedPort):
    """Mass (A-type to the inertial reference).

    Law
    ---
    ``F = M dv/dt`` (``C = M`` [kg]); Newton's law in an inertial frame, so the other end is
    always the translational ``"ground"``.

    Sign convention
    ---------------
    ``v`` is the velocity of node ``n``; ``F`` is the net force applied to the mass.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.mechanical import Mass, ForceSource
    >>> g = lgraph.LinearGraph()
    >>> _ = Mass("M", ["n"], M=100.0).add_to(g)
    >>> _ = ForceSource("F", ("ground", "n"), F="F_in").add_to(g)
    >>> g.formulate().derivative("v_M")
    0.01*F_in
    """

    kind = "translational.Mass"
    domain = _D
    element_kind = Kind.A
    parameters = (Parameter("M", "mass", "kg", constraint="positive"),)
    example_values = params(M=100.0)

    @property
    def value(self):
        return self.M


class Spring(OnePort):
    """Linear spring (T-type).

    Law
    ---
    ``dF/dt = K (v_a - v_b)``, i.e. ``F = K (x_a - x_b)`` from the unstretched state
    (``L = 1/K``, stiffness ``K`` [N/m]).

    Sign convention
    ---------------
    ``F > 0`` when the spring is compressed (``a`` has moved towards ``b``): it pushes ``b``
    and resists ``a``.

    Examples
    --------
    >>> from lgraph.components.mechanical import Spring
    >>> Spring("K", ("a", "b"), K=2.0e8).value
    5.00000000000000e-9
    """

    kind = "translational.Spring"
    domain = _D
    element_kind = Kind.T
    parameters = (Parameter("K", "stiffness", "N/m", constraint="positive"),)
    example_nodes = ("a", "b")
    example_values = params(K=2.0e8)

    @property
    def value(self):
        return 1 / self.K


class Damper(OnePort):
    """Linear viscous damper (D-type).

    Law
    ---
    ``F = B (v_a - v_b)`` with ``B`` [N s/m] (``R = 1/B``: across = R through).

    Sign convention
    ---------------
    ``F`` flows from ``a`` to ``b``: it brakes ``a`` and drags ``b`` along.

    Examples
    --------
    >>> from lgraph.components.mechanical import Damper
    >>> Damper("B", ("a", "ground"), B=1000.0).value
    0.00100000000000000
    """

    kind = "translational.Damper"
    domain = _D
    element_kind = Kind.D
    parameters = (Parameter("B", "viscous damping coefficient", "N s/m", constraint="positive"),)
    example_values = params(B=1000.0)

    @property
    def value(self):
        return 1 / self.B


class Friction(OnePort):
    """Smooth friction: viscous + Coulomb + Stribeck (D-type, admittance).

    Law
    ---
    ``F = B v + tanh(v/v_s) (F_c + (F_s - F_c) exp(-(v/v_st)^2))``, ``v = v_a - v_b``:
    viscous ``B`` [N s/m], Coulomb ``F_c`` [N], breakaway (static) ``F_s >= F_c`` [N] decaying
    to ``F_c`` over the Stribeck velocity ``v_st`` [m/s], the sign function smoothed over
    ``v_s`` [m/s]. Given as an admittance (force of velocity): it is not invertible, so it must
    be a link of the normal tree (put a mass on at least one of its nodes).

    Sign convention
    ---------------
    The force opposes the relative velocity ``v_a - v_b``.

    Examples
    --------
    >>> from lgraph.components.mechanical import Friction
    >>> f = Friction("Ff", ("r", "ground"), F_c=50.0, F_s=80.0, v_st=0.01, B=1000.0)
    >>> round(f.force(1.0), 6), round(f.force(-1.0), 6)
    (1050.0, -1050.0)
    """

    kind = "translational.Friction"
    domain = _D
    element_kind = Kind.D
    parameters = (
        Parameter("F_c", "Coulomb friction force", "N", constraint="nonnegative"),
        Parameter("F_s", "static (breakaway) friction force (absent: F_c, no Stribeck "
                  "effect)", "N", default=None, constraint="nonnegative"),
        Parameter("v_st", "Stribeck velocity", "m/s", default=0.01, constraint="positive"),
        Parameter("v_s", "smoothing velocity of the sign function", "m/s", default=1.0e-3,
                  constraint="positive"),
        Parameter("B", "viscous friction coefficient", "N s/m", default=0.0,
                  constraint="nonnegative"),
    )
    example_nodes = ("r", "ground")
    example_values = params(F_c=50.0, F_s=80.0, B=1000.0)

    def check(self) -> list[str]:
        if self.given("F_s"):
            gap = as_expr(self.F_s - self.F_c)
            if gap.is_number and gap < 0:
                return [f"static friction F_s = {float(self.F_s)} must be at least the Coulomb "
                        f"friction F_c = {float(self.F_c)}"]
        return []

    @property
    def admittance(self):
        v = across
        level = self.F_c
        if self.given("F_s"):
            level = level + (self.F_s - self.F_c) * sp.exp(-(v / self.v_st) ** 2)
        return self.B * v + sp.tanh(v / self.v_s) * level

    def force(self, v: float) -> float:
        """Friction force [N] at relative velocity ``v`` [m/s] (numeric parameters only)."""
        return float(self.admittance.subs(across, v))


class ForceSource(OnePort):
    """Force source (through source).

    Law
    ---
    ``F = value`` [N] whatever the velocity.

    Sign convention
    ---------------
    The force passes through the source from ``a`` to ``b``: with ``("ground", "n")`` it
    pushes node ``n`` in its positive direction. A bare symbol is a model input.

    Examples
    --------
    >>> from lgraph.components.mechanical import ForceSource
    >>> ForceSource("F", ("ground", "n"), F="F_d").to_netlist()
    {'name': 'F', 'kind': 'translational.ForceSource', 'nodes': ['ground', 'n'], 'F': 'F_d'}
    """

    kind = "translational.ForceSource"
    domain = _D
    element_kind = Kind.THROUGH_SOURCE
    parameters = (Parameter("F", "force from a to b through the source", "N"),)
    example_nodes = ("ground", "n")
    example_values = params(F=100.0)

    @property
    def value(self):
        return self.F


class Gravity(GroundedPort):
    """Gravity along an incline (through source): ``m g sin(theta)``.

    Law
    ---
    ``F = m g sin(theta)`` [N] drawn from node ``n`` (an axis inclined by ``theta`` [rad] from
    the horizontal, positive up the incline), i.e. the paper's ``F_gp``, ``F_gL``.

    Sign convention
    ---------------
    Positive motion of ``n`` is up the incline, so gravity pulls ``n`` in the negative direction
    (a through source from ``n`` to ground). ``theta = pi/2`` is a vertical axis pointing up.

    Examples
    --------
    >>> from lgraph.components.mechanical import Gravity
    >>> round(float(Gravity("Fg", ["n"], m=100.0, theta="pi/6").value), 3)
    490.5
    """

    kind = "translational.Gravity"
    domain = _D
    element_kind = Kind.THROUGH_SOURCE
    parameters = (
        Parameter("m", "mass", "kg", constraint="positive"),
        Parameter("theta", "inclination of the axis from the horizontal", "rad"),
        Parameter("g", "gravitational acceleration", "m/s^2", default=9.81,
                  constraint="positive"),
    )
    example_values = params(m=100.0, theta=0.5235987755982988)

    @property
    def value(self):
        return self.m * self.g * sp.sin(self.theta)


class VelocitySource(OnePort):
    """Velocity source (across source).

    Law
    ---
    ``v_a - v_b = value`` [m/s] whatever the force.

    Sign convention
    ---------------
    ``a`` moves at ``value`` relative to ``b``. A bare symbol is a model input.

    Examples
    --------
    >>> from lgraph.components.mechanical import VelocitySource
    >>> VelocitySource("Vs", ("n", "ground"), v="v_d").value
    v_d
    """

    kind = "translational.VelocitySource"
    domain = _D
    element_kind = Kind.ACROSS_SOURCE
    parameters = (Parameter("v", "velocity of a relative to b", "m/s"),)
    example_nodes = ("n", "ground")
    example_values = params(v=0.1)

    @property
    def value(self):
        return self.v


class ForceSensor(Macro):
    """Force sensor (load cell): a stiff spring and a damper in parallel (macro).

    Law
    ---
    ``dF_K/dt = K_s (v_a - v_b)`` and ``F_B = B_s (v_a - v_b)``; the measured force is
    ``F_s = F_K + F_B`` (paper Eqs. 12-14). Parts ``<name>_K`` (a :class:`Spring`) and
    ``<name>_B`` (a :class:`Damper`). :meth:`damping` gives ``B_s = 2 zeta sqrt(K_s m_r)`` for
    a damping ratio ``zeta`` with the reduced mass ``m_r`` of the masses on both sides.

    Sign convention
    ---------------
    ``a`` is the rod side, ``b`` the load; ``F_s > 0`` when the rod pushes the load
    (compression).

    Examples
    --------
    >>> from lgraph.components.mechanical import ForceSensor
    >>> round(ForceSensor.damping(K_s=2e8, zeta=0.7, m_r=5 * 100 / 105))
    43205
    >>> [el.name for el in ForceSensor("FS", ["r", "l"], K_s=2e8, B_s=4.32e4).graph().elements]
    ['FS_K', 'FS_B']
    """

    kind = "translational.ForceSensor"
    ports = (Port("a", _D, "rod side"), Port("b", _D, "load side"))
    parameters = (
        Parameter("K_s", "sensor stiffness", "N/m", constraint="positive"),
        Parameter("B_s", "sensor damping", "N s/m", constraint="positive"),
    )
    example_nodes = ("r", "l")
    example_values = params(K_s=2.0e8, B_s=4.32e4)

    @staticmethod
    def damping(*, K_s: float, zeta: float, m_r: float) -> float:
        """``B_s = 2 zeta sqrt(K_s m_r)`` [N s/m]."""
        return 2 * zeta * (K_s * m_r) ** 0.5

    def measured_force(self) -> sp.Expr:
        """The measured force ``F_<name>_K + F_<name>_B`` as output symbols."""
        return sp.Symbol(f"F_{self.internal('K')}") + sp.Symbol(f"F_{self.internal('B')}")

    def build(self, b) -> None:
        a, z = self.node("a"), self.node("b")
        b.add(Spring(self.internal("K"), (a, z), K=self.K_s))
        b.add(Damper(self.internal("B"), (a, z), B=self.B_s))


class Lever(TwoPort):
    """Ideal lever (transformer).

    Law
    ---
    ``v_2 = N v_1`` and ``F_2 = -F_1/N`` with ``N = l_2/l_1`` (arm lengths [m] from the pivot
    to port 2 and to port 1); lossless: ``F_1 v_1 + F_2 v_2 = 0``.

    Sign convention
    ---------------
    Through variables enter at the first node of each port. For a first-class lever (ends
    move in opposite directions) swap the nodes of one port.

    Examples
    --------
    >>> from lgraph.components.mechanical import Lever
    >>> Lever("lev", (("a", "ground"), ("b", "ground")), l_1=0.1, l_2=0.3).value
    3.00000000000000
    """

    kind = "translational.Lever"
    domains = (_D, _D)
    element_kind = Kind.TRANSFORMER
    parameters = (
        Parameter("l_1", "arm length to port 1", "m", constraint="positive"),
        Parameter("l_2", "arm length to port 2", "m", constraint="positive"),
    )
    example_values = params(l_1=0.1, l_2=0.3)

    @property
    def value(self):
        return self.l_2 / self.l_1
