"""Property-based oracle for the state equations (issue 2).

The eigenvalues of the ``A`` matrix lgraph derives must equal, as a multiset and to ``1e-6``
relative, the finite generalised eigenvalues of the sparse tableau pencil built straight from the
graph by :mod:`oracle_tableau` (which does not import lgraph); the number of states must equal the
number of finite eigenvalues. Checked on at least 200 random connected networks (1 to 3 domains,
sources, transformers, gyrators, dependent storage: :mod:`strategies`) and on hand-picked cases.
The oracle itself is first checked against closed-form eigenvalues.
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
import oracle_tableau as oracle
import pytest
import strategies
from hypothesis import HealthCheck, assume, given, settings

from lgraph.io import netlist

#: Accepted random examples that must really run.
MIN_EXAMPLES = 200


def _el(name: str, kind: str, domain: Any, nodes: Any, value: Any) -> dict[str, Any]:
    return {"name": name, "kind": kind, "domain": domain, "nodes": nodes, "value": value}


def _net(*elements: dict[str, Any], parameters: dict[str, float] | None = None) -> dict[str, Any]:
    return {"name": "case", "parameters": dict(parameters or {}), "element": list(elements)}


def lgraph_eigenvalues(mapping: dict[str, Any]) -> np.ndarray:
    """Eigenvalues of the ``A`` matrix lgraph derives for a netlist mapping."""
    nl = netlist.parse(mapping)
    eqs = nl.graph.formulate()
    n = len(eqs.states)
    a = np.asarray(eqs.to_matrices(nl.parameters).A, dtype=float).reshape(n, n)
    return np.linalg.eigvals(a) if n else np.empty(0, dtype=complex)


def assert_matches_oracle(mapping: dict[str, Any]) -> np.ndarray:
    """Assert lgraph's eigenvalues equal the oracle's; return the oracle's."""
    want = oracle.finite_eigenvalues(mapping)
    got = lgraph_eigenvalues(mapping)
    problems = oracle.match_spectra(got, want)
    assert not problems, (
        f"lgraph A has {got.size} eigenvalues {np.sort_complex(got)}, the tableau pencil "
        f"{want.size} finite ones {np.sort_complex(want)}:\n  " + "\n  ".join(problems)
        + f"\nnetlist: {mapping!r}"
    )
    return want


# -------------------------------------------------------------------------------- known networks

R, L, C = 1.5, 0.5, 2.0
SERIES_RLC = _net(
    _el("Vs", "across_source", "electrical", ["a", "ground"], "u_Vs"),
    _el("R1", "D", "electrical", ["a", "b"], R),
    _el("L1", "T", "electrical", ["b", "c"], L),
    _el("C1", "A", "electrical", ["c", "ground"], C),
)
SERIES_RLC_ROOTS = np.roots([L * C, R * C, 1.0])

J1, J2, N, B2 = 0.8, 1.7, 2.5, 0.6
GEAR = _net(
    _el("Tin", "through_source", "rotational", ["ground", "w1"], "u_Tin"),
    _el("J1", "A", "rotational", ["w1", "ground"], "J_1"),
    _el("gear", "transformer", ["rotational", "rotational"], [["w1", "ground"], ["w2", "ground"]],
        N),
    _el("J2", "A", "rotational", ["w2", "ground"], "J_2"),
    _el("B2", "D", "rotational", ["w2", "ground"], 1 / B2),
    parameters={"J_1": J1, "J_2": J2},
)
GEAR_ROOTS = np.array([-(N**2) * B2 / (J1 + N**2 * J2)])

C1, C2, R3 = 0.7, 1.9, 2.2
PARALLEL_C = _net(
    _el("Qs", "through_source", "hydraulic", ["ground", "p"], "u_Qs"),
    _el("C1", "A", "hydraulic", ["p", "ground"], C1),
    _el("C2", "A", "hydraulic", ["p", "ground"], C2),
    _el("R3", "D", "hydraulic", ["p", "ground"], R3),
)
PARALLEL_C_ROOTS = np.array([-1.0 / (R3 * (C1 + C2))])

CH, AREA, M, BM = 0.4, 1.3, 2.0, 0.9
PISTON = _net(
    _el("Qs", "through_source", "hydraulic", ["ground", "p"], "u_Qs"),
    _el("Ch", "A", "hydraulic", ["p", "ground"], CH),
    _el("pist", "gyrator", ["hydraulic", "translational"], [["p", "ground"], ["v", "ground"]],
        AREA),
    _el("M", "A", "translational", ["v", "ground"], M),
    _el("Bv", "D", "translational", ["v", "ground"], 1 / BM),
)
PISTON_ROOTS = np.roots([1.0, BM / M, AREA**2 / (CH * M)])

KNOWN = {
    "series RLC": (SERIES_RLC, SERIES_RLC_ROOTS),
    "two inertias and a gear": (GEAR, GEAR_ROOTS),
    "parallel capacitors": (PARALLEL_C, PARALLEL_C_ROOTS),
    "piston (gyrator) and mass": (PISTON, PISTON_ROOTS),
}

# Dependent storage, no closed form needed: lgraph vs the oracle only.
DEPENDENT = {
    "capacitor across an across source": _net(
        _el("Ps", "across_source", "hydraulic", ["a", "ground"], "u_Ps"),
        _el("C1", "A", "hydraulic", ["a", "ground"], 1.2),
        _el("R1", "D", "hydraulic", ["a", "b"], 0.7),
        _el("C2", "A", "hydraulic", ["b", "ground"], 0.9),
        _el("R2", "D", "hydraulic", ["b", "ground"], 3.1),
    ),
    "series inductors": _net(
        _el("Vs", "across_source", "electrical", ["a", "ground"], "u_Vs"),
        _el("L1", "T", "electrical", ["a", "m"], 0.6),
        _el("L2", "T", "electrical", ["m", "b"], 1.4),
        _el("R1", "D", "electrical", ["b", "ground"], 2.0),
        _el("C1", "A", "electrical", ["b", "ground"], 0.3),
    ),
    "inductor in series with a through source": _net(
        _el("Fs", "through_source", "translational", ["ground", "m"], "u_Fs"),
        _el("K1", "T", "translational", ["m", "v"], 0.5),
        _el("M1", "A", "translational", ["v", "ground"], 1.1),
        _el("B1", "D", "translational", ["v", "ground"], 0.8),
    ),
}


# ---------------------------------------------------------------------------- the oracle itself


@pytest.mark.parametrize("name", list(KNOWN))
def test_oracle_matches_closed_form(name):
    mapping, roots = KNOWN[name]
    lam = oracle.finite_eigenvalues(mapping)
    assert not oracle.match_spectra(lam, roots, rtol=1e-10), (lam, roots)


def test_oracle_counts_dependent_storage_exactly():
    order = {name: oracle.finite_eigenvalues(m).size for name, m in DEPENDENT.items()}
    assert order == {
        "capacitor across an across source": 1,
        "series inductors": 2,
        "inductor in series with a through source": 1,
    }
    only_sourced = _net(
        _el("Ps", "across_source", "hydraulic", ["a", "ground"], "u"),
        _el("C1", "A", "hydraulic", ["a", "ground"], 1.0),
        _el("R1", "D", "hydraulic", ["a", "ground"], 1.0),
    )
    assert oracle.finite_eigenvalues(only_sourced).size == 0


def test_oracle_displacement_adds_an_integrator():
    mapping = _net(
        _el("M", "A", "translational", ["v", "ground"], 2.0),
        _el("B", "D", "translational", ["v", "ground"], 0.25),  # force = v / 0.25
    )
    mapping["displacement"] = [{"name": "x", "domain": "translational", "nodes": ["v", "ground"]}]
    lam = oracle.finite_eigenvalues(mapping)
    assert not oracle.match_spectra(lam, [0.0, -1.0 / (0.25 * 2.0)], rtol=1e-10), lam


def test_oracle_rejects_singular_pencils():
    across_loop = _net(
        _el("P1", "across_source", "hydraulic", ["a", "ground"], "u1"),
        _el("P2", "across_source", "hydraulic", ["a", "ground"], "u2"),
        _el("C1", "A", "hydraulic", ["a", "ground"], 1.0),
    )
    through_cutset = _net(
        _el("Q1", "through_source", "hydraulic", ["ground", "a"], "u1"),
        _el("Q2", "through_source", "hydraulic", ["a", "b"], "u2"),
        _el("C1", "A", "hydraulic", ["b", "ground"], 1.0),
        _el("R1", "D", "hydraulic", ["b", "ground"], 1.0),
    )
    across_loop_via_transformer = _net(
        _el("P1", "across_source", "hydraulic", ["a", "ground"], "u1"),
        _el("V1", "across_source", "electrical", ["b", "ground"], "u2"),
        _el("T1", "transformer", ["hydraulic", "electrical"], [["a", "ground"], ["b", "ground"]],
            2.0),
        _el("C1", "A", "hydraulic", ["a", "ground"], 1.0),
        _el("R1", "D", "electrical", ["b", "ground"], 1.0),
    )
    for bad in (across_loop, through_cutset, across_loop_via_transformer):
        with pytest.raises(oracle.SingularPencilError):
            oracle.finite_eigenvalues(bad)


def test_match_spectra():
    pair = [-1 + 2j, -1 - 2j, -3.0]
    assert oracle.match_spectra(pair[::-1], pair) == []
    assert oracle.match_spectra([-1 + 2j, -1 + 2j, -3.0], pair)
    assert oracle.match_spectra(pair[:2], pair)
    assert oracle.match_spectra([0.0, 1e-14], [0.0, 0.0]) == []


# ------------------------------------------------------------------------------- lgraph vs oracle


@pytest.mark.parametrize("name", list(KNOWN))
def test_known_networks(name):
    mapping, roots = KNOWN[name]
    assert_matches_oracle(mapping)
    assert not oracle.match_spectra(lgraph_eigenvalues(mapping), roots)


@pytest.mark.parametrize("name", list(DEPENDENT))
def test_dependent_storage_networks(name):
    assert_matches_oracle(DEPENDENT[name])


COUNTS: collections.Counter[str] = collections.Counter()


@settings(
    max_examples=MIN_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(mapping=strategies.networks())
def _check_random_network(mapping):
    COUNTS["generated"] += 1
    try:
        want = oracle.finite_eigenvalues(mapping)
    except oracle.SingularPencilError:
        COUNTS["discarded (singular pencil)"] += 1
        assume(False)
    got = lgraph_eigenvalues(mapping)
    problems = oracle.match_spectra(got, want)
    assert not problems, (
        f"lgraph: {got.size} eigenvalues {np.sort_complex(got)}; tableau: {want.size} "
        f"{np.sort_complex(want)}\n  " + "\n  ".join(problems)
    )
    COUNTS["accepted"] += 1
    storage = sum(el["kind"] in ("A", "T") for el in mapping["element"])
    COUNTS["dependent"] += storage > want.size
    COUNTS[f"{len({d for el in mapping['element'] for d in _domains(el)})} domain(s)"] += 1
    COUNTS["two-port"] += any(el["kind"] in oracle.TWO_PORTS for el in mapping["element"])


def _domains(element: dict[str, Any]) -> list[str]:
    d = element["domain"]
    return [d] if isinstance(d, str) else list(d)


@pytest.mark.slow
def test_random_networks_match_tableau_oracle():
    COUNTS.clear()
    _check_random_network()
    print(f"random networks: {dict(COUNTS)}")  # shown with pytest -s
    assert COUNTS["accepted"] >= MIN_EXAMPLES, dict(COUNTS)
    assert COUNTS["dependent"] >= MIN_EXAMPLES // 4, dict(COUNTS)
    assert COUNTS["two-port"] >= MIN_EXAMPLES // 4, dict(COUNTS)
