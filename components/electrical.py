"""Electrical components: voltage ``V`` [V] across, current ``I`` [A] through."""

from __future__ import annotations

from lgraph import Kind
from lgraph.components.base import Macro, OnePort, Parameter, Port, TwoPort, params
from lgraph.components.mechanical.rotational import Inertia, RotaryDamper

__all__ = ["Capacitor", "CurrentSource", "DCMotor", "Inductor", "Resistor", "Transformer",
           "VoltageSource"]

_D = "electrical"


class Resistor(OnePort):
    """Resistor (D-type).

    Law
    ---
    ``V_a - V_b = R I`` (Ohm's law, ``R`` [Ohm]).

    Sign convention
    ---------------
    ``I`` flows from ``a`` to ``b``.

    Examples
    --------
    >>> from lgraph.components.electrical import Resistor
    >>> Resistor("R1", ("a", "b"), R=10.0).value
    10.0000000000000
    """

    kind = "electrical.Resistor"
    domain = _D
    element_kind = Kind.D
    parameters = (Parameter("R", "resistance", "Ohm", constraint="positive"),)
    example_nodes = ("a", "b")
    example_values = params(R=10.0)

    @property
    def value(self):
        return self.R


class Capacitor(OnePort):
    """Capacitor (A-type).

    Law
    ---
    ``I = C d(V_a - V_b)/dt`` (``C`` [F]).

    Sign convention
    ---------------
    ``I`` flows from ``a`` to ``b`` (charging ``a`` positive).

    Examples
    --------
    >>> from lgraph.components.electrical import Capacitor
    >>> Capacitor("C1", ("a", "ground"), C=1e-6).value
    1.00000000000000e-6
    """

    kind = "electrical.Capacitor"
    domain = _D
    element_kind = Kind.A
    parameters = (Parameter("C", "capacitance", "F", constraint="positive"),)
    example_values = params(C=1.0e-6)

    @property
    def value(self):
        return self.C


class Inductor(OnePort):
    """Inductor (T-type).

    Law
    ---
    ``V_a - V_b = L dI/dt`` (``L`` [H]).

    Sign convention
    ---------------
    ``I`` flows from ``a`` to ``b``.

    Examples
    --------
    >>> from lgraph.components.electrical import Inductor
    >>> Inductor("L1", ("a", "b"), L=1e-3).value
    0.00100000000000000
    """

    kind = "electrical.Inductor"
    domain = _D
    element_kind = Kind.T
    parameters = (Parameter("L", "inductance", "H", constraint="positive"),)
    example_nodes = ("a", "b")
    example_values = params(L=1.0e-3)

    @property
    def value(self):
        return self.L


class VoltageSource(OnePort):
    """Ideal voltage source (across source).

    Law
    ---
    ``V_a - V_b = V`` [V] whatever the current.

    Sign convention
    ---------------
    ``a`` is the positive terminal. A bare symbol is a model input.

    Examples
    --------
    >>> from lgraph.components.electrical import VoltageSource
    >>> VoltageSource("Vs", ("a", "ground"), V="V_in").value
    V_in
    """

    kind = "electrical.VoltageSource"
    domain = _D
    element_kind = Kind.ACROSS_SOURCE
    parameters = (Parameter("V", "voltage of a relative to b", "V"),)
    example_values = params(V=24.0)

    @property
    def value(self):
        return self.V


class CurrentSource(OnePort):
    """Ideal current source (through source).

    Law
    ---
    ``I = value`` [A] whatever the voltage.

    Sign convention
    ---------------
    The current passes through the source from ``a`` to ``b``: with ``("ground", "n")`` it
    is delivered into ``n``. A bare symbol is a model input.

    Examples
    --------
    >>> from lgraph.components.electrical import CurrentSource
    >>> CurrentSource("Is", ("ground", "n"), I="i_c").value
    i_c
    """

    kind = "electrical.CurrentSource"
    domain = _D
    element_kind = Kind.THROUGH_SOURCE
    parameters = (Parameter("I", "current from a to b through the source", "A"),)
    example_nodes = ("ground", "n")
    example_values = params(I=0.04)

    @property
    def value(self):
        return self.I


class Transformer(TwoPort):
    """Ideal electrical transformer (transformer).

    Law
    ---
    ``V_2 = N V_1`` and ``I_2 = -I_1/N`` with the turns ratio ``N = n_2/n_1``; lossless.

    Sign convention
    ---------------
    Currents enter each winding at its first node (dot convention).

    Examples
    --------
    >>> from lgraph.components.electrical import Transformer
    >>> Transformer("TR", (("p1", "ground"), ("p2", "ground")), n_1=100, n_2=10).value
    1/10
    """

    kind = "electrical.Transformer"
    domains = (_D, _D)
    element_kind = Kind.TRANSFORMER
    parameters = (
        Parameter("n_1", "primary turns", "1", constraint="positive"),
        Parameter("n_2", "secondary turns", "1", constraint="positive"),
    )
    example_nodes = (("p1", "ground"), ("p2", "ground"))
    example_values = params(n_1=100, n_2=10)

    @property
    def value(self):
        return self.n_2 / self.n_1


class DCMotor(Macro):
    """Permanent-magnet DC motor: electrical to rotational two-port with losses (macro).

    Law
    ---
    Back EMF ``e = k Omega`` and torque ``T = k I`` (ideal transducer: a transformer with
    ``N = 1/k``, motor constant ``k`` [N m/A = V s/rad]), in series with the armature
    resistance ``R_a`` [Ohm] and optional inductance ``L_a`` [H]; optional rotor inertia
    ``J`` [kg m^2] (to ground) and viscous loss ``B`` [N m s/rad] on the shaft. Steady state
    at no load without ``B``: ``Omega = V/k``.

    Sign convention
    ---------------
    Current into ``p`` (out of ``n``) drives the ``shaft`` positively relative to ``frame``.
    Internal elements ``<name>_Ra`` (a :class:`Resistor`), ``<name>_La`` (an
    :class:`Inductor`), ``<name>_k`` (the transducer), ``<name>_J`` (an
    :class:`~lgraph.components.mechanical.Inertia`), ``<name>_B`` (a
    :class:`~lgraph.components.mechanical.RotaryDamper`).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.electrical import DCMotor, VoltageSource
    >>> g = lgraph.LinearGraph()
    >>> _ = VoltageSource("Vs", ("v", "ground"), V="V_in").add_to(g)
    >>> _ = DCMotor("mot", {"p": "v", "n": "ground", "shaft": "w"}, k=0.05, R_a=1.0,
    ...             J=1e-4).add_to(g)
    >>> g.formulate().derivative("Omega_mot_J")
    500.0*(-0.05*Omega_mot_J + V_in)
    """

    kind = "electrical.DCMotor"
    ports = (
        Port("p", _D, "positive terminal"),
        Port("n", _D, "negative terminal"),
        Port("shaft", "rotational", "rotor (shaft) node"),
        Port("frame", "rotational", "stator (housing)", default="ground"),
    )
    parameters = (
        Parameter("k", "motor constant (torque per current = EMF per speed)", "N m/A",
                  constraint="positive"),
        Parameter("R_a", "armature resistance", "Ohm", constraint="positive"),
        Parameter("L_a", "armature inductance", "H", default=None, constraint="positive"),
        Parameter("J", "rotor inertia", "kg m^2", default=None, constraint="positive"),
        Parameter("B", "viscous loss on the shaft", "N m s/rad", default=None,
                  constraint="positive"),
    )
    example_nodes = params(p="v", n="ground", shaft="w")
    example_values = params(k=0.05, R_a=1.0, L_a=1.0e-3, J=1.0e-4, B=1.0e-5)

    def build(self, b) -> None:
        p, n, shaft, frame = (self.node(k) for k in ("p", "n", "shaft", "frame"))
        m = self.internal("m")
        b.add(Resistor(self.internal("Ra"), (p, m), R=self.R_a))
        if self.given("L_a"):
            e = self.internal("e")
            b.add(Inductor(self.internal("La"), (m, e), L=self.L_a))
            m = e
        # the ideal electromechanical transducer: a law of the motor's own
        b.element("k", Kind.TRANSFORMER, [_D, "rotational"], ((m, n), (shaft, frame)),
                  1 / self.k)
        if self.given("J"):
            b.add(Inertia(self.internal("J"), [shaft], J=self.J))
        if self.given("B"):
            b.add(RotaryDamper(self.internal("B"), (shaft, frame), B=self.B))
