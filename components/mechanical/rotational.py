"""Rotational mechanics: angular velocity ``Omega`` [rad/s] across, torque ``T`` [N m] through."""

from __future__ import annotations

from lgraph import Kind
from lgraph.components.base import GroundedPort, OnePort, Parameter, TwoPort, params

__all__ = ["Gear", "Inertia", "RackPinion", "RotaryDamper", "SpeedSource", "TorqueSource",
           "TorsionSpring"]

_D = "rotational"


class Inertia(GroundedPort):
    """Rotational inertia (A-type to the inertial reference).

    Law
    ---
    ``T = J dOmega/dt`` (``C = J`` [kg m^2]).

    Sign convention
    ---------------
    ``Omega`` is the speed of node ``n``; ``T`` the net torque on the body.

    Examples
    --------
    >>> from lgraph.components.mechanical import Inertia
    >>> Inertia("J", ["w"], J=0.01).value
    0.0100000000000000
    """

    kind = "rotational.Inertia"
    domain = _D
    element_kind = Kind.A
    parameters = (Parameter("J", "moment of inertia", "kg m^2", constraint="positive"),)
    example_values = params(J=0.01)

    @property
    def value(self):
        return self.J


class TorsionSpring(OnePort):
    """Torsion spring (T-type).

    Law
    ---
    ``dT/dt = K (Omega_a - Omega_b)``, i.e. ``T = K (phi_a - phi_b)`` (``L = 1/K``, ``K``
    [N m/rad]).

    Sign convention
    ---------------
    ``T > 0`` when ``a`` is twisted ahead of ``b``.

    Examples
    --------
    >>> from lgraph.components.mechanical import TorsionSpring
    >>> TorsionSpring("K", ("a", "b"), K=500.0).value
    0.00200000000000000
    """

    kind = "rotational.TorsionSpring"
    domain = _D
    element_kind = Kind.T
    parameters = (Parameter("K", "torsional stiffness", "N m/rad", constraint="positive"),)
    example_nodes = ("a", "b")
    example_values = params(K=500.0)

    @property
    def value(self):
        return 1 / self.K


class RotaryDamper(OnePort):
    """Rotary viscous damper (D-type).

    Law
    ---
    ``T = B (Omega_a - Omega_b)`` with ``B`` [N m s/rad] (``R = 1/B``).

    Sign convention
    ---------------
    The torque brakes ``a`` relative to ``b``.

    Examples
    --------
    >>> from lgraph.components.mechanical import RotaryDamper
    >>> RotaryDamper("B", ("w", "ground"), B=0.5).value
    2.00000000000000
    """

    kind = "rotational.RotaryDamper"
    domain = _D
    element_kind = Kind.D
    parameters = (Parameter("B", "rotary damping coefficient", "N m s/rad",
                            constraint="positive"),)
    example_values = params(B=0.5)

    @property
    def value(self):
        return 1 / self.B


class TorqueSource(OnePort):
    """Torque source (through source).

    Law
    ---
    ``T = value`` [N m] whatever the speed.

    Sign convention
    ---------------
    With ``("ground", "n")`` it drives node ``n`` in its positive direction. A bare symbol is
    a model input.

    Examples
    --------
    >>> from lgraph.components.mechanical import TorqueSource
    >>> TorqueSource("Tq", ("ground", "w"), T="T_L").value
    T_L
    """

    kind = "rotational.TorqueSource"
    domain = _D
    element_kind = Kind.THROUGH_SOURCE
    parameters = (Parameter("T", "torque from a to b through the source", "N m"),)
    example_nodes = ("ground", "w")
    example_values = params(T=1.0)

    @property
    def value(self):
        return self.T


class SpeedSource(OnePort):
    """Angular velocity source (across source).

    Law
    ---
    ``Omega_a - Omega_b = value`` [rad/s] whatever the torque.

    Sign convention
    ---------------
    ``a`` turns at ``value`` relative to ``b``. A bare symbol is a model input.

    Examples
    --------
    >>> from lgraph.components.mechanical import SpeedSource
    >>> SpeedSource("W", ("w", "ground"), Omega=150.0).value
    150.000000000000
    """

    kind = "rotational.SpeedSource"
    domain = _D
    element_kind = Kind.ACROSS_SOURCE
    parameters = (Parameter("Omega", "angular velocity of a relative to b", "rad/s"),)
    example_nodes = ("w", "ground")
    example_values = params(Omega=150.0)

    @property
    def value(self):
        return self.Omega


class Gear(TwoPort):
    """Ideal gear pair (transformer).

    Law
    ---
    ``Omega_2 = Omega_1/ratio`` and ``T_2 = -ratio T_1`` (``ratio = Omega_1/Omega_2``, e.g.
    the tooth ratio ``z_2/z_1``; transformer ``N = 1/ratio``); lossless.

    Sign convention
    ---------------
    Through variables enter at the first node of each port; an external gear pair reverses
    the direction: swap the nodes of one port to model that.

    Examples
    --------
    >>> from lgraph.components.mechanical import Gear
    >>> Gear("G", (("w1", "ground"), ("w2", "ground")), ratio=10).value
    1/10
    """

    kind = "rotational.Gear"
    domains = (_D, _D)
    element_kind = Kind.TRANSFORMER
    parameters = (Parameter("ratio", "speed ratio Omega_1/Omega_2", "1", constraint="positive"),)
    example_nodes = (("w1", "ground"), ("w2", "ground"))
    example_values = params(ratio=10)

    @property
    def value(self):
        return 1 / self.ratio


class RackPinion(TwoPort):
    """Rack and pinion: rotational port 1 to translational port 2 (transformer).

    Law
    ---
    ``v = r Omega`` and ``F = -T/r`` (transformer ``N = r``, pinion pitch radius ``r`` [m]);
    lossless: ``T Omega + F v = 0``.

    Sign convention
    ---------------
    Port 1 ``(a1, b1)`` rotational, port 2 ``(a2, b2)`` translational; positive ``Omega``
    drives the rack in its positive direction.

    Examples
    --------
    >>> from lgraph.components.mechanical import RackPinion
    >>> RackPinion("rp", (("w", "ground"), ("x", "ground")), r=0.02).value
    0.0200000000000000
    """

    kind = "rotational.RackPinion"
    domains = (_D, "translational")
    element_kind = Kind.TRANSFORMER
    parameters = (Parameter("r", "pinion pitch radius", "m", constraint="positive"),)
    example_nodes = (("w", "ground"), ("x", "ground"))
    example_values = params(r=0.02)

    @property
    def value(self):
        return self.r
