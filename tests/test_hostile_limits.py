"""Bounded work and the smaller findings of issue 27.

The bounded-work netlists themselves are cases of the hostile corpus (``tests/hostile``, run
in-process under a 10 s alarm by ``tests/test_hostile.py``); here the four of the issue also
go through the ``lgraph`` command in a subprocess (a 30 s guard, not a speed measurement), and
the limits are checked where they are applied.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from lgraph import LinearGraph, NetlistError, parse_value
from lgraph import netlist as nl
from lgraph.cli import main
from lgraph.errors import LGraphError
from lgraph.expressions import LIMITS, ValueProblem

sys.path.insert(0, str(Path(__file__).parent / "hostile"))
import make_corpus

ROOT = Path(__file__).resolve().parents[1]
TANK = str(ROOT / "examples" / "line_tank.toml")


# ------------------------------------------------------------------ bounded work
@pytest.mark.parametrize("name", ["value_sinh_nested_20", "value_max_400_arguments",
                                  "subsystem_arguments_doubling_18",
                                  "subsystem_large_expression_4900_times"])
def test_issue_netlists_are_refused_by_the_command(name, tmp_path):
    path = tmp_path / f"{name}.toml"
    path.write_bytes(make_corpus.text(name))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-m", "lgraph", "equations", str(path)],
                         capture_output=True, text=True, timeout=30, env=env, cwd=tmp_path)
    assert run.returncode == 2, run.stderr[-2000:]
    assert "LIMITS[" in run.stderr and "Traceback" not in run.stderr


@pytest.mark.parametrize("f", ["sinh", "cosh", "tanh"])
def test_hyperbolic_nesting(f):
    assert parse_value(f"{f}(2*{f}(x))") == getattr(sp, f)(2 * getattr(sp, f)(sp.Symbol("x")))
    with pytest.raises(ValueProblem, match=f"{f}\\(\\) of an expression that holds sinh, cosh "
                       "or tanh nested 2 deep: these may be nested at most 2 deep"):
        parse_value(f"{f}(sinh(tanh(x)))")


def test_hyperbolic_calls_are_counted():
    towers = " + ".join(f"tanh(tanh(x{i}))" for i in range(12))
    with pytest.raises(ValueProblem, match=r"too many sinh, cosh or tanh.*LIMITS\['size'\]"):
        parse_value(towers)
    assert len(parse_value(" + ".join(f"tanh(x{i})" for i in range(300))).args) == 300


@pytest.mark.parametrize("f", ["Max", "Min", "max"])
def test_min_max_argument_count(f):
    most = LIMITS["arguments"]
    xs = [f"x{i}" for i in range(most + 1)]
    assert len(parse_value(f"{f}({', '.join(xs[:most])})").args) == most
    with pytest.raises(ValueProblem, match=f"of {most + 1} arguments"):
        parse_value(f"{f}({', '.join(xs)})")
    nested = "".join(f"{f}({x}, " for x in xs[:-1]) + xs[-1] + ")" * most
    with pytest.raises(ValueProblem, match="merged"):
        parse_value(nested)


def test_long_sums_and_products_read_the_same():
    xs = sp.symbols("a0:1200")
    assert parse_value(" + ".join(map(str, xs))) == sp.Add(*xs)
    assert parse_value(" - ".join(map(str, xs))) == xs[0] - sp.Add(*xs[1:])
    assert parse_value("*".join(map(str, xs))) == sp.Mul(*xs)
    assert parse_value("/".join(map(str, xs))) == xs[0] / sp.Mul(*xs[1:])
    x, y = sp.symbols("x y")
    assert parse_value("2*(x + 1)*y") == 2 * (x + 1) * y
    with pytest.raises(ValueProblem, match="division by zero"):
        parse_value("*".join(map(str, xs[:40])) + "/0")


def test_subsystem_substitution_is_measured_before_it_is_built():
    with pytest.raises(LGraphError) as info:
        nl.loads(make_corpus.text("subsystem_arguments_doubling_18").decode())
    msg = str(info.value)
    assert "instance 'top.i.i" in msg and "parameter 'p'" in msg
    assert f"the limit is {LIMITS['size']}" in msg


def test_netlist_expression_budget(monkeypatch):
    text = make_corpus.text("value_nested_tanh_allowed").decode()
    assert nl.loads(text).graph.element("R0").value.has(sp.tanh)
    monkeypatch.setitem(nl.LIMITS, "expression_nodes", 1000)
    with pytest.raises(NetlistError, match=r"more than 1000 expression nodes.*element 'R0'"):
        nl.loads(text)


# ------------------------------------------------------------------ dotted internal nodes
def test_dotted_internal_node_is_refused_naming_both():
    with pytest.raises(NetlistError) as info:
        nl.loads(make_corpus.text("subsystem_dotted_internal_node").decode())
    msg = str(info.value)
    assert "subsystem 'outer': element 'R2': node 'b.m'" in msg
    assert "the node 'm' of its instance 'b' (subsystem 'inner')" in msg


def test_undotted_nodes_keep_both_states():
    text = make_corpus.text("subsystem_dotted_internal_node").decode().replace("b.m", "b_m")
    assert nl.loads(text).formulate().order == 2


# ------------------------------------------------------------------ writer
def test_control_characters_round_trip():
    weird = "".join(chr(i) for i in range(1, 32)) + "\x7f\x80\x9f end"
    g = LinearGraph("ctl")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_element("R", "D", "electrical", ("a", "ground"), 2.0, info={"description": weird})
    text = nl.dumps(g)
    assert "\x7f" not in text
    assert nl.loads(text).graph.element("R").info["description"] == weird


# ------------------------------------------------------------------ lgraph example
@pytest.mark.parametrize("name", ["../lgraph/netlist", "__init__", "/etc/passwd",
                                  str(ROOT / "examples" / "line_tank")])
def test_example_takes_only_gallery_names(name, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    before = {p for p in tmp_path.rglob("*")}
    assert main(["example", name, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "available examples: " in err and "line_tank" in err
    assert {p for p in tmp_path.rglob("*")} == before


def test_example_gallery_name_still_written(tmp_path):
    assert main(["example", "line_tank", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "line_tank.toml").is_file()


# ------------------------------------------------------------------ size limits
@pytest.mark.parametrize("args, what", [
    (["simulate", TANK, "--t-end", "1", "--points", "1000000000"], "--points must be at most"),
    (["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "1",
      "--points", "1000000000", "--grid", "G_drain=1e-7:3e-7:2"], "--points must be at most"),
    (["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "1",
      "--samples", "1000000000", "--range", "G_drain=1e-7:3e-7"], "--samples must be from 1"),
    (["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "1",
      "--grid", "G_drain=1e-7:3e-7:1000000000"], "1000000000 values; the limit is"),
    (["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "1",
      "--grid", "G_drain=1e-7:3e-7:100000", "--grid", "G_x=1:2:100000"],
     "the grid has 10000000000 points"),
])
def test_cli_size_limits(args, what, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert what in err and "LIMITS" in err


def test_netlist_read_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setitem(nl.LIMITS, "characters", 1000)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 2000 + "\n")
    with pytest.raises(NetlistError, match="larger than 1000 bytes"):
        nl.load(big)
    if Path("/dev/zero").exists():
        with pytest.raises(NetlistError, match="larger than 1000 bytes"):
            nl.load("/dev/zero")


# ------------------------------------------------------------------ subs and t_eval
def _rc():
    g = LinearGraph("rc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g.formulate()


@pytest.mark.parametrize("name, why", [("V_s", "an input"), ("V_C", "a state"), ("t", "time")])
def test_subs_refuses_what_is_not_a_parameter(name, why):
    from lgraph import ElementError

    with pytest.raises(ElementError, match=f"'{name}' is {why}"):
        _rc().subs({name: 2, "R": 1.0})


def test_t_eval_with_nan_is_refused():
    from lgraph.numerics import SimulationError, compile, simulate

    m = compile(_rc(), {"R": 1.0, "C": 1.0})
    with pytest.raises(SimulationError, match="t_eval holds nan at position 1"):
        simulate(m, (0, 1), inputs={"V_s": 1.0}, t_eval=[0.0, np.nan, 1.0])
