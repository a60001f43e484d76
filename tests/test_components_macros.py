"""Macros are made of leaf components (``Builder.add``): each law is written once.

A macro's graph must be exactly the graph of its parts added one by one (same elements, laws
and equations), its elements must say which leaf component states their law, and a part's
constraints, inputs and names must reach the graph as if the part had been added alone.
"""

from __future__ import annotations

import pytest
import sympy as sp

import lgraph
from lgraph.components.base import Macro, Port
from lgraph.components.electrical import DCMotor, Inductor, Resistor, VoltageSource
from lgraph.components.hydraulic import (
    Capacitance,
    Chamber,
    Cylinder,
    Inertance,
    LaminarResistance,
    Leakage,
    Line,
    Piston,
    PressureSource,
    Servovalve,
    VariableOrifice,
)
from lgraph.components.mechanical import (
    Damper,
    ForceSensor,
    Friction,
    Inertia,
    Mass,
    RotaryDamper,
    Spring,
)

S = sp.Symbol
CYL = dict(A_1="A_1", A_2="A_2", L="L_s", V_01="V_01", V_02="V_02", beta="beta", M_p="M_p",
           B_p="B_p", F_c="F_c", v_s="v_s", G_cp="G_in", x="x_p")


def _laws(g):
    return {el.name: (el.kind, el.value, el.law, el.admittance,
                      tuple((e.a, e.b) for e in el.edges)) for el in g.elements}


def _same_equations(g1, g2):
    e1, e2 = g1.formulate(), g2.formulate()
    assert [s.name for s in e1.states] == [s.name for s in e2.states]
    for f1, f2 in zip(e1.rhs, e2.rhs, strict=True):
        assert sp.simplify(f1 - f2) == 0


def test_cylinder_is_its_parts():
    g = lgraph.LinearGraph("macro")
    Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, **CYL).add_to(g)
    h = lgraph.LinearGraph("parts")
    x = S("x_p")
    h.add_displacement("x_p", "translational", ("r", "ground"))
    Chamber("cyl_C1", ("a", "ground"), V0="V_01", A="A_1", x=x, beta="beta").add_to(h)
    Chamber("cyl_C2", ("b", "ground"), V0="V_02", A="A_2", x=S("L_s") - x,
            beta="beta").add_to(h)
    Piston("cyl_A1", (("a", "ground"), ("r", "ground")), A="A_1").add_to(h)
    Piston("cyl_A2", (("b", "ground"), ("ground", "r")), A="A_2").add_to(h)
    Mass("cyl_M", ["r"], M="M_p").add_to(h)
    Damper("cyl_Bp", ("r", "ground"), B="B_p").add_to(h)
    Friction("cyl_Fc", ("r", "ground"), F_c="F_c", v_s="v_s").add_to(h)
    Leakage("cyl_leak", ("a", "b"), G_lk="G_in").add_to(h)
    for gr in (g, h):
        PressureSource("PA", ("a", "ground"), p="p_A").add_to(gr)
        PressureSource("PB", ("b", "ground"), p="p_B").add_to(gr)
    assert _laws(g) == _laws(h)
    _same_equations(g, h)
    parts = {el.name: el.info.get("part") for el in g.elements if el.name.startswith("cyl")}
    assert parts == {"cyl_C1": "hydraulic.Chamber", "cyl_C2": "hydraulic.Chamber",
                     "cyl_A1": "hydraulic.Piston", "cyl_A2": "hydraulic.Piston",
                     "cyl_M": "translational.Mass", "cyl_Bp": "translational.Damper",
                     "cyl_Fc": "translational.Friction", "cyl_leak": "hydraulic.Leakage"}
    assert all(el.info["component"] == "hydraulic.Cylinder" and el.info["instance"] == "cyl"
               for el in g.elements if el.name.startswith("cyl"))


def test_cylinder_stops_and_refined_chamber_constraints():
    cyl = Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2,
                   V_01=3e-5, V_02=3e-5, beta=1e9, M_p=5.0, K_stop=1e7, B_stop=1e4, x="x_p")
    g = cyl.graph()
    assert g.element("cyl_stop").info["part"] == "translational.ForceSource"
    assert "part" not in g.element("cyl_stopB").info  # contact damping: the cylinder's own law
    volumes = [c for c in g.constraints if "volume" in c.what]
    # one constraint per chamber volume: the cylinder's, which replaces the chamber's own
    assert [(c.owner, c.kind) for c in volumes] == [("cyl_C1", "positive"),
                                                    ("cyl_C2", "positive")]
    assert "head-chamber volume" in volumes[0].what and "rod-chamber" in volumes[1].what
    assert all("end stops are too soft" in c.hint for c in volumes)
    x = S("x_p")
    assert sp.simplify(volumes[0].expr - (3e-5 + cyl.head_area * x)) == 0
    # a chamber on its own keeps its own constraint
    alone = Chamber("C1", ("a", "ground"), V0=3e-5, A=2e-3, x="x_p", beta=1e9).graph()
    assert [c.what for c in alone.constraints if "volume" in c.what] == [
        "element 'C1' (hydraulic.Chamber): chamber volume V0 + A*x = 0.002*x_p + 3.0e-5"]


def test_servovalve_lands_are_variable_orifices():
    common = dict(i_N=0.04, G_0=2.227e-9, K_m=4.176e-6, K_l=2.784e-8)
    for options in ({}, {"intermediates": "named"}, {"f_n": 130.0, "zeta": 0.7},
                    {"p_tr": 1e4}):
        sv = Servovalve("SV", {"P": "p", "T": "t", "A": "a", "B": "b"}, **common, **options)
        g = sv.graph()
        land = {(el.name, el.info.get("part")) for el in g.elements if "_R" in el.name}
        assert land == {(f"SV_R{k}", "hydraulic.VariableOrifice") for k in range(1, 5)}
        # the land law is the orifice's: rebuild R1 from its conductance and compare
        g_pa = S("SV_G_PA") if options.get("intermediates") else sv.conductance_PA()
        alone = VariableOrifice("SV_R1", ("p", "a"), G=g_pa, p_tr=options.get("p_tr"))
        assert g.element("SV_R1").admittance == alone.graph().element("SV_R1").admittance
        assert g.inputs() == (S("i_sv"),)  # the spool position is a state, not an input
    g = Servovalve("SV", {"P": "p", "T": "t", "A": "a", "B": "b"}, **common, f_n=130.0).graph()
    assert {el.name: el.info["part"] for el in g.elements if "_R" not in el.name} == {
        "SV_spool": "translational.Mass", "SV_damp": "translational.Damper",
        "SV_drive": "translational.ForceSource"}


@pytest.mark.parametrize("config", ["T", "Pi", "RCI", "ICR"])
def test_line_sections_are_leaf_components(config):
    line = Line("L1", ["s", "p"], R="R", C="C", I="I", N=2, config=config)
    g = line.graph()
    want = {"R": ("hydraulic.LaminarResistance", LaminarResistance),
            "I": ("hydraulic.Inertance", Inertance), "C": ("hydraulic.Capacitance", Capacitance)}
    for el in g.elements:
        kind, cls = want[el.name.split("_")[1][0]]
        assert el.info["part"] == kind and el.kind == cls.element_kind


def test_force_sensor_and_motor_are_their_parts():
    g = ForceSensor("FS", ["r", "l"], K_s="K_s", B_s="B_s").graph()
    h = lgraph.LinearGraph("parts")
    Spring("FS_K", ("r", "l"), K="K_s").add_to(h)
    Damper("FS_B", ("r", "l"), B="B_s").add_to(h)
    assert _laws(g) == _laws(h)

    mot = DCMotor("mot", {"p": "v", "n": "ground", "shaft": "w"}, k="k", R_a="R_a", L_a="L_a",
                  J="J", B="B")
    g = lgraph.LinearGraph("motor")
    VoltageSource("Vs", ("v", "ground"), V="V_in").add_to(g)
    mot.add_to(g)
    h = lgraph.LinearGraph("parts")
    VoltageSource("Vs", ("v", "ground"), V="V_in").add_to(h)
    Resistor("mot_Ra", ("v", "mot_m"), R="R_a").add_to(h)
    Inductor("mot_La", ("mot_m", "mot_e"), L="L_a").add_to(h)
    h.add_transformer("mot_k", ("electrical", "rotational"),
                      (("mot_e", "ground"), ("w", "ground")), "1/k")
    Inertia("mot_J", ["w"], J="J").add_to(h)
    RotaryDamper("mot_B", ("w", "ground"), B="B").add_to(h)
    assert _laws(g) == _laws(h)
    _same_equations(g, h)


class _Feed(Macro):
    """A supply line into a volume, for testing nested macros (``Q = C dP/dt``)."""

    kind = "test.Feed"
    ports = (Port("a", "hydraulic"), Port("b", "hydraulic"))

    def build(self, b):
        b.add(Line(self.internal("line"), [self.node("a"), self.node("b")], R="R", C="C",
                   I="I", config="RCI"))
        b.add(VariableOrifice(self.internal("valve"), (self.node("b"), "ground"),
                              G="G_v*u_v", u="u_v"))


def test_nested_macro_records_the_innermost_part_and_declares_part_inputs():
    g = _Feed("F", ["s", "p"]).graph()
    info = {el.name: el.info for el in g.elements}
    assert info["F_line_C1"] == {"component": "test.Feed", "instance": "F",
                                 "part": "hydraulic.Capacitance"}
    assert info["F_valve"]["part"] == "hydraulic.VariableOrifice"
    assert S("u_v") in g.inputs()  # a part's bare-symbol input is declared


def test_macro_names_clash_all_or_nothing():
    g = lgraph.LinearGraph()
    Capacitance("F_line_C1", ("x", "ground"), C=1e-12).add_to(g)
    with pytest.raises(lgraph.ElementError, match="'F_line_C1' is already used"):
        _Feed("F", ["s", "p"]).add_to(g)
    assert [el.name for el in g.elements] == ["F_line_C1"]
