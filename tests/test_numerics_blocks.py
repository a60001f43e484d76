"""Algebraic blocks solved inside the right-hand side, on hand-built StateEquations."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from lgraph.equations.state_equations import AlgebraicBlock, Output, State, StateEquations
from lgraph.numerics import ConvergenceError, compile, simulate

x, y, z1, z2, w, k = sp.symbols("x y z1 z2 w k")


def vector_block_equations():
    """x' = -z1 - z2 + y + w, y' = -y + z1; a 2x2 nonlinear block couples z1 and z2 (its
    Jacobian is symmetric positive definite: exactly one root), a scalar block gives w."""
    blk = AlgebraicBlock(
        (z1, z2),
        (z1 + k * z1**3 + z2 / 2 - x, z2 + k * z2**3 + z1 / 2 - 2 * x),
        ("e1", "e2"),
    )
    blk2 = AlgebraicBlock((w,), (w**3 + w - z1 * z2,), ("e3",))
    states = (State(x, "C1", "across", "electrical", "V"), State(y, "C2", "across", "electrical",
                                                                 "V"))
    outs = (Output(sp.Symbol("W"), "e3", "through", None, 2 * w, "A"),)
    return StateEquations("vec", states, (-z1 - z2 + y + w, -y + z1), (), {}, (k,), (blk, blk2),
                          outs)


def test_vector_block_against_fsolve_reference():
    eqs = vector_block_equations()
    m = compile(eqs, {"k": 0.1})

    def zs(xv):
        z = fsolve(lambda v: [v[0] + 0.1 * v[0] ** 3 + v[1] / 2 - xv,
                              v[1] + 0.1 * v[1] ** 3 + v[0] / 2 - 2 * xv], [xv, 2 * xv],
                   xtol=1e-12)
        ww = fsolve(lambda v: [v[0] ** 3 + v[0] - z[0] * z[1]], [0.0], xtol=1e-12)[0]
        return z[0], z[1], ww

    def f(t, s):
        a, b, c = zs(s[0])
        return [-a - b + s[1] + c, -s[1] + a]

    res = simulate(m, 2.0, x0=[1.5, 0.0], rtol=1e-10, atol=1e-12, t_eval=41)
    ref = solve_ivp(f, (0, 2.0), [1.5, 0.0], t_eval=res.t, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(res["x"] - ref.y[0])) < 1e-7
    assert np.max(np.abs(res["y"] - ref.y[1])) < 1e-7
    z = np.array([zs(v) for v in res["x"]])
    assert np.allclose(res["z1"], z[:, 0], atol=1e-9)
    assert np.allclose(res["W"], 2 * z[:, 2], atol=1e-9)


def test_jacobian_includes_implicit_derivatives():
    m = compile(vector_block_equations(), {"k": 0.1})
    for xv in [[0.7, 0.2], [-1.3, 0.5], [2.0, -1.0]]:
        J = m.jacobian(0.0, xv)
        h = 1e-6
        for j in range(2):
            xp, xm = list(xv), list(xv)
            xp[j] += h
            xm[j] -= h
            fd = (m.rhs(0.0, xp) - m.rhs(0.0, xm)) / (2 * h)
            assert np.allclose(J[:, j], fd, rtol=1e-6, atol=1e-8)


def test_scalar_block_fallback_brackets_a_bad_warm_start():
    # z^3 + z = x: monotone; a wild warm start makes Newton wander, bracketing recovers
    blk = AlgebraicBlock((z1,), (z1**3 + z1 - x,), ("e",))
    eqs = StateEquations("cubic", (State(x, "C", "across", "electrical", "V"),), (-z1,), (), {},
                         (), (blk,), ())
    m = compile(eqs, algebraic_guess={"z1": 1e200})
    got = m.algebraic_values(0.0, [10.0])["z1"]
    assert got**3 + got == pytest.approx(10.0, rel=1e-13)
    assert m.fallback_calls >= 1


def test_block_without_root_names_the_block():
    blk = AlgebraicBlock((z1,), (z1**2 + 1 + x**2,), ("R7", "R8"))
    eqs = StateEquations("noroot", (State(x, "C", "across", "electrical", "V"),), (-z1,), (), {},
                         (), (blk,), ())
    m = compile(eqs)
    with pytest.raises(ConvergenceError) as err:
        simulate(m, 1.0, x0=[1.0])
    msg = str(err.value)
    assert "z1" in msg and "R7" in msg and err.value.time == 0.0


def test_closed_form_block_is_exact():
    # a linear block: one Newton step is exact
    blk = AlgebraicBlock((z1,), (3 * z1 - x,), ())
    eqs = StateEquations("lin", (State(x, "C", "across", "electrical", "V"),), (-z1,), (), {},
                         (), (blk,), ())
    res = simulate(compile(eqs), 3.0, x0=[1.0], rtol=1e-11, atol=1e-13)
    assert np.max(np.abs(res["x"] - np.exp(-res.t / 3))) < 1e-9
    assert math.isclose(res["z1"][-1], res["x"][-1] / 3, rel_tol=1e-12)
