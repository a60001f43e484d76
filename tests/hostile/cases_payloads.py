"""Hostile cases: code-execution payloads, name collisions, range checks."""

from __future__ import annotations

from corpus import case, q, rc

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
