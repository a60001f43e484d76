"""The numba flavour of split models (``compile(..., sparse=True, backend="numba")``).

Its right-hand side and sparse Jacobian are compiled kernels over the matrices as data plus the
remainder's numba flavour (:mod:`lgraph.numerics.jit_split`). They must give the Python split
model's values and the unsplit model's at random points (the orifice bridge and the servo,
split by force, and a long line split by default), the same simulations to solver tolerance
with every integrator form of the Jacobian (sparse for Radau/BDF, banded for odeint, dense for
LSODA), and hand fallback solves and non-finite values to Python exactly as unsplit models do.
"""

from __future__ import annotations

import math
import pickle
import stat

import numpy as np
import pytest
from scipy import sparse as sps
from test_numerics_backends import three_orifice_node
from test_sparse_split import _bridge, _line, _servo

from lgraph.numerics import CompileError, NonFiniteError, compile, jit, simulate
from lgraph.numerics.signals import InputSet

numba_missing = pytest.mark.skipif(
    not jit.available(), reason="numba (optional extra 'fast') not installed"
)

RNG = np.random.default_rng(17122026)
BRIDGE_X = np.array([1e-4, 1e6, 2e6, 1e-4])


def _refuse(*args):
    raise AssertionError("the compiled split kernel handed a call to Python")


def _compiled_functions(model, inputs):
    """``(fun, jac)`` of a new numba run whose Python fallbacks fail the test: every value
    they return was computed by the compiled kernels."""
    run = model.new_run()
    run._rhs = run._sjac = _refuse
    return run.ode_functions(InputSet(model, inputs))


CASES = {  # equations and parameters, flow scale (pressures: 1 MPa), input scale
    "bridge": lambda: (*_bridge(), 1e-4, 1e7),
    "servo": lambda: (*_servo(), 1e-3, 1.0),
    "line": lambda: (_line(200).formulate(), {}, 1e-4, 1e6),  # 400 states: split by default
}


@pytest.fixture(scope="module", params=sorted(CASES))
def models(request):
    eqs, values, flows, uscale = CASES[request.param]()
    sparse = None if request.param == "line" else True
    nb = compile(eqs, values, sparse=sparse, backend="numba")
    py = compile(eqs, values, sparse=sparse, backend="python")
    dense = compile(eqs, values, sparse=False, backend="python")
    scale = np.array([1e6 if s.startswith("P") else flows for s in dense.states])
    return request.param, nb, py, dense, scale, uscale


@pytest.mark.slow
@numba_missing
def test_compiled_split_equals_python_split_and_unsplit(models):
    case, nb, py, dense, scale, uscale = models
    assert nb.backend == "numba" and nb.linear_split is not None
    assert nb.linear_split.rows, "nonlinear: some rows keep a remainder"
    assert nb.compiled_rhs() is not None and nb.compiled_jac() is not None
    nu = len(nb.inputs) + len(nb.input_derivatives)
    for _ in range(4):
        x = RNG.normal(size=nb.n_states) * scale
        u = list(RNG.normal(size=nu) * uscale)
        inputs = dict(zip(nb.inputs, u, strict=False))
        fun, jac = _compiled_functions(nb, inputs)
        pfun, pjac = py.new_run().ode_functions(InputSet(py, inputs))
        f, J = np.array(fun(0.3, x)), jac(0.3, x)
        assert sps.issparse(J) and J.has_canonical_format
        fp, Jp = np.asarray(pfun(0.3, x)), pjac(0.3, x).toarray()
        np.testing.assert_allclose(f, fp, rtol=1e-12, atol=1e-12 * np.abs(fp).max())
        np.testing.assert_allclose(J.toarray(), Jp, rtol=1e-10, atol=1e-10 * np.abs(Jp).max())
        dense.reset_warm_start()
        fd, Jd = dense.rhs(0.3, x, u), dense.jacobian(0.3, x, u)
        np.testing.assert_allclose(f, fd, rtol=1e-11, atol=1e-11 * np.abs(fd).max())
        np.testing.assert_allclose(J.toarray(), Jd, rtol=1e-9, atol=1e-9 * np.abs(Jd).max())
        # the union pattern holds every nonzero entry (the remainder's and A's)
        assert set(zip(*np.nonzero(Jd), strict=True)) <= set(zip(*J.nonzero(), strict=True))
    if case == "line":  # no remainder or block in most rows: the linear part is exact
        np.testing.assert_array_equal(np.delete(f, nb.linear_split.rows),
                                      np.delete(fp, nb.linear_split.rows))


@numba_missing
def test_generated_code_does_not_grow_with_the_states():
    short, long_ = (compile(_line(k).formulate(), sparse=True, backend="numba")
                    for k in (10, 300))
    a, b = short._spec.jit_source, long_._spec.jit_source
    assert len(a.splitlines()) == len(b.splitlines())
    assert abs(len(b) - len(a)) < 200  # names only (x_P_C10 against x_P_C300)
    assert "def rhs(t, x, u, P, K, W, F, Ap, Aj, Ax, BIJ, Bx, NLR):" in b


@numba_missing
@pytest.mark.parametrize("method", [None, "LSODA", "Radau", "BDF"])
def test_line_simulation_equals_python_split(method):
    eqs = _line(30).formulate()
    runs = [simulate(compile(eqs, sparse=True, backend=b), (0, 2e-3), inputs={"P_s": 1e6},
                     method=method, rtol=1e-8, atol=1e-6, t_eval=np.linspace(0, 2e-3, 21))
            for b in ("python", "numba")]
    xp, xn = (np.asarray(r.x) for r in runs)
    assert np.abs(xp[-1]).max() > 1e5  # the pressure wave has arrived somewhere
    scale = np.abs(xp).max(axis=0) + 1e-30
    np.testing.assert_allclose(xn / scale, xp / scale, atol=1e-6)
    assert runs[1].solver.n_jac > 0 or method is None  # the Jacobian was used


@numba_missing
@pytest.mark.parametrize("method", [None, "Radau"])
def test_bridge_simulation_equals_python_split(method):
    eqs, values = _bridge()
    drive = {"P_s": lambda t: 1e7 * (1 + 0.5 * math.sin(4e3 * t))}
    runs, models = [], []
    for b in ("python", "numba"):
        models.append(compile(eqs, values, sparse=True, backend=b))
        runs.append(simulate(models[-1], 2e-3, x0=list(BRIDGE_X), inputs=drive,
                             method=method, rtol=1e-9, atol=1e-9, t_eval=41))
    for name in (*models[0].states, *models[0].algebraic):
        a, b = runs[0][name], runs[1][name]
        assert np.max(np.abs(a - b)) <= 1e-6 * np.max(np.abs(a)), name
    assert models[1].backend == "numba" and models[1].fallback_calls == 0


@numba_missing
def test_fallback_solves_and_errors_are_python_s():
    # a Newton start the compiled code cannot use: the calls go to the Python fallback
    eqs, p = three_orifice_node()
    z = eqs.algebraic[0].unknowns[0].name
    results = {}
    for backend in ("python", "numba"):
        m = compile(eqs, p, sparse=True, backend=backend, algebraic_guess={z: 1e15})
        results[backend] = simulate(m, 0.005, x0={"Q_L": 1e-6}, t_eval=51)
        assert m.fallback_calls >= 1, backend
    for name in ("Q_L", "P_C0", "P_C1", "P_C2", z):
        a, b = results["python"][name], results["numba"][name]
        assert np.allclose(a, b, rtol=1e-12, atol=1e-300), name
    # the compiled kernel reports the status itself (block 0 needs the fallback)
    m = compile(eqs, p, sparse=True, backend="numba", algebraic_guess={z: 1e15})
    run = m.new_run()
    arr = m._split_arrays()
    pat = arr.pattern
    F = np.empty(m.n_states)
    x = np.array(m.state_vector({"Q_L": 1e-6}))
    assert len(x) == 4 and not m.inputs
    status = m.compiled_rhs()(0.0, x, np.zeros(0), m.parameter_vector,
                              m.derived_constants, run.W, F, pat.Ap, pat.Aj, arr.Ax,
                              pat.BIJ, arr.Bx, pat.NLR)
    assert status == 1, status
    # a non-finite value: the same error as the Python split model, at the same time
    eqs, values = _bridge()
    errors = {}
    for backend in ("python", "numba"):
        m = compile(eqs, values, sparse=True, backend=backend)
        with pytest.raises(NonFiniteError) as info:
            simulate(m, 2e-3, x0=list(BRIDGE_X),
                     inputs={"P_s": lambda t: math.inf if t > 1e-3 else 1e7})
        errors[backend] = info.value
    assert errors["python"].time == errors["numba"].time
    assert str(errors["python"]) == str(errors["numba"])


@pytest.mark.slow
@numba_missing
def test_parameters_after_compile_pickling_and_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path))
    eqs, values = _bridge()
    nb = compile(eqs, values, sparse=True, backend="numba")
    new = {"C_A": 8e-12, "I_a": 5e8}  # coefficients of A and of the remainder change
    want = compile(eqs, {**values, **new}, sparse=False)
    for other in (nb.with_parameters(new), nb.new_run(new).model):
        assert other.backend == "numba"
        fun, _ = _compiled_functions(other, {"P_s": 1e7})
        np.testing.assert_allclose(fun(0.0, BRIDGE_X), want.rhs(0.0, BRIDGE_X, [1e7]),
                                   rtol=1e-12)
    fun, _ = _compiled_functions(nb, {"P_s": 1e7})
    assert not np.allclose(fun(0.0, BRIDGE_X), want.rhs(0.0, BRIDGE_X, [1e7]))
    assert nb.with_parameters(new)._spec.cache["jit_rhs"] is nb.compiled_rhs()
    # the generated module lives in the private cache folder
    folder = tmp_path / "numba"
    files = list(folder.glob("lgraph_jit_*.py"))
    assert len(files) == 1 and "def _nl(" in files[0].read_text()
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert stat.S_IMODE(files[0].stat().st_mode) & 0o077 == 0
    assert list((folder / "__pycache__").glob("*.nbi")), "numba cached the kernels on disk"
    # a model pickles and simulates compiled on arrival
    back = pickle.loads(pickle.dumps(nb))
    assert back.backend == "numba"
    got, _ = _compiled_functions(back, {"P_s": 1e7})
    np.testing.assert_array_equal(got(0.0, BRIDGE_X), fun(0.0, BRIDGE_X))


def test_backend_choice_without_and_with_numba(monkeypatch):
    eqs = _line(3).formulate()
    monkeypatch.setenv(jit.ENV, "numba")  # "auto" means numba, as for unsplit models
    if jit.available():
        assert compile(eqs, sparse=True).backend == "numba"
        assert compile(eqs, sparse=True, backend="numba").backend == "numba"
    monkeypatch.setattr(jit, "available", lambda: False)
    with pytest.raises(CompileError, match=r"pip install 'lgraph-dynamics\[fast\]'"):
        compile(eqs, sparse=True, backend="numba")
    monkeypatch.setenv(jit.ENV, "python")
    assert compile(eqs, sparse=True).backend == "python"


@numba_missing
def test_auto_falls_back_to_python_split_when_numba_cannot_compile(monkeypatch):
    eqs, values = _bridge()

    def refuse(spec, which="rhs"):
        raise CompileError("numba cannot compile (test)")

    monkeypatch.setenv(jit.ENV, "numba")
    monkeypatch.setattr(jit, "_compile", refuse)
    drive = {"P_s": 1e7}
    m = compile(eqs, values, sparse=True)
    assert m.backend == "numba"
    with pytest.warns(RuntimeWarning, match="with the Python right-hand side"):
        got = simulate(m, 1e-3, x0=list(BRIDGE_X), inputs=drive, t_eval=11)
    assert m.backend == "python"
    want = simulate(compile(eqs, values, sparse=True, backend="python"), 1e-3,
                    x0=list(BRIDGE_X), inputs=drive, t_eval=11)
    for name in m.states:
        assert np.array_equal(got[name], want[name]), name
    with pytest.raises(CompileError, match="test"):  # asked for by name: no fallback
        simulate(compile(_line(2).formulate(), sparse=True, backend="numba"), 1e-3,
                 inputs={"P_s": 1.0})


def test_kernel_text_is_load_pruned():
    from lgraph.numerics.jit_split import prune_loads

    src = ("def f(t, x, u, P, K, W, F):\n    a = x[0]\n    b = x[1]\n    c = P[3]\n"
           "    F[0] = a*c\n    return 0\n\nY = 1\n")
    assert prune_loads(src) == ("def f(t, x, u, P, K, W, F):\n    a = x[0]\n    c = P[3]\n"
                                "    F[0] = a*c\n    return 0\n\nY = 1\n")


@numba_missing
def test_jacobians_do_not_share_their_pattern():
    # a caller's in-place edit of one returned Jacobian (scipy's eliminate_zeros drops the
    # explicit zero d(x1^2)/dx1 at x1 = 0) must not change the next ones, as with Python
    import sympy as sp

    from lgraph.equations.state_equations import State, StateEquations

    x0, x1, u0 = sp.symbols("x0 x1 u0")
    states = tuple(State(x, f"C{i}", "across", "electrical", "V") for i, x in enumerate((x0, x1)))
    eqs = StateEquations("shared", states, (-2 * x0 + x1**2, -x1 + u0), (u0,), {}, (), (), ())
    want = np.array([[-2.0, 4.0], [0.0, -1.0]])
    for backend in ("python", "numba"):
        m = compile(eqs, sparse=True, backend=backend)
        _, jac = m.new_run().ode_functions(InputSet(m, {"u0": 1.0}))
        J = jac(0.0, np.array([1.0, 0.0]))
        J.eliminate_zeros()
        np.testing.assert_array_equal(jac(0.0, np.array([1.0, 2.0])).toarray(), want)
        _, jac2 = m.new_run().ode_functions(InputSet(m, {"u0": 1.0}))
        np.testing.assert_array_equal(jac2(0.0, np.array([1.0, 2.0])).toarray(), want, backend)
