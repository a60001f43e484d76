"""The paper's servo (Fig. 3) built from components, in any build order (a test helper).

Supply 70 bar, supply line R-C-I, four-land servovalve (G761 class), return line I-C-R to the
tank, single-rod cylinder with viscous friction, force sensor (spring and damper), load mass
with gravity on a 30 degree incline. Values after the project's servo parameter set.
"""

from __future__ import annotations

import math
import random

import lgraph
from lgraph.components.hydraulic import Cylinder, Line, PressureSource, Servovalve
from lgraph.components.mechanical import Damper, Gravity, Mass, Spring

LPM = 1e-3 / 60
PS = 70e5
THETA = math.pi / 6
PAPER_NAMES = {"P_L1_C1": "P_CL1", "Q_L1_I1": "Q_L1", "P_cyl_C1": "P_1", "P_cyl_C2": "P_2",
               "Q_L2_I1": "Q_L2", "P_L2_C1": "P_CL2", "v_cyl_M": "v_p", "F_Ks": "F_Ks",
               "v_ML": "v_L"}


def components_of(*, switching: str = "smooth"):
    """The servo's components (not yet added to a graph)."""
    line = {"d": 0.016, "rho": 870.0, "mu": 0.02784, "beta": 1.0e9, "N": 1}
    return [
        PressureSource("Ps", ("s", "ground"), p="P_s"),
        Line("L1", ("s", "p"), L=2.0, config="RCI", **line),
        Servovalve.from_datasheet("SV", {"P": "p", "T": "t", "A": "a", "B": "b"},
                                  Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=PS, i_N=0.04,
                                  switching=switching),
        Line("L2", ("t", "ground"), L=2.0, config="ICR", **line),
        Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
                 V_02=3e-5, beta=1e9, M_p=5.0, x="x_p", B_p=1000.0),
        Spring("Ks", ("r", "l"), K=2e8),
        Damper("Bs", ("r", "l"), B=4.32e4),
        Mass("ML", ["l"], M=100.0),
        Gravity("FgL", ["l"], m=100.0, theta=THETA),
    ]


def servo_graph(*, seed: int | None = None, switching: str = "smooth",
                prefer: tuple[str, ...] = ()) -> lgraph.LinearGraph:
    """The servo graph; ``seed`` shuffles the order in which components are added."""
    comps = components_of(switching=switching)
    if seed is not None:
        random.Random(seed).shuffle(comps)
    g = lgraph.LinearGraph("servo")
    for c in comps:
        c.add_to(g)
    if prefer:
        g.prefer_in_tree(*prefer)
    return g
