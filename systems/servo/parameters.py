"""Parameters of the paper's electrohydraulic servosystem (Fig. 3), in SI units.

The paper names its hardware but prints no numbers. This set is physically consistent and tied to
the named hardware: a constant-pressure PARKER PVP41 pump unit (ideal pressure source), a MOOG
G761 two-stage servovalve (catalogue rating: rated flow at 70 bar total valve drop, 35 bar per
land; rated current 40 mA, parallel coils), a custom double-acting single-rod MOOG cylinder, a
strain-gauge force cell and an inertial load on an inclined benchmark, ISO VG 32 mineral oil at
40 degC.

Every primary value is a field of :class:`ServoParameters` with its unit, description and source;
every derived value (areas, land conductances, line R, C, I, sensor damping, chamber
capacitances) is computed by a property from the primary ones, never typed in, so changing the
hardware recomputes everything.

Examples
--------
>>> from lgraph.systems.servo import ServoParameters
>>> p = ServoParameters()
>>> f"{p.A_1:.4e} {p.A_2:.4e} {p.K_m:.4g} {p.R_L1:.4g}"
'1.9635e-03 1.0014e-03 4.176e-06 1.731e+07'
>>> ServoParameters(M_L=500.0, theta_deg=0.0).F_gL
0.0
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

__all__ = ["DISPLAY_UNITS", "SYMBOLS", "ServoParameters", "derived_rows"]

_LPM = 1e-3 / 60  # m^3/s per l/min

#: The units an engineer reads this servo in (its default display units: ``lgraph`` shows
#: its values so unless ``--units`` says otherwise; ``--units si`` shows SI).
DISPLAY_UNITS = ("bar", "L/min", "mm", "N", "mA")


def _p(default: float, unit: str, description: str, source: str) -> Any:
    return field(default=default,
                 metadata={"unit": unit, "description": description, "source": source})


@dataclass(frozen=True)
class ServoParameters:
    """Primary parameters of the servo; derived values are properties.

    Every field carries ``unit``, ``description`` and ``source`` in its metadata
    (:meth:`describe` lists them). Change any of them with keywords, e.g.
    ``ServoParameters(M_L=500.0, theta_deg=60.0, P_s=14e6)`` or :meth:`with_values`.

    Examples
    --------
    >>> p = ServoParameters().with_values({"M_L": 250.0})
    >>> p.M_L, round(p.B_s)
    (250.0, 43836)
    """

    # supply and fluid
    P_s: float = _p(7.0e6, "Pa", "supply pressure (constant-pressure pump, ideal source)",
                    "PVP41 compensator setting; 70 bar is also the G761 rating point")
    rho: float = _p(870.0, "kg/m^3", "oil density", "ISO VG 32 mineral oil")
    nu: float = _p(32e-6, "m^2/s", "kinematic viscosity", "VG 32 at 40 degC (catalogue test "
                   "condition)")
    beta: float = _p(1.0e9, "Pa", "effective bulk modulus in the chambers",
                     "pure oil 1.4-1.8 GPa lowered by entrained air and compliance; "
                     "Merritt's design value is 0.69 GPa")
    beta_line: float = _p(1.0e9, "Pa", "effective bulk modulus in the lines",
                          "steel tube (about 0.5 GPa for hoses)")
    # lines
    L_1: float = _p(1.0, "m", "supply line length", "assumed manifold-to-pump distance")
    d_1: float = _p(0.016, "m", "supply line inner diameter", "laminar at 25 l/min (Re = 1036)")
    L_2: float = _p(1.0, "m", "return line length", "assumed")
    d_2: float = _p(0.020, "m", "return line inner diameter", "laminar at 25 l/min (Re = 829)")
    # servovalve (MOOG G761 catalogue conventions)
    Q_N: float = _p(19 * _LPM, "m^3/s", "rated flow at rated current and dp_N",
                    "G761 catalogue: 19 l/min")
    dp_N: float = _p(70e5, "Pa", "total valve pressure drop of the rating (two lands)",
                     "G761 catalogue: 70 bar, 35 bar per land")
    Q_lk: float = _p(0.5 * _LPM, "m^3/s", "null leakage at P_lk, ports blocked",
                     "about 0.9 l/min at 210 bar scaled by sqrt(70/210)")
    P_lk: float = _p(7.0e6, "Pa", "supply pressure of the null-leakage figure", "as Q_lk")
    i_N: float = _p(0.040, "A", "rated current (current limit of the command)",
                    "G761 ordering code L, parallel coils")
    closing_fraction: float = _p(0.5, "1", "fraction of G_0 left on a closing land at i_N",
                                 "keeps Eq. (17) positive over the whole +-i_N range")
    # cylinder
    D: float = _p(0.050, "m", "bore diameter", "custom MOOG cylinder")
    d: float = _p(0.035, "m", "rod diameter", "custom MOOG cylinder")
    stroke: float = _p(0.20, "m", "stroke", "custom MOOG cylinder")
    x_0: float = _p(0.10, "m", "nominal rod position (operating point)", "mid-stroke")
    V_01: float = _p(3.0e-5, "m^3", "head-side dead volume (at x = 0)",
                     "manifold-mounted valve plus end dead volume")
    V_02: float = _p(3.0e-5, "m^3", "rod-side dead volume (at x = stroke)", "as V_01")
    G_cp: float = _p(0.0, "m^3/(s Pa)", "cross-port leakage conductance (the paper's R_in)",
                     "special low-friction seals: at most 1e-14; the paper drops it")
    F_c: float = _p(50.0, "N", "Coulomb friction force", "low-friction seals, about 0.4 % of "
                    "A_1 P_s")
    v_s: float = _p(1.0e-3, "m/s", "Coulomb smoothing velocity (F_c tanh(v/v_s))",
                    "smooth sign function")
    B_p: float = _p(1000.0, "N s/m", "viscous friction coefficient", "seal viscous friction")
    # masses, incline, sensor
    M_p: float = _p(5.0, "kg", "piston, rod and half the sensor", "assumed")
    M_L: float = _p(100.0, "kg", "load mass", "nominal; the paper varies it (50-500 kg)")
    theta_deg: float = _p(30.0, "deg", "cylinder axis angle from the horizontal",
                          "nominal; the paper varies it (0-90 deg)")
    g: float = _p(9.81, "m/s^2", "gravitational acceleration", "standard")
    K_s: float = _p(2.0e8, "N/m", "force sensor stiffness", "strain-gauge load cell, "
                    "1e8-1e9 N/m typical")
    zeta_s: float = _p(0.7, "1", "force sensor damping ratio",
                       "'first order system with high stiffness and damping'")

    def __post_init__(self):
        problems = []
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                problems.append(f"{f.name} must be a finite number [{f.metadata['unit']}], "
                                f"got {v!r}")
            elif v < 0 and f.name not in ("theta_deg",):
                problems.append(f"{f.name} = {v!r} must not be negative "
                                f"[{f.metadata['unit']}]")
            elif v == 0 and f.name not in ("theta_deg", "G_cp", "F_c", "B_p", "x_0"):
                problems.append(f"{f.name} must be positive [{f.metadata['unit']}], got 0")
        if not problems:
            if not self.d < self.D:
                problems.append(f"rod diameter d = {self.d} m must be smaller than the bore "
                                f"D = {self.D} m")
            if not 0 <= self.x_0 <= self.stroke:
                problems.append(f"x_0 = {self.x_0} m must lie within the stroke "
                                f"[0, {self.stroke}] m")
            if not 0 < self.closing_fraction <= 1:
                problems.append("closing_fraction must be in (0, 1], got "
                                f"{self.closing_fraction}")
            if not self.Q_N / math.sqrt(self.dp_N / 2) > self.G_0:
                problems.append("the rated flow Q_N must exceed the null leakage's land flow "
                                "(G_max > G_0)")
        if problems:
            from lgraph import ParameterError

            raise ParameterError([f"servo parameter {p}" for p in problems])

    # -------------------------------------------------------------- derived values
    @property
    def mu(self) -> float:
        """Dynamic viscosity ``rho nu`` [Pa s]."""
        return self.rho * self.nu

    @property
    def theta(self) -> float:
        """Axis angle from the horizontal ``theta_deg pi/180`` [rad]."""
        return math.radians(self.theta_deg)

    @property
    def A_1(self) -> float:
        """Head-side piston area ``pi D^2/4`` [m^2]."""
        return math.pi * self.D**2 / 4

    @property
    def A_2(self) -> float:
        """Rod-side annulus area ``pi (D^2 - d^2)/4`` [m^2]."""
        return math.pi * (self.D**2 - self.d**2) / 4

    @property
    def G_max(self) -> float:
        """Fully open land conductance ``Q_N/sqrt(dp_N/2)`` [m^3/(s Pa^0.5)]."""
        return self.Q_N / math.sqrt(self.dp_N / 2)

    @property
    def G_0(self) -> float:
        """Null land conductance ``(Q_lk/2)/sqrt(P_lk/2)`` [m^3/(s Pa^0.5)]: at null every land
        sees about ``P_lk/2`` and carries half the leakage; ``C_R,o = 1/G_0^2``."""
        return (self.Q_lk / 2) / math.sqrt(self.P_lk / 2)

    @property
    def C_Ro(self) -> float:
        """Land resistance at valve closure ``1/G_0^2`` [Pa s^2/m^6] (the paper's ``C_R,o``)."""
        return 1.0 / self.G_0**2

    @property
    def K_m(self) -> float:
        """Main-path land gain ``(G_max - G_0)/i_N`` [m^3/(s Pa^0.5 A)] (Eq. 17)."""
        return (self.G_max - self.G_0) / self.i_N

    @property
    def K_l(self) -> float:
        """Leakage-path land gain ``(1 - closing_fraction) G_0/i_N`` [m^3/(s Pa^0.5 A)]."""
        return (1 - self.closing_fraction) * self.G_0 / self.i_N

    def _line(self, length: float, diameter: float) -> tuple[float, float, float]:
        area = math.pi * diameter**2 / 4
        return (128 * self.mu * length / (math.pi * diameter**4), area * length / self.beta_line,
                self.rho * length / area)

    @property
    def R_L1(self) -> float:
        """Supply line laminar resistance ``128 mu L_1/(pi d_1^4)`` [Pa s/m^3]."""
        return self._line(self.L_1, self.d_1)[0]

    @property
    def C_L1(self) -> float:
        """Supply line capacitance ``A L_1/beta_line`` [m^3/Pa]."""
        return self._line(self.L_1, self.d_1)[1]

    @property
    def I_L1(self) -> float:
        """Supply line inertance ``rho L_1/A`` [kg/m^4]."""
        return self._line(self.L_1, self.d_1)[2]

    @property
    def R_L2(self) -> float:
        """Return line laminar resistance ``128 mu L_2/(pi d_2^4)`` [Pa s/m^3]."""
        return self._line(self.L_2, self.d_2)[0]

    @property
    def C_L2(self) -> float:
        """Return line capacitance ``A L_2/beta_line`` [m^3/Pa]."""
        return self._line(self.L_2, self.d_2)[1]

    @property
    def I_L2(self) -> float:
        """Return line inertance ``rho L_2/A`` [kg/m^4]."""
        return self._line(self.L_2, self.d_2)[2]

    @property
    def B_s(self) -> float:
        """Sensor damping ``2 zeta_s sqrt(K_s m_r)``, ``m_r = M_p M_L/(M_p + M_L)`` [N s/m]: the
        sensor mode keeps its damping ratio ``zeta_s`` when the load mass changes."""
        m_r = self.M_p * self.M_L / (self.M_p + self.M_L)
        return 2 * self.zeta_s * math.sqrt(self.K_s * m_r)

    @property
    def F_gp(self) -> float:
        """Gravity on the piston along the axis ``M_p g sin(theta)`` [N]."""
        return self.M_p * self.g * math.sin(self.theta)

    @property
    def F_gL(self) -> float:
        """Gravity on the load along the axis ``M_L g sin(theta)`` [N]."""
        return self.M_L * self.g * math.sin(self.theta)

    def C_1(self, x: float | None = None) -> float:
        """Head chamber capacitance ``(V_01 + A_1 x)/beta`` [m^3/Pa] (default ``x = x_0``)."""
        x = self.x_0 if x is None else x
        return (self.V_01 + self.A_1 * x) / self.beta

    def C_2(self, x: float | None = None) -> float:
        """Rod chamber capacitance ``(V_02 + A_2 (stroke - x))/beta`` [m^3/Pa]."""
        x = self.x_0 if x is None else x
        return (self.V_02 + self.A_2 * (self.stroke - x)) / self.beta

    # ----------------------------------------------------------------- access
    def with_values(self, values: dict[str, float]) -> ServoParameters:
        """A copy with some primary values changed; unknown names are refused.

        Raises
        ------
        lgraph.ParameterError
            Naming every unknown parameter and listing the known ones.
        """
        known = {f.name for f in fields(self)}
        unknown = sorted(set(values) - known)
        if unknown:
            from lgraph import ParameterError

            derived = [n for n in unknown if n in DERIVED]
            msg = [f"unknown servo parameter {n!r}" + (
                " (a derived value: change the primary values it is computed from)"
                if n in derived else "") for n in unknown]
            msg.append("known parameters: " + ", ".join(sorted(known)))
            raise ParameterError(msg)
        return replace(self, **{k: float(v) for k, v in values.items()})

    def symbol_values(self) -> dict[str, float]:
        """The value of every symbol of the symbolic servo model (paper names)."""
        return {name: float(getattr(self, attr)) for name, (attr, *_ ) in SYMBOLS.items()}

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per primary field: name, default, unit, description, source."""
        return [{"name": f.name, "default": None if f.default is MISSING else f.default,
                 **f.metadata} for f in fields(cls)]

    def sheet(self, *, units: Any = None):
        """The parameter sheet: every primary value (unit, description, source) and every
        derived one (its formula), in display units (default :data:`DISPLAY_UNITS`;
        ``units="si"`` for SI; see :func:`lgraph.expressions.display_units.display_units`).

        Returns
        -------
        lgraph.display.tables.Table
            Shown as a table in Jupyter; ``.text()``, ``.markdown()``, ``.csv()``.

        Examples
        --------
        >>> t = ServoParameters().sheet()
        >>> [r for r in t.rows if r["name"] == "P_s"][0]["value"]
        70.0
        >>> "<td>bar</td>" in t._repr_html_()
        True
        """
        from lgraph.display.tables import parameter_table

        rows = [{"name": f.name, "value": float(getattr(self, f.name)), **f.metadata}
                for f in fields(self)]
        rows += [{**r, "source": "derived"} for r in derived_rows(self)]
        return parameter_table(rows, units=units, default=list(DISPLAY_UNITS),
                               title="servo parameters")

    def _repr_html_(self) -> str:
        return self.sheet()._repr_html_()

    def _repr_markdown_(self) -> str:
        return self.sheet()._repr_markdown_()


def derived_rows(p: ServoParameters) -> list[dict[str, Any]]:
    """The derived values of ``p`` with the unit and formula their docstrings state
    (``Head-side piston area ``pi D^2/4`` [m^2].``): ``name``, ``value`` (SI), ``unit``,
    ``description``, ``formula``."""
    import re

    rows = []
    for name in DERIVED:
        doc = " ".join((getattr(ServoParameters, name).__doc__ or "").split())
        unit = re.search(r"\[([^\]]+)\]", doc)
        formula = re.search(r"``([^`]+)``", doc)
        description = re.split(r"``|\[", doc, maxsplit=1)[0].strip().rstrip(".:,")
        rows.append({"name": name, "value": float(getattr(p, name)),
                     "unit": unit.group(1) if unit else "", "description": description,
                     "formula": formula.group(1) if formula else ""})
    return rows


#: Derived values, for messages.
DERIVED = ("mu", "theta", "A_1", "A_2", "G_max", "G_0", "C_Ro", "K_m", "K_l", "R_L1", "C_L1",
           "I_L1", "R_L2", "C_L2", "I_L2", "B_s", "F_gp", "F_gL")

#: Parameter symbols of the symbolic model: paper name -> (attribute of ServoParameters, unit,
#: meaning). The supply pressure ``P_s`` is an input of the model, not a parameter.
SYMBOLS: dict[str, tuple[str, str, str]] = {
    "R_L1": ("R_L1", "Pa*s/m**3", "supply line resistance"),
    "C_L1": ("C_L1", "m**3/Pa", "supply line capacitance"),
    "I_L1": ("I_L1", "kg/m**4", "supply line inertance"),
    "R_L2": ("R_L2", "Pa*s/m**3", "return line resistance"),
    "C_L2": ("C_L2", "m**3/Pa", "return line capacitance"),
    "I_L2": ("I_L2", "kg/m**4", "return line inertance"),
    "i_N": ("i_N", "A", "rated (saturation) current"),
    "G_0": ("G_0", "m**3/(s*Pa**(1/2))", "null land conductance C_R,o^(-1/2)"),
    "K_m": ("K_m", "m**3/(s*Pa**(1/2)*A)", "main-path land gain"),
    "K_l": ("K_l", "m**3/(s*Pa**(1/2)*A)", "leakage-path land gain"),
    "A_1": ("A_1", "m**2", "head-side piston area"),
    "A_2": ("A_2", "m**2", "rod-side annulus area"),
    "L_s": ("stroke", "m", "stroke"),
    "V_01": ("V_01", "m**3", "head-side dead volume"),
    "V_02": ("V_02", "m**3", "rod-side dead volume"),
    "beta": ("beta", "Pa", "chamber bulk modulus"),
    "G_in": ("G_cp", "m**3/(s*Pa)", "cross-port leakage conductance"),
    "M_p": ("M_p", "kg", "piston mass"),
    "B_p": ("B_p", "N*s/m", "viscous friction coefficient"),
    "F_c": ("F_c", "N", "Coulomb friction force"),
    "v_s": ("v_s", "m/s", "Coulomb smoothing velocity"),
    "K_s": ("K_s", "N/m", "sensor stiffness"),
    "B_s": ("B_s", "N*s/m", "sensor damping"),
    "M_L": ("M_L", "kg", "load mass"),
    "theta": ("theta", "rad", "axis angle from the horizontal"),
    "g": ("g", "m/s**2", "gravitational acceleration"),
}
