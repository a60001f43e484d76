"""`lgraph equations FILE --symbolic` / ``Netlist.formulate(symbolic=True)``: the netlist's
parameters stay symbols.

The check is against an independent path: every number written literally in a gallery netlist
is lifted into ``[parameters]`` under a new name, the lifted netlist is formulated with its
parameters as symbols, the numbers are substituted afterwards, and the result must equal the
original netlist's numeric equations (formulated with the literals inside the components) at
random points of states and inputs.
"""

import copy
import math
import random
import tomllib
from pathlib import Path

import pytest
import sympy as sp

from lgraph.cli.main import main
from lgraph.errors import LGraphError
from lgraph.io import gallery, netlist

ROOT = Path(__file__).resolve().parents[1]
NETLISTS = [n for n in gallery.names() if gallery.filename(n).endswith(".toml")]
_FIXED = {"name", "kind", "domain", "nodes", "description", "subsystem"}


def _lifted(data: dict) -> tuple[dict, dict[str, float]]:
    """``data`` with each float field of an element replaced by the name ``<element>_<field>``
    in ``[parameters]`` (kept literal where the component refuses a symbol there)."""
    out = copy.deepcopy(data)
    lifted = {}
    for el in out.get("element", []):
        for key, value in list(el.items()):
            if key in _FIXED or isinstance(value, bool) or not isinstance(value, float):
                continue
            name = f"{el['name']}_{key}".replace("-", "_")
            el[key] = name
            trial = {**out, "parameters": {**out.get("parameters", {}), **lifted, name: value}}
            try:
                netlist.parse(trial)
            except LGraphError:
                el[key] = value  # a structural number (the component needs it literal)
                continue
            lifted[name] = value
    out["parameters"] = {**out.get("parameters", {}), **lifted}
    return out, lifted


def _rhs_by_state(eqs):
    """State derivatives and algebraic residuals by name (the algebraic unknowns are
    arguments like the states)."""
    out = {s.name: f for s, f in zip(eqs.state_symbols, eqs.rhs, strict=True)}
    for b in eqs.algebraic:
        for k, r in enumerate(b.residuals):
            out[f"residual {k} of {', '.join(z.name for z in b.unknowns)}"] = r
    return out


def _points(eqs, n, seed):
    rng = random.Random(seed)
    syms = [*eqs.state_symbols, *eqs.algebraic_symbols, *eqs.inputs, eqs.time]
    return [{s: sp.Float(rng.uniform(0.2, 2.0) * rng.choice((1, -1))) for s in syms}
            for _ in range(n)]


def _value(expr, point):
    return complex(expr.xreplace(point).evalf(30))


@pytest.mark.parametrize("name", NETLISTS)
def test_symbolic_equations_with_the_numbers_equal_the_numeric_ones(name):
    text = gallery.text(name)
    numeric = netlist.loads(text).formulate()
    data, lifted = _lifted(tomllib.loads(text))
    own = tomllib.loads(text).get("parameters", {})
    assert lifted or own, f"{name}: nothing to keep symbolic"
    nl = netlist.parse(data)
    sym = nl.formulate(symbolic=True)
    names = {p.name for p in sym.parameters}
    assert names and names <= set(lifted) | set(own)
    # a parameter that survives into the equations is a symbol, not a number
    assert not sp.Tuple(*numeric.rhs).free_symbols & set(sym.parameters)
    back = sym.subs(nl.parametric()[1])
    assert not back.parameters
    a, b = _rhs_by_state(numeric), _rhs_by_state(back)
    assert a.keys() == b.keys()
    for point in _points(numeric, 5, seed=len(name)):
        for state, f in a.items():
            x, y = _value(f, point), _value(b[state], point)
            assert abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1e-300), (name, state, x, y)
    outs = {o.symbol.name: o.expr for o in numeric.outputs}
    for o in back.outputs:
        for point in _points(numeric, 2, seed=7):
            x, y = _value(outs[o.symbol.name], point), _value(o.expr, point)
            assert abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1e-300), (name, o.symbol, x, y)


DEFINED = """
name = "drain with a definition"
[parameters]
R1 = 5.0e8
C1 = 2.0e-12
[[definition]]
name = "G_1"
value = "1/R1"
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "R"
kind = "D"
domain = "hydraulic"
nodes = ["s", "a"]
admittance = "G_1*across"
[[element]]
name = "C"
kind = "A"
domain = "hydraulic"
nodes = ["a", "ground"]
value = "C1"
"""


def test_a_parameter_in_a_derived_value_appears_as_itself():
    """RC charging: dP_C/dt = G_1 (P_s - P_C)/C1 with G_1 = 1/R1 (by hand)."""
    nl = netlist.loads(DEFINED)
    sym = nl.formulate(symbolic=True)
    R1, C1, P_s, P_C, G_1 = sp.symbols("R1 C1 P_s P_C G_1")
    assert sym.definition("G_1").expr == 1 / R1
    assert sp.simplify(sym.rhs[0] - G_1 * (P_s - P_C) / C1) == 0
    assert sp.simplify(sym.expand().rhs[0] - (P_s - P_C) / (R1 * C1)) == 0
    numeric = nl.formulate()
    assert numeric.definition("G_1").expr == pytest.approx(2e-9)
    assert not numeric.parameters and {p.name for p in sym.parameters} == {"R1", "C1"}


def test_cli_symbolic_prints_symbols_and_numeric_output_is_unchanged(tmp_path, capsys):
    path = tmp_path / "rc.toml"
    path.write_text(DEFINED)

    def out(*args):
        capsys.readouterr()
        assert main([str(a) for a in args]) == 0
        return capsys.readouterr().out

    text = out("equations", path, "--symbolic", "--set", "R1=1e9")
    assert "G_1 = 1/R1" in text and "parameters: C1, R1" in text
    assert "R1 = 1e+09" in text  # the values the numeric commands use, --set included
    assert r"\frac{G_{1} \left(- P_{C} + P_{s}\right)}{C_{1}}" in out(
        "equations", path, "--symbolic", "--format", "latex")
    report = out("equations", path, "--symbolic", "--format", "markdown")
    assert r"G_{1} &= \frac{1}{R_{1}}" in report
    assert r"G_{1} &= \frac{1}{R_{1}}" not in out("equations", path, "--format", "markdown")
    plain = out("equations", path)
    # the equations name no parameter (the values listing after them, issue 25's display
    # units, names every netlist parameter in either mode)
    equations = plain.split("parameters:")[1].split("parameter values")[0]
    assert "parameters: none" in plain and "R1" not in equations
    assert math.isclose(float(plain.split("G_1 = ")[1].split()[0]), 2e-9)
    import json

    d = json.loads(out("equations", path, "--symbolic", "--format", "json"))
    assert d["parameters"] == ["C1", "R1"] or sorted(d["parameters"]) == ["C1", "R1"]
    assert d["parameter_values"] == {"R1": 5e8, "C1": 2e-12}
