"""Input-output linearising controllers generated from state equations."""

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.blocks import (
    BlockError,
    Constant,
    Diagram,
    Ramp,
    Sine,
    linearizing_controller,
)

M, B, K, v, y_d, y_d_dot = sp.symbols("M B K v_M y_d y_d_dot")


def mass_damper():
    g = lgraph.LinearGraph("md")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "M")
    g.add_D("B", "translational", ("m", "ground"), "1/B")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g.formulate()


def test_mass_damper_law_is_the_inverse_of_the_model():
    c = linearizing_controller("c", mass_damper(), output="v_M", input="F_in",
                               parameters={"M": 2.0, "B": 0.5, "K": 10.0})
    expected = M * (y_d_dot + K * (y_d - v)) + B * v
    assert c.law.lhs == sp.Symbol("F_in")
    assert sp.simplify(c.law.rhs - expected) == 0
    a, b = c.branches["F_in"]
    assert sp.simplify(a - 1 / M) == 0 and sp.simplify(b + B * v / M) == 0
    assert [p.name for p in c.input_ports] == ["y_d", "v_M"]
    assert "\\dot{y_{d}}" in c.latex()
    # the controller's own values are in the block, not the plant's symbols
    assert not {s.name for s in c.outputs["u"][0].free_symbols} & {"M", "B", "K"}


@pytest.mark.parametrize("reference", [Constant("r", 1.5), Ramp("r", 2.0, initial=0.5)])
def test_closed_loop_error_decays_as_exp_minus_K_t(reference):
    d = Diagram("lin")
    plant = d.plant(mass_damper())
    c = linearizing_controller("c", mass_damper(), output="v_M", input="F_in",
                               parameters={"M": 2.0, "B": 0.5, "K": 7.0}, measure=plant)
    d.connect(reference["y"], c["y_d"])
    d.connect(c, plant["F_in"])
    res = d.build().simulate(1.0, parameters={"M": 2.0, "B": 0.5}, x0={"v_M": -1.0},
                             t_eval=201, rtol=1e-10, atol=1e-12)
    e = res["r.y"] - res["v_M"]
    assert abs(e[0]) > 1.0
    assert np.max(np.abs(e - e[0] * np.exp(-7.0 * res.t))) < 1e-7


def test_controller_values_are_separate_from_the_plant():
    """A controller assuming the wrong mass no longer gives exp(-K t): the parameters it
    was given are the ones it uses, whatever the plant has."""
    d = Diagram("lin")
    plant = d.plant(mass_damper())
    c = linearizing_controller("c", mass_damper(), output="v_M", input="F_in",
                               parameters={"M": 4.0, "B": 0.5}, shared=["K"], measure=plant)
    d.connect(Constant("r", 1.0)["y"], c["y_d"])
    d.connect(c, plant["F_in"])
    res = d.build().simulate(1.0, parameters={"M": 2.0, "B": 0.5, "K": 7.0}, t_eval=101,
                             rtol=1e-10, atol=1e-12)
    # with M_c = 2 M the error obeys e' = -(M_c K + B_c - B)/M e = -14 e
    e = res["r.y"] - res["v_M"]
    assert np.max(np.abs(e - np.exp(-14.0 * res.t))) < 1e-7


def test_current_limit_saturates_the_command():
    d = Diagram("lin")
    plant = d.plant(mass_damper())
    c = linearizing_controller("c", mass_damper(), output="v_M", input="F_in", u_max=3.0,
                               parameters={"M": 2.0, "B": 0.5, "K": 7.0}, measure=plant)
    d.connect(Constant("r", 10.0)["y"], c["y_d"])
    d.connect(c, plant["F_in"])
    res = d.build().simulate(0.5, parameters={"M": 2.0, "B": 0.5}, t_eval=51)
    assert np.max(np.abs(res["c.u"])) <= 3.0 + 1e-12
    assert np.allclose(res["c.u"][:5], 3.0)


def valve_tank():
    """Supply P_s through a valve into a chamber C: Q = G(u) sqrt(P_s - P), the conductance
    rising with u (main path) and falling for u < 0 (leakage path)."""
    g = lgraph.LinearGraph("tank")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("V", "hydraulic", ("s", "p"),
            admittance="(G0 + Km*Max(u, 0) - Kl*Max(-u, 0))*signed_sqrt(across)")
    g.add_A("C1", "hydraulic", ("p", "ground"), "C")
    g.add_D("Out", "hydraulic", ("p", "ground"), "R_out")
    g.declare_inputs("u")
    return g.formulate()


TANK = dict(G0=2e-8, Km=4e-7, Kl=2e-7, C=1e-11, R_out=1e11, p_s=1e7)


def test_valve_branches_and_pressure_tracking():
    eqs = valve_tank()
    par = {k: v for k, v in TANK.items()}
    c = linearizing_controller("c", eqs, output="P_C1", input="u", gain=50.0,
                               parameters=par, assumptions={"P_s": "p_s"})
    P, Ps, C, G0, Km, Kl, R_out = sp.symbols("P_C1 p_s C G0 Km Kl R_out")
    root = lgraph.expressions.functions.signed_sqrt(Ps - P)
    for tag, slope in (("u > 0", Km), ("u < 0", Kl)):
        a, b = c.branches[tag]
        pts = np.random.default_rng(1).uniform(1e5, 9e6, 5)
        for p in pts:
            at = {P: p, **{sp.Symbol(k): v for k, v in par.items()}}
            assert float(a.xreplace(at)) == pytest.approx(float((slope * root / C).xreplace(at)))
            assert float(b.xreplace(at)) == pytest.approx(
                float(((G0 * root - P / R_out) / C).xreplace(at)))
    assert isinstance(c.law.rhs, sp.Piecewise)
    d = Diagram("tank")
    plant = d.plant(eqs)
    d.add(c)
    d.connect(plant["P_C1"], c["P_C1"])
    d.connect(Sine("ref", 1e6, 0.2, offset=4e6)["y"], c["y_d"])
    d.connect(Constant("supply", "p_s")["y"], plant["P_s"])
    d.connect(c, plant["u"])
    res = d.build().simulate(5.0, parameters=par, x0={"P_C1": 2e6}, t_eval=301, rtol=1e-10,
                             atol={"default": 1e-9, "P_C1": 1e-4})
    e = res["ref.y"] - res["P_C1"]
    assert abs(e[0]) > 1e6
    assert np.any(res["c.u"] > 0) and np.any(res["c.u"] < 0)  # both branches used
    assert np.max(np.abs(e - e[0] * np.exp(-50.0 * res.t))) < 1e-6 * abs(e[0])


def test_without_the_assumption_the_supply_is_a_measured_input():
    c = linearizing_controller("c", valve_tank(), output="P_C1", input="u", gain="K",
                               parameters={**{k: v for k, v in TANK.items() if k != "p_s"},
                                           "K": 5.0})
    assert sorted(p.name for p in c.input_ports) == ["P_C1", "P_s", "y_d"]


def test_refusals_name_output_and_input():
    with pytest.raises(BlockError, match=r"x.*F_in.*relative degree"):
        linearizing_controller("c", mass_damper(), output="x", input="F_in")
    g = lgraph.LinearGraph("sq")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in**3")
    g.add_A("M", "translational", ("m", "ground"), "M")
    g.declare_inputs("F_in")
    with pytest.raises(BlockError, match=r"v_M.*not affine in 'F_in'"):
        linearizing_controller("c", g.formulate(), output="v_M", input="F_in")
    with pytest.raises(BlockError) as exc:
        linearizing_controller("c", mass_damper(), output="v_M", input="F_x",
                               assumptions={"nope": 1})
    text = str(exc.value)
    assert "'F_x' is not an input" in text and "'nope'" in text
    with pytest.raises(BlockError, match=r"give the controller's value of \['B', 'K'\]"):
        linearizing_controller("c", mass_damper(), output="v_M", input="F_in",
                               parameters={"M": 1.0})


def test_undecidable_valve_comparison_is_refused():
    """Max(u, u0) switches inside the branch: not piecewise affine with the break at 0."""
    g = lgraph.LinearGraph("v")
    g.add_through_source("F", "translational", ("ground", "m"), "Max(F_in, 1)")
    g.add_A("M", "translational", ("m", "ground"), "M")
    g.declare_inputs("F_in")
    with pytest.raises(BlockError, match="changes sign"):
        linearizing_controller("c", g.formulate(), output="v_M", input="F_in",
                               parameters={"M": 1.0, "K": 1.0})


def test_servo_force_law_has_the_derived_K_sv_and_K_svo():
    """y = F_p = A_1 P_1 - A_2 P_2, u = i_sv on the ideal-supply servo, no cross-port leakage:
    on each branch a = K_sv and b = K_sv,o - A_p v_p as derived for docs/servo-equations.md
    (A_p = beta (A_1^2/C_1 + A_2^2/C_2), the chamber stiffness per unit velocity): Eq. (27)."""
    from lgraph.systems.servo import ServoParameters, symbolic_equations
    from lgraph.systems.servo.report import derived_gains

    eqs = symbolic_equations(ideal_supply=True)
    names = {q.name for q in eqs.parameters}
    values = {k: v for k, v in ServoParameters().symbol_values().items() if k in names}
    c = linearizing_controller("mbfc", eqs, output="A_1*P_1 - A_2*P_2", input="i_sv",
                               gain="K_F", assumptions={"G_in": 0}, u_max="i_N",
                               parameters={**values, "K_F": 100.0})
    assert {p.name for p in c.input_ports} >= {"P_1", "P_2", "x_p", "v_p", "P_s"}
    gains = derived_gains()
    v_p, x_p, beta, A_1, A_2, V_01, V_02, L_s = sp.symbols("v_p x_p beta A_1 A_2 V_01 V_02 L_s")
    rng = np.random.default_rng(7)
    sym = {sp.Symbol(k): val for k, val in values.items()}
    for tag in ("i_sv > 0", "i_sv < 0"):
        a, b = c.branches[tag]
        ref = gains[tag]
        A_p = beta * (A_1**2 / (A_1 * x_p + V_01) + A_2**2 / (A_2 * (L_s - x_p) + V_02))
        for _ in range(5):
            at = {**sym, sp.Symbol("P_s"): 2.1e7,
                  sp.Symbol("P_1"): rng.uniform(1e6, 2e7), sp.Symbol("P_2"): rng.uniform(1e6, 2e7),
                  sp.Symbol("x_p"): rng.uniform(0.01, 0.19), v_p: rng.uniform(-0.2, 0.2)}
            assert float(a.xreplace(at)) == pytest.approx(float(ref["K_sv"].xreplace(at)),
                                                          rel=1e-9)
            want = float((ref["K_svo"] - A_p * v_p).xreplace(at))
            assert float(b.xreplace(at)) == pytest.approx(want, rel=1e-9)


def test_servo_slope_is_the_printed_Eq_21_on_both_branches():
    """Eq. (21): K_sv = K_m (A_1/C_1 sqrt(P_s - P_1) + A_2/C_2 sqrt(P_2))
    + K_l (A_1/C_1 sqrt(P_1) + A_2/C_2 sqrt(P_s - P_2)), C_i = V_i/beta the chamber
    capacitances; K_m and K_l swap for a negative current (0 < P_1, P_2 < P_s)."""
    from lgraph.systems.servo import ServoParameters, symbolic_equations

    eqs = symbolic_equations(ideal_supply=True)
    names = {q.name for q in eqs.parameters}
    values = {k: v for k, v in ServoParameters().symbol_values().items() if k in names}
    c = linearizing_controller("mbfc", eqs, output="A_1*P_1 - A_2*P_2", input="i_sv",
                               gain="K_F", u_max="i_N", parameters={**values, "K_F": 100.0})
    P_1, P_2, P_s, x_p, beta, A_1, A_2, V_01, V_02, L_s, K_m, K_l = sp.symbols(
        "P_1 P_2 P_s x_p beta A_1 A_2 V_01 V_02 L_s K_m K_l")
    c1 = A_1 * beta / (V_01 + A_1 * x_p)
    c2 = A_2 * beta / (V_02 + A_2 * (L_s - x_p))
    main = c1 * sp.sqrt(P_s - P_1) + c2 * sp.sqrt(P_2)
    leak = c1 * sp.sqrt(P_1) + c2 * sp.sqrt(P_s - P_2)
    printed = {"i_sv > 0": K_m * main + K_l * leak, "i_sv < 0": K_l * main + K_m * leak}
    rng = np.random.default_rng(11)
    sym = {sp.Symbol(k): val for k, val in values.items()}
    for tag, want in printed.items():
        a = c.branches[tag][0]
        for _ in range(5):
            at = {**sym, P_s: 2.1e7, P_1: rng.uniform(1e5, 2e7), P_2: rng.uniform(1e5, 2e7),
                  x_p: rng.uniform(0.01, 0.19), sp.Symbol("v_p"): rng.uniform(-0.2, 0.2)}
            assert float(a.xreplace(at)) == pytest.approx(float(want.xreplace(at)), rel=1e-9)
    # the plant saturates its current at i_N: without a limit the law is refused, naming it
    with pytest.raises(BlockError, match=r"changes sign.*give u_max="):
        linearizing_controller("mbfc", eqs, output="A_1*P_1 - A_2*P_2", input="i_sv",
                               gain="K_F", parameters={**values, "K_F": 100.0})


def test_output_may_be_an_element_variable():
    """y = F_B = B v (the damper's force): y' = B (u - B v)/M."""
    eqs = mass_damper()
    F_B = next(o for o in eqs.outputs if o.symbol.name.startswith("F_B")).symbol.name
    c = linearizing_controller("c", eqs, output=F_B, input="F_in", shared=["M", "B", "K"])
    expected = M / B * (y_d_dot + K * (y_d - B * v)) + B * v
    assert sp.simplify(c.law.rhs - expected) == 0
