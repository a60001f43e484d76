"""Hostile cases: file-level problems and numeric runs."""

from __future__ import annotations

from corpus import case, rc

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
