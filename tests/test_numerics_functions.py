"""lgraph.expressions.functions and the regularisation of square-root laws (issue 3, item 5)."""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import lgraph.expressions.functions as lf
from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt, signed_square
from lgraph.numerics import regularize
from lgraph.numerics.printer import ScalarPrinter, runtime_helpers, vector_helpers

x, d = sp.symbols("x delta")


def _num(expr, **vals):
    return float(expr.subs(vals).evalf())


def test_all_names_are_functions():
    assert set(lf.__all__) == {"signed_sqrt", "signed_square", "reg_signed_sqrt"}
    for name in lf.__all__:
        assert issubclass(getattr(lf, name), sp.Function)


@pytest.mark.parametrize("v", [-7.3, -1e-3, 0.0, 2.5e-4, 4.0, 1.2e6])
def test_signed_sqrt_and_square_values(v):
    assert _num(signed_sqrt(x), x=v) == pytest.approx(math.copysign(math.sqrt(abs(v)), v))
    assert _num(signed_square(x), x=v) == pytest.approx(v * abs(v))
    # inverse of each other
    assert _num(signed_square(signed_sqrt(x)), x=v) == pytest.approx(v, rel=1e-12, abs=1e-15)


def test_derivatives():
    assert sp.simplify(sp.diff(signed_sqrt(x), x) - 1 / (2 * sp.sqrt(sp.Abs(x)))) == 0
    assert sp.simplify(sp.diff(signed_square(x), x) - 2 * sp.Abs(x)) == 0


def test_latex():
    assert r"\operatorname{sgn}" in sp.latex(signed_sqrt(x))
    assert r"\sqrt" in sp.latex(signed_sqrt(x))
    assert r"\left|" in sp.latex(signed_square(x))
    assert "delta" in sp.latex(reg_signed_sqrt(x, d))


@settings(max_examples=200, deadline=None)
@given(st.floats(-50, 50), st.floats(1e-3, 1e3))
def test_reg_exact_above_transition_odd_and_monotone(u, delta):
    v = u * delta
    val = float(reg_signed_sqrt(sp.Float(v), sp.Float(delta)))
    if abs(v) >= delta:
        assert val == pytest.approx(math.copysign(math.sqrt(abs(v)), v), rel=1e-12)
    assert float(reg_signed_sqrt(sp.Float(-v), sp.Float(delta))) == pytest.approx(-val)
    # strictly increasing: the slope is positive everywhere
    slope = float(lf.reg_signed_sqrt_slope(sp.Float(v), sp.Float(delta)))
    assert slope > 0


def test_reg_twice_continuously_differentiable_at_transition():
    delta = 2.0
    f = reg_signed_sqrt(x, delta).rewrite(sp.Piecewise)
    inner, outer = f.args[1][0], f.args[0][0]
    for k in range(3):
        a = float(sp.diff(inner, x, k).subs(x, delta))
        b = float(sp.diff(sp.sqrt(x), x, k).subs(x, delta))
        assert a == pytest.approx(b, rel=1e-12)
    assert outer.subs(x, 3.0) == pytest.approx(math.sqrt(3.0))


def test_reg_derivative_matches_finite_differences():
    delta = 1.0
    for v in [-3.0, -0.99, -0.4, 0.0, 0.3, 0.999, 1.5]:
        h = 1e-6
        fd = (float(reg_signed_sqrt(v + h, delta)) - float(reg_signed_sqrt(v - h, delta))) / (2 * h)
        an = float(sp.diff(reg_signed_sqrt(x, delta), x).subs(x, v))
        assert an == pytest.approx(fd, rel=1e-6)
        fd2 = (float(lf.reg_signed_sqrt_slope(v + h, delta))
               - float(lf.reg_signed_sqrt_slope(v - h, delta))) / (2 * h)
        an2 = float(sp.diff(reg_signed_sqrt(x, delta), x, 2).subs(x, v))
        assert an2 == pytest.approx(fd2, rel=1e-5, abs=1e-9)
    # laminar slope at zero is finite: 45/(32 sqrt(delta))
    assert float(sp.diff(reg_signed_sqrt(x, 4), x).subs(x, 0)) == pytest.approx(45 / 64)


def test_reg_error_bound_documented():
    s = np.linspace(0, 1, 100001)
    gap = np.sqrt(s) - (45 * s - 18 * s**3 + 5 * s**5) / 32
    assert gap.max() < 0.18


def test_lambdify_uses_implementations():
    f = sp.lambdify(x, signed_sqrt(x) + signed_square(x) + reg_signed_sqrt(x, 1.0), "numpy")
    v = np.array([-4.0, -0.5, 0.25, 9.0])
    ref = np.sign(v) * np.sqrt(np.abs(v)) + v * np.abs(v)
    s = v
    inner = (45 * s - 18 * s**3 + 5 * s**5) / 32
    reg = np.where(np.abs(v) >= 1, np.sign(v) * np.sqrt(np.abs(v)), inner)
    assert np.allclose(f(v), ref + reg)


@pytest.mark.parametrize(
    "expr",
    [
        lambda G, p: G * sp.sign(p) * sp.sqrt(sp.Abs(p)),
        lambda G, p: G * sp.sign(-p) * sp.sqrt(sp.Abs(p)),
        lambda G, p: G * signed_sqrt(p),
        lambda G, p: -G * signed_sqrt(-p) + 0 * p,
    ],
)
def test_regularize_replaces_patterns(expr):
    G, p, q = sp.symbols("G p q")
    e = expr(G, p - q)
    r = regularize(e, 100.0)
    assert r.has(reg_signed_sqrt)
    assert not r.has(signed_sqrt) and not r.has(sp.sign)
    for pv in [-1e4, -50.0, 0.0, 30.0, 1e5]:
        exact = float(e.subs({G: 2.0, p: pv, q: 0.0}))
        reg = float(r.subs({G: 2.0, p: pv, q: 0.0}))
        if abs(pv) >= 100:
            assert reg == pytest.approx(exact, rel=1e-12)
        assert math.copysign(1, reg) == math.copysign(1, exact) or pv == 0


def test_regularize_keeps_other_roots():
    p = sp.Symbol("p")
    e = sp.sqrt(sp.Abs(p)) + sp.sign(p) * p
    assert regularize(e, 1.0) == e


@pytest.mark.parametrize("f", [signed_sqrt(x), signed_square(x), sp.sign(x),
                               reg_signed_sqrt(x, 3.0), lf.reg_signed_sqrt_slope(x, 3.0),
                               reg_signed_sqrt(x - 1, 3.0) * sp.sign(x + 2)])
def test_generated_scalar_and_vector_code_agree_with_sympy(f):
    names = {x: "x"}
    src_s = ScalarPrinter(names).doprint(f)
    src_v = __import__("lgraph.numerics.printer", fromlist=["VectorPrinter"]).VectorPrinter(
        names).doprint(f)
    vals = [-10.0, -3.0, -1.7, -1e-9, 0.0, 0.4, 2.999, 3.0, 8.0]
    vec = eval(src_v, vector_helpers(), {"x": np.array(vals)})
    for i, v in enumerate(vals):
        ref = float(f.subs(x, v).evalf()) if f.subs(x, v).is_finite is not False else math.inf
        got = eval(src_s, runtime_helpers(), {"x": v})
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-300)
        assert np.broadcast_to(vec, (len(vals),))[i] == pytest.approx(ref, rel=1e-12, abs=1e-300)
