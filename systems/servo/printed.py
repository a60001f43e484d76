r"""The paper's printed equations (5)-(21), transcribed as data.

Each :class:`PrintedEquation` keeps the LaTeX exactly as printed (``latex``) and a plain
transcription of it (``lines``: ``(left, right)`` pairs in the safe-expression syntax, symbol for
symbol and term for term as printed, whatever is wrong in them). :data:`NOMENCLATURE` says what
every printed symbol means in terms of the derived model (the paper's Table I and its text),
with its unit; :mod:`lgraph.systems.servo.compare` holds the two against each other.

Nothing here says which equations are right: that is found by the comparison.

Source: "On model-based control of hydraulic actuators", Eqs. (5)-(21) and Table I.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["NOMENCLATURE", "PRINTED", "REGION", "Meaning", "PrintedEquation"]


@dataclass(frozen=True)
class PrintedEquation:
    """One numbered equation of the paper.

    Attributes
    ----------
    number : str
        The paper's number, e.g. ``"11"``.
    latex : str
        The equation exactly as printed.
    lines : tuple of (str, str)
        ``(left, right)`` sides of each printed line; ``d(X)`` on the left is the time
        derivative of ``X`` (the printed dot). An equality chain ``a = b = c`` is the lines
        ``(a, b)``, ``(b, c)``.
    kind : str
        ``"dynamics"`` (one of the model's state equations), ``"continuity"`` (a node or
        cutset balance), ``"valve"`` (land conductances or resistances as functions of the
        current), ``"control"`` (the control-oriented description).
    assumptions : tuple of str
        What the paper says it assumes for this equation, as substitutions ``"NAME = VALUE"``,
        conditions on the current (``"i_sv > 0"``) or the operating region (affine
        inequalities on model variables, ``"0 < P_1 < P_s"``: :data:`REGION`), transcribed
        from the text around it.
    note : str
        The paper's own words about the equation.
    mirror : tuple of (str, str)
        Symbols the paper says are exchanged for the other sign of the current (below
        Eq. 17: "for negative input commands K_m and K_l are reversed"); the equation is then
        also compared on that branch with them exchanged.
    """

    number: str
    latex: str
    lines: tuple[tuple[str, str], ...]
    kind: str
    assumptions: tuple[str, ...] = ()
    note: str = ""
    mirror: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Meaning:
    """What a printed symbol stands for.

    Attributes
    ----------
    unit : str
        SI unit of the symbol as the paper uses it.
    model : str
        Its value in the derived model: a model symbol (state, algebraic unknown, output,
        input or parameter of :func:`lgraph.systems.servo.symbolic_equations`), or an expression in
        them, in the safe-expression syntax; ``""`` when the symbol is defined by a printed
        equation itself (``K_sv``, ``K_svo``).
    text : str
        The paper's definition (Table I or the text).
    """

    unit: str
    model: str
    text: str = field(default="")


_FLOW = "m**3/s"
_G = "m**3/(s*Pa**(1/2))"

#: Every printed symbol: unit, meaning in the model, the paper's definition.
NOMENCLATURE: dict[str, Meaning] = {
    # states (Table I, Eqs. 6-14)
    "P_CL1": Meaning("Pa", "P_CL1", "pressure at the supply line capacitance"),
    "Q_L1": Meaning(_FLOW, "Q_L1", "flow in the supply line"),
    "P_1": Meaning("Pa", "P_1", "pressure in the head-side chamber"),
    "P_2": Meaning("Pa", "P_2", "pressure in the rod-side chamber"),
    "Q_L2": Meaning(_FLOW, "Q_L2", "flow in the return line"),
    "P_CL2": Meaning("Pa", "P_CL2", "pressure at the return line capacitance"),
    "v_p": Meaning("m/s", "v_p", "piston velocity"),
    "F_Ks": Meaning("N", "F_Ks", "force sensor spring force"),
    "v_L": Meaning("m/s", "v_L", "load velocity"),
    "x_p": Meaning("m", "x_p", "piston position"),
    # bridge variables (text after Table I)
    "P_R1": Meaning("Pa", "P_R1", "pressure drop across orifice R1"),
    "P_R2": Meaning("Pa", "P_R2", "pressure drop across orifice R2"),
    "P_R3": Meaning("Pa", "P_R3", "pressure drop across orifice R3"),
    "P_R4": Meaning("Pa", "P_R4", "pressure drop across orifice R4"),
    "Q_R1": Meaning(_FLOW, "Q_R1", "flow through orifice R1"),
    "Q_R2": Meaning(_FLOW, "Q_R2", "flow through orifice R2"),
    "Q_R3": Meaning(_FLOW, "Q_R3", "flow through orifice R3"),
    "Q_R4": Meaning(_FLOW, "Q_R4", "flow through orifice R4"),
    # inputs and pressures
    "i_sv": Meaning("A", "i_sv", "input current to the servovalve"),
    "P_s": Meaning("Pa", "P_s", "supply pressure"),
    "P_p": Meaning("Pa", "P_p", "servovalve inlet pressure"),
    "P_T": Meaning("Pa", "P_T", "servovalve outlet pressure"),
    "P_L": Meaning("Pa", "P_1 - P_2", "load pressure drop P_L = P_1 - P_2 (text after Eq. 14)"),
    # parameters
    "R_L1": Meaning("Pa*s/m**3", "R_L1", "resistance of the supply line"),
    "C_L1": Meaning("m**3/Pa", "C_L1", "capacitance of the supply line"),
    "I_L1": Meaning("kg/m**4", "I_L1", "inductance (inertance) of the supply line"),
    "R_L2": Meaning("Pa*s/m**3", "R_L2", "resistance of the return line"),
    "C_L2": Meaning("m**3/Pa", "C_L2", "capacitance of the return line"),
    "I_L2": Meaning("kg/m**4", "I_L2", "inductance (inertance) of the return line"),
    "C_1": Meaning("m**3/Pa", "(V_01 + A_1*x_p)/beta", "fluid capacitance of chamber 1"),
    "C_2": Meaning("m**3/Pa", "(V_02 + A_2*(L_s - x_p))/beta", "fluid capacitance of chamber 2"),
    "A_1": Meaning("m**2", "A_1", "head-side piston area"),
    "A_2": Meaning("m**2", "A_2", "rod-side piston area"),
    "R_in": Meaning("Pa*s/m**3", "1/G_in",
                    "internal (cross-port) leakage resistance of the cylinder: an R, like the "
                    "line resistances R_L (the paper does not list it in Table I)"),
    "M_p": Meaning("kg", "M_p", "piston inertia"),
    "M_L": Meaning("kg", "M_L", "load inertia"),
    "B_p": Meaning("N*s/m", "B_p", "viscous friction coefficient"),
    "F(v_p)": Meaning("N", "F_c*tanh(v_p/v_s)", "Coulomb friction"),
    "F_gp": Meaning("N", "M_p*g*sin(theta)", "gravity force on the piston"),
    "F_gL": Meaning("N", "M_L*g*sin(theta)", "gravity force on the load"),
    "B_s": Meaning("N*s/m", "B_s", "damping of the force sensor"),
    "K_s": Meaning("N/m", "K_s", "stiffness of the force sensor"),
    "g": Meaning("m/s**2", "g", "gravitational acceleration"),
    "theta": Meaning("rad", "theta", "angle with respect to the horizontal"),
    # control-oriented symbols (text around Eqs. 15-21)
    "F_p": Meaning("N", "A_1*P_1 - A_2*P_2", "force acting on the cylinder (Eq. 15's "
                   "'derivative of cylinder output force')"),
    "A_p": Meaning("Pa*m", "A_1**2*beta/(V_01 + A_1*x_p) + A_2**2*beta/(V_02 + "
                   "A_2*(L_s - x_p))", "A_p = A_1^2/C_1 + A_2^2/C_2 (text after Eq. 15)"),
    "G_RPA": Meaning(_G, "G_PA", "conductance of the P->A flow path, G_R = C_R^(-1/2)"),
    "G_RPB": Meaning(_G, "G_PB", "conductance of the P->B flow path"),
    "C_RPA": Meaning("Pa*s**2/m**6", "1/G_PA**2", "resistance of the P->A flow path"),
    "C_RPB": Meaning("Pa*s**2/m**6", "1/G_PB**2", "resistance of the P->B flow path"),
    "C_R1": Meaning("Pa*s**2/m**6", "1/G_R1**2", "resistance coefficient of orifice R1"),
    "C_R2": Meaning("Pa*s**2/m**6", "1/G_R2**2", "resistance coefficient of orifice R2"),
    "C_R3": Meaning("Pa*s**2/m**6", "1/G_R3**2", "resistance coefficient of orifice R3"),
    "C_R4": Meaning("Pa*s**2/m**6", "1/G_R4**2", "resistance coefficient of orifice R4"),
    "C_Ro": Meaning("Pa*s**2/m**6", "1/G_0**2", "orifice resistance at servovalve closure"),
    "K_m": Meaning(_G + "/A", "K_m", "main flow path constant"),
    "K_l": Meaning(_G + "/A", "K_l", "leakage flow path constant"),
    "K_sv": Meaning("N/(s*A)", "", "servovalve gain (defined by Eq. 19)"),
    "K_svo": Meaning("N/s", "", "value of the servovalve gain term for i_sv = 0 (Eq. 19)"),
}

#: The operating region the paper assumes for the control-oriented model (Eqs. 20-21: the
#: chamber pressures between tank and supply, so ``sqrt(P_s - P_1)`` is real): inequalities
#: on model variables, under which the derived expressions are shown and compared term by term.
REGION = ("0 < P_1 < P_s", "0 < P_2 < P_s")

#: The printed Eqs. (5)-(21), in the paper's order.
PRINTED: tuple[PrintedEquation, ...] = (
    PrintedEquation(
        "5",
        r"C_{R1}(i_{sv}) = C_{R3}(i_{sv}) = C_{R3}(-i_{sv}) = C_{R,P \rightarrow A} \\ "
        r"C_{R2}(i_{sv}) = C_{R4}(i_{sv}) = C_{R1}(-i_{sv}) = C_{R,P \rightarrow B}",
        (("C_R1(i_sv)", "C_R3(i_sv)"), ("C_R3(i_sv)", "C_R3(-i_sv)"), ("C_R3(-i_sv)", "C_RPA"),
         ("C_R2(i_sv)", "C_R4(i_sv)"), ("C_R4(i_sv)", "C_R1(-i_sv)"), ("C_R1(-i_sv)", "C_RPB")),
        "valve",
        note="Due to symmetry and match of the orifices the magnitude of C_R of any orifice can "
             "be obtained from one orifice for any input command.",
    ),
    PrintedEquation(
        "6", r"\dot{P}_{L1} = ((P_s - P_{CL1})/R_{L1} - Q_{L1})/C_{L1}",
        (("d(P_L1)", "((P_s - P_CL1)/R_L1 - Q_L1)/C_L1"),), "dynamics"),
    PrintedEquation(
        "7", r"\dot{Q}_{L1} = (P_{CL1} - P_{R1} - P_1)/I_{L1}",
        (("d(Q_L1)", "(P_CL1 - P_R1 - P_1)/I_L1"),), "dynamics"),
    PrintedEquation(
        "8", r"\dot{P}_1 = (Q_{L1} - A_1 v_p - Q_{R2} - Q_{R4} - R_{in} P_L)/C_1",
        (("d(P_1)", "(Q_L1 - A_1*v_p - Q_R2 - Q_R4 - R_in*P_L)/C_1"),), "dynamics"),
    PrintedEquation(
        "9", r"\dot{P}_2 = (Q_{R2} + Q_{R4} + A_2 \cdot v_p - Q_{L2} + R_{in} P_L)/C_2",
        (("d(P_2)", "(Q_R2 + Q_R4 + A_2*v_p - Q_L2 + R_in*P_L)/C_2"),), "dynamics"),
    PrintedEquation(
        "10", r"\dot{Q}_{L2} = (P_2 - P_{R3} - P_{CL2})/I_{L2}",
        (("d(Q_L2)", "(P_2 - P_R3 - P_CL2)/I_L2"),), "dynamics"),
    PrintedEquation(
        "11", r"\dot{P}_{CL2} = (Q_{L1} - P_{CL2}/R_{L2})/C_{L2}",
        (("d(P_CL2)", "(Q_L1 - P_CL2/R_L2)/C_L2"),), "dynamics"),
    PrintedEquation(
        "12",
        r"\dot{v}_p = (A_1 P_1 - A_2 P_2 - B_p v_p - B_s (v_p - v_L) - F_{Ks} - F(v_p) "
        r"- F_{gp})/M_p",
        (("d(v_p)", "(A_1*P_1 - A_2*P_2 - B_p*v_p - B_s*(v_p - v_L) - F_Ks - F(v_p) - F_gp)"
                    "/M_p"),), "dynamics"),
    PrintedEquation(
        "13", r"\dot{F}_{Ks} = K_s (v_p - v_L)", (("d(F_Ks)", "K_s*(v_p - v_L)"),),
        "dynamics"),
    PrintedEquation(
        "14", r"\dot{v}_L = (F_{Ks} + B_s (v_p - v_L) - F_{gL})/M_L",
        (("d(v_L)", "(F_Ks + B_s*(v_p - v_L) - F_gL)/M_L"),), "dynamics"),
    PrintedEquation(
        "15",
        r"\dot{F}_p = (Q_{R1} - Q_{R4})A_1/C_1 + (Q_{R3} - Q_{R2})A_2/C_2 + A_p v_p "
        r"- R_{in}(A_1/C_1 + A_2/C_2)P_L",
        (("d(F_p)", "(Q_R1 - Q_R4)*A_1/C_1 + (Q_R3 - Q_R2)*A_2/C_2 + A_p*v_p "
                    "- R_in*(A_1/C_1 + A_2/C_2)*P_L"),), "control",
        note="Eqs. (8) and (9) combined by taking the difference of pressure derivatives "
             "multiplied by the headside and rearside areas; by definition the first part is "
             "the derivative of cylinder output force.",
    ),
    PrintedEquation(
        "16", r"Q_{L1} = Q_{R1} + Q_{R2} \\ Q_{L2} = Q_{R3} + Q_{R4}",
        (("Q_L1", "Q_R1 + Q_R2"), ("Q_L2", "Q_R3 + Q_R4")), "continuity"),
    PrintedEquation(
        "17",
        r"G_{R,P \rightarrow A}(i_{sv}) = K_m \cdot i_{sv} + C_{R,o}^{-1/2} \\ "
        r"G_{R,P \rightarrow B}(i_{sv}) = -K_l \cdot i_{sv} + C_{R,o}^{-1/2}",
        (("G_RPA", "K_m*i_sv + C_Ro**(-1/2)"), ("G_RPB", "-K_l*i_sv + C_Ro**(-1/2)")), "valve",
        assumptions=("i_sv > 0",),
        note="For positive input commands; for negative input commands K_m and K_l are "
             "reversed.",
        mirror=(("K_m", "K_l"),),
    ),
    PrintedEquation(
        "18", r"\dot{F}_p + A_p v_p - K_{sv,o} = K_{sv} \cdot i_{sv}",
        (("d(F_p) + A_p*v_p - K_svo", "K_sv*i_sv"),), "control",
        assumptions=("R_in = oo",),
        note="The cylinder internal hydraulic losses have been neglected.",
    ),
    PrintedEquation(
        "19", r"K_{sv} i + K_{sv,o} = (Q_{R1} - Q_{R4})A_1/C_1 + (Q_{R3} - Q_{R2})A_2/C_2",
        (("K_sv*i_sv + K_svo", "(Q_R1 - Q_R4)*A_1/C_1 + (Q_R3 - Q_R2)*A_2/C_2"),), "control",
        assumptions=("R_in = oo",),
        note="The servovalve gain K_sv and K_sv,o are defined by this equation.",
    ),
    PrintedEquation(
        "20",
        r"K_{sv} i_{sv} + K_{sv,o} = (G_{R,P \rightarrow A} \sqrt{P_s - P_1} - "
        r"G_{R,P \rightarrow B} \sqrt{P_1})A_1/C_1 + (G_{R,P \rightarrow A} \sqrt{P_2} - "
        r"G_{R,P \rightarrow B} \sqrt{P_s - P_2})A_2/C_2",
        (("K_sv*i_sv + K_svo", "(G_RPA*sqrt(P_s - P_1) - G_RPB*sqrt(P_1))*A_1/C_1 "
                               "+ (G_RPA*sqrt(P_2) - G_RPB*sqrt(P_s - P_2))*A_2/C_2"),),
        "control",
        assumptions=("R_in = oo", "P_p = P_s", "P_T = 0", "i_sv > 0", *REGION),
        note="Provided that the pump and tank pressures can approximate the inlet and outlet "
             "pressure of the servovalve.",
        mirror=(("K_m", "K_l"),),
    ),
    PrintedEquation(
        "21",
        r"K_{sv}(P_1, P_2, P_3) = K_m(A_1/C_1 \sqrt{P_s - P_1} + A_2/C_2 \sqrt{P_2}) + "
        r"K_l(A_1/C_1 \sqrt{P_1} + A_2/C_2 \sqrt{P_s - P_2}) \\ "
        r"K_{sv,o}(P_1, P_2, P_3) = C_{R,o}^{-1/2}[A_1/C_1(\sqrt{P_s - P_1} - \sqrt{P_1}) + "
        r"A_2/C_2(\sqrt{P_2} - \sqrt{P_s - P_2})]",
        (("K_sv(P_1, P_2, P_3)", "K_m*(A_1/C_1*sqrt(P_s - P_1) + A_2/C_2*sqrt(P_2)) "
                  "+ K_l*(A_1/C_1*sqrt(P_1) + A_2/C_2*sqrt(P_s - P_2))"),
         ("K_svo(P_1, P_2, P_3)", "C_Ro**(-1/2)*(A_1/C_1*(sqrt(P_s - P_1) - sqrt(P_1)) "
                   "+ A_2/C_2*(sqrt(P_2) - sqrt(P_s - P_2)))")),
        "control",
        assumptions=("R_in = oo", "P_p = P_s", "P_T = 0", "i_sv > 0", *REGION),
        note="Replacing the G_R according to Eq. (17), (20) yields (21).",
        mirror=(("K_m", "K_l"),),
    ),
)
