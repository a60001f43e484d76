"""Write the hostile netlist corpus (``*.toml`` next to this file).

Each file starts with comment lines that say what must happen:

``# expect: N``      exit status of ``lgraph`` (2: refused as bad input, 0: a correct result)
``# command: ...``   the subcommand and its options after the file (default ``equations``)
``# message: ...``   a text the output must contain (stderr for exit 2, stdout for exit 0);
                     several lines allowed

``{PWNED}`` in a file stands for the path of a marker file that payloads try to create; the
test replaces it with a path in a temporary folder and checks that the file does not exist.

Run ``python tests/hostile/make_corpus.py`` to rewrite the corpus after changing a case.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent

RC = """
[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = {src}

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
{rline}

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["b", "{cnode}"]
value = {cap}
"""


def rc(rline='value = "R1"', *, src='"V_s"', cap='"C1"', cnode="ground", params="", extra=""):
    head = f"[parameters]\n{params}\n" if params else ""
    return head + RC.format(src=src, rline=rline, cap=cap, cnode=cnode) + extra


def q(text: str) -> str:
    """A TOML literal string (no escapes), or a basic string when it holds a quote."""
    if "'" not in text and "\n" not in text:
        return f"'{text}'"
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


CASES: dict[str, tuple] = {}


def case(name, body, expect=2, messages=(), command="equations"):
    CASES[name] = (body, expect, tuple(messages), command)


# ------------------------------------------------------------ code execution payloads
PAYLOADS = {
    "import_system": ("__import__('os').system('touch {PWNED}')", "element 'R'"),
    "exec_call": ("exec(\"open('{PWNED}', 'w')\")", "unknown function 'exec'"),
    "eval_call": ("eval(\"open('{PWNED}', 'w')\")", "unknown function 'eval'"),
    "open_call": ("open('{PWNED}', 'w')", "unknown function 'open'"),
    "sympify_string": ("sympify(\"open('{PWNED}', 'w')\")", "unknown function 'sympify'"),
    "S_string": ("S(\"open('{PWNED}', 'w')\")", "unknown function 'S'"),
    "Symbol_string": ("Symbol('x')", "unknown function 'Symbol'"),
    "sin_of_string": ("sin(\"__import__('os').system('touch {PWNED}')\")", "string literal"),
    "Abs_of_string": ("Abs('open(\"{PWNED}\", \"w\")')", "string literal"),
    "lambda_call": ("(lambda: __import__('os').system('touch {PWNED}'))()", "lambda"),
    "subclasses": ("().__class__.__bases__[0].__subclasses__()", "allowed"),
    "comprehension": ("[c for c in ().__class__.__base__.__subclasses__()]", "not allowed"),
    "generator": ("sum(c for c in x)", "unknown function 'sum'"),
    "string_concat": ("'__imp' 'ort__'", "string literal"),
    "hex_escape": ("'\\x5f\\x5fimport\\x5f\\x5f'", "string literal"),
    "fstring": ("f'{{__import__(\"os\").system(\"touch {PWNED}\")}}'", "string literal"),
    "bytes": ("b'x'", "string literal"),
    "semicolon": ("x; __import__('os').system('touch {PWNED}')", "not a valid expression"),
    "newline_statement": ("x\n__import__('os').system('touch {PWNED}')",
                          "not a valid expression"),
    "import_statement": ("import os", "not a valid expression"),
    "walrus": ("(y := 2)", "':=' is not allowed"),
    "attribute": ("x.real", "attribute access"),
    "subscript": ("x[0]", "subscripts"),
    "dunder_name": ("__builtins__", "not allowed"),
    "underscore_name": ("_x*2", "not allowed"),
    "getattr": ("getattr(x, 'y')", "unknown function 'getattr'"),
    "keyword_arg": ("exp(x=1)", "keyword arguments"),
    "starred_arg": ("Max(*x)", "starred"),
    "conditional": ("through if k else 2*through", "conditional expressions"),
    "and_operator": ("a and b", "'and'/'or'"),
    "or_operator": ("a or b", "'and'/'or'"),
    "not_operator": ("not a", "'and'/'or'"),
    "modulo": ("x % 2", "'%'"),
    "floor_div": ("x // 2", "'//'"),
    "bit_or": ("x | y", "'|'"),
    "bit_and": ("x & y", "'&'"),
    "shift": ("x << 2", "'<<'"),
    "invert": ("~x", "'~'"),
    "matmul": ("x @ y", "'@'"),
    "complex_literal": ("1j", "not a real number"),
    "dict_literal": ("{1: 2}", "dicts"),
    "set_literal": ("{1, 2}", "sets"),
    "list_literal": ("[1, 2]", "lists"),
    "tuple_value": ("(1, 2)", "tuple"),
    "comparison_value": ("x > 0", "comparison is only allowed"),
    "chained_comparison": ("Piecewise((x, 0 < x < 1), (0, True))", "chained comparisons"),
    "piecewise_no_default": ("Piecewise((x, x > 0))", "(value, True)"),
    "true_value": ("True", "last condition of Piecewise"),
    "none_value": ("None", "not a number"),
    "ellipsis": ("...", "not a number"),
    "function_as_name": ("exp", "is a function"),
    "non_ascii": ("\u03b2*x", "not allowed"),
    "fullwidth_exp": ("\uff45\uff58\uff50(1)", "not allowed"),
    "yield": ("(yield x)", "not allowed"),
    "unknown_function": ("factorial(100000)", "unknown function 'factorial'"),
    "wrong_arity": ("atan2(x)", "takes 2 arguments"),
    # bounded work
    "tower_9": ("9**9**9**9", "exponent"),
    "tower_10": ("10**10**10", "exponent"),
    "tower_caret": ("2^2^2^2^2^2", "exponent"),
    "exp_exp_exp": ("exp(exp(exp(100)))", "floating-point range"),
    "exp_overflow": ("exp(1000)", "floating-point range"),
    "literal_overflow": ("1e400", "floating-point range"),
    "literal_underflow": ("1e-400", "below floating-point range"),
    "product_overflow": ("1e300*1e300", "floating-point range"),
    "product_underflow": ("1e-300*1e-300", "underflow"),
    "big_symbolic_exponent": ("x**1000000", "exponent"),
    "huge_literal": ("1" * 200_000, "too long"),
    "long_expression": ("+".join(f"x{i}" for i in range(3000)), "too long"),
    "deep_parentheses": ("(" * 300 + "x" + ")" * 300, "not a valid expression"),
    "deep_calls": ("sin(" * 150 + "x" + ")" * 150, "nested deeper"),
    "deep_unary": ("-" * 5000 + "x", "cannot read"),
    "division_by_zero": ("1/0", "division by zero"),
    "symbolic_over_zero": ("x/0", "division by zero"),
    "sqrt_negative": ("sqrt(-1)", "not a finite real number"),
    "log_zero": ("log(0)", "not a finite real number"),
    "acos_domain": ("acos(2)", "not a finite real number"),
    "negative_cube_root": ("(-8)**(1/3)", "not a real number"),
}

for name, (text, msg) in PAYLOADS.items():
    case(f"value_{name}", rc(f"value = {q(text)}"), 2, ["element 'R'", msg])

# the same payloads in laws, admittances and component parameters
for name in ("import_system", "sin_of_string", "lambda_call", "subclasses"):
    text = PAYLOADS[name][0]
    case(f"law_{name}", rc(f"law = {q(text)}"), 2, ["element 'R'", "law"])
    case(f"admittance_{name}", rc(f"admittance = {q(text)}"), 2, ["element 'R'", "admittance"])

ORIFICE = """
[[element]]
name = "Ps"
kind = "hydraulic.PressureSource"
nodes = ["s", "ground"]
p = "P_s"

[[element]]
name = "O1"
kind = "hydraulic.Orifice"
nodes = ["s", "n"]
{orifice}

[[element]]
name = "Ct"
kind = "hydraulic.Capacitance"
nodes = ["n", "ground"]
V = 2e-4
beta = 1e9
"""
for name in ("import_system", "sin_of_string", "conditional", "tower_9"):
    text = PAYLOADS[name][0]
    case(f"component_{name}", ORIFICE.format(orifice=f"C_R = {q(text)}"), 2,
         ["element 'O1' (hydraulic.Orifice)", "parameter 'C_R'"])
case("source_value_payload", rc(src=q(PAYLOADS["import_system"][0])), 2, ["element 'Vs'"])
case("parameter_string_payload",
     rc(params=f"R1 = {q(PAYLOADS['import_system'][0])}"), 2,
     ["parameter 'R1': cannot read", "only functions called by their bare name"])
case("input_name_payload", 'inputs = ["__import__(\'os\').system(\'touch {PWNED}\')"]\n' + rc(),
     2, ["input", "is declared but no element value or law uses it"])
case("element_name_payload", rc().replace('name = "R"', 'name = "__import__"'), 2,
     ["element '__import__'", "name must start with a letter"])

# ---------------------------------------------------------------- name collisions
case("parameter_named_t", rc(params="t = 1.0\nR1 = 1.0\nC1 = 1.0"), 2,
     ["parameter 't'", "time"])
case("parameter_named_state", rc(params="V_C = 1.0\nR1 = 1.0\nC1 = 1.0"), 2,
     ["parameter 'V_C' is the across variable of element 'C'"])
case("parameter_named_pi", rc(params="pi = 3.0\nR1 = 1.0"), 2, ["parameter 'pi'"])
case("parameter_named_across", rc(params="across = 3.0"), 2, ["parameter 'across'"])
case("parameter_named_function", rc(params="exp = 3.0"), 2,
     ["parameter 'exp' is the name of a function"])
case("parameter_not_identifier", rc(params='"a-b" = 3.0'), 2, ["parameter name 'a-b'"])
case("displacement_named_state", rc(extra="""
[[displacement]]
name = "V_C"
domain = "electrical"
nodes = ["b", "ground"]
"""), 2, ["displacement 'V_C'", "across variable of element 'C'"])
case("displacement_named_t", rc(extra="""
[[displacement]]
name = "t"
domain = "electrical"
nodes = ["b", "ground"]
"""), 2, ["displacement 't'", "reserved"])
case("transformer_capacitor_share_variable", """
[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "X"
kind = "transformer"
domain = "electrical"
nodes = [["a", "ground"], ["b", "ground"]]
value = 2

[[element]]
name = "X_1"
kind = "A"
domain = "electrical"
nodes = ["b", "c"]
value = 1.0

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["c", "ground"]
value = 1.0
""", 2, ["element 'X_1'", "V_X_1", "element 'X'"])
case("source_names_own_variable", rc(src='"V_Vs"'), 2,
     ["element 'Vs'", "own variable V_Vs"])
case("source_names_own_through", rc(src='"2*I_Vs"'), 2, ["element 'Vs'", "own variable I_Vs"])
case("node_named_ground_at", rc(cnode="ground@electrical"), 2,
     ["element 'C'", "'ground@electrical'"])
case("node_with_at", rc(cnode="b@x"), 2, ["element 'C'", "'b@x'"])
case("input_named_state", 'inputs = ["V_C"]\n' + rc(), 2,
     ["input 'V_C' is the across variable of element 'C'"])
case("input_named_t", 'inputs = ["t"]\n' + rc(), 2, ["input 't'"])
case("law_admittance_disagree", rc('law = "k*through"\nadmittance = "2*across/k"'), 2,
     ["element 'R'", "not inverses"])
case("law_admittance_agree", rc('law = "k*through^3"\nadmittance = "(across/k)^(1/3)"'), 0,
     ["parameters: C1, k"])
case("orifice_law_admittance_agree",
     rc('law = "C_R*through*Abs(through)"\nadmittance = "sign(across)*sqrt(Abs(across)/C_R)"'),
     0, ["dV_C/dt"])

# ---------------------------------------------------------------- range checks
case("negative_capacitance_parameter", rc(params="C1 = -1e-6\nR1 = 1e3"), 2,
     ["element 'C'", "capacitance C1 must be positive, got C1 = -1e-06"])
case("zero_resistance_parameter", rc(params="R1 = 0.0\nC1 = 1e-6"), 2,
     ["element 'R'", "resistance R1 must be positive"])
case("negative_resistance_expression", rc('value = "R1 - R2"', params="R1 = 1.0\nR2 = 2.0"), 2,
     ["element 'R'", "so R1 - R2 = -1.0"])
case("negative_capacitance_literal", rc(cap="-1.0"), 2, ["element 'C'", "must be positive"])
case("infinite_literal", rc(cap="inf"), 2, ["element 'C'", "not finite"])
case("infinite_parameter", rc(params="C1 = inf"), 2, ["parameter 'C1' must be a finite number"])
case("nan_parameter", rc(params="C1 = nan"), 2, ["parameter 'C1' must be a finite number"])
case("boolean_value", rc(cap="true"), 2, ["element 'C'"])
case("list_value", rc(cap="[1, 2]"), 2, ["element 'C'"])
TWO_PORT = """
[parameters]
N = 0.0

[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "X"
kind = "{kind}"
domain = "electrical"
nodes = [["a", "ground"], ["b", "ground"]]
value = "N"

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["b", "ground"]
value = 1.0
"""
case("zero_ratio_parameter", TWO_PORT.format(kind="transformer"), 2,
     ["element 'X'", "ratio N must not be zero"])
case("zero_modulus_parameter", TWO_PORT.format(kind="gyrator"), 2,
     ["element 'X'", "modulus N must not be zero"])
LINE = """
[parameters]
Lx = {L}

[[element]]
name = "Ps"
kind = "hydraulic.PressureSource"
nodes = ["s", "ground"]
p = "P_s"

[[element]]
name = "L1"
kind = "hydraulic.Line"
nodes = ["s", "e"]
L = "Lx"
d = 0.016
rho = 870.0
mu = 0.02784
beta = 1.0e9
N = {N}

[[element]]
name = "Ct"
kind = "hydraulic.Capacitance"
nodes = ["e", "ground"]
V = 2e-4
beta = 1e9
"""
case("component_negative_length_parameter", LINE.format(L=-2.0, N=2), 2,
     ["element 'L1' (hydraulic.Line): parameter 'L'", "must be positive, got Lx = -2.0"])
case("line_with_1e9_sections", LINE.format(L=2.0, N=1_000_000_000), 2,
     ["element 'L1' (hydraulic.Line)", "'N'", "at most 1000"])
case("line_with_zero_sections", LINE.format(L=2.0, N=0), 2,
     ["element 'L1' (hydraulic.Line)", "'N'", "must be positive"])
case("orifice_negative_coefficient_parameter",
     "[parameters]\nCr = -1.0\n" + ORIFICE.format(orifice='C_R = "Cr"'), 2,
     ["element 'O1' (hydraulic.Orifice)", "'C_R'", "must be positive, got Cr = -1.0"])
case("product_underflow_coefficient", rc(params="R1 = 1e-200\nC1 = 1e-200"), 2,
     ["dV_C/dt", "overflows in double precision"], "simulate --t-end 1 --input V_s=1")

# ---------------------------------------------------------------- file-level problems
case("not_toml", "this is [not toml", 2, ["not valid TOML"])
case("empty_file", "", 2, ["no [[element]] entries"])
case("deep_toml_arrays", "a = " + "[" * 100_000 + "]" * 100_000, 2, ["nested too deeply"])
case("deep_toml_tables", "a = " + "{b = " * 5000 + "1" + "}" * 5000, 2, ["nested too deeply"])
case("unknown_top_key", "colour = 1\n" + rc(), 2, ["unknown top-level key 'colour'"])
case("element_missing_kind", rc().replace('kind = "D"\n', ""), 2, ["element 'R'", "missing kind"])
case("unknown_kind", rc().replace('kind = "D"', 'kind = "Q"'), 2, ["element 'R'", "unknown kind"])
case("unknown_component_kind", rc().replace('kind = "D"', 'kind = "hydraulic.Nope"'), 2,
     ["element 'R'", "unknown component kind 'hydraulic.Nope'"])
case("unknown_domain", rc().replace('domain = "electrical"\nnodes = ["a", "b"]',
                                     'domain = "optical"\nnodes = ["a", "b"]'), 2,
     ["element 'R'", "unknown domain 'optical'"])
case("nodes_wrong_shape", rc().replace('nodes = ["a", "b"]', 'nodes = ["a"]'), 2,
     ["element 'R'", "nodes must be"])
case("duplicate_names", rc(extra="""
[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["b", "ground"]
value = 1.0
"""), 2, ["element 'R'", "already used"])
case("all_problems_at_once", """
[parameters]
unused = 1.0

[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
value = "x.y"

[[element]]
name = "R2"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
value = "-1"

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["c", "ground"]
value = 1.0
""", 2, ["element 'R'", "element 'R2'", "parameter 'unused' is not used",
         "node 'c' is connected only to element 'C'"])
case("across_source_loop", """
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
""", 2, ["across sources V1, V2 form a loop"])
case("through_source_cutset", """
[[element]]
name = "I1"
kind = "through_source"
domain = "electrical"
nodes = ["ground", "a"]
value = "I_1"

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["b", "ground"]
value = 1.0

[[element]]
name = "I2"
kind = "through_source"
domain = "electrical"
nodes = ["a", "b"]
value = "I_2"
""", 2, ["form a cutset"])
case("no_ground", """
[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
value = 1.0

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["a", "b"]
value = 1.0
""", 2, ["not connected to 'ground'"])
case("node_in_two_domains", rc().replace('domain = "electrical"\nnodes = ["b", "ground"]',
                                          'domain = "hydraulic"\nnodes = ["b", "ground"]'), 2,
     ["node 'b' is used in several domains"])

# ---------------------------------------------------------------- numeric runs
case("linearize_zero_states", """
[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = "V_s"

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "ground"]
value = 2.0
""", 0, ['"states": []', "-0.5"], "linearize --input V_s=1 --format json")
case("cylinder_past_its_stroke", """
[[element]]
name = "Q"
kind = "hydraulic.FlowSource"
nodes = ["ground", "a"]
q = 1e-4

[[element]]
name = "cyl"
kind = "hydraulic.Cylinder"
nodes = { A = "a", B = "b", rod = "r" }
D = 0.05
d = 0.035
L = 0.2
V_01 = 3e-5
V_02 = 3e-5
beta = 1e9
M_p = 5.0
x = "x_p"

[[element]]
name = "B"
kind = "translational.Damper"
nodes = ["r", "ground"]
B = 1e4

[[element]]
name = "O"
kind = "hydraulic.Orifice"
nodes = ["b", "ground"]
C_R = 1e12
""", 2, ["element 'cyl' (hydraulic.Cylinder)", "rod-chamber volume", "must be positive",
         "at t = ", "no end stops"], "simulate --t-end 10")
case("blow_up_reports_a_real_time", """
[[element]]
name = "Is"
kind = "through_source"
domain = "electrical"
nodes = ["ground", "a"]
value = "1 + V_C^2"

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["a", "ground"]
value = 1.0

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "ground"]
value = 1e9
""", 2, ["at t = 1.5"], "simulate --t-end 5")


#: Cases whose text is too large to keep as a file (the test generates them).
LARGE = 20_000
NOT_UTF8 = b"# expect: 2\n# command: equations\n# message: not UTF-8\nname = \"\xff\xfe\"\n"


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


def text(name: str) -> bytes:
    """The netlist file of case ``name`` (header comments and body) as bytes."""
    if name == "not_utf8":
        return NOT_UTF8
    body, expect, messages, command = CASES[name]
    head = [f"# expect: {expect}", f"# command: {command}"]
    head += [f"# message: {m}" for m in messages]
    return ("\n".join(head) + "\n" + body).encode("utf-8")


def names() -> list[str]:
    """Every case name (the non-UTF-8 file included)."""
    return [*CASES, "not_utf8"]


def main() -> None:
    for old in HERE.glob("*.toml"):
        old.unlink()
    kept = 0
    for name in names():
        data = text(name)
        if len(data) <= LARGE:
            (HERE / f"{name}.toml").write_bytes(data)
            kept += 1
    print(f"{len(names())} cases, {kept} written as files to {HERE} (larger ones are generated "
          "by the test)")


if __name__ == "__main__":
    main()
