"""The sparse linear/nonlinear split (``compile(..., sparse=True)``) against the ordinary
compiled model: the same right-hand side, Jacobian and outputs at random points on nonlinear
models (the orifice bridge, the servo), and the same simulations to solver tolerance, with the
sparse Jacobian handed to Radau and BDF and the banded one to odeint."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse as sps
from test_textbook import bridge_graph

import lgraph
from lgraph.io.prebuilt import get_system
from lgraph.numerics import compile, linear_split, simulate

RNG = np.random.default_rng(20261217)


def _line(n: int) -> lgraph.LinearGraph:
    g = lgraph.LinearGraph(f"line {n}")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), "P_s")
    for k in range(1, n + 1):  # 1 m of 16 mm line, n sections; an orifice at the far end
        g.add_D(f"R{k}", "hydraulic", (f"n{k - 1}", f"m{k}"), 1.731e7 / n)
        g.add_T(f"L{k}", "hydraulic", (f"m{k}", f"n{k}"), 4.327e6 / n)
        g.add_A(f"C{k}", "hydraulic", (f"n{k}", "ground"), 2.011e-13 / n)
    g.add_D("Ro", "hydraulic", (f"n{n}", "ground"), law="2e12*through*Abs(through)")
    return g


def _bridge():
    eqs = bridge_graph().formulate()
    values = {"I_a": 2e8, "I_t": 3e8, "C_A": 4e-12, "C_B": 6e-12, "C_R1": 1e13,
              "C_R2": 1.3e13, "C_R3": 0.8e13, "C_R4": 1.1e13}
    return eqs, values


def _servo():
    system = get_system("servo")
    return system.derive(), system.values()


def _compare_points(eqs, values, scale, uscale):
    dense = compile(eqs, values, sparse=False)
    split = compile(eqs, values, sparse=True)
    assert split.linear_split is not None and dense.linear_split is None
    assert split.linear_split.rows, "the model is nonlinear: some rows keep a remainder"
    nu = len(dense.inputs) + len(dense.input_derivatives)
    for _ in range(5):
        x = RNG.normal(size=dense.n_states) * scale
        u = RNG.normal(size=nu) * uscale
        fd, fs = dense.rhs(0.3, x, u), split.rhs(0.3, x, u)
        np.testing.assert_allclose(fs, fd, rtol=1e-12, atol=1e-12 * np.abs(fd).max())
        dense.reset_warm_start()
        split.reset_warm_start()
        jd, js = dense.jacobian(0.3, x, u), split.jacobian(0.3, x, u)
        np.testing.assert_allclose(js, jd, rtol=1e-9, atol=1e-9 * np.abs(jd).max())
        J = split.new_run().jac_sparse(0.3, x, u)
        assert sps.issparse(J)
        np.testing.assert_array_equal(J.toarray(), js)
        # linearisation (and trim) see the linear part too: [[A, B], [C, D]] at the point
        dd, ds = dense.derivative_matrix(0.3, x, u), split.derivative_matrix(0.3, x, u)
        np.testing.assert_allclose(ds, dd, rtol=1e-9, atol=1e-9 * np.abs(dd).max())
    return dense, split


def test_split_reproduces_bridge():
    eqs, values = _bridge()
    _compare_points(eqs, values, np.array([1e-4, 1e6, 1e6, 1e-4]), 1e7)


def test_split_reproduces_servo():
    eqs, values = _servo()
    dense = compile(eqs, values, sparse=False)
    scale = np.array([1e6 if s.startswith("P") else 1e-3 for s in dense.states])
    _compare_points(eqs, values, scale, 1.0)


def test_split_outputs_on_grid():
    eqs, values = _bridge()
    dense, split = compile(eqs, values, sparse=False), compile(eqs, values, sparse=True)
    n_t = 7
    t = np.linspace(0, 1, n_t)
    X = RNG.normal(size=(n_t, dense.n_states)) * np.array([1e-4, 1e6, 1e6, 1e-4])
    U = RNG.normal(size=(n_t, 1)) * 1e7
    Z = dense.algebraic_on_grid(t, X, U)
    a, b = dense.outputs_on_grid(t, X, U, Z), split.outputs_on_grid(t, X, U, Z)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_allclose(b[k], a[k], rtol=1e-12, atol=1e-9 * (np.abs(a[k]).max()),
                                   err_msg=k)


@pytest.mark.parametrize("method", [None, "Radau", "BDF"])
def test_sparse_jacobian_simulation_equals_dense(method):
    eqs = _line(30).formulate()
    dense, split = compile(eqs, sparse=False), compile(eqs, sparse=True)
    if method is None:  # odeint gets the banded form
        band = split.jacobian_band
        assert band and band[0] <= 3 and band[1] <= 3
        run = split.new_run()
        jac, opts = linear_split.integrator_jacobian(
            lambda t, y: run.jac_sparse(t, y, [1e6]), "odeint", band)
        assert opts == {"ml": band[0], "mu": band[1]}
        y = RNG.normal(size=split.n_states) * 1e6
        J = run.jac_sparse(0.0, y, [1e6]).toarray()  # banded storage: J[i, j] at mu + i - j
        Jb = jac(0.0, y)
        for i, j in zip(*np.nonzero(J), strict=True):
            assert Jb[band[1] + i - j, j] == J[i, j]
    kw = dict(inputs={"P_s": 1e6}, method=method, rtol=1e-8, atol=1e-6,
              t_eval=np.linspace(0, 2e-3, 21))
    rd, rs = simulate(dense, (0, 2e-3), **kw), simulate(split, (0, 2e-3), **kw)
    xd, xs = np.asarray(rd.x), np.asarray(rs.x)
    scale = np.abs(xd).max(axis=0) + 1e-30
    assert np.abs(xd[-1]).max() > 1e5  # the pressure wave has arrived somewhere
    np.testing.assert_allclose(xs / scale, xd / scale, atol=1e-5)


def test_threshold_default():
    small = _line(3).formulate()
    assert compile(small).linear_split is None
    assert linear_split.wanted(linear_split.THRESHOLD, None)
    assert not linear_split.wanted(linear_split.THRESHOLD - 1, None)
    m = compile(small, sparse=True)
    assert m.linear_split is not None
    assert m.backend == "python"  # "auto" as for unsplit models (the suite pins Python);
    # the numba flavour of a split model: tests/test_jit_split.py


def test_split_model_pickles_and_takes_new_parameters():
    import pickle

    eqs, values = _bridge()
    split = compile(eqs, values, sparse=True)
    x, u = [1e-4, 1e6, 2e6, 1e-4], [1e7]
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(split)).rhs(0, x, u),
                                  split.rhs(0, x, u))
    new = {"C_A": 8e-12, "I_a": 5e8}  # coefficients of A and of the remainder change
    dense = compile(eqs, {**values, **new}, sparse=False)
    np.testing.assert_allclose(split.with_parameters(new).rhs(0, x, u), dense.rhs(0, x, u),
                               rtol=1e-12)
    assert not np.allclose(split.rhs(0, x, u), dense.rhs(0, x, u))


def test_interleaved_runs_of_a_split_model_are_independent():
    """Two runs of one split model (the bridge: two algebraic blocks, warm-started Newton)
    driven alternately give exactly what each gives alone, Jacobians included, and the
    model's own direct calls do not disturb them: the warm starts are per run."""
    from lgraph.numerics.signals import InputSet

    eqs, values = _bridge()
    model = compile(eqs, values, sparse=True)
    inp = InputSet(model, {model.inputs[0]: lambda t: 1e7 * (1 + 0.5 * np.sin(4e3 * t))})
    ts = np.linspace(0.0, 2e-3, 200)
    ya, yb = np.array([1e-4, 1e6, 2e6, 1e-4]), np.array([-2e-4, 3e6, 1e6, 2e-4])

    def alone(y0):
        fun, jac = model.new_run().ode_functions(inp)
        return [(np.array(fun(t, y0 * (1 + t))), jac(t, y0 * (1 + t)).toarray()) for t in ts]

    want_a, want_b = alone(ya), alone(yb)
    fa, ja = model.new_run().ode_functions(inp)
    fb, jb = model.new_run().ode_functions(inp)
    for k, t in enumerate(ts):
        got_a = (np.array(fa(t, ya * (1 + t))), ja(t, ya * (1 + t)).toarray())
        model.rhs(t, [3e-4, 5e6, 5e6, -1e-4], [2e7])  # the model's own run, far away
        got_b = (np.array(fb(t, yb * (1 + t))), jb(t, yb * (1 + t)).toarray())
        for got, want in ((got_a, want_a[k]), (got_b, want_b[k])):
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
