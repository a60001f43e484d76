"""Renaming derived variables: the names reach equations, provenance, reports, JSON,
compiled models, results and the command line; clashes and unknown names are refused."""

from __future__ import annotations

import json
import math
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.components.hydraulic import Cylinder, Leakage, PressureSource, Servovalve
from lgraph.components.mechanical import Damper, Gravity, Mass, Spring
from lgraph.equations.naming import NamingError

ROOT = Path(__file__).resolve().parents[1]
LPM = 1e-3 / 60
PS = 70e5
S = sp.Symbol

#: The paper's names for the states and bridge unknowns of a valve-cylinder rig.
PAPER = {"P_cyl_C1": "P_1", "P_cyl_C2": "P_2", "v_cyl_M": "v_p", "Q_SV_R1": "Q_R1",
         "Q_SV_R2": "Q_R2", "Q_SV_R3": "Q_R3", "Q_SV_R4": "Q_R4", "v_ML": "v_L",
         "P_Rs": "dP_in", "P_Rt": "dP_out"}


def rig_graph() -> lgraph.LinearGraph:
    """Servovalve fed at 70 bar, single-rod cylinder, load mass with gravity."""
    g = lgraph.LinearGraph("rig")
    PressureSource("Ps", ("s", "ground"), p="P_s").add_to(g)
    Leakage("Rs", ("s", "p"), G_lk=1e-8).add_to(g)
    Servovalve.from_datasheet("SV", {"P": "p", "T": "t", "A": "a", "B": "b"},
                              Q_N=19 * LPM, dp_N=70e5, Q_lk=0.5 * LPM, P_s=PS,
                              i_N=0.04).add_to(g)
    Leakage("Rt", ("t", "ground"), G_lk=1e-8).add_to(g)
    Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
             V_02=3e-5, beta=1e9, M_p=5.0, x="x_p", B_p=1000.0).add_to(g)
    Spring("Ks", ("r", "l"), K=2e8).add_to(g)
    Damper("Bs", ("r", "l"), B=4e4).add_to(g)
    Mass("ML", ["l"], M=100.0).add_to(g)
    Gravity("Fg", ["l"], m=100.0, theta=math.pi / 6).add_to(g)
    return g


@pytest.fixture(scope="module")
def rig():
    return rig_graph().formulate()


def _point(eqs, seed=1):
    rnd = random.Random(seed)
    syms = {*eqs.state_symbols, *eqs.inputs, *eqs.parameters, *eqs.algebraic_symbols}
    return {s: sp.Float(rnd.uniform(0.1, 1.0)) for s in syms}


def test_rename_reaches_states_unknowns_outputs_and_equals_the_original(rig):
    eqs = rig.rename(PAPER)
    rep = {S(k): S(v) for k, v in PAPER.items()}
    assert [s.name for s in eqs.states] == [rep.get(s.symbol, s.symbol).name for s in rig.states]
    assert "P_1" in [s.name for s in eqs.states] and "v_p" in [s.name for s in eqs.states]
    # the node unknowns are renamed in the blocks
    old_z = [z.name for z in rig.algebraic_symbols]
    assert old_z and set(old_z) <= set(PAPER)
    assert [z.name for z in eqs.algebraic_symbols] == [PAPER.get(n, n) for n in old_z]
    # every expression is the old one with the symbols renamed (values at a random point)
    pt_old = _point(rig)
    pt_new = {rep.get(k, k): v for k, v in pt_old.items()}

    def num(e, pt):
        return complex(e.xreplace(pt).replace(lgraph.expressions.functions.signed_sqrt,
                                             lambda x: sp.sign(x) * sp.sqrt(abs(x)))).real

    for f_old, f_new in zip(rig.rhs, eqs.rhs, strict=True):
        assert not {s.name for s in f_new.free_symbols} & set(PAPER)
        assert num(f_new, pt_new) == pytest.approx(num(f_old, pt_old), rel=1e-12)
    for b_old, b_new in zip(rig.algebraic, eqs.algebraic, strict=True):
        for r_old, r_new in zip(b_old.residuals, b_new.residuals, strict=True):
            assert num(r_new, pt_new) == pytest.approx(num(r_old, pt_old), rel=1e-12)
    assert num(eqs.output("Q_R1"), pt_new) == pytest.approx(num(rig.output("Q_SV_R1"), pt_old),
                                                           rel=1e-12)
    with pytest.raises(KeyError):
        eqs.output("Q_SV_R1")
    # units and provenance travel with the symbol
    old_states = {s.name: s for s in rig.states}
    for s in eqs.states:
        src = old_states[next((k for k, v in PAPER.items() if v == s.name), s.name)]
        assert (s.unit, s.element, s.variable) == (src.unit, src.element, src.variable)
    assert next(o for o in eqs.outputs if o.symbol.name == "Q_R4").unit == "m^3/s"


def test_rename_reaches_report_latex_json_and_derivation(rig):
    eqs = rig.rename(PAPER)
    texts = [eqs.report(), eqs.report(fmt="latex"), eqs.latex(), str(eqs),
             json.dumps(eqs.to_dict())]
    for text in texts:
        for old in ("P_cyl_C1", "P_{cyl C1}", "v_cyl_M", "Q_SV_R2", "Q_{SV R2}"):
            assert old not in text, old
    assert r"\dot{P}_{1}" in eqs.latex()
    d = eqs.to_dict()
    assert {s["symbol"] for s in d["states"]} >= {"P_1", "P_2", "v_p", "v_L", "x_p"}
    assert {a["symbol"] for a in d["algebraic"]} == {"dP_in", "dP_out"}
    assert "Q_R1" in d["outputs"]
    # the derivation's tree, laws, loops and cutsets use the new names
    der = eqs.derivation
    syms = set()
    for e in der.tree.edges.values():
        syms |= {e.across.name, e.through.name}
    for _, lhs, rhs in der.laws():
        syms |= {s.name for s in (lhs.free_symbols | rhs.free_symbols)}
    for s, e in [*der.compatibility, *der.continuity]:
        syms |= {x.name for x in s.free_symbols | e.free_symbols}
    assert not syms & set(PAPER)
    assert {"P_1", "Q_R1", "v_p"} <= syms


def test_swap_and_round_trip(rig):
    swapped = rig.rename({"P_cyl_C1": "P_cyl_C2", "P_cyl_C2": "P_cyl_C1"})
    names = [s.name for s in rig.states]
    i, j = names.index("P_cyl_C1"), names.index("P_cyl_C2")
    assert swapped.states[i].name == "P_cyl_C2" and swapped.states[j].name == "P_cyl_C1"
    back = rig.rename(PAPER).rename({v: k for k, v in PAPER.items()})
    assert back == rig


def test_refused_renames_are_named_all_at_once(rig):
    with pytest.raises(NamingError) as exc:
        rig.rename({"P_cyl_C1": "i_sv",        # an input
                    "P_cyl_C2": "P_s",         # an input (source value)
                    "v_cyl_M": "x_p",          # another state
                    "Q_SV_R1": "Q_SV_R2",      # another variable, not renamed away
                    "P_nowhere": "P_9",        # unknown
                    "i_sv": "i",               # an input cannot be renamed
                    "F_ML": "1F",              # invalid identifier
                    "P_SV_R1": "t"})           # reserved
    text = str(exc.value)
    assert len(exc.value.problems) == 8
    for needle in ("P_cyl_C1 to 'i_sv': i_sv is already an input",
                   "P_cyl_C2 to 'P_s': P_s is already an input",
                   "v_cyl_M to 'x_p': x_p is already a state",
                   "Q_SV_R1 to 'Q_SV_R2'", "cannot rename P_nowhere: no such variable",
                   "cannot rename i_sv: it is an input", "'1F' is not a valid name",
                   "'t' is reserved"):
        assert needle in text, needle
    with pytest.raises(NamingError, match="cannot rename both"):
        rig.rename({"P_cyl_C1": "P_x", "P_cyl_C2": "P_x"})
    params = [p.name for p in rig.parameters]
    if params:  # a parameter of the equations is refused as a new name too
        with pytest.raises(NamingError, match="already a parameter"):
            rig.rename({"P_cyl_C1": params[0]})


def test_parameter_names_are_refused():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    eqs = g.formulate()
    with pytest.raises(NamingError, match="V_C to 'R': R is already a parameter"):
        eqs.rename({"V_C": "R"})
    with pytest.raises(NamingError, match="cannot rename C: it is a parameter"):
        eqs.rename({"C": "C_1"})


def test_build_time_names_equal_renaming():
    g = rig_graph()
    g.name_variables(PAPER)
    assert g.formulate() == rig_graph().formulate().rename(PAPER)
    with pytest.raises(NamingError, match="not a valid name"):
        g.name_variables({"P_cyl_C1": "bad name"})
    g.name_variables({"nothing_here": "P_7"})  # checked against the equations at formulate()
    with pytest.raises(NamingError, match="nothing_here: no such variable"):
        g.formulate()


def _tank():
    g = lgraph.LinearGraph("tank")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("R1", "hydraulic", ("s", "n"), 1e9)
    g.add_A("C1", "hydraulic", ("n", "ground"), 1e-12)
    return g


def test_compiled_model_and_results_use_the_new_names():
    eqs = _tank().formulate()
    new = eqs.rename({"P_C1": "P_tank", "Q_R1": "Q_in"})
    m_old, m_new = lgraph.compile(eqs, backend="python"), lgraph.compile(new, backend="python")
    assert m_new.states == ("P_tank",)
    r_old = lgraph.simulate(m_old, (0.0, 5e-3), inputs={"P_s": 1e6}, t_eval=11)
    r_new = lgraph.simulate(m_new, (0.0, 5e-3), inputs={"P_s": 1e6}, t_eval=11)
    np.testing.assert_allclose(r_new["P_tank"], r_old["P_C1"], rtol=1e-12)
    np.testing.assert_allclose(r_new["Q_in"], r_old["Q_R1"], rtol=1e-12)
    assert "P_C1" not in r_new.to_csv().splitlines()[0]
    # the analytic solution of the RC charge, under the new name
    tau = 1e9 * 1e-12
    np.testing.assert_allclose(r_new["P_tank"], 1e6 * (1 - np.exp(-r_new.t / tau)), rtol=1e-4,
                               atol=1.0)


NETLIST = """
name = "tank"
[parameters]
R = 1.0e9
C = 1.0e-12
[names]
P_C1 = "P_tank"
Q_R1 = "Q_in"
[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"
[[element]]
name = "R1"
kind = "D"
domain = "hydraulic"
nodes = ["s", "n"]
value = "R"
[[element]]
name = "C1"
kind = "A"
domain = "hydraulic"
nodes = ["n", "ground"]
value = "C"
"""


@pytest.mark.slow
def test_netlist_names_table_reaches_the_command_line(tmp_path):
    f = tmp_path / "tank.toml"
    f.write_text(NETLIST)
    run = [sys.executable, "-m", "lgraph"]
    r = subprocess.run([*run, "equations", str(f), "--format", "json"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert [s["symbol"] for s in d["states"]] == ["P_tank"]
    assert "Q_in" in d["outputs"] and "P_C1" not in r.stdout
    r = subprocess.run([*run, "simulate", str(f), "--t-end", "1e-3", "--input", "P_s=1e6"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    header = [h.split(" [")[0] for h in r.stdout.splitlines()[0].split(",")]
    assert "P_tank" in header and "Q_in" in header and "P_C1" not in header
    bad = tmp_path / "bad.toml"
    bad.write_text(NETLIST.replace('Q_R1 = "Q_in"', 'Q_R1 = "P_s"'))
    r = subprocess.run([*run, "equations", str(bad)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and "P_s is already an input" in r.stderr
