"""Loops of ideal two-ports: singular ones are refused by name, regular ones are formulated.

Whether a network is singular is decided independently by the tableau oracle (a singular
pencil ``det(s E - A) = 0`` for every ``s``, exact over GF(p)); the regular ones are compared
with a hand derivation or with the oracle's eigenvalues.
"""

from __future__ import annotations

import numpy as np
import oracle_tableau as oracle
import pytest
import sympy as sp

import lgraph
from lgraph.errors import FormulationError
from lgraph.io import netlist

H, T, R = "hydraulic", "translational", "rotational"


def _el(name, kind, domain, nodes, value):
    return {"name": name, "kind": kind, "domain": domain, "nodes": nodes, "value": value}


def _net(*elements, parameters=None):
    return {"name": "two-port loop", "parameters": dict(parameters or {}),
            "element": list(elements)}


def parallel_transformers(n1, n2, *, reverse=False):
    """An inertance and two transformers in parallel on both sides (the random-network find)."""
    port2 = ["m1", "ground"] if reverse else ["ground", "m1"]
    return _net(
        _el("L1", "T", H, ["ground", "h1"], 0.2),
        _el("C1", "A", T, ["m2", "m1"], 0.2),
        _el("C2", "A", T, ["m1", "m2"], 0.2),
        _el("TF1", "transformer", [H, T], [["ground", "h1"], ["ground", "m1"]], n1),
        _el("TF2", "transformer", [H, T], [["ground", "h1"], port2], n2),
        parameters={k: 0.5 for k in (n1, n2) if isinstance(k, str) and k.isidentifier()},
    )


def transformer_ring(n1, n2, n3):
    """Three transformers in a ring hydraulic -> translational -> rotational -> hydraulic."""
    return _net(
        _el("L1", "T", H, ["h1", "ground"], 0.3),
        _el("M", "A", T, ["m1", "ground"], 2.0),
        _el("J", "A", R, ["r1", "ground"], 1.5),
        _el("TF1", "transformer", [H, T], [["h1", "ground"], ["m1", "ground"]], n1),
        _el("TF2", "transformer", [T, R], [["m1", "ground"], ["r1", "ground"]], n2),
        _el("TF3", "transformer", [R, H], [["r1", "ground"], ["h1", "ground"]], n3),
    )


def gyrator_pair(g2):
    """A flow source into a node joined to a damped mass only by two opposed gyrators."""
    return _net(
        _el("St", "through_source", H, ["ground", "h1"], "u"),
        _el("M", "A", T, ["m1", "ground"], 0.5),
        _el("B", "D", T, ["m1", "ground"], 2.0),
        _el("GY1", "gyrator", [H, T], [["h1", "ground"], ["ground", "m1"]], 1.5),
        _el("GY2", "gyrator", [H, T], [["h1", "ground"], ["m1", "ground"]], g2),
    )


def graph(mapping):
    return netlist.parse(mapping).graph


def singular_pencil(mapping) -> bool:
    try:
        oracle.count_finite(oracle.build_tableau(mapping))
    except oracle.SingularPencilError:
        return True
    return False


def refusal(mapping) -> str:
    """The error of g.formulate(), checked to be the free functions' error too."""
    g = graph(mapping)
    with pytest.raises(FormulationError) as method:
        g.formulate()
    with pytest.raises(FormulationError) as tree:
        lgraph.normal_tree(g)
    assert str(tree.value) == str(method.value)
    return str(method.value)


@pytest.mark.parametrize("mapping, names", [
    (parallel_transformers(0.2, 0.2), ["TF1", "TF2"]),
    (parallel_transformers(0.2, -0.2, reverse=True), ["TF1", "TF2"]),
    (transformer_ring(2.0, 0.25, 2.0), ["TF1", "TF2", "TF3"]),
    (gyrator_pair(1.5), ["GY1", "GY2"]),
])
def test_a_loop_of_gain_one_is_refused_by_name(mapping, names):
    assert singular_pencil(mapping)  # independently: the model has no unique solution
    message = refusal(mapping)
    assert f"{', '.join(names)} close a loop whose laws are singular" in message
    assert "the gain around the loop is 1" in message
    assert "remove one of them" in message and "loop's gain is not 1" in message


def test_the_refusal_says_what_is_left_undetermined():
    message = refusal(parallel_transformers(0.2, 0.2))
    assert "leave Q_TF1_1, F_TF1_2, Q_TF2_1, F_TF2_2 undetermined" in message
    assert "a through can circulate among them" in message
    message = refusal(gyrator_pair(1.5))
    assert "P_GY1_1" in message and "P_GY2_1" in message  # the node's pressure is free


def test_a_ring_whose_ratio_product_rounds_to_one_is_refused():
    mapping = transformer_ring(3.0, 0.3, 1 / 0.9)  # 0.9999999999999999 in floating point
    assert "TF1, TF2, TF3 close a loop" in refusal(mapping)


def test_more_parallel_transformers_than_laws_are_refused_whatever_the_ratios():
    mapping = parallel_transformers(0.2, 0.3)
    mapping["element"].append(_el("TF3", "transformer", [H, T],
                                  [["ground", "h1"], ["ground", "m1"]], 0.4))
    assert singular_pencil(mapping)
    message = refusal(mapping)
    assert "TF1, TF2, TF3" in message and "whatever the ratios" in message
    assert "loop's gain" not in message  # no ratio would help


def test_symbolic_ratios_equal_by_construction_are_refused():
    assert "TF1, TF2 close a loop" in refusal(parallel_transformers("n", "n"))
    ring = transformer_ring("n", "1/n", 1.0)
    ring["parameters"] = {"n": 0.7}
    assert "TF1, TF2, TF3 close a loop" in refusal(ring)


def test_symbolic_ratios_singular_only_for_equal_values_are_formulated():
    """Two transformers of ratios n_1, n_2 in parallel: singular only where n_1 = n_2, so
    accepted, and equal to the hand derivation. Both across variables are forced to zero
    (n_1 P = v = n_2 P), so the inertance sees no pressure and the capacitors no velocity; the
    inertance's flow splits as Q_TF1_1 = -Q_L1 n_1/(n_1 - n_2), Q_TF2_1 = Q_L1 n_2/(n_1 - n_2)
    (continuity at h1 and at m1 with F_TFk_2 = -Q_TFk_1/n_k)."""
    eqs = graph(parallel_transformers("n_1", "n_2")).formulate()
    n1, n2, q = sp.symbols("n_1 n_2 Q_L1")
    assert eqs.rhs == (0, 0)
    out = {o.symbol.name: o.expr for o in eqs.outputs}
    assert sp.simplify(out["Q_TF1_1"] - (-q * n1 / (n1 - n2))) == 0
    assert sp.simplify(out["Q_TF2_1"] - q * n2 / (n1 - n2)) == 0
    assert sp.simplify(out["F_TF1_2"] + out["F_TF2_2"]) == 0
    assert out["P_L1"] == 0 and out["P_TF1_1"] == 0 and out["v_TF2_2"] == 0


@pytest.mark.parametrize("mapping", [
    parallel_transformers(0.2, 0.3),
    transformer_ring(2.0, 0.5, 2.0),
    gyrator_pair(2.0),
])
def test_a_loop_of_gain_other_than_one_matches_the_oracle(mapping):
    assert not singular_pencil(mapping)
    nl = netlist.parse(mapping)
    eqs = nl.graph.formulate()
    n = len(eqs.states)
    a = np.asarray(eqs.to_matrices(nl.parameters).A, dtype=float).reshape(n, n)
    got = np.linalg.eigvals(a) if n else np.empty(0, dtype=complex)
    assert not oracle.match_spectra(got, oracle.finite_eigenvalues(mapping))
    out = {o.symbol.name: o.expr for o in eqs.outputs}
    for name, value in out.items():
        assert not value.has(sp.zoo, sp.nan, sp.oo), (name, value)


def test_a_transformer_between_across_sources_is_refused():
    mapping = _net(
        _el("S1", "across_source", H, ["h1", "ground"], "u_1"),
        _el("S2", "across_source", T, ["m1", "ground"], "u_2"),
        _el("R1", "D", H, ["h1", "ground"], 1.0),
        _el("C", "A", T, ["m1", "ground"], 1.0),
        _el("TF", "transformer", [H, T], [["h1", "ground"], ["m1", "ground"]], 2.0),
    )
    assert singular_pencil(mapping)
    assert "transformer TF with across sources S1, S2 close a loop" in refusal(mapping)


def test_the_free_formulate_checks_the_loop_too():
    """A tree built while the ratios differed does not let a unity-gain loop through."""
    g = graph(parallel_transformers("n_1", "n_2"))
    tree = lgraph.normal_tree(g)
    bad = graph(parallel_transformers(0.2, 0.2))
    with pytest.raises(FormulationError, match="TF1, TF2 close a loop") as info:
        lgraph.formulation.formulate(bad, tree)
    with pytest.raises(FormulationError) as method:
        bad.formulate()
    assert str(info.value) == str(method.value)
