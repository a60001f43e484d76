"""Fluid line of N lumped sections (T, Pi, or the paper's R-C-I and I-C-R)."""

from __future__ import annotations

import sympy as sp

from lgraph.components.base import Macro, Parameter, Port, params
from lgraph.components.hydraulic.capacitance import Capacitance
from lgraph.components.hydraulic.inertance import Inertance
from lgraph.components.hydraulic.resistance import LaminarResistance
from lgraph.components.parameters import numeric

__all__ = ["Line"]

_GEOMETRY = ("L", "d", "rho", "mu", "beta")
_LUMPED = ("R", "C", "I")


class Line(Macro):
    """Fluid transmission line as N lumped sections (macro).

    Law
    ---
    Give the geometry and the fluid, or the lumped totals ``R``, ``C``, ``I`` directly (not
    both). From geometry the whole line has laminar resistance ``R = 128 mu L/(pi d^4)``
    [Pa s/m^3], inertance ``I = rho L/A`` [kg/m^4] and capacitance ``C = A L/beta_e``
    [m^3/Pa], ``A = pi d^2/4`` (``pi`` is evaluated when the values are numbers; symbolic
    values keep it). The effective bulk modulus includes the wall (thin-walled tube of Young's
    modulus ``E_wall`` and thickness ``s_wall``): ``1/beta_e = 1/beta + d/(E_wall s_wall)``; a
    rigid wall if they are absent. Each of the ``N`` sections carries ``R/N``, ``I/N``,
    ``C/N``:

    - ``config = "T"``: series ``R/2N + I/2N``, shunt ``C/N``, series ``R/2N + I/2N``
      (halves merge between sections, so there are N-1 full series elements inside);
    - ``config = "Pi"``: shunt ``C/2N``, series ``R/N + I/N``, shunt ``C/2N``;
    - ``config = "RCI"``: series ``R/N``, shunt ``C/N``, series ``I/N`` from ``a`` to ``b``
      (the paper's supply line, Eqs. 6-7: ``C P_CL' = (P_s - P_CL)/R - Q_L``,
      ``I Q_L' = P_CL - P_b``);
    - ``config = "ICR"``: series ``I/N``, shunt ``C/N``, series ``R/N`` from ``a`` to ``b``
      (the paper's return line, Eqs. 10-11, with ``a`` at the valve and ``b`` at the tank:
      ``I Q_L' = P_a - P_CL``, ``C P_CL' = Q_L - P_CL/R``).

    The lumped line is a discretised wave equation with wave speed ``c = sqrt(beta_e/rho)``:
    a line closed at one end has its first resonance at ``c/(4 L)``; N sections reproduce it
    within a fraction of a percent at N = 20 (and the line is usable below about ``N c/(8 L)``).
    ``mu = 0`` (or ``R = 0``) gives a lossless line. A shunt capacitance that would sit on a
    port connected to ``"ground"`` is omitted (it is shorted).

    Sign convention
    ---------------
    Flows are positive from ``a`` to ``b``; shunt capacitances go to the hydraulic reference.
    The sections' parts are :class:`LaminarResistance`, :class:`Inertance` and
    :class:`Capacitance` (given ``R``, ``I``, ``C``). Internal elements are ``<name>_R<k>``,
    ``<name>_I<k>``, ``<name>_C<k>`` and internal nodes ``<name>_n<k>``, ``<name>_m<k>``.

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.components.hydraulic import Line
    >>> line = Line("L1", ["s", "p"], L=1.0, d=0.016, rho=870, mu=0.02784, beta=1e9, N=2)
    >>> round(float(line.wave_speed))          # m/s
    1072
    >>> g = line.graph()
    >>> [el.name for el in g.elements]
    ['L1_R1', 'L1_I1', 'L1_C1', 'L1_R2', 'L1_I2', 'L1_C2', 'L1_R3', 'L1_I3']
    >>> Line("L_1", ["s", "p"], L="L_1", d="d_1", rho="rho", mu="mu", beta="beta").resistance
    128*L_1*mu/(pi*d_1**4)

    The paper's return line from lumped values, inertance at the valve side:

    >>> ret = Line("L2", ["t", "ground"], R="R_L2", C="C_L2", I="I_L2", config="ICR")
    >>> [(el.name, el.kind, el.value) for el in ret.graph().elements]
    [('L2_I1', 'T', I_L2), ('L2_C1', 'A', C_L2), ('L2_R1', 'D', R_L2)]
    """

    kind = "hydraulic.Line"
    ports = (Port("a", "hydraulic", "line inlet"), Port("b", "hydraulic", "line outlet"))
    parameters = (
        Parameter("L", "line length", "m", default=None, constraint="positive"),
        Parameter("d", "inner diameter", "m", default=None, constraint="positive"),
        Parameter("rho", "fluid density", "kg/m^3", default=None, constraint="positive"),
        Parameter("mu", "dynamic viscosity (0: lossless line)", "Pa s", default=None,
                  constraint="nonnegative"),
        Parameter("beta", "fluid bulk modulus", "Pa", default=None, constraint="positive"),
        Parameter("R", "total laminar resistance, instead of geometry (0: lossless line)",
                  "Pa s/m^3", default=None, constraint="nonnegative"),
        Parameter("C", "total capacitance, instead of geometry", "m^3/Pa", default=None,
                  constraint="positive"),
        Parameter("I", "total inertance, instead of geometry", "kg/m^4", default=None,
                  constraint="positive"),
        Parameter("N", "number of lumped sections", "1", default=1, type="integer",
                  constraint="positive", maximum=1000),
        Parameter("config", "section layout", "", default="T", type="choice",
                  choices=("T", "Pi", "RCI", "ICR")),
        Parameter("E_wall", "Young's modulus of the wall (absent: rigid wall)", "Pa",
                  default=None, constraint="positive"),
        Parameter("s_wall", "wall thickness (absent: rigid wall)", "m", default=None,
                  constraint="positive"),
    )
    example_nodes = ("s", "p")
    example_values = params(L=1.0, d=0.016, rho=870.0, mu=0.02784, beta=1.0e9, N=2)

    alternatives = ((_GEOMETRY, _LUMPED),)

    def check(self) -> list[str]:
        if self.given("E_wall") != self.given("s_wall"):
            return ["give both E_wall and s_wall (an elastic wall) or neither (a rigid wall)"]
        if self.given("E_wall") and self.given("C"):
            return ["E_wall and s_wall apply to a line given by geometry; with C given "
                    "directly include the wall compliance in C"]
        return []

    @property
    def geometric(self) -> bool:
        """True if the line is given by geometry and fluid, False if by ``R``, ``C``, ``I``."""
        return not self.given("C")

    def _need_geometry(self, what: str) -> None:
        if not self.geometric:
            raise ValueError(f"{self.label}: the {what} needs the line's geometry and fluid "
                             "(L, d, rho, beta); this line was given by R, C, I")

    # ------------------------------------------------------------- properties
    @property
    def area(self) -> sp.Expr:
        """Flow area ``pi d^2/4`` [m^2] (geometry only)."""
        self._need_geometry("flow area")
        return numeric(sp.pi * self.d**2 / 4)

    @property
    def effective_bulk_modulus(self) -> sp.Expr:
        """``beta_e`` [Pa], including wall compliance (geometry only)."""
        self._need_geometry("effective bulk modulus")
        if not self.given("E_wall"):
            return self.beta
        return 1 / (1 / self.beta + self.d / (self.E_wall * self.s_wall))

    @property
    def wave_speed(self) -> sp.Expr:
        """``c = sqrt(beta_e/rho)`` [m/s] (geometry only)."""
        return sp.sqrt(self.effective_bulk_modulus / self.rho)

    @property
    def resistance(self) -> sp.Expr:
        """Total laminar resistance [Pa s/m^3]: ``R``, or ``128 mu L/(pi d^4)``."""
        if not self.geometric:
            return self.R
        return numeric(128 * self.mu * self.L / (sp.pi * self.d**4))

    @property
    def inertance(self) -> sp.Expr:
        """Total inertance [kg/m^4]: ``I``, or ``rho L/A``."""
        if not self.geometric:
            return self.I
        return numeric(self.rho * self.L / self.area)

    @property
    def capacitance(self) -> sp.Expr:
        """Total capacitance [m^3/Pa]: ``C``, or ``A L/beta_e``."""
        if not self.geometric:
            return self.C
        return numeric(self.area * self.L / self.effective_bulk_modulus)

    @property
    def lossy(self) -> bool:
        """True if the line has resistance (``mu`` or ``R`` not zero)."""
        return self.active("mu") if self.geometric else self.active("R")

    # ------------------------------------------------------------------ build
    def _series(self, b, k: int, left: str, right: str, frac) -> None:
        """Resistance then inertance from ``left`` to ``right`` (fraction ``frac`` of the line)."""
        if self.lossy:
            mid = self.internal(f"m{k}")
            self._resistance(b, k, (left, mid), frac)
            left = mid
        self._inertance(b, k, (left, right), frac)

    def _shunt(self, b, k: int, node: str, frac) -> None:
        if node == "ground":  # a port held at the reference: the capacitance is shorted
            return
        b.add(Capacitance(self.internal(f"C{k}"), (node, "ground"), C=self.capacitance * frac))

    def _resistance(self, b, k: int, nodes: tuple[str, str], frac) -> None:
        b.add(LaminarResistance(self.internal(f"R{k}"), nodes, R=self.resistance * frac))

    def _inertance(self, b, k: int, nodes: tuple[str, str], frac) -> None:
        b.add(Inertance(self.internal(f"I{k}"), nodes, I=self.inertance * frac))

    def build(self, b) -> None:
        n, a, z = self.N, self.node("a"), self.node("b")
        full, half = sp.Rational(1, n), sp.Rational(1, 2 * n)
        if self.config == "T":
            shunt = [self.internal(f"n{k}") for k in range(1, n + 1)]
            self._series(b, 1, a, shunt[0], half)
            for k in range(1, n + 1):
                self._shunt(b, k, shunt[k - 1], full)
                self._series(b, k + 1, shunt[k - 1], shunt[k] if k < n else z,
                             half if k == n else full)
        elif self.config == "Pi":
            nodes = [a, *(self.internal(f"n{k}") for k in range(1, n)), z]
            self._shunt(b, 0, a, half)
            for k in range(1, n + 1):
                self._series(b, k, nodes[k - 1], nodes[k], full)
                self._shunt(b, k, nodes[k], half if k == n else full)
        elif self.config == "RCI":
            nodes = [a, *(self.internal(f"n{k}") for k in range(1, n)), z]
            for k in range(1, n + 1):
                left = nodes[k - 1]
                if self.lossy:
                    mid = self.internal(f"m{k}")
                    self._resistance(b, k, (left, mid), full)
                    left = mid
                self._shunt(b, k, left, full)
                self._inertance(b, k, (left, nodes[k]), full)
        else:  # ICR
            nodes = [a, *(self.internal(f"n{k}") for k in range(1, n)), z]
            for k in range(1, n + 1):
                right = self.internal(f"m{k}") if self.lossy else nodes[k]
                self._inertance(b, k, (nodes[k - 1], right), full)
                self._shunt(b, k, right, full)
                if self.lossy:
                    self._resistance(b, k, (right, nodes[k]), full)
