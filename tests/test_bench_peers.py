"""``benchmarks/peers.py``: the RLC ladder built by lcapy and BondGraphTools is the ladder
lgraph derives (checked state by state at exact parameter values), the check refuses the
page's earlier BondGraphTools circuit (a leftover junction that shorts the last capacitor),
and the timing table comes from fresh processes. The peers need the extra ``bench``."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import sympy as sp

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def peers():
    spec = importlib.util.spec_from_file_location("bench_peers", BENCH / "peers.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_peers"] = mod
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        del sys.modules["bench_peers"]


def _by_hand(states: int, values: dict) -> dict:
    """The ladder from Kirchhoff's laws, written out: L_k I_k' = V_(k-1) - R_k I_k - V_k,
    C_k V_k' = I_k - I_(k+1) (V_0 = V_s, I_(n+1) = 0)."""
    n = states // 2
    i = {k: sp.Symbol(f"I_L{k}") for k in range(1, n + 1)}
    v = {k: sp.Symbol(f"V_C{k}") for k in range(1, n + 1)}
    v[0], i[n + 1] = values["V_s"], 0
    out = {}
    for k in range(1, n + 1):
        out[f"I_L{k}"] = (v[k - 1] - values[f"R{k}"] * i[k] - v[k]) / values[f"L{k}"]
        out[f"V_C{k}"] = (i[k] - i[k + 1]) / values[f"C{k}"]
    return out


def test_the_reference_is_the_ladder_by_kirchhoff(peers):
    for states in (2, 6):
        ref = peers.reference(states)
        hand = _by_hand(states, peers._values(states))
        assert set(ref) == set(hand)
        assert all(sp.expand(ref[k] - hand[k]) == 0 for k in ref)


def test_a_wrong_coefficient_is_a_mismatch(peers):
    ref = peers.reference(4)
    wrong = dict(ref, V_C2=2 * ref["V_C2"])
    with pytest.raises(peers.Mismatch, match=r"RLC ladder 4: dV_C2/dt"):
        peers._compare("planted", 4, wrong, ref)
    with pytest.raises(peers.Mismatch, match="states"):
        peers._compare("planted", 4, {k: ref[k] for k in list(ref)[:-1]}, ref)


@pytest.mark.needs_extra("lcapy")
def test_lcapy_derives_lgraphs_ladder(peers):
    peers.check("lcapy", 6)  # raises Mismatch otherwise
    eqs = peers.lgraph_ladder(6)
    syms = {s.symbol.name: s.symbol for s in eqs.states}
    got = peers.lcapy_rhs(peers.lcapy_ladder(6), 6, syms)
    hand = _by_hand(6, peers._values(6))
    assert all(sp.expand(got[k] - hand[k]) == 0 for k in hand)


@pytest.mark.needs_extra("BondGraphTools")
def test_bondgraphtools_derives_lgraphs_ladder_and_the_old_circuit_is_refused(peers):
    peers.check("BondGraphTools", 6)
    eqs = peers.lgraph_ladder(6)
    syms = {s.symbol.name: s.symbol for s in eqs.states}
    got = peers.bgt_rhs(peers.bgt_ladder(6), 6, syms)
    hand = _by_hand(6, peers._values(6))
    assert all(sp.expand(got[k] - hand[k]) == 0 for k in hand)
    old = peers.bgt_ladder(6, leftover_junction=True)
    assert len(old.relations) == 7  # the page's earlier circuit: 7 relations for 6 states
    with pytest.raises(peers.Mismatch, match="7 relations for 6 states"):
        peers.bgt_rhs(old, 6, syms)


def test_timings_come_from_fresh_processes_cold_and_warm(peers):
    lines = peers.timings((2,), rounds=2, warm=1, tools=["lgraph"])
    rows = [line for line in lines if line.startswith("| lgraph | 2 |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    cold_cpu, warm_cpu = float(cells[2]), float(cells[4])
    # a cold call imports lgraph and sympy: far more than one warm 2-state derivation
    assert cold_cpu > 5 * warm_cpu > 0
    assert cells[6:] == ["1.0x", "1x"]
