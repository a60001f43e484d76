"""Hostile cases: units in values and parameters, bounded work (issue 27), subsystem node
names."""

from __future__ import annotations

from corpus import RC, case, q, rc

# ------------------------------------------------------------ units in values and parameters
UNIT_VALUES = {
    "unit_import_payload": ("1 __import__('os').system('touch {PWNED}')",
                            "not a valid expression"),
    "unit_open_payload": ("1 open('{PWNED}', 'w')", "calls are not allowed"),
    "unit_attribute_payload": ("1 Ohm.__class__", "attribute access"),
    "unit_string_payload": ("1 Ohm*'x'", "string literal"),
    "unit_wrong_dimension": ("1 bar", "expected unit is V/A"),
    "unit_unknown_name": ("5 furlong", "unknown unit 'furlong'"),
    "unit_celsius": ("20 degC", "unknown unit 'degC'"),
    "unit_huge_power": ("1 m^1000000", "too large"),
    "unit_power_of_name": ("1 Ohm^x", "unknown unit 'x'"),
    "unit_overflow": ("1e308 MOhm", "beyond floating-point range"),
    "unit_after_symbol": ("R1 Ohm", "may only follow a number"),
    "unit_sum": ("1 Ohm + 1 Ohm", "is not allowed in it"),
    "unit_function": ("1 sqrt(Ohm)", "calls are not allowed"),
    "unit_number_inside": ("1 1000 Ohm", "not a valid expression"),
    "unit_long_tail": ("1 " + "Ohm*" * 100 + "Ohm", "not a valid expression"),
    "unit_many_spaces": ("1 " + "x " * 3000 + "Ohm", "not a valid expression"),
    "unit_in_law": (None, "may only follow a number"),
}
for _name, (_text, _msg) in UNIT_VALUES.items():
    _line = (f"value = {q(_text)}" if _text is not None
             else f"law = {q('through * 1 Ohm')}")
    case(_name, rc(_line, params="R1 = 1.0" if "R1" in (_text or "") else ""),
         messages=("element 'R'", _msg))

case("unit_parameter_wrong_dimension", rc(params='R1 = "2 F"\nC1 = "1 uF"'),
     messages=("parameter 'R1'", "in F", "expected unit is V/A"))
case("unit_parameter_in_expression_only", rc('value = "2*R1"', params='R1 = "2 kOhm"'),
     messages=("parameter 'R1'", "accepted only where the expected unit is known"))
case("unit_parameter_payload", rc(params="R1 = \"1 __import__('os').system('touch {PWNED}')\""),
     messages=("parameter 'R1'", "not a valid expression"))
case("unit_parameter_negative", rc(params='R1 = "-1 kOhm"\nC1 = "1 uF"'),
     messages=("element 'R'", "must be positive, got R1 = -1000"))
case("unit_parameter_two_dimensions", rc(cap='"R1"', params='R1 = "1 kOhm"'),
     messages=("parameter 'R1' is used as", "differ in dimension"))
case("unit_parameters_converted", rc(params='R1 = "1 kOhm"\nC1 = "1 uF"'), expect=0,
     command="linearize", messages=("-1000",))


# ------------------------------------------------------------ bounded work (issue 27)
# sympy's own evaluation is the work here: nested sinh/cosh/tanh double it per level, Min/Max
# compare every pair of arguments, a doubled subsystem argument doubles the tree per level,
# and one large expression instantiated thousands of times multiplies everything after it.
for _f in ("sinh", "cosh", "tanh"):
    case(f"value_{_f}_nested_20", rc(f"value = {q((_f + '(') * 20 + 'R1' + ')' * 20)}"),
         messages=("element 'R'", "nested at most 2 deep", "exp"))
case("value_max_400_arguments",
     rc(f"value = {q('Max(' + ', '.join(f'R{i}' for i in range(400)) + ')')}"),
     messages=("element 'R'", "Max() of 400 arguments", "the limit is 20"))
case("value_max_nested_merged",
     rc(f"value = {q(''.join(f'Max(R{i}, ' for i in range(30)) + 'R' + ')' * 30)}"),
     messages=("element 'R'", "Max() of 21 arguments (nested Max() merged"))


def _doubling(levels: int) -> str:
    """Subsystem ``s_k`` passes ``p*(p + 1)`` to ``s_(k-1)``: the tree doubles per level."""
    out = ['[[subsystem]]\nname = "s0"\nports = ["a", "b"]\nrequired = ["p"]\n'
           '[[subsystem.element]]\nname = "R"\nkind = "D"\ndomain = "electrical"\n'
           'nodes = ["a", "b"]\nvalue = "p"\n']
    for k in range(1, levels + 1):
        out.append(f'[[subsystem]]\nname = "s{k}"\nports = ["a", "b"]\nrequired = ["p"]\n'
                   f'[[subsystem.element]]\nname = "i"\nsubsystem = "s{k - 1}"\n'
                   'nodes = ["a", "b"]\np = "p*(p + 1)"\n')
    return "\n".join(out) + RC_TOP.format(sub=f"s{levels}")


RC_TOP = """
[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "top"
subsystem = "{sub}"
nodes = ["a", "b"]
p = "R1"

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["b", "ground"]
value = "C1"
"""
case("subsystem_arguments_doubling_18", _doubling(18),
     messages=("parameter 'p': with the arguments substituted", "the limit is 20000",
               "[[definition]]"))


def _instances(rows: int, leaves: int, terms: int) -> str:
    """One expression of ``terms`` products passed down to ``rows * leaves`` resistors."""
    big = " + ".join(f"a{i}*b{i}" for i in range(terms))
    out = ['[[subsystem]]\nname = "leaf"\nports = ["a"]\nrequired = ["p"]\n'
           '[[subsystem.element]]\nname = "R"\nkind = "D"\ndomain = "electrical"\n'
           'nodes = ["a", "ground"]\nvalue = "p"\n',
           '[[subsystem]]\nname = "row"\nports = ["a"]\nrequired = ["q"]\n']
    out += [f'[[subsystem.element]]\nname = "l{i}"\nsubsystem = "leaf"\nnodes = ["a"]\n'
            'p = "q"\n' for i in range(leaves)]
    out.append('[[subsystem]]\nname = "grid"\nports = ["a"]\nrequired = ["r"]\n')
    out += [f'[[subsystem.element]]\nname = "w{i}"\nsubsystem = "row"\nnodes = ["a"]\n'
            'q = "r"\n' for i in range(rows)]
    out.append('[[element]]\nname = "Vs"\nkind = "across_source"\ndomain = "electrical"\n'
               'nodes = ["a", "ground"]\nvalue = "V_s"\n')
    out.append(f'[[element]]\nname = "g"\nsubsystem = "grid"\nnodes = ["a"]\nr = "{big}"\n')
    return "\n".join(out)


case("subsystem_large_expression_4900_times", _instances(70, 70, 600),
     messages=("expression nodes after expansion", "lgraph.io.netlist.LIMITS['expression_nodes']",
               "[[definition]]"))


def _towers(elements: int, towers: int) -> str:
    """Elements whose values are sums of tanh(tanh(x^2)^2), each with its own names."""
    out = [RC.split("[[element]]")[1].join(["[[element]]", ""])]
    for e in range(elements):
        value = " + ".join(f"tanh(tanh(x{e}_{j}**2)**2)" for j in range(towers))
        out.append(f'[[element]]\nname = "R{e}"\nkind = "D"\ndomain = "electrical"\n'
                   f'nodes = ["a", "n{e}"]\nvalue = "{value}"\n\n[[element]]\n'
                   f'name = "C{e}"\nkind = "A"\ndomain = "electrical"\n'
                   f'nodes = ["n{e}", "ground"]\nvalue = 1.0\n')
    return "\n".join(out).replace('value = {src}', 'value = "V_s"')


case("value_many_nested_tanh", _towers(1, 19),
     messages=("element 'R0'", "lgraph.expressions.LIMITS['size']"))
case("netlist_many_nested_tanh", _towers(40, 9),
     messages=("lgraph.io.netlist.LIMITS['expression_nodes']",))
case("value_nested_tanh_allowed", _towers(2, 4), expect=0,
     messages=("order 2", "tanh(tanh("))

# a node name with '.' inside a subsystem would merge with a nested instance's node
case("subsystem_dotted_internal_node", """
[[subsystem]]
name = "inner"
ports = ["a"]
[[subsystem.element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "m"]
value = 1.0
[[subsystem.element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["m", "ground"]
value = 1.0

[[subsystem]]
name = "outer"
ports = ["a"]
[[subsystem.element]]
name = "b"
subsystem = "inner"
nodes = ["a"]
[[subsystem.element]]
name = "R2"
kind = "D"
domain = "electrical"
nodes = ["a", "b.m"]
value = 1.0
[[subsystem.element]]
name = "C2"
kind = "A"
domain = "electrical"
nodes = ["b.m", "ground"]
value = 1.0

[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["in", "ground"]
value = "V_s"
[[element]]
name = "o"
subsystem = "outer"
nodes = ["in"]
""", messages=("subsystem 'outer': element 'R2': node 'b.m'",
               "the node 'm' of its instance 'b' (subsystem 'inner')", "'b_m'"))
