"""Netlist files: the fixed minimum format, extensions, and collected errors."""
# ruff: noqa: E501  (MINIMUM is the issue's text verbatim, long comments included)

import textwrap

import pytest
import sympy as sp

from lgraph import ElementError, NetlistError, TopologyError, ValidationError
from lgraph.io import netlist

MINIMUM = '''
name = "pressure source, line, tank"
[parameters]            # numeric values for symbols; symbols left out stay symbolic
R1 = 5.0e8
[[element]]
name = "Ps"             # unique identifier
kind = "across_source"  # A | T | D | across_source | through_source | transformer | gyrator
domain = "hydraulic"    # electrical | hydraulic | translational | rotational
nodes = ["s", "ground"] # [a, b]: across = v_a - v_b, through flows a -> b; "ground" = the domain's reference
value = "P_s"           # a symbol that is not in [parameters] and names a source value is a model input
[[element]]
name = "Rout"
kind = "D"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "R1"
'''


def test_issue_minimum_reads_exactly_as_written():
    nl = netlist.loads(MINIMUM)
    assert nl.name == "pressure source, line, tank"
    assert nl.parameters == {"R1": 5.0e8}
    eqs = nl.formulate()
    assert eqs.order == 0 and [u.name for u in eqs.inputs] == ["P_s"]
    assert eqs.parameters == ()
    assert sp.simplify(eqs.output("Q_Rout") - sp.Symbol("P_s") / 5.0e8) == 0


SERVO_LIKE = '''
name = "piston"
inputs = ["i_sv"]
[parameters]
A_p = 2e-3
M = 10.0
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "Valve"
kind = "D"
domain = "hydraulic"
nodes = ["s", "a"]
admittance = "K*i_sv*sign(across)*sqrt(Abs(across))"
law = "through*Abs(through)/(K*i_sv)^2"
[[element]]
name = "Ch"
kind = "A"
domain = "hydraulic"
nodes = ["a", "ground"]
value = "(V0 + A_p*x_p)/beta"
[[element]]
name = "pist"
kind = "gyrator"
domain = ["hydraulic", "translational"]
nodes = [["a", "ground"], ["v", "ground"]]
value = "A_p"
[[element]]
name = "Mass"
kind = "A"
domain = "translational"
nodes = ["v", "ground"]
value = "M"
[[displacement]]
name = "x_p"
domain = "translational"
nodes = ["v", "ground"]
'''


def test_extensions_inputs_two_ports_displacements():
    nl = netlist.loads(SERVO_LIKE)
    eqs = nl.formulate()
    assert [u.name for u in eqs.inputs] == ["P_s", "i_sv"]
    assert [s.name for s in eqs.states] == ["P_Ch", "v_Mass", "x_p"]
    P, Ps, K, i, V0, x, beta, v = sp.symbols("P_Ch P_s K i_sv V0 x_p beta v_Mass")
    q = K * i * sp.sign(Ps - P) * sp.sqrt(sp.Abs(Ps - P))
    expected = (q - 2e-3 * v) * beta / (V0 + 2e-3 * x)
    f = sp.lambdify((P, Ps, K, i, V0, x, beta, v), eqs.derivative("P_Ch") - expected)
    assert abs(f(3e6, 7e6, 1e-6, 0.01, 1e-5, 0.05, 1e9, 0.1)) < 1e-6 * 1e9


def test_every_problem_is_collected_once():
    text = textwrap.dedent('''
        name = "bad"
        colour = "red"
        [parameters]
        Rx = 1.0
        [[element]]
        name = "C1"
        kind = "A"
        domain = "hydraulic"
        nodes = ["a", "ground"]
        value = -2e-12
        [[element]]
        name = "L1"
        kind = "T"
        domain = "hydraulic"
        nodes = ["a", "ground"]
        value = "1/("
        [[element]]
        name = "X"
        kind = "resistor"
        domain = "hydraulic"
        nodes = ["a", "ground"]
        [[element]]
        name = "Y"
        kind = "D"
        domain = "hydraulic"
        nodes = ["a", "ground"]
        value = 1.0
        colour = "blue"
    ''')
    with pytest.raises(ValidationError) as exc:
        netlist.loads(text)
    msg = "\n".join(exc.value.problems)
    for needle in ("colour", "C1", "positive", "L1", "cannot read", "'resistor'", "Y"):
        assert needle in msg, needle
    assert len(exc.value.problems) >= 5


def test_topology_errors_from_file():
    text = '''
        [[element]]
        name = "V1"
        kind = "across_source"
        domain = "electrical"
        nodes = ["a", "ground"]
        value = "V_1"
        [[element]]
        name = "V2"
        kind = "across_source"
        domain = "electrical"
        nodes = ["a", "ground"]
        value = "V_2"
    '''
    with pytest.raises(TopologyError, match="V1, V2 form a loop"):
        netlist.loads(textwrap.dedent(text))


def test_toml_syntax_and_unused_parameter():
    with pytest.raises(NetlistError, match="not valid TOML"):
        netlist.loads("name = \n")
    text = MINIMUM.replace("R1 = 5.0e8", "R1 = 5.0e8\nR9 = 1.0")
    with pytest.raises(NetlistError, match="R9"):
        netlist.loads(text)
    with pytest.raises(NetlistError, match="cannot read"):
        netlist.load("/nonexistent/file.toml")


def test_unknown_kind_is_an_element_error():
    text = MINIMUM.replace('kind = "D"', 'kind = "Q"')
    with pytest.raises(ElementError, match="unknown kind 'Q'"):
        netlist.loads(text)
    text = MINIMUM.replace('kind = "D"', 'kind = "hydraulic.NoSuchThing"')
    with pytest.raises(NetlistError, match="NoSuchThing"):
        netlist.loads(text)
