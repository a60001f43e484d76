"""Mechanical components, translational (``v`` [m/s], ``F`` [N]) and rotational
(``Omega`` [rad/s], ``T`` [N m]). The other end of masses and inertias is the inertial
reference ``"ground"``."""

from lgraph.components.mechanical.rotational import (
    Gear,
    Inertia,
    RackPinion,
    RotaryDamper,
    SpeedSource,
    TorqueSource,
    TorsionSpring,
)
from lgraph.components.mechanical.translational import (
    Damper,
    ForceSensor,
    ForceSource,
    Friction,
    Gravity,
    Lever,
    Mass,
    Spring,
    VelocitySource,
)

__all__ = [
    "Damper",
    "ForceSensor",
    "ForceSource",
    "Friction",
    "Gear",
    "Gravity",
    "Inertia",
    "Lever",
    "Mass",
    "RackPinion",
    "RotaryDamper",
    "SpeedSource",
    "Spring",
    "TorqueSource",
    "TorsionSpring",
    "VelocitySource",
]
