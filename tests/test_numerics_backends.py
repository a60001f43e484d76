"""The numba backend gives the Python backend's results, fallbacks and errors (issue 3).

The compiled right-hand side runs the same arithmetic as the generated Python code, so runs
agree to rounding; a call that needs the bracketing fallback or meets a non-finite value is
handed to Python, so those behave exactly as with ``backend="python"``.
"""

import math

import numpy as np
import pytest
from test_numerics_blocks import vector_block_equations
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
    assert compile(eqs, BRIDGE).backend == "python"  # by expected cost (see auto_backend)
    with pytest.raises(lgraph.numerics.ParameterError, match="backend 'C'"):
        compile(eqs, BRIDGE, backend="C")
    monkeypatch.setattr(jit, "available", lambda: False)
    with pytest.raises(CompileError, match=r"pip install 'lgraph-dynamics\[fast\]'"):
        compile(eqs, BRIDGE, backend="numba")
    assert compile(eqs, BRIDGE).backend == "python"


def same(a, b, names):
    for name in names:
        scale = np.max(np.abs(a[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * scale, name


@numba_missing
def test_two_unknown_blocks_compile_and_agree():
    eqs = vector_block_equations()
    runs = [simulate(compile(eqs, {"k": 0.1}, backend=b), 2.0, x0=[1.5, 0.0], rtol=1e-10,
                     atol=1e-12, t_eval=41) for b in ("python", "numba")]
    same(*runs, ("x", "y", "z1", "z2", "w"))


@numba_missing
def test_kink_start_with_exact_laws_goes_to_the_fallback_like_python():
    # the warm start 0 sits on the kink of exact square roots: an infinite Newton slope
    eqs, p = three_orifice_node()
    runs = []
    for backend in ("python", "numba"):
        m = compile(eqs, p, backend=backend, regularize=False)
        runs.append(simulate(m, 1e-3, x0={"Q_L": 1e-6}, t_eval=21))
    same(*runs, ("Q_L", "P_C0", "P_C1", "P_C2"))


@numba_missing
def test_numerical_jacobian_with_strided_states():
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    runs = [run(compile(eqs, BRIDGE, backend=b), method="BDF", jacobian=False)
            for b in ("python", "numba")]
    same(*runs, ("P_CA", "P_CB"))


def test_runs_with_parameters_are_reproducible():
    eqs, p = three_orifice_node()
    m = compile(eqs, p, backend="python")

    def go():
        return simulate(m, 0.005, x0={"Q_L": 1e-6}, t_eval=51, parameters={"G0": 2e-8})

    a = go()
    simulate(m, 0.005, x0={"Q_L": 3e-6}, t_eval=51)
    b = go()
    assert a.solver.n_steps == b.solver.n_steps
    assert np.array_equal(a["P_C0"], b["P_C0"])


@numba_missing
def test_generated_modules_load_safely_from_threads(tmp_path, monkeypatch):
    import threading

    jit = lgraph.numerics.jit
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path))
    src = "def rhs(t, x, u, P, K, W, F):\n    return 0\n"
    got, errors = [], []

    def load():
        try:
            module, in_file = jit._load(src, "t")
            got.append((hasattr(module, "rhs"), in_file))
        except Exception as exc:  # collected, asserted below
            errors.append(exc)

    threads = [threading.Thread(target=load) for _ in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert got == [(True, True)] * 8
    assert len(list((tmp_path / "numba").glob("*.py"))) == 1
    assert not list((tmp_path / "numba").glob("*.tmp"))


def _one_state(rhs, block=None, inputs=()):
    """x' = rhs (sympy, in x, z, u, k), with an optional scalar block 0 = block(z)."""
    import sympy as sp

    from lgraph.equations.state_equations import AlgebraicBlock, State, StateEquations

    x, z, k = sp.symbols("x z k")
    blocks = (AlgebraicBlock((z,), (block,), ("e",)),) if block is not None else ()
    return StateEquations("one", (State(x, "C", "across", "electrical", "V"),), (rhs,),
                          tuple(inputs), {}, (k,), blocks, ())


@numba_missing
def test_integer_powers_round_alike():
    import sympy as sp

    from lgraph.numerics.signals import InputSet

    x, z, k = sp.symbols("x z k")
    eqs = _one_state(sp.cos(3 * x) - z**4 - x - (x + 1) ** 7 / 10, z + k * z**5 - x)
    funs = []
    for b in ("python", "numba"):
        m = compile(eqs, {"k": 0.3}, backend=b)
        funs.append(m.ode_functions(InputSet(m, {}))[0])
    rng = np.random.default_rng(4)
    for v in rng.uniform(-3.0, 3.0, 2000):
        y = np.array([v])
        assert np.asarray(funs[0](0.0, y))[0] == np.asarray(funs[1](0.0, y))[0], v


@numba_missing
def test_floor_of_a_huge_input_and_errors_hidden_by_later_arithmetic():
    import sympy as sp

    x, u = sp.symbols("x u")
    eqs = _one_state(-x + sp.floor(u) * 1e-300, inputs=(u,))
    got = [simulate(compile(eqs, {"k": 1.0}, backend=b, ignore_unknown=True), 1.0, x0=[0.0],
                    inputs={"u": 1e300}, t_eval=5)["x"] for b in ("python", "numba")]
    assert np.array_equal(*got) and got[0][-1] == pytest.approx(1 - math.exp(-1), rel=1e-6)
    # sqrt of a negative state under Min (and a log under Heaviside): Python raises, so must
    # the compiled code, although Min and Heaviside would turn NaN into a finite number
    for expr in (-1 + 1e-9 * sp.Min(sp.sqrt(x), 0.5), -1 + 1e-9 * sp.Heaviside(sp.log(x))):
        errors = []
        for backend in ("python", "numba"):
            m = compile(_one_state(expr), {"k": 1.0}, backend=backend, ignore_unknown=True)
            with pytest.raises(NonFiniteError) as info:
                simulate(m, 2.0, x0=[1.0])
            errors.append(info.value)
        assert errors[0].time == errors[1].time
        assert str(errors[0]) == str(errors[1])


@numba_missing
def test_auto_falls_back_to_python_when_numba_cannot_compile(monkeypatch):
    jit = lgraph.numerics.jit
    eqs = bridge_graph().formulate(parameters=BRIDGE)

    def refuse(spec):
        raise CompileError("numba cannot compile (test)")

    monkeypatch.setenv(jit.ENV, "numba")  # "auto" means numba here
    monkeypatch.setattr(jit, "_compile", refuse)
    m = compile(eqs, BRIDGE, backend="auto")
    with pytest.warns(RuntimeWarning, match="with the Python right-hand side"):
        got = run(m)
    assert m.backend == "python"
    want = run(compile(eqs, BRIDGE, backend="python"))
    for name in ("P_CA", "P_O1", "P_O4"):
        assert np.array_equal(got[name], want[name]), name
    with pytest.raises(CompileError, match="test"):  # asked for by name: no fallback
        run(compile(bridge_graph().formulate(parameters=BRIDGE), BRIDGE, backend="numba"))


def test_auto_is_python_unless_told_otherwise(monkeypatch):
    """A single run never repays numba's import and compilation (see auto_backend)."""
    jit = lgraph.numerics.jit
    monkeypatch.delenv(jit.ENV, raising=False)
    assert jit.auto_backend() == "python"
    eqs = bridge_graph().formulate(parameters=BRIDGE)
    assert compile(eqs, BRIDGE).backend == "python"
    monkeypatch.setenv(jit.ENV, "numba")
    assert jit.auto_backend() == "numba"


@numba_missing
@pytest.mark.parametrize("case", ["bridge", "two-unknown blocks"])
def test_compiled_jacobian_equals_the_python_one(case):
    """The numba Jacobian (the integrators' ``jac``) is the generated Python Jacobian to
    rounding at random points, implicit derivatives of one- and two-unknown blocks included,
    and agrees with central differences of the right-hand side."""
    if case == "bridge":
        eqs, values = bridge_graph().formulate(parameters=BRIDGE), BRIDGE
        x = np.array([X0[s] for s in ("Q_L1", "Q_L2", "P_CA", "P_CB")])
        scale, inputs = np.abs(x), {"i_v": i_of_t}
    else:
        eqs, values = vector_block_equations(), {"k": 0.1}
        x, scale, inputs = np.array([1.5, 0.0]), np.array([1.0, 1.0]), None
    nb = compile(eqs, values, backend="numba")
    py = compile(eqs, values, backend="python")
    assert nb.compiled_jac() is not None
    from lgraph.numerics.signals import InputSet

    rng = np.random.default_rng(7)
    for _ in range(5):
        y = x + scale * rng.uniform(-0.3, 0.3, size=x.size)
        t = float(rng.uniform(0.0, 0.02))
        inp = InputSet(nb, inputs) if inputs else InputSet(nb, {})
        _, jac_nb = nb.new_run().ode_functions(inp)
        _, jac_py = py.new_run().ode_functions(InputSet(py, inputs or {}))
        a, b = np.asarray(jac_nb(t, y)), np.asarray(jac_py(t, y), dtype=float)
        assert a.shape == b.shape == (x.size, x.size)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b))), case
        fun, _ = py.new_run().ode_functions(InputSet(py, inputs or {}))
        h = 1e-6 * scale
        num = np.column_stack([(np.asarray(fun(t, y + h[j] * e)) -
                                np.asarray(fun(t, y - h[j] * e))) / (2 * h[j])
                               for j, e in enumerate(np.eye(x.size))])
        assert np.allclose(a, num, rtol=1e-4, atol=1e-6 * np.max(np.abs(a))), case
