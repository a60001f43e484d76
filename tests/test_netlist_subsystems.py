"""Subsystems in netlists: instances expand to the same equations as the hand-flattened graph,
parameters and port connections per instance, nesting, quantities, every error collected with
the instance and the element named, recursion and blow-up refused, the writer round trip."""

import pytest
import sympy as sp

import lgraph
from lgraph.errors import LGraphError, NetlistError
from lgraph.io import netlist

SECTION = """
[[subsystem]]
name = "line_section"
description = "one lumped section of a fluid line: inertance, resistance, capacitance"
ports = ["a", "b"]
parameters = {R = "R_s", L = "L_s", C = "C_s"}

[[subsystem.element]]
name = "L"
kind = "T"
domain = "hydraulic"
nodes = ["a", "m"]
value = "L"

[[subsystem.element]]
name = "R"
kind = "D"
domain = "hydraulic"
nodes = ["m", "b"]
value = "R"

[[subsystem.element]]
name = "C"
kind = "A"
domain = "hydraulic"
nodes = ["b", "ground"]
value = "C"
"""


def line_text(n=5, extra=""):
    nodes = [f"n{i}" for i in range(n + 1)]
    inst = "".join(f"""
[[element]]
name = "sec{i + 1}"
subsystem = "line_section"
nodes = {{a = "{nodes[i]}", b = "{nodes[i + 1]}"}}
""" for i in range(n))
    return SECTION + f"""
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["n0", "ground"]
value = "P_s"
{inst}
[[element]]
name = "Rout"
kind = "D"
domain = "hydraulic"
nodes = ["{nodes[-1]}", "ground"]
value = "R_out"
{extra}"""


def line_by_hand(n=5, values=None):
    """The same line built element by element, names as the instances give them."""
    values = values or {}
    g = lgraph.LinearGraph("line")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), "P_s")
    for i in range(1, n + 1):
        a, b, m = f"n{i - 1}", f"n{i}", f"sec{i}.m"
        v = values.get(i, {})
        g.add_T(f"sec{i}_L", "hydraulic", (a, m), v.get("L", "L_s"))
        g.add_D(f"sec{i}_R", "hydraulic", (m, b), v.get("R", "R_s"))
        g.add_A(f"sec{i}_C", "hydraulic", (b, "ground"), v.get("C", "C_s"))
    g.add_D("Rout", "hydraulic", (f"n{n}", "ground"), "R_out")
    return g


def same(a, b):
    assert [s.name for s in a.states] == [s.name for s in b.states]
    assert a.inputs == b.inputs and set(a.parameters) == set(b.parameters)
    for x, y in zip(a.rhs, b.rhs, strict=True):
        assert sp.simplify(x - y) == 0


def test_five_sections_give_the_equations_of_the_hand_built_line():
    nl = netlist.loads(line_text(5))
    names = [el.name for el in nl.graph.elements]
    assert names[:4] == ["Ps", "sec1_L", "sec1_R", "sec1_C"] and len(names) == 17
    el = nl.graph.element("sec3_R")
    assert el.info["description"] == "element 'R' of instance 'sec3' (subsystem 'line_section')"
    eqs = nl.graph.formulate()
    assert len(eqs.states) == 10  # one inertance flow and one capacitance pressure per section
    same(eqs, line_by_hand(5).formulate())


def test_steady_state_of_the_line_is_the_resistive_divider():
    """Independent check: at steady state every inertance is a short and every capacitance
    open, so the outlet pressure is P_s R_out / (R_out + 5 R_s)."""
    nl = netlist.loads(line_text(5))
    eqs = nl.graph.formulate()
    sol = sp.solve(list(eqs.rhs), [s.symbol for s in eqs.states], dict=True)[0]
    p_out = sol[sp.Symbol("P_sec5_C")]
    R_s, R_out, P_s = sp.symbols("R_s R_out P_s")
    assert sp.simplify(p_out - P_s * R_out / (R_out + 5 * R_s)) == 0


def test_instances_take_their_own_parameters_and_connections():
    text = line_text(2).replace(
        'name = "sec2"\nsubsystem = "line_section"\nnodes = {a = "n1", b = "n2"}',
        'name = "sec2"\nsubsystem = "line_section"\nnodes = ["n1", "n2"]\nR = "2*R_s"\nC = 3e-12')
    nl = netlist.loads(text)
    g = nl.graph
    assert g.element("sec2_R").value == 2 * sp.Symbol("R_s")
    assert g.element("sec2_C").value == sp.Float(3e-12)
    assert g.element("sec1_R").value == sp.Symbol("R_s")
    same(nl.graph.formulate(), line_by_hand(2, {2: {"R": "2*R_s", "C": 3e-12}}).formulate())


DRIVE = """
[[subsystem]]
name = "chamber"
ports = ["p", "x"]
parameters = {V0 = 1e-4, A = "A_p", beta = 1e9}
required = ["pos"]
[[subsystem.element]]
name = "C"
kind = "A"
domain = "hydraulic"
nodes = ["p", "ground"]
value = "(V0 + A*pos)/beta"
[[subsystem.element]]
name = "piston"
kind = "gyrator"
domain = ["hydraulic", "translational"]
nodes = [["p", "ground"], ["x", "ground"]]
value = "A"

[[subsystem]]
name = "drive"
description = "a cylinder with one chamber pushing a load mass against a spring"
ports = ["supply"]
parameters = {M = 10.0, k = 1e5, R_in = 1e10}
[[subsystem.displacement]]
name = "x"
domain = "translational"
nodes = ["rod", "ground"]
[[subsystem.element]]
name = "Rin"
kind = "D"
domain = "hydraulic"
nodes = ["supply", "p"]
value = "R_in"
[[subsystem.element]]
name = "ch"
subsystem = "chamber"
nodes = {p = "p", x = "rod"}
pos = "x"
[[subsystem.element]]
name = "load"
kind = "A"
domain = "translational"
nodes = ["rod", "ground"]
value = "M"
[[subsystem.element]]
name = "spring"
kind = "T"
domain = "translational"
nodes = ["rod", "ground"]
value = "1/k"

[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "left"
subsystem = "drive"
nodes = ["s"]
[[element]]
name = "right"
subsystem = "drive"
nodes = {supply = "s"}
M = "M_right"
"""


def drive_by_hand():
    g = lgraph.LinearGraph("drives")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    for side, M in (("left", 10.0), ("right", "M_right")):
        g.add_displacement(f"{side}_x", "translational", (f"{side}.rod", "ground"))
        g.add_D(f"{side}_Rin", "hydraulic", ("s", f"{side}.p"), 1e10)
        g.add_A(f"{side}_ch_C", "hydraulic", (f"{side}.p", "ground"),
                f"(1e-4 + A_p*{side}_x)/1e9")
        g.add_gyrator(f"{side}_ch_piston", ["hydraulic", "translational"],
                      [(f"{side}.p", "ground"), (f"{side}.rod", "ground")], "A_p")
        g.add_A(f"{side}_load", "translational", (f"{side}.rod", "ground"), M)
        g.add_T(f"{side}_spring", "translational", (f"{side}.rod", "ground"), "1/1e5")
    return g


def test_nested_subsystems_with_a_displacement_give_the_hand_built_equations():
    nl = netlist.loads(DRIVE)
    g = nl.graph
    assert [d.name for d in g.displacements] == ["left_x", "right_x"]
    # the chamber's volume follows its own instance's rod
    assert g.element("right_ch_C").value.free_symbols == {sp.Symbol("A_p"),
                                                          sp.Symbol("right_x")}
    assert g.element("left_load").value == sp.Float(10.0)
    assert g.element("right_load").value == sp.Symbol("M_right")
    same(g.formulate(), drive_by_hand().formulate())


def test_writer_flattens_and_reads_back_to_the_same_equations():
    for text in (line_text(5), DRIVE):
        nl = netlist.loads(text)
        written = nl.dumps()
        assert "subsystem" not in written.split("description")[0]
        assert "[[subsystem]]" not in written
        again = netlist.loads(written)
        assert [e.name for e in again.graph.elements] == [e.name for e in nl.graph.elements]
        same(again.graph.formulate(), nl.graph.formulate())
        assert again.graph.element(nl.graph.elements[2].name).info["description"] == \
            nl.graph.elements[2].info["description"]


def test_a_quantity_argument_is_checked_where_it_is_used_whole():
    nl = netlist.loads(line_text(1).replace(
        'nodes = {a = "n0", b = "n1"}', 'nodes = {a = "n0", b = "n1"}\nR = "5 bar/(mL/s)"'))
    assert nl.graph.element("sec1_R").value == sp.Float(5e5 / 1e-6)
    with pytest.raises(LGraphError) as exc:
        netlist.loads(line_text(1).replace(
            'nodes = {a = "n0", b = "n1"}', 'nodes = {a = "n0", b = "n1"}\nR = "5 bar"'))
    assert "sec1" in str(exc.value) and "5 bar" in str(exc.value)


def problems(text):
    with pytest.raises(LGraphError) as exc:
        netlist.loads(text)
    return exc.value.problems


def test_every_instance_error_is_collected_and_names_instance_and_element():
    bad = SECTION.replace('value = "R"', 'value = "R*Z"') + """
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["n0", "ground"]
value = "P_s"
[[element]]
name = "s1"
subsystem = "line_section"
nodes = {a = "n0", b = "n1", c = "n2"}
Rr = 1.0
[[element]]
name = "s2"
subsystem = "no_such"
nodes = ["n1", "ground"]
[[element]]
name = "s3"
subsystem = "line_section"
nodes = {a = "n1"}
[[element]]
name = "s4"
subsystem = "line_section"
nodes = {a = "n0", b = "n5"}
"""
    text = "\n".join(problems(bad))
    assert "instance 's1' (subsystem 'line_section'): unknown parameter 'Rr'" in text
    assert "'c' is not a port of 'line_section'" in text
    assert "instance 's2': unknown subsystem 'no_such'" in text
    assert "instance 's3' (subsystem 'line_section'): port 'b' is not connected" in text
    assert "instance 's4' (subsystem 'line_section'), element 'R', value uses 'Z'" in text
    assert "neither a parameter nor a displacement" in text
    assert "dangling" not in text  # the nodes of instances not built cause no follow-up error


def test_required_parameter_and_unused_parameter():
    text = DRIVE.replace('pos = "x"\n', "")
    assert any("instance 'left.ch' (subsystem 'chamber'): parameter 'pos' has no default" in p
               for p in problems(text))
    text = SECTION.replace('C = "C_s"}', 'C = "C_s", Q = 1.0}') + line_text(1)[len(SECTION):]
    assert any("subsystem 'line_section': parameter 'Q' is not used" in p for p in problems(text))


def test_a_default_may_not_use_a_later_parameter():
    text = line_text(1).replace('parameters = {R = "R_s", L = "L_s", C = "C_s"}',
                                'parameters = {R = "2*C", L = "L_s", C = "C_s"}')
    assert any("the default of 'R' ('2*C') uses the later parameter(s) C" in p
               for p in problems(text))
    ok = line_text(1).replace('parameters = {R = "R_s", L = "L_s", C = "C_s"}',
                              'parameters = {C = "C_s", R = "2*C", L = "L_s"}')
    assert netlist.loads(ok).graph.element("sec1_R").value == 2 * sp.Symbol("C_s")


def test_recursion_is_refused_with_the_path():
    loop = """
[[subsystem]]
name = "a"
ports = ["p"]
[[subsystem.element]]
name = "inner"
subsystem = "b"
nodes = ["p"]
[[subsystem]]
name = "b"
ports = ["p"]
[[subsystem.element]]
name = "inner"
subsystem = "a"
nodes = ["p"]
[[subsystem]]
name = "self"
ports = ["p"]
[[subsystem.element]]
name = "me"
subsystem = "self"
nodes = ["p"]
[[element]]
name = "x"
subsystem = "a"
nodes = ["n"]
"""
    text = "\n".join(problems(loop))
    assert "subsystem 'self' uses itself ('self' -> 'self')" in text
    assert "subsystem 'a' uses itself ('a' -> 'b' -> 'a')" in text


def test_many_mutual_uses_are_refused_without_enumerating_every_cycle():
    n = 25  # a complete graph of uses has more elementary cycles than could ever be listed
    text = "".join(
        f'[[subsystem]]\nname = "s{i}"\nports = ["p"]\n' + "".join(
            f'[[subsystem.element]]\nname = "k{j}"\nsubsystem = "s{j}"\nnodes = ["p"]\n'
            for j in range(n) if j != i) for i in range(n))
    text += '[[element]]\nname = "top"\nsubsystem = "s0"\nnodes = ["n"]\n'
    found = problems(text)
    assert len(found) == 1 and "subsystem 's0' uses itself ('s0' -> 's1' -> 's0')" in found[0]


def test_a_subsystem_name_that_is_not_text_is_refused():
    text = line_text(1).replace('name = "sec1"\nsubsystem = "line_section"',
                                'name = "sec1"\nsubsystem = ["line_section"]')
    assert any("instance 'sec1': unknown subsystem ['line_section']" in p for p in problems(text))


def test_an_exponential_expansion_is_refused_before_it_is_built():
    levels = ['[[subsystem]]\nname = "s0"\nports = ["p"]\n[[subsystem.element]]\nname = "R"\n'
              'kind = "D"\ndomain = "electrical"\nnodes = ["p", "ground"]\nvalue = 1.0\n']
    for i in range(1, 12):
        levels.append(f'[[subsystem]]\nname = "s{i}"\nports = ["p"]\n' + "".join(
            f'[[subsystem.element]]\nname = "k{j}"\nsubsystem = "s{i - 1}"\nnodes = ["p"]\n'
            for j in range(10)))
    text = "".join(levels) + '[[element]]\nname = "top"\nsubsystem = "s11"\nnodes = ["n"]\n'
    with pytest.raises(NetlistError, match="expand to 100000000000 elements; the limit"):
        netlist.loads(text)


def test_flattened_names_that_collide_are_refused():
    two = SECTION + """
[[subsystem]]
name = "other"
ports = ["a"]
[[subsystem.element]]
name = "b_R"
kind = "D"
domain = "hydraulic"
nodes = ["a", "ground"]
value = 1.0
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["n0", "ground"]
value = "P_s"
[[element]]
name = "a_b"
subsystem = "line_section"
nodes = ["n0", "n1"]
[[element]]
name = "a"
subsystem = "other"
nodes = ["n1"]
[[element]]
name = "Rx"
kind = "D"
domain = "hydraulic"
nodes = ["sec1.m", "ground"]
value = 1.0
[[element]]
name = "sec1"
subsystem = "line_section"
nodes = ["n1", "n2"]
"""
    text = "\n".join(problems(two))
    assert "instance 'a' (subsystem 'other'), element 'b_R'" in text
    assert "'a_b_R', is also element 'R' of instance 'a_b'" in text
    assert "node 'sec1.m' is used outside instance 'sec1'" in text


def test_arguments_go_through_the_safe_parser():
    text = line_text(1).replace('nodes = {a = "n0", b = "n1"}',
                                'nodes = {a = "n0", b = "n1"}\nR = "__import__(\'os\')"')
    assert any("instance 'sec1'" in p and "the name '__import__' is not allowed" in p
               for p in problems(text))


COMPONENTS = """
[[subsystem]]
name = "restriction"
ports = ["in", "out"]
parameters = {A = 3.0e-5, rho = 870.0}
[[subsystem.element]]
name = "orifice"
kind = "hydraulic.Orifice"
nodes = ["in", "out"]
C_d = 0.7
A = "A"
rho = "rho"
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "r1"
subsystem = "restriction"
nodes = ["s", "ground"]
A = "30 mm^2"
[[element]]
name = "r2"
subsystem = "restriction"
nodes = ["s", "ground"]
A = "2*A_2"
"""


def test_component_kinds_inside_subsystems_take_arguments_and_quantities():
    nl = netlist.loads(COMPONENTS)
    direct = netlist.loads("""
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "r1_orifice"
kind = "hydraulic.Orifice"
nodes = ["s", "ground"]
C_d = 0.7
A = "30 mm^2"
rho = 870.0
[[element]]
name = "r2_orifice"
kind = "hydraulic.Orifice"
nodes = ["s", "ground"]
C_d = 0.7
A = "2*A_2"
rho = 870.0
""")
    assert [e.name for e in nl.graph.elements] == [e.name for e in direct.graph.elements]
    for a, b in zip(nl.graph.elements, direct.graph.elements, strict=True):
        for x, y in ((a.value, b.value), (a.law, b.law), (a.admittance, b.admittance)):
            assert (x is None and y is None) or sp.simplify(x - y) == 0, a.name
    wrong = COMPONENTS.replace('A = "30 mm^2"', 'A = "30 mm"')
    assert any("instance 'r1'" in p and "30 mm" in p for p in problems(wrong))


def test_a_displacement_named_like_a_parameter_is_refused_once():
    text = DRIVE.replace('parameters = {M = 10.0, k = 1e5, R_in = 1e10}',
                         'parameters = {M = 10.0, k = 1e5, R_in = 1e10, x = 1.0}')
    found = [p for p in problems(text) if "displacement 'x' has the name" in p]
    assert len(found) == 1 and "subsystem 'drive'" in found[0]
