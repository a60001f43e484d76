"""``lgraph.equations.assume.under`` and ``StateEquations.under``: expressions under stated
inequalities.

The rewrite must equal the original wherever the assumptions hold (random points drawn in the
region) and may differ outside it (a point outside shows that the assumption was used); bad
assumptions are refused, all at once, naming each.
"""

import random

import pytest
import sympy as sp

import lgraph
from lgraph.equations.assume import AssumptionError, Region, parse_assumptions, under
from lgraph.expressions.functions import signed_sqrt, signed_square

P_1, P_2, P_s, i, x, y = sp.symbols("P_1 P_2 P_s i_sv x y")
REGION = ["0 < P_1 < P_s", "0 < P_2 < P_s", "i_sv > 0"]


def _inside(rng):
    ps = rng.uniform(1e5, 3e7)
    return {P_s: ps, P_1: rng.uniform(0, 1) * ps, P_2: rng.uniform(0, 1) * ps,
            i: rng.uniform(1e-4, 1e-2)}


def _num(e, point):
    return complex(e.xreplace({k: sp.Float(v) for k, v in point.items()}).evalf(30))


def _bridge():
    """A valve-bridge-like expression: orifice flows at every port, clipped openings."""
    g_a = 1e-9 + 4e-6 * sp.Max(0, sp.Min(0.04, i))
    g_b = 1e-9 + 3e-8 * sp.Max(0, -sp.Min(0.04, i))
    return (g_a * signed_sqrt(P_s - P_1) - g_b * sp.sign(P_1) * sp.sqrt(sp.Abs(P_1))
            + g_a * signed_sqrt(P_2) - g_b * signed_sqrt(P_2 - P_s)
            + sp.Heaviside(P_s - P_1) * signed_square(P_2 - P_s) * 1e-12
            + sp.Piecewise((P_1, P_1 > P_s), (P_2, True)))


def test_the_rewrite_equals_the_original_in_the_region_and_not_outside():
    e = _bridge()
    r = under(e, [*REGION, "i_sv < 0.04"])
    assert not r.has(sp.sign, sp.Abs, sp.Heaviside, sp.Piecewise, sp.Min, sp.Max,
                     signed_sqrt, signed_square)
    assert sp.sqrt(P_s - P_1) in r.atoms(sp.Pow) and sp.sqrt(P_s - P_2) in r.atoms(sp.Pow)
    rng = random.Random(1)
    for _ in range(30):
        p = _inside(rng)
        a, b = _num(e, p), _num(r, p)
        assert abs(a - b) <= 1e-12 * abs(a), (p, a, b)
    outside = {P_s: 1e7, P_1: 2e7, P_2: 5e6, i: 1e-3}  # P_1 > P_s: the branch chosen is wrong
    assert abs(_num(e, outside) - _num(r, outside)) > 1e-6 * abs(_num(e, outside))


def test_the_orifice_form_becomes_the_papers():
    q = sp.sign(P_1 - P_s) * sp.sqrt(sp.Abs(P_1 - P_s))
    assert under(q, ["0 < P_1 < P_s"]) == -sp.sqrt(P_s - P_1)
    assert under(signed_sqrt(P_1 - P_s), ["0 < P_1 < P_s"]) == -sp.sqrt(P_s - P_1)
    assert under(signed_sqrt(P_1), ["0 < P_1 < P_s"]) == sp.sqrt(P_1)


def test_what_the_region_does_not_decide_stays():
    # P_1 - P_2 changes sign inside 0 < P_1, P_2 < P_s
    e = sp.sign(P_1 - P_2) + sp.Abs(P_1 - 1) + signed_sqrt(P_1 * P_2 - 1) + sp.Max(P_1, P_2)
    assert under(e, ["0 < P_1 < P_s", "0 < P_2 < P_s"]) == e


def test_strict_and_closed_boundaries():
    # open region: x < y strictly, so sign(x - y) = -1 although sup(x - y) = 0
    assert under(sp.sign(x - y), ["0 < x < y"]) == -1
    # closed region: x = y is allowed, the sign stays; |x - y| = y - x everywhere
    assert under(sp.sign(x - y), ["0 <= x", "x <= y"]) == sp.sign(x - y)
    assert under(sp.Abs(x - y), ["0 <= x", "x <= y"]) == y - x
    assert under(sp.Min(x, y), ["0 <= x", "x <= y"]) == x
    # a transitive consequence (y > 0 from 0 < x < y), found by the linear program
    assert under(sp.sign(y), ["0 < x < y"]) == 1
    # an argument that is zero on the whole region
    assert under(sp.sign(x - y), ["x <= y", "y <= x"]) == 0


def test_bad_assumptions_are_refused_all_at_once():
    with pytest.raises(AssumptionError) as err:
        parse_assumptions(["P_1 == 3", "x**2 < 1", "0 < Q < 1", "oops", "import os < 1"],
                          symbols=["P_1", "x"])
    msg = str(err.value)
    for needle in ("'P_1 == 3'", "not an inequality", "'x**2 < 1'", "not affine",
                   "Q is not a symbol", "'oops'", "'import os < 1'"):
        assert needle in msg, needle
    with pytest.raises(AssumptionError, match="contradict"):
        Region(parse_assumptions(["0 < x < y", "y < 0"]))
    with pytest.raises(AssumptionError, match="contradict"):
        Region(parse_assumptions(["x < y", "y < x"]))


def test_hostile_text_is_never_evaluated(tmp_path):
    marker = tmp_path / "ran"
    text = f'__import__("pathlib").Path("{marker}").touch() < 1'
    with pytest.raises(AssumptionError, match=r"not allowed|cannot read"):
        parse_assumptions([text])
    assert not marker.exists()


def test_state_equations_under_a_region():
    """An orifice from a pressure source to tank: Q = G signed_sqrt(P_s); for P_s > 0 it is
    G sqrt(P_s)."""
    g = lgraph.LinearGraph("drain")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("R", "hydraulic", ("s", "a"), "R")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("O", "hydraulic", ("a", "ground"), admittance="G*signed_sqrt(across)")
    eqs = g.formulate()
    P_C, G, C, R = sp.symbols("P_C G C R")
    cut = eqs.under(["P_C > 0"])
    assert cut.output("Q_O") == G * sp.sqrt(P_C)
    assert sp.simplify(cut.rhs[0] - ((P_s - P_C) / R - G * sp.sqrt(P_C)) / C) == 0
    assert eqs.rhs[0].has(signed_sqrt)  # the original is unchanged
    with pytest.raises(AssumptionError, match="P_x is not a symbol"):
        eqs.under(["P_x > 0"])
