"""``lgraph.numerics.modes``: frequencies and damping ratios of a linear model's modes."""

import math

import numpy as np

from lgraph.numerics.modes import modes


def test_a_zero_eigenvalue_at_round_off_has_no_damping_whatever_its_sign():
    # a free integrator (position of a mass) beside a stable lag at -1000 rad/s; the zero
    # comes out of a trim as +-1e-19, whose sign would otherwise read as damping -1 or +1
    for eps in (5e-19, -5e-19, 0.0):
        A = np.array([[eps, 1.0], [0.0, -1000.0]])
        zero, lag = modes(A, ["x", "v"])
        assert zero.frequency_hz == 0.0 and math.isnan(zero.damping)
        assert lag.damping == 1.0
        assert math.isclose(lag.frequency_hz, 1000.0 / (2 * math.pi))


def test_a_slow_system_keeps_its_small_eigenvalues():
    # all eigenvalues small: they are the system, not round-off of a larger one
    A = np.diag([-1e-15, 2e-15])
    slow, unstable = modes(A, ["a", "b"])
    assert slow.damping == 1.0 and unstable.damping == -1.0
    assert math.isclose(unstable.frequency_hz, 2e-15 / (2 * math.pi))
