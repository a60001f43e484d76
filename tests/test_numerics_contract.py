"""What a compiled model promises beyond its numbers: it pickles (so process pools and
Dask workers can receive it), its generated code lives as long as its equations (no global
cache that grows), and it can be used by several runs at once.
"""

import dataclasses
import gc
import math
import pickle
import subprocess
import sys
import threading
import tracemalloc
import weakref

import numpy as np
import pytest
import sympy as sp
from sympy.core.cache import clear_cache

import lgraph
from lgraph.expressions.functions import signed_sqrt
from lgraph.numerics import compile, simulate

numba_missing = pytest.mark.skipif(
    not lgraph.numerics.jit.available(), reason="numba (optional extra 'fast') not installed"
)

VALUES = {"G1": 2e-8, "G2": 1e-8, "C_a": 1e-12, "R": 1e11}


def orifice_pair():
    """Two orifices in series (the node between them has no capacitance, so its pressure is
    an algebraic unknown solved by Newton) filling a chamber that leaks to tank."""
    g = lgraph.LinearGraph("orifice pair")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "v"), admittance=sp.Symbol("G1") * signed_sqrt(
        lgraph.across))
    g.add_D("O2", "hydraulic", ("v", "a"), admittance=sp.Symbol("G2") * signed_sqrt(
        lgraph.across))
    g.add_A("Ca", "hydraulic", ("a", "ground"), "C_a")
    g.add_D("leak", "hydraulic", ("a", "ground"), "R")
    return g


def run(model):
    res = simulate(model, 2e-3, x0=[1e5], inputs={"P_s": lambda t: 1e6 * (1 + 0.5 * math.sin(
        4e3 * t))}, t_eval=201, rtol=1e-9, atol=1e-6)
    return {k: np.asarray(res[k]) for k in ("P_Ca", "P_O1", "Q_O2")}


_CHILD = """
import pickle, sys, math
import numpy as np
from lgraph.numerics import simulate
model = pickle.loads(sys.stdin.buffer.read())
res = simulate(model, 2e-3, x0=[1e5], inputs={"P_s": lambda t: 1e6 * (1 + 0.5 * math.sin(
    4e3 * t))}, t_eval=201, rtol=1e-9, atol=1e-6)
out = {k: np.asarray(res[k]) for k in ("P_Ca", "P_O1", "Q_O2")}
sys.stdout.buffer.write(pickle.dumps((model.backend, model.parameters, out)))
"""


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["python", pytest.param("numba", marks=numba_missing)])
def test_pickled_model_simulates_identically_in_another_process(backend):
    eqs = orifice_pair().formulate()
    assert len(eqs.algebraic) == 1  # the middle node is solved by Newton
    model = compile(eqs, VALUES, backend=backend).with_parameters(G2=1.5e-8)
    here = run(model)
    blob = pickle.dumps(model)
    again = pickle.loads(blob)  # same process: a working, independent model
    assert again.parameters == model.parameters and again.backend == backend
    for k, v in run(again).items():
        np.testing.assert_array_equal(v, here[k])
    done = subprocess.run([sys.executable, "-c", _CHILD], input=blob, capture_output=True,
                          check=False, timeout=300)
    assert done.returncode == 0, done.stderr.decode()
    child_backend, child_values, there = pickle.loads(done.stdout)
    assert child_backend == backend and child_values == model.parameters
    for k, v in here.items():
        np.testing.assert_allclose(there[k], v, rtol=1e-12, atol=0)
    assert np.ptp(here["P_Ca"]) > 1e4  # the run is not trivial


def rc_equations():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g.formulate()


@pytest.mark.slow
def test_compiled_code_lives_as_long_as_its_equations():
    eqs = rc_equations()
    first = compile(eqs, {"R": 1.0, "C": 2.0})
    # the same equations compile once; other parameter values share the code
    assert compile(eqs, {"R": 3.0, "C": 4.0})._spec is first._spec
    assert compile(eqs, {"R": 1.0, "C": 2.0}, transition=5.0)._spec is not first._spec
    # the cache is not part of the equations' value: they pickle without code
    clone = pickle.loads(pickle.dumps(eqs))
    assert clone == eqs
    assert compile(clone, {"R": 1.0, "C": 2.0})._spec is not first._spec

    def compiles(n):
        refs = []
        for i in range(n):
            fresh = dataclasses.replace(eqs, name=f"RC {i}")
            model = compile(fresh, {"R": 1.0 + i, "C": 1.0})
            assert model.rhs(0.0, [1.0], {"V_s": 0.0})[0] == pytest.approx(-1.0 / (1.0 + i))
            refs.append(weakref.ref(model._spec))
        return refs

    compiles(20)  # warm-up: sympy's and lgraph's module-level caches fill once
    clear_cache()  # sympy's own caches (bounded, not lgraph's) are emptied before counting
    gc.collect()
    before = len(gc.get_objects())
    refs = compiles(1000)
    clear_cache()
    gc.collect()
    # every spec (generated sources, code objects, symbols) freed with its equations
    assert sum(r() is not None for r in refs) == 0
    del refs
    gc.collect()
    # and nothing else accumulates: not one object per 20 compiles (a model kept alive
    # holds more than a hundred)
    assert len(gc.get_objects()) - before < 50
    keep = rc_equations()
    model = compile(keep, {"R": 1.0, "C": 1.0})
    spec = weakref.ref(model._spec)
    del model
    gc.collect()
    assert spec() is not None  # while the equations live, their code stays compiled
    del keep
    gc.collect()
    assert spec() is None


@pytest.mark.slow
def test_compiling_fresh_equations_keeps_memory_flat():
    """Memory traced by tracemalloc after 50 and after 200 compiles of fresh equations (each
    compiled, evaluated and dropped) differs by less than 1% of one kept model per compile."""
    eqs = rc_equations()

    def one(i):
        model = compile(dataclasses.replace(eqs, name=f"RC {i}"), {"R": 1.0 + i, "C": 1.0})
        model.rhs(0.0, [1.0], {"V_s": 0.0})
        return model

    for i in range(30):  # module-level caches fill once
        one(i)
    tracemalloc.start()
    try:
        def traced() -> int:
            clear_cache()  # sympy's own bounded caches
            gc.collect()
            return tracemalloc.get_traced_memory()[0]

        base = traced()
        kept = [one(i) for i in range(5)]
        per_model = (traced() - base) / len(kept)
        del kept
        for i in range(50):
            one(i)
        m1 = traced()
        for i in range(150):
            one(i)
        growth = (traced() - m1) / 150
    finally:
        tracemalloc.stop()
    assert per_model > 10_000  # the measure sees a model (generated code, namespaces)
    assert growth < 0.01 * per_model, (growth, per_model)


@pytest.mark.parametrize("backend", ["python", pytest.param("numba", marks=numba_missing)])
@pytest.mark.parametrize("method", [None, "BDF"])
def test_zero_state_model_simulates_against_closed_form(backend, method):
    """A supply through two orifices in series, and a resistive divider beside them: no
    energy storage, so no states; the orifices' middle node is an algebraic unknown.
    Closed form: equal flows G1 sqrt(P_s - P_v) = G2 sqrt(P_v) give
    P_v = P_s G1^2 / (G1^2 + G2^2); the divider gives V_b = P_s R2 / (R1 + R2)."""
    g = lgraph.LinearGraph("no storage")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "v"), admittance=sp.Symbol("G1") * signed_sqrt(
        lgraph.across))
    g.add_D("O2", "hydraulic", ("v", "ground"), admittance=sp.Symbol("G2") * signed_sqrt(
        lgraph.across))
    g.add_across_source("Vs", "electrical", ("e", "ground"), "V_s")
    g.add_D("R1", "electrical", ("e", "b"), "R_1")
    g.add_D("R2", "electrical", ("b", "ground"), "R_2")
    eqs = g.formulate()
    assert eqs.states == () and len(eqs.algebraic) == 1
    G1, G2, R1, R2 = 3e-8, 2e-8, 1e3, 3e3
    model = compile(eqs, {"G1": G1, "G2": G2, "R_1": R1, "R_2": R2}, backend=backend)
    assert model.n_states == 0

    def p_s(t):
        return 2e6 + 1e6 * math.sin(40 * t)  # stays far above the laminar band (1e3 Pa)

    t = np.linspace(0.1, 0.5, 41)
    res = simulate(model, (0.1, 0.5), inputs={"P_s": p_s, "V_s": lambda t: 5 * t},
                   t_eval=t, method=method)
    np.testing.assert_array_equal(res.t, t)
    ps = np.array([p_s(v) for v in t])
    pv = ps * G1**2 / (G1**2 + G2**2)
    np.testing.assert_allclose(res["P_O2"], pv, rtol=1e-10)
    np.testing.assert_allclose(res["P_O1"], ps - pv, rtol=1e-10)
    np.testing.assert_allclose(res["Q_O1"], G2 * np.sqrt(pv), rtol=1e-10)
    np.testing.assert_allclose(res["Q_O2"], res["Q_O1"], rtol=1e-12)
    np.testing.assert_allclose(res["V_R2"], 5 * t * R2 / (R1 + R2), rtol=1e-12)
    assert res.solver.success and res.solver.n_rhs == 0
    # an explicit empty initial state, or "steady" (the operating point is the inputs'), is
    # accepted and changes nothing
    for x0 in ([], {}, "steady"):
        again = simulate(model, (0.1, 0.5), x0=x0, inputs={"P_s": p_s, "V_s": lambda t: 5 * t},
                         t_eval=t, method=method)
        np.testing.assert_array_equal(again["P_O2"], res["P_O2"])


CUBIC = {"G1": 2e-8, "G3": 1e-11, "P_0": 1e5, "C_a": 1e-12, "R": 1e11}


def orifice_and_cubic():
    """An orifice in series with a cubic conductance (no closed form: the middle node's
    pressure is found by warm-started Newton in the right-hand side) filling a chamber."""
    g = lgraph.LinearGraph("orifice and cubic")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "v"), admittance=sp.Symbol("G1") * signed_sqrt(
        lgraph.across))
    g.add_D("N", "hydraulic", ("v", "a"), admittance="G3*(across + across**3/P_0**2)")
    g.add_A("Ca", "hydraulic", ("a", "ground"), "C_a")
    g.add_D("leak", "hydraulic", ("a", "ground"), "R")
    return g


def run_cubic(model):
    # long enough (thousands of steps) for concurrent runs to interleave many times
    res = simulate(model, 5e-2, x0=[1e5], inputs={"P_s": lambda t: 1e6 * (1 + 0.5 * math.sin(
        4e3 * t))}, t_eval=2001, rtol=1e-10, atol=1e-6)
    return {k: np.asarray(res[k]) for k in ("P_Ca", "P_O1", "Q_N")}


@pytest.mark.parametrize("case", ["cubic", "bridge"])
@pytest.mark.parametrize("backend", ["python", pytest.param("numba", marks=numba_missing)])
def test_two_threads_simulating_one_model_give_the_serial_results(backend, case):
    if case == "cubic":
        model = compile(orifice_and_cubic().formulate(), CUBIC, backend=backend)
        assert "_two_root" not in model.source  # Newton, started from the last solution
        run = run_cubic
    else:  # two algebraic loops: a closed-form-started node and a Newton node
        model = compile(orifice_bridge().formulate(), BRIDGE, backend=backend)
        assert len(model.equations.algebraic) == 2
        run = run_bridge
    other = model.with_parameters(G3=2e-11)
    serial = [run(model), run(other)]
    results: dict = {}
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible: runs interleave
    try:
        threads = [threading.Thread(target=lambda i=i, m=m: results.__setitem__(i, run(m)))
                   for i, m in enumerate([model, model, other, model])]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    finally:
        sys.setswitchinterval(old)
    assert sorted(results) == [0, 1, 2, 3]
    for i, expected in enumerate([serial[0], serial[0], serial[1], serial[0]]):
        for k, v in expected.items():
            np.testing.assert_array_equal(results[i][k], v, err_msg=f"run {i}, {k}")
    state = model.states[-1]
    assert not np.array_equal(serial[0][state], serial[1][state])


# ---------------------------------------------------------------------------- the contract
def _private_names() -> set[str]:
    """Private attributes and methods of NumericModel (its base ModelLayout too) and Run (from
    their source)."""
    import ast
    from pathlib import Path

    import lgraph.numerics.model as model_mod
    import lgraph.numerics.model_layout as layout_mod
    import lgraph.numerics.run as run_mod

    names: set[str] = set()
    for mod, cls in ((model_mod, "NumericModel"), (layout_mod, "ModelLayout"), (run_mod, "Run")):
        tree = ast.parse(Path(mod.__file__).read_text())
        (node,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls]
        for n in ast.walk(node):
            if isinstance(n, ast.FunctionDef) and n.name.startswith("_") and not (
                    n.name.startswith("__") and n.name.endswith("__")):
                names.add(n.name)
            if (isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                    and n.value.id == "self" and n.attr.startswith("_")
                    and not n.attr.startswith("__")):
                names.add(n.attr)
    return names


def test_nothing_outside_the_model_reads_its_private_fields():
    """Every capability of a compiled model has a public name (the numbered contract in
    NumericModel's docstring); lgraph uses only those: no ``<expr>._spec``, ``._ns``,
    ``._rhs`` ... on anything but ``self`` outside the files that define the classes."""
    import ast
    from pathlib import Path

    private = _private_names()
    assert {"_spec", "_ns", "_P", "_K", "_own", "_fns", "_solver"} <= private
    root = Path(lgraph.__file__).parent
    owners = {root / "numerics" / f for f in ("model.py", "model_layout.py", "run.py")}
    hits = []
    for path in sorted(root.rglob("*.py")):
        if path in owners:
            continue
        for n in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(n, ast.Attribute) and n.attr in private and not (
                    isinstance(n.value, ast.Name) and n.value.id in ("self", "cls")):
                hits.append(f"{path.relative_to(root)}:{n.lineno}: .{n.attr}")
            if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
                    and n.func.id in ("getattr", "setattr", "hasattr") and len(n.args) >= 2
                    and isinstance(n.args[1], ast.Constant) and n.args[1].value in private):
                hits.append(f"{path.relative_to(root)}:{n.lineno}: {n.func.id} "
                            f"{n.args[1].value!r}")
    assert not hits, "private fields of NumericModel/Run read outside them:\n" + "\n".join(hits)
    # and the contract names them all
    doc = lgraph.numerics.NumericModel.__doc__
    for name in ("rhs", "jacobian", "derivative_matrix", "algebraic_values",
                 "algebraic_on_grid", "outputs_on_grid", "parameter_vector",
                 "derived_constants", "with_parameters", "new_run", "ode_functions",
                 "compiled_rhs", "input_derivative_of", "run_constraints", "math_error"):
        assert name in doc, name
        assert hasattr(lgraph.numerics.NumericModel, name), name


def test_generated_code_keeps_no_run_state():
    """The warm starts are the argument W of every block-solving function, in both flavours;
    the generated module has no mutable globals for them."""
    model = compile(orifice_and_cubic().formulate(), CUBIC, backend="python")
    for src in (model.source, model._spec.jit_source):
        for old in ("_Z[", "_ZT[", "_ZS[", "_ZH["):
            assert old not in src
        assert "W[" in src
    assert "def rhs(t, x, u, W):" in model.source
    assert "def rhs(t, x, u, P, K, W, F):" in model._spec.jit_source


@pytest.mark.parametrize("backend", ["python", pytest.param("numba", marks=numba_missing)])
def test_interleaved_runs_of_one_model_are_independent(backend):
    """Two runs of one model driven alternately (no threads: deterministic) give exactly what
    each gives alone; the model's own direct calls do not disturb them either."""
    from lgraph.numerics.signals import InputSet

    model = compile(orifice_and_cubic().formulate(), CUBIC, backend=backend)
    inp = InputSet(model, {"P_s": lambda t: 1e6 * (1 + 0.5 * math.sin(4e3 * t))})
    ts = np.linspace(0.0, 2e-3, 400)
    ya = np.array([1e5])
    yb = np.array([6e5])

    def alone(y0):
        fun, jac = model.new_run().ode_functions(inp)
        return [(np.asarray(fun(t, y0 * (1 + t)), dtype=float).copy(),
                 np.asarray(jac(t, y0 * (1 + t)), dtype=float).copy()) for t in ts]

    want_a, want_b = alone(ya), alone(yb)
    fa, ja = model.new_run().ode_functions(inp)
    fb, jb = model.new_run().ode_functions(inp)
    for k, t in enumerate(ts):
        got_a = (np.asarray(fa(t, ya * (1 + t)), dtype=float), np.asarray(ja(t, ya * (1 + t))))
        model.rhs(t, [3e5], {"P_s": 2e6})  # the model's own run, far away
        got_b = (np.asarray(fb(t, yb * (1 + t)), dtype=float), np.asarray(jb(t, yb * (1 + t))))
        for got, want in ((got_a, want_a[k]), (got_b, want_b[k])):
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])


BRIDGE = {"I_a": 2e8, "I_t": 1e8, "C_A": 1e-12, "C_B": 1.5e-12, "G1": 2e-8, "G2": 1.5e-8,
          "G4": 1e-8, "G3": 1e-11, "P_0": 1e6}


def orifice_bridge():
    """A bridge of four restrictions between a supply and a return line (inertances): the
    valve inlet and outlet have no capacitance, so their pressures are two algebraic blocks;
    one restriction has a cubic law (no closed-form root: warm-started Newton)."""
    g = lgraph.LinearGraph("orifice bridge")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_T("Ls", "hydraulic", ("s", "pin"), "I_a")
    for name, nodes in (("R1", ("pin", "a")), ("R2", ("pin", "b")), ("R4", ("a", "tout"))):
        g.add_D(name, "hydraulic", nodes, admittance=sp.Symbol("G" + name[1]) * signed_sqrt(
            lgraph.across))
    g.add_D("R3", "hydraulic", ("b", "tout"), admittance="G3*(across + across**3/P_0**2)")
    g.add_A("CA", "hydraulic", ("a", "ground"), "C_A")
    g.add_A("CB", "hydraulic", ("b", "ground"), "C_B")
    g.add_T("Lt", "hydraulic", ("tout", "ground"), "I_t")
    return g


def run_bridge(model):
    res = simulate(model, 2e-2, x0={"P_CA": 2e6, "P_CB": 1e6}, inputs={
        "P_s": lambda t: 5e6 * (1 + 0.5 * math.sin(2e3 * t))}, t_eval=1001, rtol=1e-9,
        atol=1e-9)
    return {k: np.asarray(res[k]) for k in res.states + res.algebraic}
