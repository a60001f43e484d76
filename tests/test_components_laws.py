"""Component laws against textbook values and analytic results (not values from the code)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

import lgraph
from lgraph.components.electrical import (
    Capacitor,
    DCMotor,
    Inductor,
    Resistor,
    Transformer,
    VoltageSource,
)
from lgraph.components.hydraulic import (
    Capacitance,
    Chamber,
    CheckValve,
    Cylinder,
    FlowSource,
    Inertance,
    LaminarResistance,
    Leakage,
    LinearOrifice,
    Orifice,
    PolynomialOrifice,
    PressureSource,
    ReliefValve,
    TableOrifice,
    VariableOrifice,
)
from lgraph.components.mechanical import (
    Damper,
    ForceSensor,
    ForceSource,
    Friction,
    Gear,
    Gravity,
    Inertia,
    Lever,
    Mass,
    RackPinion,
    Spring,
    TorqueSource,
    TorsionSpring,
    VelocitySource,
)

LPM = 1e-3 / 60  # 1 l/min in m^3/s
RHO, MU, BETA = 870.0, 0.02784, 1.0e9  # ISO VG32 at 40 C; effective bulk modulus


def eigenfrequencies(eqs, values=None):
    A = eqs.to_matrices(values).A
    return np.linalg.eigvals(np.asarray(A, dtype=float))


# ----------------------------------------------------------------------------- orifices
def test_orifice_g761_rated_flow_per_land():
    """MOOG G761 rating: 19 l/min at 35 bar per land. A sharp-edged orifice of 5.8 mm^2 with
    C_d = 0.61 (Merritt's value) in VG32 oil passes it: Q = C_d A sqrt(2 dp/rho)."""
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("s", "ground"), p=35e5).add_to(g)
    Orifice("R1", ("s", "ground"), C_d=0.61, A=5.8e-6, rho=RHO).add_to(g)
    q = float(g.formulate().output("Q_R1"))
    assert q / LPM == pytest.approx(19.0, rel=0.01)
    # the same land given by its datasheet coefficient C_R = dp_N/Q_N^2 (paper Eq. 1)
    c_r = 35e5 / (19 * LPM) ** 2
    land = Orifice("R2", ("a", "b"), C_R=c_r)
    assert land.flow(35e5) / LPM == pytest.approx(19.0, rel=1e-12)
    assert land.flow(-35e5) / LPM == pytest.approx(-19.0, rel=1e-12)
    # turbulent scaling: four times the drop, twice the flow
    assert land.flow(4 * 35e5) == pytest.approx(2 * land.flow(35e5))
    # both forms describe the same law: dp = C_R Q|Q| at the computed flow
    law = land.law.subs(lgraph.through, land.flow(35e5))
    assert float(law) == pytest.approx(35e5)


def test_orifice_regularised_law_is_exact_above_transition_and_finite_at_zero():
    R = Orifice("R", ("a", "b"), C_R=3.49e13, p_tr=1e3)
    assert R.law is None
    x = lgraph.across
    assert float(R.admittance.subs(x, 35e5)) == pytest.approx(35e5**0.5 / 3.49e13**0.5)
    slope0 = float(sp.diff(R.admittance, x).subs(x, 0))
    assert math.isfinite(slope0) and slope0 > 0
    exact = Orifice("E", ("a", "b"), C_R=3.49e13)
    assert exact.admittance.has(lgraph.expressions.functions.signed_sqrt)


def test_linear_variable_orifice_is_eq17():
    g0, km = 2.227e-9, 4.176e-6
    R = LinearOrifice("R1", ("p", "a"), G_0=g0, K=km, u="i_sv")
    # at null only the leakage conductance: Q = G_0 sqrt(dp)
    assert R.flow(35e5, 0.0) == pytest.approx(g0 * 35e5**0.5)
    # linear in the current at fixed drop
    q1, q2 = R.flow(35e5, 0.01), R.flow(35e5, 0.02)
    assert q2 - q1 == pytest.approx(q1 - R.flow(35e5, 0.0))
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("p", "ground"), p="P_s").add_to(g)
    R.add_to(g)
    Capacitance("C", ("a", "ground"), V=1e-4, beta=BETA).add_to(g)
    assert sp.Symbol("i_sv") in g.formulate().inputs


def test_polynomial_orifice_fit_recovers_measured_curve():
    """Fitting exact data of a known cubic recovers it; noisy data fits within the noise."""
    true = [1e-9, 2e-6, 5e-5, 1e-3]
    u = np.linspace(-0.04, 0.04, 21)
    G = np.polyval(true[::-1], u)
    R = PolynomialOrifice.fit("R", ("p", "a"), u=u, G=G, degree=3, input="i_sv")
    assert [float(c) for c in R.coefficients] == pytest.approx(true, rel=1e-6)
    noisy = G * (1 + 0.01 * np.random.default_rng(1).standard_normal(u.size))
    R2 = PolynomialOrifice.fit("R2", ("p", "a"), u=u, G=noisy, degree=3, input="i_sv")
    fitted = np.array([float(R2.conductance.subs("i_sv", x)) for x in u])
    assert np.max(np.abs(fitted - G) / np.max(G)) < 0.03
    with pytest.raises(ValueError, match="need more than degree"):
        PolynomialOrifice.fit("R3", ("p", "a"), u=[0, 1], G=[1, 2], degree=3)


def test_table_orifice_interpolates_and_holds_ends():
    R = TableOrifice("R", ("p", "a"), u_points=[-1, 0, 2], G_points=[1e-9, 2e-9, 6e-9], u="x")
    G = R.conductance
    for x, want in ((-5, 1e-9), (-1, 1e-9), (-0.5, 1.5e-9), (0, 2e-9), (1, 4e-9), (2, 6e-9),
                    (9, 6e-9)):
        assert float(G.subs("x", x)) == pytest.approx(want)
    with pytest.raises(lgraph.ElementError, match="'u_points' must increase strictly"):
        TableOrifice("R", ("p", "a"), u_points=[0, 0], G_points=[1e-9, 2e-9], u="x")
    with pytest.raises(lgraph.ElementError, match="same length"):
        TableOrifice("R", ("p", "a"), u_points=[0, 1, 2], G_points=[1e-9, 2e-9], u="x")


def test_variable_orifice_must_depend_on_its_input():
    VariableOrifice("R", ("p", "a"), G="G0*(1 + u)", u="u")
    with pytest.raises(lgraph.ElementError, match="does not depend on the input"):
        VariableOrifice("R", ("p", "a"), G="G0", u="u")


def test_check_valve_blocks_reverse_and_opens_forward():
    G, p_open = 1e-7, 2e5
    v = CheckValve("CV", ("a", "b"), G=G, p_crack=1e5, p_open=p_open, G_lk=1e-14)
    # fully open well above cracking: turbulent law G sqrt(dp) (plus the leakage)
    assert v.flow(50e5) == pytest.approx(G * 50e5**0.5 + 1e-14 * 50e5, rel=1e-5)
    # reverse: only the laminar leakage
    assert v.flow(-50e5) == pytest.approx(-1e-14 * 50e5, rel=1e-6)
    assert v.flow(-1e5) == pytest.approx(-1e-14 * 1e5, rel=0.02)
    # half open in the middle of the opening band
    mid = 1e5 + p_open / 2
    assert v.flow(mid) == pytest.approx(0.5 * G * mid**0.5 + 1e-14 * mid, rel=1e-3)
    # monotone (a valid resistive law)
    dps = np.linspace(-1e6, 1e6, 4001)
    qs = [v.flow(x) for x in dps]
    assert np.all(np.diff(qs) > 0)


def test_relief_valve_holds_pressure_between_setting_and_override():
    """A pump flow into a relief valve: the line pressure settles between cracking and
    full-open pressure, above the setting."""
    p_set, p_open, G = 100e5, 10e5, 2e-7
    q = 10 * LPM
    rv = ReliefValve("RV", ("p", "ground"), G=G, p_set=p_set, p_open=p_open)
    g = lgraph.LinearGraph()
    FlowSource("Q", ("ground", "p"), q=q).add_to(g)
    Capacitance("C", ("p", "ground"), V=1e-3, beta=BETA).add_to(g)
    rv.add_to(g)
    rhs = sp.lambdify(sp.Symbol("P_C"), g.formulate().derivative("P_C"))
    p = brentq(rhs, 1e5, 200e5)
    assert p_set < p < p_set + p_open
    assert rv.flow(p) == pytest.approx(q, rel=1e-9)


# -------------------------------------------------------------------- line elements
def test_laminar_resistance_inertance_capacitance_of_1m_16mm_line():
    """Hagen-Poiseuille R = 128 mu L/(pi d^4), I = rho L/A, C = A L/beta for 1 m x 16 mm
    (servo-parameters.md: 1.731e7 Pa s/m^3, 4.327e6 kg/m^4, 2.011e-13 m^3/Pa)."""
    L, d = 1.0, 0.016
    A = math.pi * d**2 / 4
    R = LaminarResistance("R", ("a", "b"), mu=MU, L=L, d=d)
    assert float(R.value) == pytest.approx(1.731e7, rel=1e-3)
    # mean velocity form of Poiseuille flow: v = d^2 dp/(32 mu L)
    dp = 1e5
    assert dp / float(R.value) == pytest.approx(d**2 * dp / (32 * MU * L) * A, rel=1e-12)
    inert = Inertance("I", ("a", "b"), rho=RHO, L=L, A=A)
    assert float(inert.value) == pytest.approx(4.327e6, rel=1e-3)
    # Newton on the fluid column: dp A = rho L A dv/dt
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("a", "ground"), p=dp).add_to(g)
    Inertance("I", ("a", "ground"), rho=RHO, L=L, A=A).add_to(g)
    dq = float(g.formulate().derivative("Q_I"))
    assert dq / A == pytest.approx(dp * A / (RHO * L * A))
    C = Capacitance("C", ("a", "ground"), V=A * L, beta=BETA)
    assert float(C.value) == pytest.approx(2.011e-13, rel=1e-3)


def test_capacitance_compression_rate():
    """Filling a closed volume: dP/dt = beta q/V."""
    V, q = 2e-3, 1e-4
    g = lgraph.LinearGraph()
    FlowSource("Q", ("ground", "n"), q=q).add_to(g)
    Capacitance("C", ("n", "ground"), V=V, beta=BETA).add_to(g)
    assert float(g.formulate().derivative("P_C")) == pytest.approx(BETA * q / V)


def test_chamber_capacitance_follows_position():
    """servo-parameters.md: C1 = 2.26e-13, C2 = 1.30e-13 m^3/Pa at mid-stroke (x = 0.1 m)."""
    A1, A2 = math.pi * 0.05**2 / 4, math.pi * (0.05**2 - 0.035**2) / 4
    c1 = Chamber("C1", ("A", "ground"), V0=3e-5, A=A1, x="x_p", beta=BETA)
    c2 = Chamber("C2", ("B", "ground"), V0=3e-5, A=A2, x="0.2 - x_p", beta=BETA)
    assert float(c1.value.subs("x_p", 0.1)) == pytest.approx(2.26e-13, rel=3e-3)
    assert float(c2.value.subs("x_p", 0.1)) == pytest.approx(1.30e-13, rel=3e-3)
    cyl = Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
                   V_02=3e-5, beta=BETA, M_p=5.0, x="x_p")
    g = cyl.graph()
    assert float(g.element("cyl_C1").value.subs("x_p", 0.1)) == pytest.approx(2.26e-13, rel=3e-3)
    assert float(g.element("cyl_C2").value.subs("x_p", 0.1)) == pytest.approx(1.30e-13, rel=3e-3)
    with pytest.raises(lgraph.ElementError, match="is not positive"):
        Chamber("C3", ("A", "ground"), V0=3e-5, A=A1, x=-0.1, beta=BETA)


def test_leakage_is_laminar():
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("a", "ground"), p=1e7).add_to(g)
    Leakage("Lk", ("a", "ground"), G_lk=1e-13).add_to(g)
    assert float(g.formulate().output("Q_Lk")) == pytest.approx(1e-6)


# ---------------------------------------------------------------------- mechanical
def test_mass_spring_damper_frequency_and_damping():
    M, K, B = 100.0, 4.0e5, 2.0e3
    g = lgraph.LinearGraph()
    Mass("M", ["n"], M=M).add_to(g)
    Spring("K", ("n", "ground"), K=K).add_to(g)
    Damper("B", ("n", "ground"), B=B).add_to(g)
    ev = eigenfrequencies(g.formulate())
    wn, zeta = math.sqrt(K / M), B / (2 * math.sqrt(K * M))
    assert np.abs(ev) == pytest.approx([wn, wn])
    assert -ev.real / np.abs(ev) == pytest.approx([zeta, zeta])


def test_gravity_on_incline_and_force_balance():
    """A mass on a 30 degree incline accelerates at -g sin(theta); a force m g sin(theta)
    up the incline holds it."""
    g = lgraph.LinearGraph()
    Mass("M", ["n"], M=100.0).add_to(g)
    Gravity("Fg", ["n"], m=100.0, theta="pi/6").add_to(g)
    ForceSource("F", ("ground", "n"), F="F_up").add_to(g)
    acc = g.formulate().derivative("v_M")
    assert float(acc.subs("F_up", 0)) == pytest.approx(-9.81 * 0.5)
    assert float(acc.subs("F_up", 100 * 9.81 * 0.5)) == pytest.approx(0.0, abs=1e-12)


def test_friction_coulomb_stribeck_viscous():
    f = Friction("Ff", ("r", "ground"), F_c=50.0, F_s=80.0, v_st=0.01, v_s=1e-4, B=1000.0)
    # odd in velocity, opposing motion
    for v in (1e-3, 0.01, 0.3):
        assert f.force(v) == pytest.approx(-f.force(-v))
        assert f.force(v) > 0
    # just past the smoothing band: close to the breakaway force F_s
    assert f.force(1e-3) == pytest.approx(80.0 + 1.0, rel=0.01)
    # well past the Stribeck velocity: Coulomb + viscous
    assert f.force(0.1) == pytest.approx(50.0 + 100.0, rel=1e-6)
    # the Stribeck dip (no viscous part): the force falls from F_s towards F_c
    dry = Friction("Fd", ("r", "ground"), F_c=50.0, F_s=80.0, v_st=0.01, v_s=1e-4)
    assert dry.force(0.001) > dry.force(0.01) > dry.force(0.03) > 50.0
    assert dry.force(0.01) == pytest.approx(50.0 + 30.0 * math.exp(-1), rel=1e-6)
    with pytest.raises(lgraph.ElementError, match="static friction F_s"):
        Friction("Fb", ("r", "ground"), F_c=50.0, F_s=10.0)


def test_force_sensor_mode_frequency():
    """Rod mass and load joined by the paper's sensor: a two-mass oscillator with natural
    frequency sqrt(K_s/m_r) (1.03 kHz for the servo's numbers) and damping ratio
    B_s/(2 sqrt(K_s m_r)); the rigid-body mode is at zero."""
    Mp, ML, Ks = 5.0, 100.0, 2.0e8
    mr = Mp * ML / (Mp + ML)
    Bs = ForceSensor.damping(K_s=Ks, zeta=0.7, m_r=mr)
    g = lgraph.LinearGraph()
    Mass("Mp", ["r"], M=Mp).add_to(g)
    ForceSensor("FS", ["r", "l"], K_s=Ks, B_s=Bs).add_to(g)
    Mass("ML", ["l"], M=ML).add_to(g)
    ev = eigenfrequencies(g.formulate())
    osc = ev[np.abs(ev) > 1.0]
    wn = math.sqrt(Ks / mr)
    assert np.abs(osc) == pytest.approx([wn, wn])
    assert wn / (2 * math.pi) == pytest.approx(1.031e3, rel=1e-3)
    assert -osc.real / np.abs(osc) == pytest.approx([0.7, 0.7])


def test_lever_moment_balance():
    """A force F_1 at arm l_1 balances F_1 l_1/l_2 at arm l_2 (speeds in ratio l_2/l_1)."""
    g = lgraph.LinearGraph()
    VelocitySource("V", ("a", "ground"), v=0.2).add_to(g)
    Lever("lev", (("a", "ground"), ("b", "ground")), l_1=0.1, l_2=0.3).add_to(g)
    Damper("B", ("b", "ground"), B=100.0).add_to(g)
    eqs = g.formulate()
    assert float(eqs.output("v_B")) == pytest.approx(0.6)
    f2 = float(eqs.output("F_B"))
    assert f2 == pytest.approx(60.0)
    assert -float(eqs.output("F_lev_1")) * 0.1 == pytest.approx(-f2 * 0.3)


def test_torsion_pendulum_and_gear_reflected_inertia():
    J, K = 0.01, 500.0
    g = lgraph.LinearGraph()
    Inertia("J", ["w"], J=J).add_to(g)
    TorsionSpring("K", ("w", "ground"), K=K).add_to(g)
    assert np.abs(eigenfrequencies(g.formulate())) == pytest.approx([math.sqrt(K / J)] * 2)
    # two inertias through a gear of ratio n: J_eq = J1 + J2/n^2 seen from shaft 1
    J1, J2, n, T = 0.01, 0.5, 10.0, 2.0
    g = lgraph.LinearGraph()
    TorqueSource("T", ("ground", "w1"), T=T).add_to(g)
    Inertia("J1", ["w1"], J=J1).add_to(g)
    Gear("G", (("w1", "ground"), ("w2", "ground")), ratio=n).add_to(g)
    Inertia("J2", ["w2"], J=J2).add_to(g)
    eqs = g.formulate()
    assert eqs.order == 1
    acc1 = float(eqs.rhs[0]) * (1 if eqs.states[0].name == "Omega_J1" else n)
    assert acc1 == pytest.approx(T / (J1 + J2 / n**2))


def test_rack_and_pinion_moves_mass():
    """Torque T on a pinion of radius r drives a rack of mass m: a = T r/(m r^2 + J)."""
    T, r, m, J = 3.0, 0.02, 10.0, 1e-3
    g = lgraph.LinearGraph()
    TorqueSource("T", ("ground", "w"), T=T).add_to(g)
    Inertia("J", ["w"], J=J).add_to(g)
    RackPinion("rp", (("w", "ground"), ("x", "ground")), r=r).add_to(g)
    Mass("m", ["x"], M=m).add_to(g)
    eqs = g.formulate()
    s = eqs.states[0].name
    acc = float(eqs.rhs[0]) * (1 if s == "v_m" else r)
    assert acc == pytest.approx(T * r / (m * r**2 + J))


# ---------------------------------------------------------------------- electrical
def test_rc_time_constant_and_lc_resonance():
    g = lgraph.LinearGraph()
    VoltageSource("Vs", ("a", "ground"), V="V_in").add_to(g)
    Resistor("R", ("a", "b"), R=1e3).add_to(g)
    Capacitor("C", ("b", "ground"), C=1e-6).add_to(g)
    assert eigenfrequencies(g.formulate()) == pytest.approx([-1 / (1e3 * 1e-6)])
    g = lgraph.LinearGraph()
    Inductor("L", ("a", "ground"), L=1e-3).add_to(g)
    Capacitor("C", ("a", "ground"), C=1e-6).add_to(g)
    assert np.abs(eigenfrequencies(g.formulate())) == pytest.approx([1 / math.sqrt(1e-9)] * 2)


def test_ideal_transformer_reflects_load():
    """A load R_L on the secondary of ratio N is seen as R_L/N^2 by the primary."""
    N, RL, V = 0.1, 5.0, 230.0
    g = lgraph.LinearGraph()
    VoltageSource("Vs", ("p", "ground"), V=V).add_to(g)
    Transformer("TR", (("p", "ground"), ("s", "ground")), n_1=100, n_2=10).add_to(g)
    Resistor("RL", ("s", "ground"), R=RL).add_to(g)
    eqs = g.formulate()
    assert float(eqs.output("V_RL")) == pytest.approx(N * V)
    assert -float(eqs.output("I_Vs")) == pytest.approx(V / (RL / N**2))


def test_dc_motor_no_load_speed_stall_torque_and_time_constant():
    k, Ra, J, V = 0.05, 1.0, 1e-4, 12.0
    g = lgraph.LinearGraph()
    VoltageSource("Vs", ("v", "ground"), V=V).add_to(g)
    DCMotor("mot", {"p": "v", "n": "ground", "shaft": "w"}, k=k, R_a=Ra, J=J).add_to(g)
    TorqueSource("TL", ("w", "ground"), T="T_L").add_to(g)
    eqs = g.formulate()
    f = eqs.derivative("Omega_mot_J")
    w0 = sp.solve(f.subs("T_L", 0), sp.Symbol("Omega_mot_J"))[0]
    assert float(w0) == pytest.approx(V / k)
    stall = sp.solve(f.subs("Omega_mot_J", 0), sp.Symbol("T_L"))[0]
    assert float(stall) == pytest.approx(k * V / Ra)
    lam = float(sp.diff(f, "Omega_mot_J"))
    assert lam == pytest.approx(-(k**2) / (Ra * J))
