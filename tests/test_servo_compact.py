"""The derived Eqs. (20)/(21) in the paper's compact form under its operating region
(``0 < P_1, P_2 < P_s``), compared with the printed ones term by term.

The compact form must equal the exact derived law at random points of the region (and differ
outside it: the region is used), its coefficients must equal the paper's Eq. (21) written here
again by hand (``C_i`` replaced by the chamber capacitances), and a printed line with one
wrong term must fail on exactly the terms that are wrong.
"""

from __future__ import annotations

import random

import pytest
import servo_memo
import sympy as sp

from lgraph.expressions.functions import signed_sqrt
from lgraph.systems.servo.compare import compare_equation
from lgraph.systems.servo.printed import PRINTED, REGION, PrintedEquation

P_1, P_2, P_s, x_p, i = sp.symbols("P_1 P_2 P_s x_p i_sv")
A_1, A_2, V_01, V_02, L_s, beta, K_m, K_l, G_0 = sp.symbols(
    "A_1 A_2 V_01 V_02 L_s beta K_m K_l G_0")
C_1 = (V_01 + A_1 * x_p) / beta
C_2 = (V_02 + A_2 * (L_s - x_p)) / beta


@pytest.fixture(scope="module")
def views():
    return servo_memo.model_views()


@pytest.fixture(scope="module")
def findings(views):
    return {f.equation: f for f in servo_memo.compare(views)}


def test_eqs_20_21_print_in_the_compact_form_and_agree_term_by_term(findings):
    for number, n_lines in (("20", 2), ("21", 4)):  # each line on both branches
        f = findings[number]
        assert len(f.lines) == n_lines
        for ln in f.lines:
            text = ln["derived"]
            assert "sqrt(-P_1 + P_s)" in text and "sqrt(-P_2 + P_s)" in text, text
            for exact in ("signed_sqrt", "sign(", "Abs(", "Max(", "Min("):
                assert exact not in text, (number, exact, text)
            terms = {t["term"]: t["agrees"] for t in ln["terms"]}
            assert terms == {"sqrt(P_1)": True, "sqrt(P_2)": True, "sqrt(-P_1 + P_s)": True,
                             "sqrt(-P_2 + P_s)": True}, (number, ln["printed"], ln["terms"])
    assert findings["20"].status == "agrees"


def _coefficient(expr, root):
    return sp.collect(sp.expand(expr), [sp.sqrt(P_1), sp.sqrt(P_2), sp.sqrt(P_s - P_1),
                                        sp.sqrt(P_s - P_2)], evaluate=False).get(root, 0)


def test_the_derived_gains_have_the_papers_eq_21_coefficients(views):
    """Eq. (21) transcribed again here, K_m and K_l exchanged for i_sv < 0 (text below
    Eq. 17): the coefficients of the compact K_sv and K_sv,o are exactly the paper's."""
    from lgraph.systems.servo.report import derived_gains

    gains = derived_gains(views)
    for tag, (km, kl) in (("i_sv > 0", (K_m, K_l)), ("i_sv < 0", (K_l, K_m))):
        paper_sv = {sp.sqrt(P_s - P_1): km * A_1 / C_1, sp.sqrt(P_2): km * A_2 / C_2,
                    sp.sqrt(P_1): kl * A_1 / C_1, sp.sqrt(P_s - P_2): kl * A_2 / C_2}
        paper_svo = {sp.sqrt(P_s - P_1): G_0 * A_1 / C_1, sp.sqrt(P_1): -G_0 * A_1 / C_1,
                     sp.sqrt(P_2): G_0 * A_2 / C_2, sp.sqrt(P_s - P_2): -G_0 * A_2 / C_2}
        for name, paper in (("K_sv", paper_sv), ("K_svo", paper_svo)):
            got = gains[tag][name]
            assert not got.has(signed_sqrt, sp.sign, sp.Abs)
            for root, want in paper.items():
                assert sp.cancel(_coefficient(got, root) - want) == 0, (tag, name, root)


def test_the_compact_form_equals_the_exact_law_in_the_region_only(views):
    from lgraph.equations.assume import parse_assumptions
    from lgraph.systems.servo.reading import read_printed
    from lgraph.systems.servo.resolve import Context, compact, resolve

    view = views["ideal"]
    n = view.values["i_N"]
    ctx = Context(view, {sp.Symbol("G_in"): sp.S.Zero}, (0.0, n), None,
                  region=tuple(parse_assumptions(REGION)))
    exact = resolve(read_printed("d(F_p) + A_p*v_p"), ctx)
    short = compact(exact, ctx)
    assert exact.has(signed_sqrt) and not short.has(signed_sqrt, sp.sign, sp.Abs)
    values = {sp.Symbol(k): sp.Float(v) for k, v in view.values.items()}
    rng = random.Random(5)
    ps = view.values["P_s"] if "P_s" in view.values else 2.1e7

    def at(p1, p2):
        pt = {**values, P_s: sp.Float(ps), P_1: sp.Float(p1), P_2: sp.Float(p2),
              x_p: sp.Float(0.1), sp.Symbol("v_p"): sp.Float(0.05), i: sp.Float(0.3 * n)}
        return complex(exact.xreplace(pt).evalf(30)), complex(short.xreplace(pt).evalf(30))

    for _ in range(10):
        a, b = at(rng.uniform(0.01, 0.99) * ps, rng.uniform(0.01, 0.99) * ps)
        assert abs(a - b) <= 1e-10 * abs(a)
    a, b = at(1.2 * ps, 0.5 * ps)  # P_1 above the supply: outside the region
    assert abs(a - b) > 1e-3 * abs(a)


def test_a_wrong_term_fails_on_exactly_that_term(views):
    definition = next(e for e in PRINTED if e.number == "19")
    right = ("K_m*(A_1/C_1*sqrt(P_s - P_1) + A_2/C_2*sqrt(P_2)) "
             "+ K_l*(A_1/C_1*sqrt(P_1) + A_2/C_2*sqrt(P_s - P_2))")
    wrong = right.replace("A_2/C_2*sqrt(P_2)", "A_1/C_1*sqrt(P_2)")
    assumptions = ("R_in = oo", "P_p = P_s", "P_T = 0", "i_sv > 0", *REGION)
    for text, bad in ((right, set()), (wrong, {"sqrt(P_2)"})):
        eq = PrintedEquation("x", "", (("K_sv", text),), "control", assumptions)
        f = compare_equation(eq, views, definition=definition)
        (ln,) = f.lines
        assert {t["term"] for t in ln["terms"] if not t["agrees"]} == bad, ln["terms"]
        assert f.status == ("agrees" if not bad else "differs")


def test_a_region_on_a_name_the_model_lacks_is_refused(views):
    definition = next(e for e in PRINTED if e.number == "19")
    eq = PrintedEquation("x", "", (("K_sv", "K_m"),), "control",
                         ("R_in = oo", "P_p = P_s", "P_T = 0", "i_sv > 0", "0 < P_9 < P_s"))
    f = compare_equation(eq, views, definition=definition)
    assert f.status == "not comparable" and "P_9 is not a symbol" in f.reason
