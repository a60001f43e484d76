"""The N-section fluid line converges to the distributed (wave equation) line."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.components.hydraulic import Line, PressureSource

L, D, RHO, BETA, MU = 1.0, 0.016, 870.0, 1.0e9, 0.02784
C_WAVE = math.sqrt(BETA / RHO)  # 1072 m/s


def first_resonance(config: str, n: int, *, closed: bool, mu: float = 0.0, **wall) -> float:
    """Lowest natural frequency [Hz] of a line driven by a pressure source at ``a``, with
    ``b`` closed (``closed=True``) or held at tank pressure."""
    g = lgraph.LinearGraph()
    PressureSource("Ps", ("s", "ground"), p="P_s").add_to(g)
    Line("L1", ("s", "end" if closed else "ground"), L=L, d=D, rho=RHO, mu=mu, beta=BETA, N=n,
         config=config, **wall).add_to(g)
    ev = np.linalg.eigvals(g.formulate().to_matrices().A)
    return float(np.min(np.abs(ev[np.abs(ev.imag) > 1e-9]))) / (2 * math.pi)


@pytest.mark.parametrize("n", [5, 10, 20, 40])
def test_closed_line_quarter_wave_resonance_converges(n):
    """Closed at one end, driven by a pressure source: f1 = c/(4L) (268 Hz) as N grows;
    within 2 % at N = 20 (the discrete chain gives 2N/(pi) sin(pi/(4N)) of it for Pi)."""
    target = C_WAVE / (4 * L)
    err = abs(first_resonance("Pi", n, closed=True) - target) / target
    bound = {5: 0.01, 10: 0.003, 20: 0.001, 40: 3e-4}[n]
    assert err < bound
    if n == 20:
        assert err < 0.02


def test_quarter_wave_error_decreases_like_one_over_n_squared():
    target = C_WAVE / (4 * L)
    errs = [abs(first_resonance("Pi", n, closed=True) - target) / target for n in (5, 10, 20, 40)]
    assert all(b < a for a, b in pairwise(errs))
    ratios = [a / b for a, b in pairwise(errs)]
    assert ratios == pytest.approx([4.0, 4.0, 4.0], rel=0.05)


def test_friction_barely_moves_the_resonance():
    """VG32 laminar friction in a 16 mm line: R/I = 4 1/s against 1684 rad/s, so the
    damped resonance stays within 2 % of c/(4L) at N = 20."""
    target = C_WAVE / (4 * L)
    f = first_resonance("Pi", 20, closed=True, mu=MU)
    assert abs(f - target) / target < 0.02


@pytest.mark.parametrize("config", ["T", "Pi", "RCI"])
def test_line_held_at_both_ends_half_wave(config):
    """Pressure held at both ends: f1 = c/(2L) (536 Hz), within 2 % at N = 20 for every
    section layout."""
    target = C_WAVE / (2 * L)
    f = first_resonance(config, 20, closed=False)
    assert abs(f - target) / target < 0.02


def test_elastic_wall_lowers_wave_speed_korteweg():
    """Thin steel wall: 1/beta_e = 1/beta + d/(E s) (Korteweg); the resonance follows."""
    E, s = 2.1e11, 2.0e-3
    beta_e = 1 / (1 / BETA + D / (E * s))
    target = math.sqrt(beta_e / RHO) / (4 * L)
    f = first_resonance("Pi", 20, closed=True, E_wall=E, s_wall=s)
    assert abs(f - target) / target < 0.002
    assert f < C_WAVE / (4 * L)
    with pytest.raises(lgraph.ElementError, match="give both E_wall and s_wall"):
        Line("L2", ("a", "b"), L=L, d=D, rho=RHO, mu=0.0, beta=BETA, E_wall=E)


@pytest.mark.parametrize("config", ["T", "Pi", "RCI"])
@pytest.mark.parametrize("n", [1, 3])
def test_sections_add_up_to_the_whole_line(config, n):
    """Series resistances and inertances and shunt capacitances sum to the distributed
    totals R = 128 mu L/(pi d^4), I = rho L/A, C = A L/beta."""
    A = math.pi * D**2 / 4
    g = Line("L1", ("a", "b"), L=L, d=D, rho=RHO, mu=MU, beta=BETA, N=n, config=config).graph()
    tot = {"A": 0.0, "T": 0.0, "D": 0.0}
    for el in g.elements:
        tot[el.kind] += float(el.value)
    assert tot["D"] == pytest.approx(128 * MU * L / (math.pi * D**4))
    assert tot["T"] == pytest.approx(RHO * L / A)
    assert tot["A"] == pytest.approx(A * L / BETA)
    assert all(el.name.startswith("L1_") for el in g.elements)


S = sp.Symbol


def _supply_return(config, nodes, **values):
    """The line between two pressure sources (P_a at ``a``; ``b`` at P_b or the tank)."""
    g = lgraph.LinearGraph()
    PressureSource("Pa", ("a", "ground"), p="P_a").add_to(g)
    if nodes[1] != "ground":
        PressureSource("Pb", ("b", "ground"), p="P_b").add_to(g)
    Line("L1", nodes, N=1, config=config, **values).add_to(g)
    return g.formulate()


def test_rci_is_the_papers_supply_line_eqs_6_7():
    """R-C-I from the supply: C P_CL' = (P_s - P_CL)/R - Q_L, I Q_L' = P_CL - P_b."""
    eqs = _supply_return("RCI", ("a", "b"), R="R_L1", C="C_L1", I="I_L1")
    assert sorted(s.name for s in eqs.states) == ["P_L1_C1", "Q_L1_I1"]
    P, Q, R, C, In = S("P_L1_C1"), S("Q_L1_I1"), S("R_L1"), S("C_L1"), S("I_L1")
    assert sp.simplify(eqs.derivative("P_L1_C1") - ((S("P_a") - P) / R - Q) / C) == 0
    assert sp.simplify(eqs.derivative("Q_L1_I1") - (P - S("P_b")) / In) == 0


def test_icr_is_the_papers_return_line_eqs_10_11():
    """I-C-R from the valve outlet to the tank: I Q_L' = P_a - P_CL, C P_CL' = Q_L - P_CL/R."""
    eqs = _supply_return("ICR", ("a", "ground"), R="R_L2", C="C_L2", I="I_L2")
    assert sorted(s.element for s in eqs.states) == ["L1_C1", "L1_I1"]
    P, Q, R, C, In = S("P_L1_C1"), S("Q_L1_I1"), S("R_L2"), S("C_L2"), S("I_L2")
    assert sp.simplify(eqs.derivative("Q_L1_I1") - (S("P_a") - P) / In) == 0
    assert sp.simplify(eqs.derivative("P_L1_C1") - (Q - P / R) / C) == 0


@pytest.mark.parametrize("config", ["T", "Pi", "RCI", "ICR"])
@pytest.mark.parametrize("n", [1, 3])
def test_lumped_values_equal_geometry(config, n):
    """R, C, I given directly build the same elements as the geometry that gives them."""
    geo = Line("L1", ("a", "b"), L=L, d=D, rho=RHO, mu=MU, beta=BETA, N=n, config=config)
    lumped = Line("L1", ("a", "b"), R=float(geo.resistance), C=float(geo.capacitance),
                  I=float(geo.inertance), N=n, config=config)
    e1, e2 = geo.graph().elements, lumped.graph().elements
    assert [(e.name, e.kind, tuple((x.a, x.b) for x in e.edges)) for e in e1] == \
        [(e.name, e.kind, tuple((x.a, x.b) for x in e.edges)) for e in e2]
    for a, b in zip(e1, e2, strict=True):
        assert float(a.value) == pytest.approx(float(b.value), rel=1e-12)
    # a lossless line has no resistors either way
    assert not [e for e in Line("L0", ("a", "b"), R=0.0, C=1e-13, I=1e6, N=n,
                                config=config).graph().elements if e.kind == "D"]


def test_numeric_geometry_evaluates_pi_symbolic_keeps_it():
    g = Line("L1", ("a", "b"), L=L, d=D, rho=RHO, mu=MU, beta=BETA, N=1, config="RCI").graph()
    for el in g.elements:
        assert el.value.is_Float, el.value
    assert float(g.element("L1_R1").value) == pytest.approx(128 * MU * L / (math.pi * D**4))
    sym = Line("L1", ("a", "b"), L="L_1", d="d_1", rho="rho", mu="mu", beta="beta", N=1,
               config="RCI")
    assert sym.resistance == 128 * S("L_1") * S("mu") / (sp.pi * S("d_1") ** 4)
    assert sp.simplify(sym.inertance - 4 * S("rho") * S("L_1") / (sp.pi * S("d_1") ** 2)) == 0


def test_geometry_and_lumped_values_are_mutually_exclusive():
    with pytest.raises(lgraph.ElementError, match=r"'L1' \(hydraulic.Line\): give only one of "
                       r"L, d, rho, mu, beta or R, C, I"):
        Line("L1", ("a", "b"), L=L, d=D, rho=RHO, mu=MU, beta=BETA, R=1e7, C=1e-13, I=1e6)
    with pytest.raises(lgraph.ElementError, match=r"missing parameter 'C', 'I'"):
        Line("L1", ("a", "b"), R=1e7)
    with pytest.raises(lgraph.ElementError, match=r"missing parameter 'beta'"):
        Line("L1", ("a", "b"), L=L, d=D, rho=RHO, mu=MU)
    with pytest.raises(lgraph.ElementError, match="give L, d, rho, mu, beta or R, C, I"):
        Line("L1", ("a", "b"))
    with pytest.raises(lgraph.ElementError, match="include the wall compliance in C"):
        Line("L1", ("a", "b"), R=1e7, C=1e-13, I=1e6, E_wall=2e11, s_wall=2e-3)
    with pytest.raises(ValueError, match="needs the line's geometry"):
        _ = Line("L1", ("a", "b"), R=1e7, C=1e-13, I=1e6).wave_speed


def test_resistance_and_inertance_take_values_directly():
    from lgraph.components.hydraulic import Inertance, LaminarResistance

    assert LaminarResistance("R1", ("a", "b"), R="R_L1").value == S("R_L1")
    assert LaminarResistance("R1", ("a", "b"), R=2e7).value == pytest.approx(2e7)
    geo = LaminarResistance("R1", ("a", "b"), mu=MU, L=L, d=D).value
    assert geo.is_Float and float(geo) == pytest.approx(128 * MU * L / (math.pi * D**4))
    assert LaminarResistance("R1", ("a", "b"), mu="mu", L="L_1", d="d_1").value.has(sp.pi)
    assert Inertance("I1", ("a", "b"), I="I_L1").value == S("I_L1")
    for cls, extra in ((LaminarResistance, {"R": 1.0, "mu": MU}), (Inertance, {"I": 1.0,
                                                                                "rho": RHO})):
        with pytest.raises(lgraph.ElementError, match="give only one of"):
            cls("X", ("a", "b"), **extra)
