"""Integrating sparse (split) models. BLAS threads (:mod:`lgraph.numerics.threads`): one
thread while a sparse-Jacobian integration runs (Radau's and BDF's small vector products are
slower split over threads), the previous setting restored after it, dense integrations left
alone, and the results equal to the ones computed with the threads. The split right-hand side's
kept ``B u`` follows every change of the inputs and parameters."""

from __future__ import annotations

import numpy as np
import pytest
from test_sparse_split import _line

import lgraph
from lgraph.numerics import compile, integrate, simulate
from lgraph.numerics.errors import SolverError
from lgraph.numerics.signals import InputSet


def _blas_threads() -> set[int]:
    import threadpoolctl

    return {i["num_threads"] for i in threadpoolctl.threadpool_info()
            if i["user_api"] == "blas"}


@pytest.mark.parametrize("method", ["Radau", "BDF", None])
def test_sparse_integration_runs_blas_on_one_thread(method):
    threadpoolctl = pytest.importorskip("threadpoolctl")
    model = compile(_line(30).formulate(), sparse=True)
    fun, jac = model.new_run().ode_functions(InputSet(model, {"P_s": 1e6}))
    seen: set[int] = set()
    calls = [0]

    def rhs(t, y):  # the thread count seen from inside the integration (a costly query:
        calls[0] += 1  # on the first call and every 300th after it)
        if calls[0] % 300 == 1:
            seen.update(_blas_threads())
        return fun(t, y)

    te = np.linspace(0.0, 1e-3, 11)
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert before == {2}
        Y1, rec = integrate(rhs, jac, np.zeros(model.n_states), te, t_span=(0.0, 1e-3),
                            method=method, rtol=1e-8, atol=1e-6, sparse_jac=True,
                            band=model.jacobian_band)
        assert seen == {1}, "BLAS on one thread during the sparse integration"
        assert _blas_threads() == before, "the setting is restored after it"
        seen.clear()
        # the same integration with a dense Jacobian keeps the threads ...
        Y2, _ = integrate(rhs, lambda t, y: jac(t, y).toarray(), np.zeros(model.n_states), te,
                          t_span=(0.0, 1e-3), method=method, rtol=1e-8, atol=1e-6)
        assert seen == {2}
    # ... and gives the same states to solver tolerance (the wave has reached the far end)
    assert rec["n_steps"] > 50 and np.abs(Y1[-1]).max() > 1e5
    scale = np.abs(Y2).max(axis=0) + 1e-30
    np.testing.assert_allclose(Y1 / scale, Y2 / scale, atol=1e-5)


def test_simulate_of_a_split_model_restores_threads_after_a_failure():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    model = compile(_line(30).formulate(), sparse=True)
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        with pytest.raises(SolverError, match=r"BDF failed at t = 0\.0005"):
            simulate(model, (0, 1e-3), inputs={"P_s": lambda t: 1e6 / (t - 5e-4)},
                     method="BDF")
        assert _blas_threads() == {2}


def test_split_rhs_follows_inputs_and_parameters():
    """The split right-hand side keeps ``B u`` of the last input values: a new value, the same
    list changed in place, other parameters and alternating values all give the dense
    model's derivatives."""
    g = lgraph.LinearGraph("line with a symbolic first inertance")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), "P_s")
    for k in range(1, 11):
        g.add_D(f"R{k}", "hydraulic", (f"n{k - 1}", f"m{k}"), 1.7e6)
        g.add_T(f"L{k}", "hydraulic", (f"m{k}", f"n{k}"), "I_1" if k == 1 else 4.3e5)
        g.add_A(f"C{k}", "hydraulic", (f"n{k}", "ground"), 2e-14)
    eqs = g.formulate()
    dense, split = (compile(eqs, {"I_1": 4.3e5}, sparse=s) for s in (False, True))
    rng = np.random.default_rng(7)
    x = (rng.normal(size=split.n_states) * 1e5).tolist()
    u = [1e6]
    for value in [1e6, 1e6, 2e6, -3e5, 2e6]:
        u[0] = value  # the same list object, changed in place
        ref = np.asarray(dense.new_run().rhs(0.0, x, [value]))
        got = np.asarray(split.own_run.rhs(0.0, x, u))
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    r = {"I_1": 4e4}  # B's entry (the input's row) is 1 / I_1
    ref = np.asarray(dense.new_run(r).rhs(0.0, x, u))
    got = np.asarray(split.new_run(r).rhs(0.0, x, u))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert not np.allclose(got, split.own_run.rhs(0.0, x, u))
