"""The servosystem of the paper's Fig. 3, built from ``components/`` only.

Constant-pressure supply ``P_s`` (an input), supply line lumped R-C-I (Eqs. 6-7), four-land
servovalve bridge driven by ``i_sv`` (orifices ``R1 = P->A``, ``R2 = P->B``, ``R3 = B->T``,
``R4 = A->T``, the exact piecewise-linear land conductances of Eq. 17), return line lumped
I-C-R to the tank (Eqs. 10-11), single-rod cylinder with position-dependent chamber
capacitances, cross-port leakage ``G_in``, piston mass with viscous and Coulomb friction, the
force sensor (spring ``K_s`` and damper ``B_s`` between rod and load), the load mass and gravity
on both masses along the incline.

The equations are derived symbolically once per variant, with the paper's symbols as parameters
(``R_L1``, ``C_L1``, ``A_1``, ``K_m`` ...) and the paper's names for states and unknowns;
numbers come from :class:`~lgraph.systems.servo.parameters.ServoParameters` at compile time.

Variants
--------
- ``"servo"``: free motion, the load on the incline (10 states: the paper's nine and the piston
  position ``x_p``, on which the chamber capacitances depend).
- ``"servo-constrained"``: the rod pushes a fixed wall through the sensor; the load equation
  (14) drops out (9 states).
- ``ideal_supply=True`` (either variant): the controller's view, ``P_p = P_s`` and ``P_T = 0``:
  the lines are removed, the valve's P port on the source and its T port on the tank.

Switching: the paper's Eq. (17) is the exact ``Max``/``Min`` form (``switching="piecewise"``,
the default here). ``switching="smooth"`` gives the component's analytic form, which moves the
null bias current by a few percent (see :class:`lgraph.components.hydraulic.Servovalve`).

Examples
--------
>>> from lgraph.systems.servo import symbolic_equations
>>> eqs = symbolic_equations()
>>> [s.name for s in eqs.states]
['P_CL1', 'Q_L1', 'Q_L2', 'P_CL2', 'P_1', 'P_2', 'v_p', 'F_Ks', 'v_L', 'x_p']
>>> [z.name for z in eqs.algebraic_symbols]
['P_R1', 'P_R3']
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import lgraph
from lgraph import components
from lgraph.components.hydraulic import Cylinder, Line, PressureSource, Servovalve
from lgraph.components.mechanical import ForceSensor, Gravity, Mass
from lgraph.memo import remember

__all__ = ["PAPER_NAMES", "VARIANTS", "servo_graph", "symbolic_equations"]

VARIANTS = ("servo", "servo-constrained")

#: Component variable names -> the paper's names.
PAPER_NAMES = {
    "P_L1_C1": "P_CL1", "Q_L1_I1": "Q_L1", "P_cyl_C1": "P_1", "P_cyl_C2": "P_2",
    "Q_L2_I1": "Q_L2", "P_L2_C1": "P_CL2", "v_cyl_M": "v_p", "F_FS_K": "F_Ks", "v_ML": "v_L",
    **{f"{v}_SV_R{k}": f"{v}_R{k}" for k in (1, 2, 3, 4) for v in ("P", "Q")},
    "SV_G_PA": "G_PA", "SV_G_PB": "G_PB",
}


def servo_graph(variant: str = "servo", *, ideal_supply: bool = False,
                switching: str = "piecewise", measured_ports: bool = False
                ) -> lgraph.LinearGraph:
    """The linear graph of the servo with the paper's symbols as parameters.

    Parameters
    ----------
    variant : {"servo", "servo-constrained"}
    ideal_supply : bool
        The controller's view: no lines, ``P_p = P_s``, ``P_T = 0``.
    switching : {"piecewise", "smooth"}
        Form of the land conductances (the paper's Eq. 17 is piecewise).
    measured_ports : bool
        A richer controller's view (with ``ideal_supply=True``): no lines, the valve's P and T
        ports on pressure sources ``P_p`` and ``P_T`` (the port pressures, measured) instead
        of ``P_s`` and the tank (:mod:`lgraph.systems.servo.full_control`).

    Returns
    -------
    lgraph.LinearGraph
    """
    if variant not in VARIANTS:
        raise lgraph.InputError(f"unknown servo variant {variant!r}; choose one of "
                                f"{', '.join(VARIANTS)}")
    if measured_ports and not ideal_supply:
        raise lgraph.InputError("servo_graph: measured_ports=True is a controller's view "
                                "without lines; give ideal_supply=True as well")
    g = lgraph.LinearGraph(variant + ("-ideal" if ideal_supply else "")
                           + ("-ports" if measured_ports else ""))
    inlet, outlet = ("p", "t") if not ideal_supply or measured_ports else ("s", "ground")
    parts = [PressureSource("Ps", ("s", "ground"), p="P_s")]
    if measured_ports:  # the port pressures as the controller's measured inputs
        parts = [PressureSource("Pp", ("p", "ground"), p="P_p"),
                 PressureSource("PT", ("t", "ground"), p="P_T")]
    if not ideal_supply:
        parts += [Line("L1", ("s", "p"), R="R_L1", C="C_L1", I="I_L1", config="RCI"),
                  Line("L2", ("t", "ground"), R="R_L2", C="C_L2", I="I_L2", config="ICR")]
    parts += [
        Servovalve("SV", {"P": inlet, "T": outlet, "A": "a", "B": "b"}, i="i_sv", i_N="i_N",
                   G_0="G_0", K_m="K_m", K_l="K_l", switching=switching,
                   intermediates="named"),
        Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, A_1="A_1", A_2="A_2", L="L_s",
                 V_01="V_01", V_02="V_02", beta="beta", M_p="M_p", B_p="B_p", F_c="F_c",
                 v_s="v_s", G_cp="G_in", x="x_p"),
        Gravity("Fgp", ["r"], m="M_p", theta="theta", g="g"),
    ]
    if variant == "servo":
        parts += [ForceSensor("FS", ("r", "l"), K_s="K_s", B_s="B_s"),
                  Mass("ML", ["l"], M="M_L"),
                  Gravity("FgL", ["l"], m="M_L", theta="theta", g="g")]
    else:
        parts.append(ForceSensor("FS", ("r", "ground"), K_s="K_s", B_s="B_s"))
    for part in parts:
        part.add_to(g)
    if not ideal_supply:  # the paper's bridge unknowns P_R1, Q_R2, P_R3, Q_R4
        g.prefer_in_tree("SV_R1", "SV_R3")
    return g


#: What the servo's derived data depend on besides lgraph: the components and this package.
SOURCES = (components, Path(__file__).parent)


@lru_cache(maxsize=8)
def symbolic_equations(variant: str = "servo", *, ideal_supply: bool = False,
                       switching: str = "piecewise", measured_ports: bool = False
                       ) -> lgraph.StateEquations:
    """The derived state equations with the paper's names (cached per variant, in memory
    and across processes: :func:`lgraph.memo.remember`).

    The land conductances ``G_PA``, ``G_PB`` (Eq. 17) and the land flows ``Q_R1`` ...
    ``Q_R4`` stay named intermediates (``eqs.definitions``; ``eqs.expand()`` substitutes
    them), so the printed equations read like the paper's Eqs. (8)-(9). ``measured_ports``:
    see :func:`servo_graph`.

    Examples
    --------
    >>> eqs = symbolic_equations("servo-constrained")
    >>> eqs.order, "v_L" in [s.name for s in eqs.states]
    (9, False)
    """
    def derive():
        eqs = servo_graph(variant, ideal_supply=ideal_supply, switching=switching,
                          measured_ports=measured_ports).formulate()
        names = ({o.symbol.name for o in eqs.outputs} | {s.name for s in eqs.states}
                 | {d.name for d in eqs.definitions})
        return eqs.rename({k: v for k, v in PAPER_NAMES.items() if k in names})

    # derived once per content (variant, options, the source of lgraph, the components and
    # this package), then loaded from the private disk memo (lgraph.memo)
    key = (variant, bool(ideal_supply), switching) + (("ports",) if measured_ports else ())
    return remember("servo plant equations", key, derive,
                    sources=SOURCES, expect=lgraph.StateEquations)
