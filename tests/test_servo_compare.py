"""The comparer itself, on deliberately altered copies of printed equations: a flipped sign, a
swapped variable and a wrong unit are flagged (with the right reason); an algebraically
equivalent rewrite is not. Then the full comparison's shape, and the document's freshness."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import servo_memo

from lgraph.systems.servo.compare import compare, compare_equation
from lgraph.systems.servo.printed import NOMENCLATURE, PRINTED, PrintedEquation
from lgraph.systems.servo.report import compare_paper

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def views():
    return servo_memo.model_views()  # computed once per process, shared with compare_paper


def check(views, left, right, *, kind="dynamics", assumptions=(), number="x"):
    eq = PrintedEquation(number, "", ((left, right),), kind, assumptions)
    return compare_equation(eq, views, definition=_definition())


def _definition():
    return next(e for e in PRINTED if e.number == "19")


# ------------------------------------------------------------------ correct lines agree
@pytest.mark.parametrize("left, right", [
    ("d(F_Ks)", "K_s*(v_p - v_L)"),
    ("d(F_Ks)", "K_s*v_p - K_s*v_L"),                         # expanded
    ("d(Q_L2)", "(P_2 - P_R3 - P_CL2)/I_L2"),
    ("d(Q_L2)", "P_2/I_L2 - (P_R3 + P_CL2)/I_L2"),            # regrouped
    ("d(P_CL2)", "(Q_L2 - P_CL2/R_L2)/C_L2"),
    ("d(P_1)", "(Q_R1 - Q_R4 - A_1*v_p - P_L/R_in)/C_1"),    # with R1's own flow
    ("Q_L1", "Q_R1 + Q_R2"),
])
def test_equivalent_rewrites_agree(views, left, right):
    f = check(views, left, right)
    assert f.status == "agrees", f.reason
    assert f.difference == "0"


# ------------------------------------------------------------------ altered lines differ
def test_a_flipped_sign_is_flagged_and_located(views):
    f = check(views, "d(F_Ks)", "K_s*(v_L - v_p)")
    assert f.status == "differs"
    assert "sign of the whole right side" in f.reason
    f = check(views, "d(Q_L2)", "(P_2 + P_R3 - P_CL2)/I_L2")
    assert f.status == "differs"
    assert "sign of the term P_R3" in f.reason


def test_a_swapped_variable_is_flagged_and_named(views):
    f = check(views, "d(Q_L2)", "(P_1 - P_R3 - P_CL2)/I_L2")
    assert f.status == "differs"
    assert "wrong variable: P_1 where the derived equation has P_2" in f.reason
    f = check(views, "d(v_L)", "(F_Ks + B_s*(v_p - v_L) - F_gp)/M_L")
    assert f.status == "differs"
    assert "F_gp where the derived equation has F_gL" in f.reason


def test_a_wrong_unit_is_flagged_even_where_values_could_agree(views):
    f = check(views, "d(P_CL2)", "(Q_L2 - P_CL2*R_L2)/C_L2")
    assert f.status == "differs"
    assert "unit mismatch" in f.reason and "R_L2 stands where its inverse belongs" in f.reason
    # a unit error that no inverse repairs: the units check is still reported
    f = check(views, "Q_L1", "Q_R1 + Q_R2*A_1")
    assert f.status == "differs"
    assert "differ in dimension" in f.reason


def test_a_wrong_left_hand_side_is_found_from_the_right_side(views):
    f = check(views, "d(P_X)", "((P_s - P_CL1)/R_L1 - Q_L1)/C_L1")
    assert f.status == "differs"
    assert "P_X is not a variable of the model" in f.reason and "dP_CL1/dt" in f.reason


@pytest.mark.slow
def test_assumptions_select_the_controllers_view_and_the_branch(views):
    """Eq. (20) holds only with P_p = P_s, P_T = 0 and on the stated branch of the current."""
    right = ("(G_RPA*sqrt(P_s - P_1) - G_RPB*sqrt(P_1))*A_1/C_1 "
             "+ (G_RPA*sqrt(P_2) - G_RPB*sqrt(P_s - P_2))*A_2/C_2")
    left = "K_sv*i_sv + K_svo"
    ok = check(views, left, right, kind="control",
               assumptions=("R_in = oo", "P_p = P_s", "P_T = 0", "i_sv > 0"))
    assert ok.status == "agrees", ok.reason
    wrong = check(views, left, right.replace("G_RPA*sqrt(P_2)", "G_RPB*sqrt(P_2)"),
                  kind="control", assumptions=("R_in = oo", "P_p = P_s", "P_T = 0",
                                               "i_sv > 0"))
    assert wrong.status == "differs"


# ------------------------------------------------------------------ the paper as printed
@pytest.fixture(scope="module")
def findings(views):
    return servo_memo.compare(views)  # as compare(views), computed once per process


@pytest.mark.slow
def test_one_finding_per_printed_equation_with_reasons(findings):
    assert [f.equation for f in findings] == [e.number for e in PRINTED]
    assert [e.number for e in PRINTED] == [str(n) for n in range(5, 22)]
    for f in findings:
        assert f.status in ("agrees", "differs", "not comparable")
        if f.status != "agrees":
            assert f.reason, f.equation
        else:
            assert f.difference == "0"


@pytest.mark.slow
def test_the_comparison_does_not_depend_on_the_random_points(views, findings):
    again = compare(views, seed=12345)
    assert [(f.equation, f.status) for f in again] == [(f.equation, f.status) for f in findings]


def test_every_printed_symbol_has_a_unit_or_is_reported(findings):
    """Every printed name has a unit and a meaning, or the finding of its equation names it:
    nothing printed is passed over silently."""
    from lgraph.expressions.dimensions import unit_dimension
    from lgraph.systems.servo.reading import read_printed

    for meaning in NOMENCLATURE.values():
        unit_dimension(meaning.unit)
    by_number = {f.equation: f for f in findings}
    for eq in PRINTED:
        for left, right in eq.lines:
            for side in (left, right):
                p = read_printed(side)
                names = {s.name for s in p.expr.free_symbols if s not in p.apps}
                for name, args in p.apps.values():
                    names.add(name)
                    for a in args:
                        names |= {s.name for s in a.expr.free_symbols if s not in a.apps}
                for name in names - set(NOMENCLATURE) - {"d"}:
                    assert name in by_number[eq.number].reason, (eq.number, name)


def test_json_document_has_the_fixed_keys(shared_comparison):
    data = json.loads(compare_paper("servo", fmt="json"))
    assert data["system"] == "servo"
    assert [f["equation"] for f in data["findings"]] == [e.number for e in PRINTED]
    for f in data["findings"]:
        assert set(f) == {"equation", "status", "printed", "derived", "difference", "reason"}


def test_docs_servo_equations_is_up_to_date(shared_comparison):
    text = compare_paper("servo", fmt="markdown")
    path = ROOT / "docs" / "servo-equations.md"
    assert path.read_text() == text, (
        "docs/servo-equations.md is out of date: run "
        "`lgraph compare-paper servo --format markdown --output docs/servo-equations.md`")
