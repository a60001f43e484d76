"""Normal tree: independent of build order, user preferences honoured within the rules, and
impossible preferences refused by name."""

from __future__ import annotations

import random

import numpy as np
import pytest
from paper_servo import servo_graph

import lgraph


def _tree(g):
    t = g.normal_tree()
    return frozenset(t.branches), frozenset(t.links)


def test_servo_tree_does_not_depend_on_build_order():
    trees = {_tree(servo_graph(seed=seed)) for seed in (None, 1, 2, 3, 4, 5)}
    assert len(trees) == 1
    branches, _ = trees.pop()
    # one land per bridge node is a branch; the paper's R1 and R3 by name order
    assert {"SV_R1", "SV_R3"} <= branches and not {"SV_R2", "SV_R4"} & branches


def _random_ladder(order_seed: int) -> lgraph.LinearGraph:
    """Resistor and capacitor network with many ties (equal kinds in parallel and series)."""
    calls = [("add_across_source", "Vs", ("a", "ground"), "V_s")]
    calls += [("add_D", f"R{k}", pair, f"R_{k}") for k, pair in enumerate(
        [("a", "b"), ("a", "b"), ("b", "c"), ("c", "d"), ("b", "d"), ("d", "ground")])]
    calls += [("add_A", f"C{k}", pair, f"C_{k}") for k, pair in enumerate(
        [("c", "ground"), ("c", "ground"), ("d", "ground")])]
    calls += [("add_T", f"L{k}", pair, f"L_{k}") for k, pair in enumerate(
        [("b", "ground"), ("b", "ground")])]
    random.Random(order_seed).shuffle(calls)
    g = lgraph.LinearGraph("ladder")
    for method, name, nodes, value in calls:
        getattr(g, method)(name, "electrical", nodes, value)
    return g


def test_ties_are_broken_by_name_whatever_the_order():
    trees = {_tree(_random_ladder(seed)) for seed in range(12)}
    assert len(trees) == 1
    # and the equations are the same up to the order of states
    ref = _random_ladder(0).formulate()
    for seed in (3, 7):
        eqs = _random_ladder(seed).formulate()
        assert dict(zip(eqs.state_symbols, eqs.rhs, strict=True)) == \
            dict(zip(ref.state_symbols, ref.rhs, strict=True))


def test_preference_is_honoured_and_order_independent():
    trees = {_tree(servo_graph(seed=seed, prefer=("SV_R2", "SV_R4"))) for seed in (None, 1, 2, 3)}
    assert len(trees) == 1
    branches, links = trees.pop()
    assert {"SV_R2", "SV_R4"} <= branches and {"SV_R1", "SV_R3"} <= links
    # the rules still come first: every A-type of the default tree is still a branch
    default, _ = _tree(servo_graph())
    assert {b for b in default if b.startswith(("cyl_C", "L1_C", "L2_C", "ML", "cyl_M"))} \
        <= branches


def test_either_bridge_tree_gives_the_same_dynamics():
    """R1/R3 or R2/R4 as branches: different algebraic unknowns, same right-hand side."""
    g13, g24 = servo_graph(prefer=("SV_R1", "SV_R3")), servo_graph(prefer=("SV_R2", "SV_R4"))
    e13, e24 = g13.formulate(), g24.formulate()
    assert {z.name for z in e13.algebraic_symbols} == {"P_SV_R1", "P_SV_R3"}
    assert {z.name for z in e24.algebraic_symbols} == {"P_SV_R2", "P_SV_R4"}
    m13, m24 = (lgraph.compile(e, backend="python") for e in (e13, e24))
    assert m13.states == m24.states
    rnd = np.random.default_rng(5)
    names = m13.states
    for _ in range(5):
        x = {"P_L1_C1": rnd.uniform(6.5e6, 7e6), "Q_L1_I1": rnd.uniform(0, 2e-4),
             "Q_L2_I1": rnd.uniform(0, 2e-4), "P_L2_C1": rnd.uniform(1e4, 3e5),
             "P_cyl_C1": rnd.uniform(2e6, 5e6), "P_cyl_C2": rnd.uniform(2e6, 5e6),
             "v_cyl_M": rnd.uniform(-0.05, 0.05), "F_Ks": rnd.uniform(0, 2e3),
             "v_ML": rnd.uniform(-0.05, 0.05), "x_p": rnd.uniform(0.05, 0.15)}
        u = {"P_s": 7e6, "i_sv": rnd.uniform(-0.01, 0.01)}
        a = np.asarray(m13.rhs(0.0, [x[n] for n in names], u))
        b = np.asarray(m24.rhs(0.0, [x[n] for n in names], u))
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9 * np.abs(a).max())


def test_impossible_preference_names_the_element_and_the_loop():
    g = lgraph.LinearGraph("rc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    g.add_D("Rp", "electrical", ("b", "ground"), "R_p")  # across the capacitor: a link
    g.prefer_in_tree("Rp")
    with pytest.raises(lgraph.FormulationError,
                       match=r"'Rp' is preferred in the tree but cannot be a branch: its nodes "
                             r"are already joined by the branches C"):
        g.normal_tree()
    # a chain node needs one of its two resistors in the tree
    h = lgraph.LinearGraph("chain")
    h.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    h.add_D("Ra", "electrical", ("a", "m"), "R_a")
    h.add_D("Rb", "electrical", ("m", "ground"), "R_b")
    h.prefer_as_link("Ra", "Rb")
    with pytest.raises(lgraph.FormulationError, match="'Ra' is preferred as a link but must be"):
        h.normal_tree()
    h.prefer_in_tree("Rb")  # a later statement replaces the earlier one
    assert "Rb" in h.normal_tree().branches and "Ra" in h.normal_tree().links


def test_bad_preference_requests_are_refused():
    g = lgraph.LinearGraph("g")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "ground"), "R")
    with pytest.raises(lgraph.ElementError) as exc:
        g.prefer_in_tree("Vs", "nope")
    assert "cannot prefer element 'Vs' (across_source)" in str(exc.value)
    assert "cannot prefer 'nope': no element of that name" in str(exc.value)
    assert g.tree_preferences == {}
    g.prefer_in_tree("R")
    g.remove("R")
    assert g.tree_preferences == {}
