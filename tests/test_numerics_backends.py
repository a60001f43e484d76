"""The numba backend gives the Python backend's results, fallbacks and errors (issue 3).

The compiled right-hand side runs the same arithmetic as the generated Python code, so runs
agree to rounding; a call that needs the bracketing fallback or meets a non-finite value is
handed to Python, so those behave exactly as with ``backend="python"``.
"""

import math

import numpy as np
import pytest
from test_numerics_nonlinear import BRIDGE, bridge_graph

import lgraph
from lgraph.numerics import CompileError, NonFiniteError, compile, simulate

numba_missing = pytest.mark.skipif(
    not lgraph.numerics.jit.available(), reason="numba (optional extra 'fast') not installed"
)

X0 = {"Q_L1": 2e-5, "Q_L2": 2e-5, "P_CA": 3.5e6, "P_CB": 3.5e6}


def i_of_t(t):
    return 0.6 * math.sin(2 * math.pi * 40 * t)


def run(model, **kw):
    return simulate(model, 0.03, x0=X0, inputs={"i_v": i_of_t}, t_eval=301, **kw)


@numba_missing
def test_bridge_same_results_with_both_backends():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    py = compile(eqs, BRIDGE, backend="python")
    nb = compile(eqs, BRIDGE, backend="numba")
    assert (py.backend, nb.backend) == ("python", "numba")
    a, b = run(py), run(nb)
    assert a.solver.n_steps == b.solver.n_steps
    for name in (*py.states, *py.algebraic, "Q_O1", "Q_O3"):
        scale = np.max(np.abs(a[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * scale, name
    # an implicit solve_ivp method (the Jacobian stays in Python, warm starts are shared)
    c, d = run(py, method="Radau", rtol=1e-8), run(nb, method="Radau", rtol=1e-8)
    assert np.max(np.abs(c["P_CA"] - d["P_CA"])) <= 1e-9 * np.max(np.abs(c["P_CA"]))


@numba_missing
def test_parameters_change_without_recompiling():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    nb = compile(eqs, BRIDGE, backend="numba")
    run(nb)
    fn = nb._spec.cache["jit_rhs"]
    stiffer = nb.with_parameters(K=2e-7)
    assert stiffer.backend == "numba"
    got = run(stiffer)
    assert stiffer._spec.cache["jit_rhs"] is fn
    want = run(compile(eqs, BRIDGE, backend="python").with_parameters(K=2e-7))
    assert np.allclose(got["P_CA"], want["P_CA"], rtol=1e-12, atol=0.0)
    assert not np.allclose(got["P_CA"], run(nb)["P_CA"], rtol=1e-6)


def three_orifice_node():
    """One node feeding three chambers through orifices: a scalar block without closed form."""
    g = lgraph.LinearGraph("three")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("L", "hydraulic", ("s", "v"), "L")
    for k, node in enumerate(("a", "b", "c")):
        g.add_D(f"O{k}", "hydraulic", ("v", node), admittance=f"G{k}*signed_sqrt(across)")
        g.add_A(f"C{k}", "hydraulic", (node, "ground"), "C")
        g.add_D(f"R{k}", "hydraulic", (node, "ground"), "R")
    p = {"P_s": 1e6, "L": 1e6, "G0": 1e-8, "G1": 2e-8, "G2": 0.5e-8, "C": 1e-12, "R": 1e11}
    return g.formulate(parameters=p), p


@numba_missing
def test_fallback_solves_are_handed_to_python():
    eqs, p = three_orifice_node()
    z = eqs.algebraic[0].unknowns[0].name
    results = {}
    for backend in ("python", "numba"):
        m = compile(eqs, p, backend=backend, algebraic_guess={z: 1e15})  # Newton cannot start
        res = simulate(m, 0.005, x0={"Q_L": 1e-6}, t_eval=51)
        assert m.fallback_calls >= 1, backend
        results[backend] = res
    for name in ("Q_L", "P_C0", "P_C1", "P_C2", z):
        a, b = results["python"][name], results["numba"][name]
        assert np.allclose(a, b, rtol=1e-12, atol=1e-300), name


@numba_missing
def test_non_finite_values_raise_the_same_error():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    errors = {}
    for backend in ("python", "numba"):
        m = compile(eqs, BRIDGE, backend=backend)
        with pytest.raises(NonFiniteError) as info:
            simulate(m, 0.01, x0=X0, inputs={"i_v": lambda t: math.inf if t > 0.004 else 0.1})
        errors[backend] = info.value
    assert errors["python"].time == errors["numba"].time
    assert str(errors["python"]) == str(errors["numba"])


def test_backend_choice_and_messages(monkeypatch):
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    jit = lgraph.numerics.jit
    monkeypatch.setenv(jit.ENV, "python")
    assert compile(eqs, BRIDGE).backend == "python"  # "auto" follows the variable
    monkeypatch.setenv(jit.ENV, "fortran")
    with pytest.raises(CompileError, match="LGRAPH_BACKEND='fortran'"):
        compile(eqs, BRIDGE)
    monkeypatch.delenv(jit.ENV)
    assert compile(eqs, BRIDGE).backend == ("numba" if jit.available() else "python")
    with pytest.raises(lgraph.numerics.ParameterError, match="backend 'C'"):
        compile(eqs, BRIDGE, backend="C")
    monkeypatch.setattr(jit, "available", lambda: False)
    with pytest.raises(CompileError, match=r"pip install 'lgraph\[fast\]'"):
        compile(eqs, BRIDGE, backend="numba")
    assert compile(eqs, BRIDGE).backend == "python"
