"""Physical domains: the across/through variable pair of each, with symbols and units.

=============  ==========  ========  ===========  ========  ==================
domain         across      symbol    through      symbol    reference node
=============  ==========  ========  ===========  ========  ==================
hydraulic      pressure    ``P``     flow rate    ``Q``     tank
translational  velocity    ``v``     force        ``F``     inertial frame
rotational     ang. vel.   ``Omega`` torque       ``T``     inertial frame
electrical     voltage     ``V``     current      ``I``     ground
=============  ==========  ========  ===========  ========  ==================

Power into an element is across x through in every domain (W).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DOMAINS", "REFERENCE", "Domain", "get_domain", "reference_node"]

#: Name of the reference node of every domain, as written by users ("ground").
REFERENCE = "ground"


@dataclass(frozen=True)
class Domain:
    """An energy domain and its across/through pair.

    Parameters
    ----------
    name : str
        Domain name, e.g. ``"hydraulic"``.
    across, through : str
        Symbol prefixes of the across and through variables (``"P"``, ``"Q"``).
    across_unit, through_unit : str
        SI units of the two variables.
    displacement_unit : str
        Unit of the integral of the across variable (a position, an angle, a volume...).

    Examples
    --------
    >>> get_domain("hydraulic").across
    'P'
    """

    name: str
    across: str
    through: str
    across_unit: str
    through_unit: str
    displacement_unit: str

    @property
    def reference(self) -> str:
        """Internal key of this domain's reference node (``"ground@hydraulic"``)."""
        return reference_node(self.name)


DOMAINS: dict[str, Domain] = {
    d.name: d
    for d in (
        Domain("hydraulic", "P", "Q", "Pa", "m^3/s", "Pa s"),
        Domain("translational", "v", "F", "m/s", "N", "m"),
        Domain("rotational", "Omega", "T", "rad/s", "N m", "rad"),
        Domain("electrical", "V", "I", "V", "A", "Wb"),
    )
}


def get_domain(name: str) -> Domain | None:
    """Return the :class:`Domain` called ``name``, or ``None`` if there is none."""
    return DOMAINS.get(name)


def reference_node(domain: str) -> str:
    """Internal key of the reference node of ``domain``."""
    return f"{REFERENCE}@{domain}"
