"""The four-land servovalve: datasheet flow and leakage, bridge symmetry, pressure gain,
saturation, switching forms and spool dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import fsolve

import lgraph
from lgraph.components.hydraulic import Capacitance, Leakage, PressureSource, Servovalve
from lgraph.expressions.functions import signed_sqrt

LPM = 1e-3 / 60
PS = 70e5
DATASHEET = {"Q_N": 19 * LPM, "dp_N": 70e5, "Q_lk": 0.5 * LPM, "P_s": PS, "i_N": 0.04}
PORTS = {"P": "p", "T": "ground", "A": "a", "B": "b"}


def numeric(expr):
    return expr.replace(signed_sqrt, lambda x: sp.sign(x) * sp.sqrt(sp.Abs(x)))


def valve_circuit(*, load_ports=None, **options):
    """Supply 70 bar at P, T to tank, chambers of 1e-13 m^3/Pa at A and B (blocked ports)."""
    sv = Servovalve.from_datasheet("SV", load_ports or PORTS, **DATASHEET, **options)
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    sv.add_to(g)
    nodes = sorted({sv.node("A"), sv.node("B")})
    for k, n in enumerate(nodes):
        Capacitance(f"C{k}", (n, "ground"), V=1e-4, beta=1e9).add_to(g)
    return sv, g, g.formulate()


def steady_pressures(eqs, i_value):
    x = list(eqs.state_symbols)
    f = sp.lambdify([x, sp.Symbol("i_sv")], [numeric(e) for e in eqs.rhs])
    p = fsolve(lambda y: np.array(f(y, i_value)) * 1e-6, [PS / 2] * len(x), xtol=1e-13)
    return dict(zip([s.name for s in x], p, strict=True))


def supply_flow(eqs, state, i_value):
    q = -numeric(eqs.output("Q_Ps"))
    return float(q.subs({**{sp.Symbol(k): v for k, v in state.items()}, "i_sv": i_value}))


def test_datasheet_parameters_match_the_derivation():
    sv = Servovalve.from_datasheet("SV", PORTS, **DATASHEET)
    g_max = 19 * LPM / math.sqrt(35e5)
    assert float(sv.G_0 + sv.K_m * 0.04) == pytest.approx(g_max)
    assert float(sv.conductance_PA(0.04)) == pytest.approx(g_max, rel=1e-6)
    assert float(sv.conductance_PB(0.04)) == pytest.approx(float(sv.G_0) / 2, rel=1e-6)


def test_null_leakage_with_blocked_ports():
    """Ports blocked, zero current: P_A = P_B = P_s/2 and the supply passes the catalogue
    null leakage of 0.5 l/min."""
    _, _, eqs = valve_circuit()
    st = steady_pressures(eqs, 0.0)
    assert st["P_C0"] == pytest.approx(PS / 2, rel=1e-6)
    assert st["P_C1"] == pytest.approx(PS / 2, rel=1e-6)
    assert supply_flow(eqs, st, 0.0) / LPM == pytest.approx(0.5, rel=1e-6)


def test_rated_flow_with_load_ports_shorted():
    """Rated current, A joined to B (no load): 35 bar per land and the catalogue rated flow
    19 l/min (plus the closing lands' leakage, below 1 %)."""
    _, _, eqs = valve_circuit(load_ports={"P": "p", "T": "ground", "A": "ab", "B": "ab"})
    st = steady_pressures(eqs, 0.04)
    assert st["P_C0"] == pytest.approx(PS / 2, rel=1e-6)
    q = supply_flow(eqs, st, 0.04) / LPM
    assert q == pytest.approx(19.0, rel=0.01)
    assert q > 19.0
    # reversed current: same flow (matched, symmetric lands)
    assert supply_flow(eqs, steady_pressures(eqs, -0.04), -0.04) / LPM == pytest.approx(q)


def test_bridge_symmetry_and_direction():
    """Blocked ports: P_A(i) = P_B(-i); positive current pressurises A; at rest with blocked
    ports P_A + P_B = P_s (matched lands)."""
    _, _, eqs = valve_circuit(switching="piecewise")
    for i in (1e-5, 4e-5, 4e-3):
        plus, minus = steady_pressures(eqs, i), steady_pressures(eqs, -i)
        assert plus["P_C0"] > PS / 2 > plus["P_C1"]
        assert plus["P_C0"] == pytest.approx(minus["P_C1"], rel=1e-7)
        assert plus["P_C0"] + plus["P_C1"] == pytest.approx(PS, rel=1e-7)


def test_pressure_gain_at_null():
    """Blocked-port pressure gain from the bridge equations: P_A = P_s G_PA^2/(G_PA^2+G_PB^2)
    gives dP_L/di = P_s (K_m + K_l)/G_0 on each side of null; a servovalve has more than
    30 % P_s per 1 % rated current."""
    sv, _, eqs = valve_circuit(switching="piecewise")
    di = 1e-7  # A: far inside the linear range
    st = steady_pressures(eqs, di)
    gain = (st["P_C0"] - st["P_C1"]) / di
    analytic = PS * float((sv.K_m + sv.K_l) / sv.G_0)
    assert gain == pytest.approx(analytic, rel=1e-3)
    per_percent = gain * 0.01 * 0.04 / PS
    assert per_percent > 0.30


def test_smooth_and_piecewise_switching_agree_away_from_null():
    smooth = Servovalve.from_datasheet("S", PORTS, **DATASHEET)
    exact = Servovalve.from_datasheet("E", PORTS, **DATASHEET, switching="piecewise")
    eps = float(smooth.smoothing)
    assert eps == pytest.approx(0.04 / 200)
    for i in (-0.039, -20 * eps, 20 * eps, 0.02, 0.039):
        for f in ("conductance_PA", "conductance_PB"):
            a = float(getattr(smooth, f)(i))
            b = float(getattr(exact, f)(i))
            assert a == pytest.approx(b, rel=1e-9)
    # the smooth form is analytic at null and keeps the null conductance
    assert float(smooth.conductance_PA(0.0)) == pytest.approx(float(smooth.G_0))
    i = sp.Symbol("i")
    assert sp.diff(smooth.conductance_PA(i), i).subs(i, 0).is_finite


def test_current_saturation():
    """Beyond i_max the valve does not open further."""
    for switching in ("smooth", "piecewise"):
        sv = Servovalve.from_datasheet("SV", PORTS, **DATASHEET, switching=switching)
        sat = float(sv.conductance_PA().subs("i_sv", 0.04 * 3))
        rated = float(sv.conductance_PA().subs("i_sv", 0.04))
        assert sat == pytest.approx(rated, rel=1e-6)
        closing = float(sv.conductance_PB().subs("i_sv", 1.0))
        assert closing == pytest.approx(float(sv.G_0) / 2, rel=1e-6)


def test_flow_direction_through_a_load():
    """A laminar load between A and B: positive current drives flow A -> B, negative B -> A."""
    sv = Servovalve.from_datasheet("SV", PORTS, **DATASHEET)
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    sv.add_to(g)
    Capacitance("CA", ("a", "ground"), V=1e-4, beta=1e9).add_to(g)
    Capacitance("CB", ("b", "ground"), V=1e-4, beta=1e9).add_to(g)
    Leakage("load", ("a", "b"), G_lk=1e-11).add_to(g)
    eqs = g.formulate()
    for i, sign in ((0.02, 1), (-0.02, -1)):
        st = steady_pressures(eqs, i)
        assert sign * (st["P_CA"] - st["P_CB"]) > 0.1 * PS


def test_spool_dynamics_second_order():
    """With f_n and zeta the spool obeys s'' + 2 zeta w s' + w^2 s = w^2 i: eigenvalues
    w(-zeta +- j sqrt(1-zeta^2)) and s -> i at rest."""
    f_n, zeta = 130.0, 0.7
    sv = Servovalve.from_datasheet("SV", PORTS, **DATASHEET, f_n=f_n, zeta=zeta)
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    sv.add_to(g)
    Capacitance("CA", ("a", "ground"), V=1e-4, beta=1e9).add_to(g)
    Capacitance("CB", ("b", "ground"), V=1e-4, beta=1e9).add_to(g)
    eqs = g.formulate()
    spool = [sp.Symbol("v_SV_spool"), sp.Symbol("SV_xs")]
    assert set(spool) <= set(eqs.state_symbols)
    rhs = [eqs.derivative(s) for s in spool]
    at = {spool[0]: 0, spool[1]: 0, sp.Symbol("i_sv"): 0}
    J = np.array(sp.Matrix(rhs).jacobian(spool).subs(at).evalf(), dtype=float)
    w = 2 * math.pi * f_n
    ev = np.sort_complex(np.linalg.eigvals(J))
    want = np.sort_complex(np.array([w * (-zeta + 1j * math.sqrt(1 - zeta**2)),
                                     w * (-zeta - 1j * math.sqrt(1 - zeta**2))]))
    assert ev == pytest.approx(want, rel=1e-6)
    rest = {spool[0]: 0, spool[1]: 0.01, sp.Symbol("i_sv"): 0.01}
    assert float(rhs[0].subs(rest)) == pytest.approx(0.0, abs=1e-6 * w**2 * 0.01)
    assert sp.Symbol("i_sv") in eqs.inputs


def test_non_physical_parameters_are_named():
    with pytest.raises(lgraph.ElementError, match=r"parameter 'zeta'.*must be zero or positive"):
        Servovalve.from_datasheet("SV", PORTS, **DATASHEET, f_n=100.0, zeta=-0.1)
    with pytest.raises(lgraph.ElementError, match="closing land would shut"):
        Servovalve("SV", PORTS, i_N=0.04, G_0=1e-9, K_m=4e-6, K_l=1e-7)
    with pytest.raises(lgraph.ElementError, match="Q_lk must be positive"):
        Servovalve.from_datasheet("SV", PORTS, **{**DATASHEET, "Q_lk": 0.0})
    with pytest.raises(lgraph.ElementError, match="port 'B'"):
        Servovalve("SV", {"P": "p", "T": "t", "A": "a"}, i_N=0.04, G_0=2e-9, K_m=4e-6, K_l=2e-8)


def _holding_rig(switching):
    """Supply at P, tank at T, cylinder (M 105 kg, gravity on a 30 degree incline)."""
    from lgraph.components.hydraulic import Cylinder
    from lgraph.components.mechanical import Gravity

    g = lgraph.LinearGraph("hold")
    PressureSource("Ps", ("p", "ground"), p=PS).add_to(g)
    sv = Servovalve.from_datasheet("SV", PORTS, **DATASHEET, switching=switching)
    sv.add_to(g)
    Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
             V_02=3e-5, beta=1e9, M_p=105.0, x="x_p", B_p=1000.0).add_to(g)
    Gravity("Fg", ["r"], m=105.0, theta=math.pi / 6).add_to(g)
    return sv, g.formulate()


def test_piecewise_switching_is_eq_17_exactly_holding_current_in_closed_form():
    """At rest both load ports carry no flow: G_PA sqrt(P_s - P1) = G_PB sqrt(P1) and
    G_PB sqrt(P_s - P2) = G_PA sqrt(P2), so P1 = P_s/(1 + r), P2 = r P_s/(1 + r) with
    r = (G_PB/G_PA)^2 = (A1 P_s - F)/(A2 P_s + F). With Eq. (17) for i < 0
    (G_PA = G_0 + K_l i, G_PB = G_0 - K_m i) the holding current is
    i = G_0 (1 - sqrt(r))/(K_m + sqrt(r) K_l). The piecewise valve holds the load at exactly
    that current, simulated with the compiled model; the smooth valve is several percent off."""
    A1, A2 = math.pi * 0.05**2 / 4, math.pi * (0.05**2 - 0.035**2) / 4
    F = 105.0 * 9.81 * 0.5
    rho = math.sqrt((A1 * PS - F) / (A2 * PS + F))
    found = {}
    for switching in ("piecewise", "smooth"):
        sv, eqs = _holding_rig(switching)
        G0, Km, Kl = float(sv.G_0), float(sv.K_m), float(sv.K_l)
        i_hold = G0 * (1 - rho) / (Km + rho * Kl)
        m = lgraph.compile(eqs, backend="python")

        def residual(y, m=m):
            x = {"P_cyl_C1": y[0] * PS, "P_cyl_C2": y[1] * PS, "v_cyl_M": 0.0, "x_p": 0.1}
            d = m.rhs(0.0, [x[s] for s in m.states], {"i_sv": y[2] * 1e-4})
            return [d[0] * 1e-12, d[1] * 1e-12, d[2]]

        y = fsolve(residual, [0.5, 0.5, 0.0], xtol=1e-14)
        found[switching] = y[2] * 1e-4
        if switching == "piecewise":
            assert found[switching] == pytest.approx(i_hold, rel=1e-9)
            assert y[0] * PS == pytest.approx(PS / (1 + rho**2), rel=1e-9)
            # usable in simulation: held at rest from the closed-form state
            x0 = {"P_cyl_C1": PS / (1 + rho**2), "P_cyl_C2": rho**2 * PS / (1 + rho**2),
                  "v_cyl_M": 0.0, "x_p": 0.1}
            res = lgraph.simulate(m, (0.0, 0.2), x0=x0, inputs={"i_sv": i_hold}, t_eval=5)
            assert np.max(np.abs(res["v_cyl_M"])) < 1e-7
            assert res["x_p"][-1] == pytest.approx(0.1, abs=1e-7)
    shift = found["smooth"] / found["piecewise"] - 1
    assert 0.01 < abs(shift) < 0.1  # the smoothing band (i_N/200) moves the holding current
