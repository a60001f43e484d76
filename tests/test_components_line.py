"""The N-section fluid line converges to the distributed (wave equation) line."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

import lgraph
from components.hydraulic import Line, PressureSource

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
