"""Textbook reference systems (Rowell & Wormley, "System Dynamics", ch. 5) in all four domains.

Every expected state equation below is derived by hand from the elemental, continuity and
compatibility equations (the derivation is summarised in each test's comments), never taken
from lgraph's output. Sign conventions (from the contract): an edge ``(a, b)`` has
``across = v_a - v_b`` and its through variable flows ``a -> b`` inside the element, so a through
source on ``("ground", "n")`` injects its value into node ``n``.
"""

from __future__ import annotations

import itertools
import random

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

import lgraph
from lgraph.errors import FormulationError

RNG = random.Random(1997)
GND = "ground"


def sy(names: str):
    """Plain sympy symbols (no assumptions), as lgraph creates them."""
    return sp.symbols(names)


def _numeric(free, signed, vals=None):
    """Random point: ``signed`` names in [-2, 2], every other symbol of ``free`` in [0.5, 2]."""
    vals = dict(vals or {})
    for s in free:
        if s not in vals:
            vals[s] = sp.Float(RNG.uniform(-2, 2) if s.name in signed else RNG.uniform(0.5, 2))
    return vals


def assert_same(got, expected, signed=(), what="", symbolic=True):
    """``got == expected``: ``simplify(a - b) == 0`` or equal at random points."""
    got, expected = sp.sympify(got), sp.sympify(expected)
    diff = got - expected
    if symbolic and sp.simplify(diff) == 0:
        return
    names = {str(s) for s in signed}
    for _ in range(8):
        vals = _numeric(got.free_symbols | expected.free_symbols, names)
        a, b = got.xreplace(vals), expected.xreplace(vals)
        assert not (a.free_symbols | b.free_symbols), f"{what}: stray symbols in {got}"
        a, b = complex(sp.N(a)), complex(sp.N(b))
        assert abs(a - b) <= 1e-9 * (1 + abs(b)), f"{what}: lgraph {got}, by hand {expected}"


def signed_of(eqs):
    """Names of symbols that may take either sign (states, inputs, their derivatives)."""
    both = (*eqs.state_symbols, *eqs.inputs, *eqs.input_derivatives.values())
    return {s.name for s in (*both, *eqs.algebraic_symbols)}


def check_states(eqs, *alternatives, symbolic=True):
    """Compare ``eqs`` with the hand model whose state set matches lgraph's choice.

    Each alternative maps a state name to its expected right-hand side; dependent storage may
    leave a choice of which element keeps the state. Returns the alternative used.
    """
    names = {s.name for s in eqs.states}
    for alt in alternatives:
        if set(alt) == names:
            break
    else:
        pytest.fail(f"states {sorted(names)}, expected one of {[sorted(a) for a in alternatives]}")
    for name, rhs in alt.items():
        assert_same(eqs.derivative(name), rhs, signed_of(eqs), f"d{name}/dt", symbolic)
    return alt


def check_outputs(eqs, expected, symbolic=True):
    for name, expr in expected.items():
        assert_same(eqs.output(name), expr, signed_of(eqs), f"output {name}", symbolic)


def check_matrices(eqs, states, inputs, A, B, E=None, values=None):
    """Check ``to_matrices()`` against hand matrices written in the order ``states``/``inputs``."""
    m = eqs.to_matrices(values)
    assert sorted(m.states) == sorted(states) and sorted(m.inputs) == sorted(inputs)
    rows = [m.states.index(s) for s in states]
    cols = [m.inputs.index(u) for u in inputs]
    E = E if E is not None else [[0] * len(inputs) for _ in states]
    for label, got, exp, cidx, cnames in (("A", m.A, A, rows, states),
                                          ("B", m.B, B, cols, inputs),
                                          ("E", m.E, E, cols, inputs)):
        assert tuple(np.shape(got)) == (len(states), len(cidx)), label
        for (i, r), (j, c) in itertools.product(enumerate(rows), enumerate(cidx)):
            want = sp.sympify(exp[i][j])
            if values is not None:
                want = want.xreplace({sp.Symbol(k): v for k, v in values.items()})
            assert_same(sp.sympify(got[r, c]), want, what=f"{label}[{states[i]}, {cnames[j]}]")
    return m


# ---------------------------------------------------------------------------- electrical
def test_rc_voltage_source():
    R, C, Vs, VC = sy("R C V_s V_C")
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_D("R", "electrical", ("a", "b"), R)
    g.add_A("C", "electrical", ("b", GND), C)
    eqs = g.formulate()
    # KCL at b: C V_C' = I_R = (V_s - V_C)/R
    check_states(eqs, {"V_C": (Vs - VC) / (R * C)})
    assert (eqs.states[0].element, eqs.states[0].variable) == ("C", "across")
    assert {u.name for u in eqs.inputs} == {"V_s"}
    assert {p.name for p in eqs.parameters} == {"R", "C"}
    assert eqs.linear and not eqs.algebraic and not eqs.input_derivatives
    # KCL at a: I_Vs + I_R = 0 (both leave node a)
    check_outputs(eqs, {"I_R": (Vs - VC) / R, "V_R": Vs - VC, "I_C": (Vs - VC) / R,
                        "I_Vs": -(Vs - VC) / R, "V_Vs": Vs})
    for values in (None, {"R": 1e3, "C": 1e-6}):
        m = check_matrices(eqs, ["V_C"], ["V_s"], [[-1 / (R * C)]], [[1 / (R * C)]], values=values)
    assert isinstance(m.A, np.ndarray) and np.isclose(m.A[0, 0], -1e3)


def test_series_rlc():
    R, L, C, Vs, VC, IL = sy("R L C V_s V_C I_L")
    g = lgraph.LinearGraph("series RLC")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_D("R", "electrical", ("a", "b"), R)
    g.add_T("L", "electrical", ("b", "c"), L)
    g.add_A("C", "electrical", ("c", GND), C)
    eqs = g.formulate()
    # KVL: V_s = R I + L I' + V_C;  KCL at c: C V_C' = I
    check_states(eqs, {"V_C": IL / C, "I_L": (Vs - R * IL - VC) / L})
    check_outputs(eqs, {"V_R": R * IL, "I_R": IL, "V_L": Vs - R * IL - VC, "I_C": IL})
    check_matrices(eqs, ["V_C", "I_L"], ["V_s"], [[0, 1 / C], [-1 / L, -R / L]], [[0], [1 / L]])


def test_parallel_rlc_current_source():
    R, L, C, Is, VC, IL = sy("R L C I_s V_C I_L")
    g = lgraph.LinearGraph("parallel RLC")
    g.add_through_source("Is", "electrical", (GND, "a"), Is)  # injects I_s into a
    g.add_D("R", "electrical", ("a", GND), R)
    g.add_T("L", "electrical", ("a", GND), L)
    g.add_A("C", "electrical", ("a", GND), C)
    eqs = g.formulate()
    # KCL at a: I_s = V/R + I_L + C V'; L I_L' = V
    check_states(eqs, {"V_C": (Is - VC / R - IL) / C, "I_L": VC / L})
    # across of the source = v_ground - v_a
    check_outputs(eqs, {"I_R": VC / R, "V_L": VC, "V_Is": -VC, "I_Is": Is})
    check_matrices(eqs, ["V_C", "I_L"], ["I_s"], [[-1 / (R * C), -1 / C], [1 / L, 0]],
                   [[1 / C], [0]])


def test_electrical_transformer():
    R1, R2, C2, N, Vs, V = sy("R1 R2 C2 N V_s V_C2")
    g = lgraph.LinearGraph("transformer")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_D("R1", "electrical", ("a", "b"), R1)
    g.add_transformer("tr", "electrical", (("b", GND), ("c", GND)), N)
    g.add_D("R2", "electrical", ("c", GND), R2)
    g.add_A("C2", "electrical", ("c", GND), C2)
    eqs = g.formulate()
    # V_b = V/N; KCL at c: I_tr2 = -(V/R2 + C2 V'); I_tr1 = -N I_tr2 = I_R1 = (V_s - V/N)/R1
    check_states(eqs, {"V_C2": ((Vs - V / N) / (N * R1) - V / R2) / C2})
    i1 = (Vs - V / N) / R1
    check_outputs(eqs, {"V_tr_1": V / N, "V_tr_2": V, "I_R1": i1, "I_tr_1": i1,
                        "I_tr_2": -i1 / N})
    check_matrices(eqs, ["V_C2"], ["V_s"], [[-(1 / (N**2 * R1) + 1 / R2) / C2]],
                   [[1 / (N * R1 * C2)]])


# ------------------------------------------------------------------------- translational
def test_mass_spring_damper():
    M, B, K, Fs, v, F = sy("M B K F_s v_M F_K")
    g = lgraph.LinearGraph("msd")
    g.add_through_source("Fs", "translational", (GND, "m"), Fs)
    g.add_A("M", "translational", ("m", GND), M)
    g.add_D("B", "translational", ("m", GND), 1 / B)  # v = F/B
    g.add_T("K", "translational", ("m", GND), 1 / K)  # v = (1/K) F'
    eqs = g.formulate()
    # node m: F_s = M v' + B v + F_K;  F_K' = K v
    check_states(eqs, {"v_M": (Fs - B * v - F) / M, "F_K": K * v})
    kinds = {s.name: (s.element, s.variable, s.domain) for s in eqs.states}
    assert kinds == {"v_M": ("M", "across", "translational"),
                     "F_K": ("K", "through", "translational")}
    check_outputs(eqs, {"F_B": B * v, "v_K": v, "F_M": Fs - B * v - F})
    check_matrices(eqs, ["v_M", "F_K"], ["F_s"], [[-B / M, -1 / M], [K, 0]], [[1 / M], [0]])


def test_two_masses():
    M1, M2, K1, K12, B12, B2, Fs = sy("M1 M2 K1 K12 B12 B2 F_s")
    v1, v2, F1, F12 = sy("v_M1 v_M2 F_K1 F_K12")
    g = lgraph.LinearGraph("two masses")
    g.add_through_source("Fs", "translational", (GND, "n1"), Fs)
    g.add_A("M1", "translational", ("n1", GND), M1)
    g.add_T("K1", "translational", ("n1", GND), 1 / K1)
    g.add_T("K12", "translational", ("n1", "n2"), 1 / K12)
    g.add_D("B12", "translational", ("n1", "n2"), 1 / B12)
    g.add_A("M2", "translational", ("n2", GND), M2)
    g.add_D("B2", "translational", ("n2", GND), 1 / B2)
    eqs = g.formulate()
    fb = B12 * (v1 - v2)
    check_states(eqs, {"v_M1": (Fs - F1 - F12 - fb) / M1, "v_M2": (F12 + fb - B2 * v2) / M2,
                       "F_K1": K1 * v1, "F_K12": K12 * (v1 - v2)})
    check_outputs(eqs, {"F_B12": fb, "v_K12": v1 - v2, "F_B2": B2 * v2})
    check_matrices(
        eqs, ["v_M1", "v_M2", "F_K1", "F_K12"], ["F_s"],
        [[-B12 / M1, B12 / M1, -1 / M1, -1 / M1], [B12 / M2, -(B12 + B2) / M2, 0, 1 / M2],
         [K1, 0, 0, 0], [K12, -K12, 0, 0]],
        [[1 / M1], [0], [0], [0]])


# ---------------------------------------------------------------------------- rotational
def test_inertia_damper_torsion_spring():
    J, B, K, Ts, w, T = sy("J B_r K_r T_s Omega_J T_K")
    g = lgraph.LinearGraph("rotor")
    g.add_through_source("Ts", "rotational", (GND, "n"), Ts)
    g.add_A("J", "rotational", ("n", GND), J)
    g.add_D("Br", "rotational", ("n", GND), 1 / B)
    g.add_T("K", "rotational", ("n", GND), 1 / K)
    eqs = g.formulate()
    check_states(eqs, {"Omega_J": (Ts - B * w - T) / J, "T_K": K * w})
    check_outputs(eqs, {"T_Br": B * w, "Omega_Ts": -w})
    check_matrices(eqs, ["Omega_J", "T_K"], ["T_s"], [[-B / J, -1 / J], [K, 0]], [[1 / J], [0]])


# ----------------------------------------------------------------------------- hydraulic
def test_hydraulic_rc():
    R, C, Ps, P = sy("R_l C_t P_s P_Ct")
    g = lgraph.LinearGraph("source, line, tank")
    g.add_across_source("Ps", "hydraulic", ("s", GND), Ps)
    g.add_D("Rl", "hydraulic", ("s", "a"), R)
    g.add_A("Ct", "hydraulic", ("a", GND), C)
    eqs = g.formulate()
    check_states(eqs, {"P_Ct": (Ps - P) / (R * C)})
    check_outputs(eqs, {"Q_Rl": (Ps - P) / R, "P_Rl": Ps - P, "Q_Ps": -(Ps - P) / R})
    check_matrices(eqs, ["P_Ct"], ["P_s"], [[-1 / (R * C)]], [[1 / (R * C)]])


def test_hydraulic_t_section():
    R, C, Ii, Ro, Ps, P, Q = sy("R_L C_L I_L R_o P_s P_CL Q_IL")
    g = lgraph.LinearGraph("T-section")
    g.add_across_source("Ps", "hydraulic", ("s", GND), Ps)
    g.add_D("RL", "hydraulic", ("s", "m"), R)
    g.add_A("CL", "hydraulic", ("m", GND), C)
    g.add_T("IL", "hydraulic", ("m", "e"), Ii)
    g.add_D("Ro", "hydraulic", ("e", GND), Ro)
    eqs = g.formulate()
    # paper Eqs. (6)-(7): C P' = (P_s - P)/R - Q;  I Q' = P - R_o Q
    check_states(eqs, {"P_CL": ((Ps - P) / R - Q) / C, "Q_IL": (P - Ro * Q) / Ii})
    check_outputs(eqs, {"Q_RL": (Ps - P) / R, "P_Ro": Ro * Q, "P_IL": P - Ro * Q})
    check_matrices(eqs, ["P_CL", "Q_IL"], ["P_s"], [[-1 / (R * C), -1 / C], [1 / Ii, -Ro / Ii]],
                   [[1 / (R * C)], [0]])


# ----------------------------------------------------------------------------- two-ports
def test_gear_between_inertias():
    J1, J2, B2, N, Tm, w1, w2 = sy("J1 J2 B2 N T_m Omega_J1 Omega_J2")
    g = lgraph.LinearGraph("geared load")
    g.add_through_source("Tm", "rotational", (GND, "n1"), Tm)
    g.add_A("J1", "rotational", ("n1", GND), J1)
    g.add_transformer("gear", "rotational", (("n1", GND), ("n2", GND)), N)
    g.add_A("J2", "rotational", ("n2", GND), J2)
    g.add_D("B2", "rotational", ("n2", GND), 1 / B2)
    eqs = g.formulate()
    # Omega2 = N Omega1; node n2: T_g2 = -(J2 Omega2' + B2 Omega2); T_g1 = -N T_g2;
    # node n1: T_m = J1 Omega1' + T_g1  =>  (J1 + N^2 J2) Omega1' = T_m - N^2 B2 Omega1
    jeq = J1 + N**2 * J2
    alt = check_states(eqs, {"Omega_J1": (Tm - N**2 * B2 * w1) / jeq},
                       {"Omega_J2": N * (Tm - N * B2 * w2) / jeq})
    assert eqs.order == 1 and not eqs.input_derivatives
    om1 = w1 if "Omega_J1" in alt else w2 / N
    acc1 = (Tm - N**2 * B2 * om1) / jeq
    tg2 = -(J2 * N * acc1 + B2 * N * om1)
    check_outputs(eqs, {"Omega_gear_1": om1, "Omega_gear_2": N * om1, "T_J2": J2 * N * acc1,
                        "T_gear_2": tg2, "T_gear_1": -N * tg2, "T_J1": J1 * acc1})


def test_piston_gyrator_pushing_mass():
    R, C, A, M, B, Ps, P, v = sy("R_l C_c A_p M_p B_p P_s P_Cc v_Mp")
    g = lgraph.LinearGraph("piston")
    g.add_across_source("Ps", "hydraulic", ("s", GND), Ps)
    g.add_D("Rl", "hydraulic", ("s", "c"), R)
    g.add_A("Cc", "hydraulic", ("c", GND), C)
    g.add_gyrator("pist", ("hydraulic", "translational"), (("c", GND), ("m", GND)), A)
    g.add_A("Mp", "translational", ("m", GND), M)
    g.add_D("Bp", "translational", ("m", GND), 1 / B)
    eqs = g.formulate()
    # gyrator: F_2 = -A P (so A P pushes node m), v = Q_1/A => Q_1 = A v (paper Eq. 3)
    check_states(eqs, {"P_Cc": ((Ps - P) / R - A * v) / C, "v_Mp": (A * P - B * v) / M})
    check_outputs(eqs, {"Q_pist_1": A * v, "P_pist_1": P, "v_pist_2": v, "F_pist_2": -A * P,
                        "F_Mp": A * P - B * v})
    check_matrices(eqs, ["P_Cc", "v_Mp"], ["P_s"], [[-1 / (R * C), -A / C], [A / M, -B / M]],
                   [[1 / (R * C)], [0]])


# -------------------------------------------------------------------- dependent storage
def test_parallel_capacitors():
    R, C1, C2, Vs, V1, V2 = sy("R C1 C2 V_s V_C1 V_C2")
    g = lgraph.LinearGraph("parallel C")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_D("R", "electrical", ("a", "b"), R)
    g.add_A("C1", "electrical", ("b", GND), C1)
    g.add_A("C2", "electrical", ("b", GND), C2)
    eqs = g.formulate()
    alt = check_states(eqs, {"V_C1": (Vs - V1) / (R * (C1 + C2))},
                       {"V_C2": (Vs - V2) / (R * (C1 + C2))})
    (x,) = (sp.Symbol(n) for n in alt)
    assert not eqs.input_derivatives
    dv = (Vs - x) / (R * (C1 + C2))
    check_outputs(eqs, {"I_C1": C1 * dv, "I_C2": C2 * dv, "I_R": (Vs - x) / R})
    check_matrices(eqs, [x.name], ["V_s"], [[-1 / (R * (C1 + C2))]], [[1 / (R * (C1 + C2))]])


def test_series_inductors():
    R, L1, L2, Vs, I1, I2 = sy("R L1 L2 V_s I_L1 I_L2")
    g = lgraph.LinearGraph("series L")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_T("L1", "electrical", ("a", "b"), L1)
    g.add_T("L2", "electrical", ("b", "c"), L2)
    g.add_D("R", "electrical", ("c", GND), R)
    eqs = g.formulate()
    alt = check_states(eqs, {"I_L1": (Vs - R * I1) / (L1 + L2)},
                       {"I_L2": (Vs - R * I2) / (L1 + L2)})
    (x,) = (sp.Symbol(n) for n in alt)
    di = (Vs - R * x) / (L1 + L2)
    check_outputs(eqs, {"V_L1": L1 * di, "V_L2": L2 * di, "V_R": R * x})
    check_matrices(eqs, [x.name], ["V_s"], [[-R / (L1 + L2)]], [[1 / (L1 + L2)]])


def test_capacitor_across_voltage_source():
    R, C, Vs, dVs = sy("R C V_s V_s_dot")
    g = lgraph.LinearGraph("C on source")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_A("C", "electrical", ("a", GND), C)
    g.add_D("R", "electrical", ("a", GND), R)
    eqs = g.formulate()
    assert eqs.order == 0
    assert {k.name: d.name for k, d in eqs.input_derivatives.items()} == {"V_s": "V_s_dot"}
    check_outputs(eqs, {"I_C": C * dVs, "V_C": Vs, "I_R": Vs / R, "I_Vs": -(C * dVs + Vs / R)})
    m = eqs.to_matrices()
    assert np.shape(m.A) == (0, 0)
    u = m.inputs.index("V_s")
    for out, d, f in (("I_C", 0, C), ("I_Vs", -1 / R, -C), ("V_C", 1, 0)):
        assert_same(m.D[m.outputs.index(out), u], d, what=f"D[{out}]")
        assert_same(m.F[m.outputs.index(out), u], f, what=f"F[{out}]")


def test_inductor_in_series_with_current_source():
    L, R, C, Is, dIs, VC = sy("L R C I_s I_s_dot V_C")
    g = lgraph.LinearGraph("L on source")
    g.add_through_source("Is", "electrical", (GND, "a"), Is)
    g.add_T("L", "electrical", ("a", "b"), L)
    g.add_D("R", "electrical", ("b", "c"), R)
    g.add_A("C", "electrical", ("c", GND), C)
    eqs = g.formulate()
    check_states(eqs, {"V_C": Is / C})
    assert {k.name: d.name for k, d in eqs.input_derivatives.items()} == {"I_s": "I_s_dot"}
    # v_a = V_L + V_R + V_C and the source's across is v_ground - v_a
    check_outputs(eqs, {"I_L": Is, "V_L": L * dIs, "V_R": R * Is,
                        "V_Is": -(L * dIs + R * Is + VC)})
    check_matrices(eqs, ["V_C"], ["I_s"], [[0]], [[1 / C]], E=[[0]])
    m = eqs.to_matrices()
    assert_same(m.F[m.outputs.index("V_L"), m.inputs.index("I_s")], L, what="F[V_L]")


def test_capacitive_divider_input_derivative():
    R, C1, C2, Vs, dVs, V1, V2 = sy("R C1 C2 V_s V_s_dot V_C1 V_C2")
    g = lgraph.LinearGraph("capacitive divider")
    g.add_across_source("Vs", "electrical", ("a", GND), Vs)
    g.add_A("C1", "electrical", ("a", "b"), C1)
    g.add_A("C2", "electrical", ("b", GND), C2)
    g.add_D("R", "electrical", ("b", GND), R)
    eqs = g.formulate()
    # KCL at b: C1 (V_s' - V_b') = C2 V_b' + V_b/R
    cs = C1 + C2
    alt = check_states(eqs, {"V_C2": (C1 * dVs - V2 / R) / cs},
                       {"V_C1": (C2 * dVs + (Vs - V1) / R) / cs})
    assert {k.name: d.name for k, d in eqs.input_derivatives.items()} == {"V_s": "V_s_dot"}
    if "V_C2" in alt:
        check_matrices(eqs, ["V_C2"], ["V_s"], [[-1 / (R * cs)]], [[0]], E=[[C1 / cs]])
    else:
        check_matrices(eqs, ["V_C1"], ["V_s"], [[-1 / (R * cs)]], [[1 / (R * cs)]],
                       E=[[C2 / cs]])


def test_velocity_source_through_gear():
    J1, J2, N, W, dW = sy("J1 J2 N Omega_s Omega_s_dot")
    g = lgraph.LinearGraph("driven gear")
    g.add_across_source("Ws", "rotational", ("n1", GND), W)
    g.add_A("J1", "rotational", ("n1", GND), J1)
    g.add_transformer("gear", "rotational", (("n1", GND), ("n2", GND)), N)
    g.add_A("J2", "rotational", ("n2", GND), J2)
    eqs = g.formulate()
    assert eqs.order == 0
    assert {k.name: d.name for k, d in eqs.input_derivatives.items()} == {"Omega_s": "Omega_s_dot"}
    check_outputs(eqs, {"Omega_J2": N * W, "T_J1": J1 * dW, "T_J2": J2 * N * dW,
                        "T_gear_1": N**2 * J2 * dW, "T_Ws": -(J1 + N**2 * J2) * dW})


def test_springs_in_series_massless_node():
    M, B, K1, K2, Fs, v, F1, F2 = sy("M B K1 K2 F_s v_M F_K1 F_K2")
    g = lgraph.LinearGraph("series springs")
    g.add_through_source("Fs", "translational", (GND, "m"), Fs)
    g.add_A("M", "translational", ("m", GND), M)
    g.add_D("B", "translational", ("m", GND), 1 / B)
    g.add_T("K1", "translational", ("m", "n"), 1 / K1)
    g.add_T("K2", "translational", ("n", GND), 1 / K2)
    eqs = g.formulate()
    # F_K1 = F_K2 = F; F' = K1 (v - v_n) = K2 v_n  =>  F' = K1 K2/(K1 + K2) v
    keq = K1 * K2 / (K1 + K2)
    alt = check_states(eqs, {"v_M": (Fs - F1 - B * v) / M, "F_K1": keq * v},
                       {"v_M": (Fs - F2 - B * v) / M, "F_K2": keq * v})
    f = F1 if "F_K1" in alt else F2
    assert not eqs.input_derivatives
    check_outputs(eqs, {"v_K2": K1 * v / (K1 + K2), "v_K1": K2 * v / (K1 + K2),
                        "F_K1": f, "F_K2": f})
    check_matrices(eqs, ["v_M", f.name], ["F_s"], [[-B / M, -1 / M], [keq, 0]], [[1 / M], [0]])


def test_velocity_source_on_mass_and_spring():
    M, K, vs, dvs, F = sy("M K v_s v_s_dot F_K")
    g = lgraph.LinearGraph("shaker")
    g.add_across_source("Vsrc", "translational", ("m", GND), vs)
    g.add_A("M", "translational", ("m", GND), M)
    g.add_T("K", "translational", ("m", GND), 1 / K)
    eqs = g.formulate()
    check_states(eqs, {"F_K": K * vs})
    check_outputs(eqs, {"F_M": M * dvs, "F_Vsrc": -(M * dvs + F)})
    check_matrices(eqs, ["F_K"], ["v_s"], [[0]], [[K]], E=[[0]])


# ---------------------------------------------------------------------------- nonlinear
def test_quadratic_drag():
    M, c, Fs, v = sy("M c F_s v_M")
    g = lgraph.LinearGraph("drag")
    g.add_through_source("Fs", "translational", (GND, "m"), Fs)
    g.add_A("M", "translational", ("m", GND), M)
    g.add_D("Dq", "translational", ("m", GND), admittance="c*across*Abs(across)")
    eqs = g.formulate()
    check_states(eqs, {"v_M": (Fs - c * v * sp.Abs(v)) / M}, symbolic=False)
    check_outputs(eqs, {"F_Dq": c * v * sp.Abs(v), "v_Dq": v}, symbolic=False)
    assert not eqs.algebraic and not eqs.linear
    with pytest.raises(FormulationError):
        eqs.to_matrices()


def test_nonlinear_tank_with_orifice():
    c0, p0, G, Qin, P = sy("c0 p0 G Q_in P_Tk")
    g = lgraph.LinearGraph("nonlinear tank")
    g.add_through_source("Qin", "hydraulic", (GND, "a"), Qin)
    g.add_A("Tk", "hydraulic", ("a", GND), "c0*(1 + across/p0)")
    a = lgraph.across  # the element's own across variable, as a sympy symbol
    g.add_D("Or", "hydraulic", ("a", GND), admittance=G * sp.sign(a) * sp.sqrt(sp.Abs(a)))
    eqs = g.formulate()
    q = G * sp.sign(P) * sp.sqrt(sp.Abs(P))
    check_states(eqs, {"P_Tk": (Qin - q) / (c0 * (1 + P / p0))}, symbolic=False)
    check_outputs(eqs, {"Q_Or": q, "Q_Tk": Qin - q}, symbolic=False)
    assert not eqs.algebraic and not eqs.linear
    assert {p.name for p in eqs.parameters} == {"c0", "p0", "G"}


# ------------------------------------------------------------------ the orifice bridge
def phi(y):
    """Signed square root."""
    return float(np.sign(y) * np.sqrt(abs(y)))


def root(f, x0=0.0):
    """A root of a scalar function by bracketing on a wide two-sided grid, then brentq."""
    grid = sorted({x0, *(x0 + s * 10.0**k for k in range(-6, 10) for s in (-1, 1))})
    vals = [f(x) for x in grid]
    for (a, fa), (b, fb) in itertools.pairwise(zip(grid, vals, strict=True)):
        if fa == 0:
            return a
        if np.sign(fa) * np.sign(fb) < 0:
            return brentq(f, a, b, xtol=1e-15, rtol=1e-14, maxiter=500)
    raise AssertionError("no sign change found")


def bridge_graph():
    g = lgraph.LinearGraph("orifice bridge")
    Ps, Ia, It, CA, CB = sy("P_s I_a I_t C_A C_B")
    g.add_across_source("Ps", "hydraulic", ("s", GND), Ps)
    g.add_T("Ls", "hydraulic", ("s", "pin"), Ia)  # supply line inertance into the valve inlet
    for name, nodes in (("R1", ("pin", "a")), ("R2", ("pin", "b")),
                        ("R3", ("b", "tout")), ("R4", ("a", "tout"))):
        g.add_D(name, "hydraulic", nodes, law=f"C_{name}*through*Abs(through)")
    g.add_A("CA", "hydraulic", ("a", GND), CA)
    g.add_A("CB", "hydraulic", ("b", GND), CB)
    g.add_T("Lt", "hydraulic", ("tout", GND), It)  # return line inertance to tank
    return g


def bridge_balance(node, p, v):
    """Hand-written flow balance at the valve inlet (``"pin"``) or outlet (``"tout"``)."""
    k = {i: 1 / np.sqrt(v[f"C_R{i}"]) for i in range(1, 5)}  # orifice: Q = k phi(dP)
    if node == "pin":
        return v["Q_Ls"] - k[1] * phi(p - v["P_CA"]) - k[2] * phi(p - v["P_CB"])
    return k[3] * phi(v["P_CB"] - p) + k[4] * phi(v["P_CA"] - p) - v["Q_Lt"]


def bridge_hand(v):
    """Hand model: node balances at the valve inlet/outlet solved by brentq, then the ODEs."""
    PA, PB = v["P_CA"], v["P_CB"]
    k = {i: 1 / np.sqrt(v[f"C_R{i}"]) for i in range(1, 5)}
    pin = root(lambda p: bridge_balance("pin", p, v), PA)
    pout = root(lambda p: bridge_balance("tout", p, v), PA)
    q1, q2 = k[1] * phi(pin - PA), k[2] * phi(pin - PB)
    q3, q4 = k[3] * phi(PB - pout), k[4] * phi(PA - pout)
    rhs = {"P_CA": (q1 - q4) / v["C_A"], "P_CB": (q2 - q3) / v["C_B"],
           "Q_Ls": (v["P_s"] - pin) / v["I_a"], "Q_Lt": pout / v["I_t"]}
    return rhs, {"pin": pin, "tout": pout, "Q_R1": q1, "Q_R2": q2, "Q_R3": q3, "Q_R4": q4,
                 "P_R1": pin - PA, "P_R2": pin - PB, "P_R3": PB - pout, "P_R4": PA - pout,
                 "P_Ls": v["P_s"] - pin, "P_Lt": pout}


def solve_block(block, sub, v, node_pressure, hand):
    """Solve one scalar block with brentq; check its residual is the node's flow balance."""
    (z,) = block.unknowns
    res = block.residuals[0].xreplace(sub)
    assert res.free_symbols <= {z}, f"block {z}: residual {res} has stray symbols"
    f = sp.lambdify(z, res, "numpy")
    zs = root(lambda x: float(f(x)))
    # which node is this block? the one whose pressure (as lgraph expresses it) depends on z
    nodes = [n for n, e in node_pressure.items() if e.has(z)]
    assert len(nodes) == 1, f"unknown {z} is not tied to exactly one of the valve nodes"
    node = nodes[0]
    pnode = sp.lambdify(z, node_pressure[node].xreplace(sub), "numpy")
    assert np.isclose(float(pnode(zs)), hand[node], rtol=1e-8, atol=1e-9), node
    # residual = (sign, positive scale) x node flow balance: same zero, same sign pattern
    signs = set()
    for d in (-3, -1, -0.3, -0.05, 0.05, 0.3, 1, 3):
        zz = zs + d * (1 + abs(zs))
        r, bal = float(f(zz)), bridge_balance(node, float(pnode(zz)), v)
        if abs(bal) > 1e-9 and abs(r) > 1e-12:
            signs.add(np.sign(r) * np.sign(bal))
    assert len(signs) == 1, f"residual of {z} is not the flow balance at node {node}"
    return z, zs


def bridge_point():
    v = {f"C_R{i}": RNG.uniform(1, 3) for i in range(1, 5)}
    v |= {n: RNG.uniform(0.5, 2) for n in ("I_a", "I_t", "C_A", "C_B")}
    return v | {"P_s": 10.0, "P_CA": RNG.uniform(0.5, 9.5), "P_CB": RNG.uniform(0.5, 9.5),
                "Q_Ls": RNG.uniform(-2, 2), "Q_Lt": RNG.uniform(-2, 2)}


def node_pressures(eqs):  # valve inlet/outlet pressures as lgraph expresses them
    return {"pin": sp.Symbol("P_s") - eqs.output("P_Ls"), "tout": eqs.output("P_Lt")}


def test_orifice_bridge_blocks():
    """The valve inlet and outlet have no capacitance: one scalar flow balance at each."""
    eqs = bridge_graph().formulate()
    assert {s.name for s in eqs.states} == {"P_CA", "P_CB", "Q_Ls", "Q_Lt"}
    assert not eqs.linear
    blocks = eqs.algebraic
    shape = [(tuple(z.name for z in b.unknowns), len(b.residuals)) for b in blocks]
    assert len(blocks) in (0, 2) and all(b.size == 1 for b in blocks), (
        f"expected two scalar blocks (valve inlet, outlet flow balances), got {shape}"
    )
    for _ in range(12):
        v = bridge_point()
        _, hand = bridge_hand(v)
        sub = {sp.Symbol(k): x for k, x in v.items()}
        for b in blocks:
            z, zs = solve_block(b, sub, v, node_pressures(eqs), hand)
            sub[z] = zs


def test_orifice_bridge_rhs():
    """rhs at random points (scalar blocks solved by brentq) against the hand model.

    A larger block is not solved: its residuals must vanish at the hand-derived element
    variables (``test_orifice_bridge_blocks`` judges the block structure).
    """
    eqs = bridge_graph().formulate()
    for _ in range(12):
        v = bridge_point()
        rhs, hand = bridge_hand(v)
        sub = {sp.Symbol(k): x for k, x in v.items()}
        for b in eqs.algebraic:
            if b.size == 1:
                z, zs = solve_block(b, sub, v, node_pressures(eqs), hand)
                sub[z] = zs
                continue
            sub |= {z: hand[z.name] for z in b.unknowns}
            for r in b.residuals:
                val = r.xreplace(sub)
                assert not val.free_symbols and abs(float(val)) < 1e-8, (b.unknowns, r, val)
        for name, want in rhs.items():
            got = eqs.derivative(name).xreplace(sub)
            assert not got.free_symbols, f"d{name}/dt keeps {got.free_symbols}"
            assert np.isclose(float(got), want, rtol=1e-7, atol=1e-9), (name, float(got), want)
        for name in ("Q_R1", "Q_R2", "Q_R3", "Q_R4", "P_R1", "P_R2", "P_R3", "P_R4"):
            got = float(eqs.output(name).xreplace(sub))
            assert np.isclose(got, hand[name], rtol=1e-7, atol=1e-9), name
