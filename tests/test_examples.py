"""The examples gallery: every shipped example runs and agrees with physics derived by hand
(steady states, eigenvalues, the wave solution of water hammer), and draws its figure."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import lgraph
from lgraph.cli.main import main
from lgraph.io import gallery, netlist

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"


def _load(name):
    nl = netlist.load(EX / f"{name}.toml")
    eqs = nl.formulate()
    return nl, eqs, lgraph.compile(eqs, backend="python")


def _script(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EX / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# the command that draws each netlist example's figure (as its description says)
FIGURES = {
    "line_tank": ["--t-end", "0.05", "--input", "P_s=7e6"],
    "cylinder_relief": ["--t-end", "4", "--method", "BDF"],
    "quarter_car": ["--t-end", "1", "--x0", "steady"],
    "dc_motor_gear": ["--t-end", "0.3", "--input", "V_in=24"],
}
SCRIPTS = {"water_hammer", "servo_modes"}


def test_every_example_is_covered_here():
    assert set(gallery.names()) == set(FIGURES) | SCRIPTS


@pytest.mark.slow
@pytest.mark.needs_extra("matplotlib")
@pytest.mark.parametrize("name", sorted(FIGURES))
def test_netlist_example_draws_its_figures(name, tmp_path, capsys):
    png, svg = tmp_path / f"{name}.png", tmp_path / f"{name}.svg"
    assert main(["simulate", str(EX / f"{name}.toml"), *FIGURES[name], "--backend", "python",
                 "--output", str(tmp_path / f"{name}.csv"), "--plot", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["draw", str(EX / f"{name}.toml"), "--out", str(svg)]) == 0
    nl = netlist.load(EX / f"{name}.toml")
    assert all(f">{el.name}</text>" in svg.read_text() for el in nl.graph.elements
               if not el.is_two_port)


def test_line_tank_steady_state():
    nl, _eqs, model = _load("line_tank")
    p = nl.parameters
    ps = 7e6
    # line: Ps - P = R Q (the inertance carries no drop at rest); drain: Q = G sqrt(P)
    P = brentq(lambda P: (ps - P) / p["R_line"] - p["G_drain"] * math.sqrt(P), 0, ps)
    op = lgraph.steady_state(model, {"P_s": ps})
    assert op.x["P_Ctank"] == pytest.approx(P, rel=1e-9)
    assert op.x["Q_Iline"] == pytest.approx(p["G_drain"] * math.sqrt(P), rel=1e-9)


def test_cylinder_relief_settles_where_the_relief_valve_takes_the_pump_flow():
    nl, _eqs, model = _load("cylinder_relief")
    spec = {el.name: el for el in nl.graph.elements}
    q_pump, p_set, p_open, G, G_lk = 1.0e-4, 100e5, 10e5, 4.0e-8, 1e-14
    K, A1 = 2.0e5, math.pi * 0.05**2 / 4

    def relief(dp):  # the documented law, with the ramp r(dp) = dp well above zero
        f = (1 + math.tanh(4 * (dp - p_set) / p_open - 2)) / 2
        return G * f * math.sqrt(dp) + G_lk * dp

    p_ss = brentq(lambda dp: relief(dp) - q_pump, p_set - p_open, p_set + 3 * p_open)
    res = lgraph.simulate(model, (0, 4.0), method="BDF", rtol=1e-8, atol=1e-10)
    end = res.final()
    assert "RV" in {el.info.get("instance") for el in spec.values()}
    assert end["P_cyl_C1"] == pytest.approx(p_ss, rel=1e-4)
    assert abs(end["v_cyl_M"]) < 1e-6
    # force balance on the piston and the load (rod side at tank pressure): K x = A1 p
    assert end["F_spring"] == pytest.approx(A1 * p_ss, rel=1e-4)
    # the spring force and the position integrate the same velocity: F = K x
    assert end["F_spring"] == pytest.approx(K * end["x_p"], rel=1e-6)
    # until the setting is reached the piston moves on average at the pump flow over the area
    # (less the little the oil's compression stores); the load rings about it
    t = res.t
    early = (t > 0.3) & (t < 0.6)
    assert np.mean(res["v_cyl_M"][early]) == pytest.approx(q_pump / A1, rel=0.02)
    # the relief valve never lets the pressure exceed its override pressure
    assert res["P_cyl_C1"].max() < p_set + 2 * p_open


def test_quarter_car_modes_and_a_road_step():
    _nl, _eqs, model = _load("quarter_car")
    ms, mu, ks, cs, kt = 250.0, 35.0, 16e3, 1e3, 160e3
    # hand-derived: M z'' + C z' + K z = [kt z_r, 0], z = (z_wheel, z_body)
    M = np.diag([mu, ms])
    C = np.array([[cs, -cs], [-cs, cs]])
    Kmat = np.array([[ks + kt, -ks], [-ks, ks]])
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ Kmat, -Minv @ C]])
    expected = np.sort_complex(np.linalg.eigvals(A))
    lin = lgraph.linearize(model, lgraph.steady_state(model, {"v_r": 0.0}), {"v_r": 0.0})
    got = np.sort_complex(np.array([z for z in lin.eigenvalues() if abs(z) > 1e-9]))
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    freqs = sorted(abs(z.imag) / (2 * math.pi) for z in got if z.imag > 0)
    assert 1.0 < freqs[0] < 1.4 and 10 < freqs[1] < 12.5  # body bounce, wheel hop
    # a 5 cm road step taken in 50 ms: the body ends 5 cm higher, every spring unloaded
    h, tau = 0.05, 0.05
    road = lgraph.numerics.signals.FunctionSignal(
        lambda t: h / tau if 0 <= t < tau else 0.0, lambda t: 0.0, breakpoints=[tau])
    res = lgraph.simulate(model, (0, 6.0), inputs={"v_r": road}, rtol=1e-9, atol=1e-12)
    end = res.final()
    assert end["z_s"] == pytest.approx(h, rel=1e-4)
    # (the body mode decays as exp(-1.68 t): after 6 s, below 1e-4 of the force ks h)
    assert abs(end["F_spring"]) < 1e-4 * ks * h and abs(end["F_tyre"]) < 1e-4 * ks * h


def test_dc_motor_gear_steady_speed_and_modes():
    _nl, eqs, model = _load("dc_motor_gear")
    k, R, L, J, B, N, JL, BL, V = 0.05, 0.5, 1e-3, 5e-5, 1e-5, 10.0, 0.02, 0.01, 24.0
    b_eq, j_eq = B + BL / N**2, J + JL / N**2  # the load seen at the motor through the gear
    w_m = k * V / (R * b_eq + k**2)
    op = lgraph.steady_state(model, {"V_in": V})
    assert op.x["Omega_load"] == pytest.approx(w_m / N, rel=1e-9)
    assert op.x["I_motor_La"] == pytest.approx((V - k * w_m) / R, rel=1e-9)
    # [L I' = V - R I - k w;  J_eq w' = k I - b_eq w] (the two inertias are one store)
    A = np.array([[-R / L, -k / L], [k / j_eq, -b_eq / j_eq]])
    lin = lgraph.linearize(model, op, {"V_in": V})
    np.testing.assert_allclose(np.sort(lin.eigenvalues().real),
                               np.sort(np.linalg.eigvals(A).real), rtol=1e-9)
    assert eqs.order == 2  # dependent storage: the gear joins the two inertias


@pytest.mark.needs_extra("matplotlib")
def test_water_hammer_against_the_wave_solution(tmp_path, capsys):
    wh = _script("water_hammer")
    _res, _p_valve, measured, wave = wh.run(sections=40, backend="python")
    assert wave["wave_speed"] == pytest.approx(math.sqrt(2.2e9 / 1000))
    # Joukowsky: the plateau after the closure is rho c v0 above, then below, the supply
    assert measured["pressure_rise"] == pytest.approx(wave["pressure_rise"], rel=0.01)
    assert measured["pressure_drop"] == pytest.approx(-wave["pressure_rise"], rel=0.01)
    # period 4 L/c: the slowest mode of the closed line, and the simulated zero crossings
    assert measured["period_from_eigenvalues"] == pytest.approx(wave["period"], rel=1e-3)
    assert measured["period"] == pytest.approx(wave["period"], rel=0.02)
    png = tmp_path / "wh.png"
    assert wh.main(["--plot", str(png), "--sections", "20", "--backend", "python"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and "wave solution" in capsys.readouterr().out


@pytest.mark.needs_extra("matplotlib")
def test_servo_modes_against_the_hydraulic_natural_frequency(tmp_path, capsys):
    sm = _script("servo_modes")
    ratios = {}
    for m_l in (100.0, 500.0):
        _lin, op, all_modes, piston, omega_h = sm.run({"M_L": m_l})
        assert op.x["x_p"] == pytest.approx(0.10) and abs(op.x["v_p"]) < 1e-9
        # Merritt's oil-spring frequency, from the parameters by hand (not by the script)
        p = sm.get_system("servo").values({"M_L": m_l})
        v1 = p["V_01"] + p["A_1"] * 0.10
        v2 = p["V_02"] + p["A_2"] * (p["L_s"] - 0.10)
        w = math.sqrt(p["beta"] * (p["A_1"] ** 2 / v1 + p["A_2"] ** 2 / v2) / (p["M_p"] + m_l))
        assert omega_h == pytest.approx(w, rel=1e-12)
        assert piston.oscillatory and piston in all_modes
        ratios[m_l] = piston.frequency_hz * 2 * math.pi / w
    # the derived piston mode is the oil-spring mode, shifted a little by valve, lines, sensor
    assert ratios[100.0] == pytest.approx(1.0, abs=0.02)
    assert ratios[500.0] == pytest.approx(1.0, abs=0.06)
    png = tmp_path / "modes.png"
    assert sm.main(["--plot", str(png), "--set", "M_L=100"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and "<- piston" in capsys.readouterr().out
