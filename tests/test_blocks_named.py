"""Closed loops keep block outputs as named intermediates; the disk cache of generated code;
compile errors that name the block; compile options of ClosedLoop."""

import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.blocks import PD, Constant, Diagram, Step, SymbolicBlock, UserBlock
from lgraph.numerics import CompileError
from lgraph.numerics import compile as compile_eqs
from lgraph.numerics import loopcache as loop_cache

ROOT = Path(__file__).resolve().parent.parent


def msd():
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g.formulate()


def pd_loop():
    """A saturated PD on the position, through a nonlinear user block."""
    d = Diagram("pdsat")
    plant = d.plant(msd())
    pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
    sat = UserBlock("sat", inputs=["u"], outputs={"y": "Min(u_max, Max(-u_max, u + c*u**3))"})
    d.connect(Step("r", 1.0), pd["r"])
    d.connect(plant["x"], pd["y"])
    d.connect(pd, sat["u"])
    d.connect(sat, plant["F_in"])
    return d, {"m": 2.0, "b": 0.5, "k": 3.0, "k_p": 40.0, "k_d": 6.0, "u_max": 25.0, "c": 0.1}


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))


def test_block_outputs_are_named_and_equal_the_substituted_loop():
    d, vals = pd_loop()
    cl = d.build()
    named = cl.named_equations
    assert [x.name for x in named.definitions] == ["r.y", "pd.u", "sat.y"]
    assert named.definition("sat.y").element == "sat"
    # the plant sees the symbol, not a copy of the controller
    assert sp.Symbol("sat.y") in named.derivative("v_M").free_symbols
    # the substituted form (sympy's own expand) is the one ClosedLoop.equations gives
    full = named.expand()
    rng = np.random.default_rng(3)
    syms = [*full.state_symbols, *full.parameters, full.time]
    for _ in range(20):
        at = {s: rng.uniform(-2, 2) for s in syms}
        for a, b in zip(full.rhs, cl.equations.rhs, strict=True):
            assert float(a.xreplace(at)) == pytest.approx(float(b.xreplace(at)), rel=1e-12)
    # the compiled loop (outputs as one-step algebraic blocks) against the substituted one
    model = cl.compile(vals, backend="python").model
    ref = compile_eqs(cl.equations, vals, backend="python")
    for _ in range(20):
        x = rng.uniform(-2, 2, size=model.n_states)
        t = rng.uniform(-0.5, 1.0)
        assert np.allclose(model.rhs(t, x), ref.rhs(t, x), rtol=1e-12, atol=1e-12)
        assert np.allclose(model.jacobian(t, x), ref.jacobian(t, x), rtol=1e-9, atol=1e-9)
    res = cl.simulate(2.0, parameters=vals, backend="python", rtol=1e-9, atol=1e-11)
    # block outputs are in the results by name, and sat.y is the saturation of pd.u
    u = res["pd.u"]
    assert np.allclose(res["sat.y"], np.clip(u + 0.1 * u**3, -25, 25), atol=1e-9)
    assert abs(res["x"][-1] - 40 / 43) < 0.05  # k_p/(k + k_p), settling


def test_servo_force_loop_is_the_substituted_loop_at_random_points():
    """The linearising force controller on the constrained servo: the compiled closed loop
    (controller computed once) equals the plant with the law substituted into i_sv."""
    from lgraph.blocks import linearizing_controller
    from lgraph.systems.servo import ServoParameters, symbolic_equations

    def values(eqs):
        names = {q.name for q in eqs.parameters}
        return {k: v for k, v in ServoParameters().symbol_values().items() if k in names}

    view = symbolic_equations("servo-constrained", ideal_supply=True)
    d = Diagram("force")
    plant = d.plant(symbolic_equations("servo-constrained"))
    c = linearizing_controller("mbfc", view, output="A_1*P_1 - A_2*P_2", input="i_sv",
                               gain="K_F", u_max="i_N", assumptions={"G_in": 0},
                               parameters={**values(view), "K_F": 100.0}, measure=plant)
    d.connect(Constant("Ps", "P_sup")["y"], plant["P_s"], c["P_s"])
    d.connect(Step("Fd", 2000.0)["y"], c["y_d"])
    d.connect(c, plant["i_sv"])
    cl = d.build()
    vals = {**values(plant.equations), "P_sup": 2.1e7}
    model = cl.compile(vals, backend="python").model
    # the reference: i_sv = the law evaluated by sympy, substituted into the open-loop plant
    open_loop = compile_eqs(plant.equations, values(plant.equations), backend="python")
    law = cl.equations.output("mbfc.u")
    names = list(model.states)
    p = ServoParameters()
    rng = np.random.default_rng(5)
    for _ in range(8):
        x = {"P_CL1": p.P_s * rng.uniform(0.9, 1.0), "Q_L1": rng.uniform(-1e-4, 1e-4),
             "Q_L2": rng.uniform(-1e-4, 1e-4), "P_CL2": p.P_s * rng.uniform(0, 0.1),
             "P_1": p.P_s * rng.uniform(0.2, 0.8), "P_2": p.P_s * rng.uniform(0.2, 0.8),
             "v_p": rng.uniform(-0.05, 0.05), "F_Ks": rng.uniform(0, 4e3),
             "x_p": p.x_0 + rng.uniform(-0.01, 0.01)}
        t = rng.uniform(0.0, 0.1)
        at = {sp.Symbol(k): v for k, v in {**vals, **x}.items()}
        at[lgraph.t] = t
        i = float(law.xreplace(at))
        vec = [x[n] for n in names]
        want = open_loop.rhs(t, vec, {"i_sv": i, "P_s": 2.1e7})
        assert np.allclose(model.rhs(t, vec), want, rtol=1e-9, atol=1e-6)


CHILD = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {tests!r})
    from test_blocks_named import pd_loop
    d, vals = pd_loop()
    cl = d.build()
    m = cl.compile(vals, backend="python")
    print(json.dumps({{"cached": m.cached, "rhs": list(m.model.rhs(0.3, [0.1, -0.2, 0.3])),
                      "source": m.model.source}}))
""")


def run_child(env_dir):
    env = dict(os.environ, LGRAPH_CACHE_DIR=str(env_dir), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", CHILD.format(tests=str(ROOT / "tests"))],
                         env=env, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_second_process_hits_the_cache_and_gives_identical_results(tmp_path):
    first, second = run_child(tmp_path), run_child(tmp_path)
    assert not first["cached"] and second["cached"]
    assert first["rhs"] == second["rhs"] and first["source"] == second["source"]
    folder = tmp_path / "closedloop"
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    files = list(folder.glob("*.pickle"))
    assert len(files) == 1 and stat.S_IMODE(files[0].stat().st_mode) == 0o600
    # a file others may write is never unpickled: compiled afresh (and replaced)
    files[0].chmod(0o666)
    third = run_child(tmp_path)
    assert not third["cached"] and third["rhs"] == first["rhs"]
    assert stat.S_IMODE(files[0].stat().st_mode) == 0o600


def test_cache_key_follows_the_content():
    eqs = pd_loop()[0].build().numeric_equations
    k = loop_cache.key(eqs, regularize=True, transition=1e3)
    assert k == loop_cache.key(pd_loop()[0].build().numeric_equations, regularize=True,
                               transition=1e3)
    assert k != loop_cache.key(eqs, regularize=True, transition=2e3)
    changed = eqs.subs({"c": sp.Rational(1, 5)})
    assert k != loop_cache.key(changed, regularize=True, transition=1e3)


def test_comparison_of_a_piecewise_compiles():
    """sympy turns ``Piecewise(...) > 0.5`` into ITE(...), which once failed to compile
    naming a generated temporary."""
    d = Diagram("pw")
    plant = d.plant(msd())
    law = UserBlock("law", inputs=["x"],
                    outputs={"F": "Piecewise((-a, Piecewise((x, x > 0), (-x, True)) > 0.5), "
                                  "(-b*x, True))"})
    d.connect(plant["x"], law["x"])
    d.connect(law, plant["F_in"])
    cl = d.build()
    vals = {"m": 1.0, "b": 1.0, "k": 1.0, "a": 3.0}
    m = cl.compile(vals, backend="python").model
    for x, want in ((0.7, -3.0), (-0.7, -3.0), (0.2, -0.2), (-0.3, 0.3)):
        assert m.evaluate(0.0, [0.0, 0.0, x])["law.F"] == pytest.approx(want)


class Zeta(SymbolicBlock):
    def __init__(self, name):
        super().__init__(name, inputs=["u"], outputs=["y"])
        self.set_output("y", sp.zeta(self.input_symbols("u")[0]))


def test_compile_error_names_the_block_and_its_expression():
    d = Diagram("bad")
    plant = d.plant(msd())
    d.connect(plant["x"], Zeta("zb")["u"])
    d.connect("zb.y", plant["F_in"])
    cl = d.build()
    with pytest.raises(CompileError, match=r"block 'zb', output y = zeta\(zb\.u\)"):
        cl.compile({"m": 1.0, "b": 1.0, "k": 1.0}, cache=False)


def test_compile_and_simulate_take_the_options_of_numerics_compile():
    d, vals = pd_loop()
    cl = d.build()
    assert cl.compile(vals, backend="python").model.backend == "python"
    with pytest.raises(lgraph.numerics.ParameterError, match="transition"):
        cl.compile(vals, transition=-1.0)
    a = cl.simulate(0.5, parameters=vals, backend="python", regularize=False, t_eval=11)
    b = cl.compile(vals, backend="python", regularize=False).simulate(0.5, t_eval=11)
    assert np.array_equal(a["x"], b["x"])


def test_closed_loop_simulate_passes_first_step_and_jacobian_to_the_run():
    d, vals = pd_loop()
    cl = d.build()
    opts = dict(method="Radau", first_step=1e-4, jacobian=False, t_eval=11)
    a = cl.simulate(0.5, parameters=vals, backend="python", **opts)
    b = cl.compile(vals, backend="python").simulate(0.5, **opts)
    c = cl.compile(vals, backend="python").simulate(0.5, method="Radau", first_step=1e-4,
                                                   t_eval=11)
    assert np.array_equal(a["x"], b["x"])
    # a differenced Jacobian costs right-hand-side calls the analytic one does not
    assert a.solver.n_rhs > c.solver.n_rhs
