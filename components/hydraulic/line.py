"""Fluid line of N lumped sections (T, Pi, or the paper's R-C-I)."""

from __future__ import annotations

import sympy as sp

from ..base import Macro, Parameter, Port, params

__all__ = ["Line"]


class Line(Macro):
    """Fluid transmission line as N lumped sections (macro).

    Law
    ---
    The whole line has laminar resistance ``R = 128 mu L/(pi d^4)`` [Pa s/m^3], inertance
    ``I = rho L/A`` [kg/m^4] and capacitance ``C = A L/beta_e`` [m^3/Pa], ``A = pi d^2/4``.
    The effective bulk modulus includes the wall (thin-walled tube of Young's modulus
    ``E_wall`` and thickness ``s_wall``): ``1/beta_e = 1/beta + d/(E_wall s_wall)``; a rigid
    wall if they are absent. Each of the ``N`` sections carries ``R/N``, ``I/N``, ``C/N``:

    - ``config = "T"``: series ``R/2N + I/2N``, shunt ``C/N``, series ``R/2N + I/2N``
      (halves merge between sections, so there are N-1 full series elements inside);
    - ``config = "Pi"``: shunt ``C/2N``, series ``R/N + I/N``, shunt ``C/2N``;
    - ``config = "RCI"``: series ``R/N``, shunt ``C/N``, series ``I/N`` (the paper's lumping of
      its supply line, Eqs. 6-7; the return line is the same with the ports swapped).

    The lumped line is a discretised wave equation with wave speed ``c = sqrt(beta_e/rho)``:
    a line closed at one end has its first resonance at ``c/(4 L)``; N sections reproduce it
    within a fraction of a percent at N = 20 (and the line is usable below about ``N c/(8 L)``).
    ``mu = 0`` gives a lossless line. A shunt capacitance that would sit on a port connected
    to ``"ground"`` is omitted (it is shorted).

    Sign convention
    ---------------
    Flows are positive from ``a`` to ``b``; shunt capacitances go to the hydraulic reference.
    Internal elements are ``<name>_R<k>``, ``<name>_I<k>``, ``<name>_C<k>`` and internal nodes
    ``<name>_n<k>``, ``<name>_m<k>``.

    Examples
    --------
    >>> import lgraph
    >>> from components.hydraulic import Line
    >>> line = Line("L1", ["s", "p"], L=1.0, d=0.016, rho=870, mu=0.02784, beta=1e9, N=2)
    >>> round(float(line.wave_speed))          # m/s
    1072
    >>> g = line.graph()
    >>> [el.name for el in g.elements]
    ['L1_R1', 'L1_I1', 'L1_C1', 'L1_R2', 'L1_I2', 'L1_C2', 'L1_R3', 'L1_I3']
    """

    kind = "hydraulic.Line"
    ports = (Port("a", "hydraulic", "line inlet"), Port("b", "hydraulic", "line outlet"))
    parameters = (
        Parameter("L", "line length", "m", constraint="positive"),
        Parameter("d", "inner diameter", "m", constraint="positive"),
        Parameter("rho", "fluid density", "kg/m^3", constraint="positive"),
        Parameter("mu", "dynamic viscosity (0: lossless line)", "Pa s", constraint="nonnegative"),
        Parameter("beta", "fluid bulk modulus", "Pa", constraint="positive"),
        Parameter("N", "number of lumped sections", "1", default=1, type="integer",
                  constraint="positive", maximum=1000),
        Parameter("config", "section layout", "", default="T", type="choice",
                  choices=("T", "Pi", "RCI")),
        Parameter("E_wall", "Young's modulus of the wall (absent: rigid wall)", "Pa",
                  default=None, constraint="positive"),
        Parameter("s_wall", "wall thickness (absent: rigid wall)", "m", default=None,
                  constraint="positive"),
    )
    example_nodes = ("s", "p")
    example_values = params(L=1.0, d=0.016, rho=870.0, mu=0.02784, beta=1.0e9, N=2)

    def check(self) -> list[str]:
        if self.given("E_wall") != self.given("s_wall"):
            return ["give both E_wall and s_wall (an elastic wall) or neither (a rigid wall)"]
        return []

    # ------------------------------------------------------------- properties
    @property
    def area(self) -> sp.Expr:
        """Flow area ``pi d^2/4`` [m^2]."""
        return sp.pi * self.d**2 / 4

    @property
    def effective_bulk_modulus(self) -> sp.Expr:
        """``beta_e`` [Pa], including wall compliance."""
        if not self.given("E_wall"):
            return self.beta
        return 1 / (1 / self.beta + self.d / (self.E_wall * self.s_wall))

    @property
    def wave_speed(self) -> sp.Expr:
        """``c = sqrt(beta_e/rho)`` [m/s]."""
        return sp.sqrt(self.effective_bulk_modulus / self.rho)

    @property
    def resistance(self) -> sp.Expr:
        """Total laminar resistance [Pa s/m^3]."""
        return 128 * self.mu * self.L / (sp.pi * self.d**4)

    @property
    def inertance(self) -> sp.Expr:
        """Total inertance [kg/m^4]."""
        return self.rho * self.L / self.area

    @property
    def capacitance(self) -> sp.Expr:
        """Total capacitance [m^3/Pa]."""
        return self.area * self.L / self.effective_bulk_modulus

    # ------------------------------------------------------------------ build
    def _series(self, b, k: int, left: str, right: str, frac) -> None:
        """Resistance then inertance from ``left`` to ``right`` (fraction ``frac`` of the line)."""
        if self.active("mu"):
            mid = self.internal(f"m{k}")
            b.element(f"R{k}", "D", "hydraulic", (left, mid), self.resistance * frac)
            left = mid
        b.element(f"I{k}", "T", "hydraulic", (left, right), self.inertance * frac)

    def _shunt(self, b, k: int, node: str, frac) -> None:
        if node == "ground":  # a port held at the reference: the capacitance is shorted
            return
        b.element(f"C{k}", "A", "hydraulic", (node, "ground"), self.capacitance * frac)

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
        else:  # RCI
            nodes = [a, *(self.internal(f"n{k}") for k in range(1, n)), z]
            for k in range(1, n + 1):
                left = nodes[k - 1]
                if self.active("mu"):
                    mid = self.internal(f"m{k}")
                    b.element(f"R{k}", "D", "hydraulic", (left, mid), self.resistance * full)
                    left = mid
                self._shunt(b, k, left, full)
                b.element(f"I{k}", "T", "hydraulic", (left, nodes[k]), self.inertance * full)
