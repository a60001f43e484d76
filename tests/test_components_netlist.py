"""Components in netlist files: a servo rig written with component kinds, symbolic parameters
from [parameters], and every problem of every component reported at once."""

from __future__ import annotations

import pytest
import sympy as sp

from lgraph import ElementError, ValidationError
from lgraph.io import netlist

RIG = '''
name = "valve-controlled cylinder"
[parameters]
P_s = 7.0e6
beta = 1.0e9

[[element]]
name = "Ps"
kind = "hydraulic.PressureSource"
nodes = ["s", "ground"]
p = "P_s"

[[element]]
name = "L1"
kind = "hydraulic.Line"
nodes = ["s", "p"]
L = 1.0
d = 0.016
rho = 870.0
mu = 0.02784
beta = "beta"
config = "RCI"

[[element]]
name = "SV"
kind = "hydraulic.Servovalve"
nodes = { P = "p", T = "ground", A = "a", B = "b" }
i_N = 0.04
G_0 = 2.227e-9
K_m = 4.176e-6
K_l = 2.784e-8

[[element]]
name = "cyl"
kind = "hydraulic.Cylinder"
nodes = { A = "a", B = "b", rod = "r" }
D = 0.05
d = 0.035
L = 0.2
V_01 = 3.0e-5
V_02 = 3.0e-5
beta = "beta"
M_p = 5.0
B_p = 1000.0
F_c = 50.0
x = "x_p"

[[element]]
name = "FS"
kind = "translational.ForceSensor"
nodes = ["r", "l"]
K_s = 2.0e8
B_s = 4.32e4

[[element]]
name = "ML"
kind = "translational.Mass"
nodes = ["l"]
M = 100.0

[[element]]
name = "FgL"
kind = "translational.Gravity"
nodes = ["l"]
m = 100.0
theta = "pi/6"
'''


def test_servo_rig_from_component_kinds():
    nl = netlist.loads(RIG)
    eqs = nl.formulate()
    assert [u.name for u in eqs.inputs] == ["i_sv"]
    names = {s.name for s in eqs.states}
    # paper Eqs. 6-14 (supply line, chambers, piston, sensor, load) plus the position
    assert {"P_L1_C1", "Q_L1_I1", "P_cyl_C1", "P_cyl_C2", "v_cyl_M", "F_FS_K", "v_ML",
            "x_p"} <= names
    assert eqs.parameters == ()
    # the valve inlet (after the line inertance) is a resistive node: one implicit unknown
    assert len(eqs.algebraic_symbols) == 1


def test_every_problem_of_every_component_is_reported():
    bad = RIG.replace("D = 0.05", "D = -0.05").replace("K_s = 2.0e8", "K_s = 0.0") \
             .replace('config = "RCI"', 'config = "X"\nfoo = 1')
    with pytest.raises(ValidationError) as info:
        netlist.loads(bad)
    text = str(info.value)
    for needle in ("element 'cyl' (hydraulic.Cylinder): parameter 'D'",
                   "element 'FS' (translational.ForceSensor): parameter 'K_s'",
                   "element 'L1' (hydraulic.Line): parameter 'config'",
                   "element 'L1' (hydraulic.Line): unknown parameter 'foo'"):
        assert needle in text
    assert isinstance(info.value, ElementError)


def test_unknown_component_kind_lists_the_registered_ones():
    with pytest.raises(ValidationError, match=r"registered component kinds: .*hydraulic\.Orifice"):
        netlist.parse({"element": [{"name": "X", "kind": "hydraulic.Nope", "nodes": ["a", "b"]}]})


def test_symbolic_component_parameters_stay_symbolic():
    nl = netlist.parse({"element": [
        {"name": "Ps", "kind": "hydraulic.PressureSource", "nodes": ["s", "ground"], "p": "P_s"},
        {"name": "R", "kind": "hydraulic.Orifice", "nodes": ["s", "ground"], "C_R": "C_R1"},
    ]})
    eqs = nl.graph.formulate()
    assert sp.Symbol("C_R1") in eqs.parameters
    assert sp.Symbol("P_s") in eqs.inputs
