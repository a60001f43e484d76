"""The CVODE engine: ``simulate(..., engine="cvode")``, the model's C flavour and SUNDIALS
CVODE compiled into one library (:mod:`lgraph.numerics.cvode`).

Checked as the numbalsoda engine is (``tests/test_compiled_engine.py``): against analytic
solutions (an RC step with a breakpoint, a PD loop's step response, whose controller puts
time into the C kernel), against today's path at tight tolerances (a gallery netlist under a
sine, the servo open loop, the Fig. 6b closed loops, a discrete controller segment-wise),
a range left refused at the analytic crossing with today's report and no odeint call, a
failing run reported as today's path reports it, and what the engine cannot take goes to
today's path with a note. Then what is CVODE's own: a Python-backend model (no numba),
the analytic Jacobian used (and ``jacobian=False`` differenced), ``max_step`` and
``first_step`` honoured, the step counts reported, and a cached library whose bytes were
changed is never loaded.
"""

import math

import numpy as np
import pytest
from engine_cases import (
    EXAMPLES,
    TIGHT,
    assert_failure_reported_as_today,
    assert_range_left_as_today,
    assert_runs_follow_their_inputs,
    assert_same_run,
    capacitor_voltage,
    fig6b_loops,
    msd_discrete_pd,
    msd_pd,
    rc,
    servo_open_loop,
    step_response,
)

import lgraph
from lgraph.blocks import Sine, Source, Step
from lgraph.numerics import compile as ncompile
from lgraph.numerics import cvode

pytestmark = [
    pytest.mark.skipif(not cvode.available(), reason="needs a C compiler and SUNDIALS' "
                       "CVODE (Debian: apt install gcc libsundials-dev)"),
    pytest.mark.filterwarnings("error:engine='cvode':RuntimeWarning"),
]

CVODE = cvode.METHOD


def test_a_step_with_a_breakpoint_matches_the_analytic_rc_response_without_numba():
    model = rc("python")
    t = np.linspace(0.0, 0.01, 201)
    res = lgraph.simulate(model, 0.01, inputs={"V_s": Step("s", 2.0, time=0.004)}, t_eval=t,
                          engine="cvode", **TIGHT)
    assert res.solver.method == CVODE
    want = np.where(t < 0.004, 0.0, 2.0 * (1.0 - np.exp(-(t - 0.004) / 1e-3)))
    assert np.max(np.abs(capacitor_voltage(res) - want)) < 1e-8
    # CVODE's own counts: steps, the analytic Jacobian, LU factorisations
    assert res.solver.n_steps > 100 and res.solver.n_jac > 0 and res.solver.n_lu > 0
    assert res.solver.n_rhs >= res.solver.n_steps


def test_a_vector_atol_is_given_to_cvode_as_a_vector():
    model = rc("python")
    t = np.linspace(0.0, 0.005, 51)
    (state,) = model.states
    tight = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t, engine="cvode",
                            rtol=1e-10, atol={state: 1e-14})
    loose = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t, engine="cvode",
                            rtol=1e-10, atol={state: 1e-4})
    assert np.max(np.abs(capacitor_voltage(tight) - (1.0 - np.exp(-t / 1e-3)))) < 1e-8
    assert loose.solver.n_steps < tight.solver.n_steps  # the state's atol was used


def test_a_gallery_netlist_driven_by_a_sine_equals_todays_path():
    from lgraph.io.netlist import load

    net = load(EXAMPLES / "quarter_car.toml")
    model = ncompile(net.formulate())
    road = Sine("road", 0.05, 11.0)
    kw = dict(inputs={"v_r": road}, t_eval=np.linspace(0.0, 1.0, 101), **TIGHT)
    new = lgraph.simulate(model, 1.0, engine="cvode", **kw)
    old = lgraph.simulate(model, 1.0, **kw)
    assert new.solver.method == CVODE
    assert np.allclose(new["v_r"], 0.05 * np.sin(2 * math.pi * 11.0 * new.t), atol=1e-15)
    for s in [*model.states, *model.algebraic]:
        scale = np.max(np.abs(old[s]))
        assert scale > 0 and np.max(np.abs(new[s] - old[s])) < 1e-7 * scale, s


def test_a_closed_loop_with_a_continuous_controller_runs_in_the_c_kernel():
    m = msd_pd(backend="python")
    res = m.simulate(1.0, t_eval=np.linspace(0.0, 1.0, 101), engine="cvode", **TIGHT)
    assert res.solver.method == CVODE
    assert np.max(np.abs(res["x"] - step_response(res.t))) < 1e-9


def test_a_range_left_is_refused_at_the_crossing_as_today_without_a_python_rerun(monkeypatch):
    assert_range_left_as_today("cvode", "python", monkeypatch)


def test_a_failing_run_reports_time_and_state_as_todays_path():
    assert_failure_reported_as_today("cvode", "python")


def test_what_the_engine_cannot_take_goes_to_todays_path_with_a_note():
    model = rc("python")
    kw = dict(t_eval=11, rtol=1e-8, atol=1e-12)
    old = lgraph.simulate(model, 0.005, inputs={"V_s": lambda t: 1.0 + t}, **kw)
    with pytest.warns(RuntimeWarning, match=r"engine='cvode'.*Python callables: V_s"):
        new = lgraph.simulate(model, 0.005, inputs={"V_s": lambda t: 1.0 + t},
                              engine="cvode", **kw)
    assert new.solver.method == "odeint"
    assert np.array_equal(new[model.states[0]], old[model.states[0]])
    with pytest.warns(RuntimeWarning, match=r"method='Radau'.*CVODE's BDF"):
        lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, method="Radau", engine="cvode")


def test_step_options_and_the_jacobian_switch_are_cvode_options():
    model = rc("python")
    t = np.linspace(0.0, 0.005, 11)
    want = 1.0 - np.exp(-t / 1e-3)
    free = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t, engine="cvode",
                           rtol=1e-8, atol=1e-12)
    capped = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t, engine="cvode",
                             rtol=1e-8, atol=1e-12, max_step=1e-5, first_step=1e-9)
    assert capped.solver.n_steps >= 500 > free.solver.n_steps  # 5 ms in steps of 10 us
    differenced = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t,
                                  engine="cvode", rtol=1e-8, atol=1e-12, jacobian=False)
    for res in (free, capped, differenced):
        assert res.solver.method == CVODE
        assert np.max(np.abs(capacitor_voltage(res) - want)) < 1e-6


def _cvode(method: str) -> bool:
    return method == CVODE


@pytest.mark.slow
def test_servo_open_loop_with_a_current_step_equals_todays_path():
    model, op, step = servo_open_loop(backend="python")
    te = np.linspace(0.0, 1.0, 11)
    new = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te, engine="cvode",
                          rtol=1e-10, atol=1e-13)
    old = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te, rtol=1e-10, atol=1e-13)
    assert_same_run(new, old, [*model.states, *model.algebraic], 1e-7, _cvode)
    assert abs(new["x_p"][-1] - new["x_p"][0]) > 1e-3


@pytest.mark.slow
def test_fig6b_closed_loops_equal_todays_path():
    for _kind, m, x0 in fig6b_loops("python"):
        new = m.simulate(1.0, x0=x0, t_eval=11, engine="cvode", rtol=1e-10, atol=1e-13)
        old = m.simulate(1.0, x0=x0, t_eval=11, rtol=1e-10, atol=1e-13)
        assert_same_run(new, old, new.states, 1e-7, _cvode)


def test_a_discrete_controller_runs_segment_wise_in_c():
    m = msd_discrete_pd("python")
    t = np.linspace(0.0, 0.2, 201)
    new = m.simulate(0.2, t_eval=t, engine="cvode", **TIGHT)
    old = m.simulate(0.2, t_eval=t, **TIGHT)
    assert new.solver.method == CVODE and old.solver.method == "odeint"
    assert new.solver.message.endswith("200 segments") and new.solver.n_steps > 200
    # two integrators, each restarted 200 times at rtol 1e-10: measured 6.5e-9 relative
    assert np.max(np.abs(new["x"] - old["x"])) < 1e-7 * np.max(np.abs(old["x"]))
    scale = np.max(np.abs(old["pd.u"]))  # k_p times the error of x, at most
    assert np.max(np.abs(new["pd.u"] - old["pd.u"])) < 1e-7 * scale


def test_the_simulate_command_takes_engine_cvode(tmp_path):
    import json

    from lgraph.cli import main

    out = {}
    for engine in ("cvode", "scipy"):
        path = tmp_path / f"{engine}.json"
        assert main(["simulate", str(EXAMPLES / "quarter_car.toml"), "--t-end", "0.5",
                     "--input", "v_r=0.1", "--points", "6", "--engine", engine,
                     "--rtol", "1e-10", "--atol", "1e-13", "--format", "json",
                     "--output", str(path)]) == 0
        out[engine] = json.loads(path.read_text())
    assert out["cvode"]["solver"]["method"] == CVODE
    for name, values in out["scipy"]["signals"].items():
        scale = max(abs(v) for v in values) or 1.0
        assert np.allclose(out["cvode"]["signals"][name], values, rtol=0,
                           atol=1e-7 * scale), name


def test_a_cached_library_whose_bytes_changed_is_never_loaded(tmp_path, monkeypatch):
    """The library is kept as an authenticated entry: one changed byte and the entry is a
    miss (deleted and compiled again), never loaded."""
    from lgraph.numerics import cbuild

    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    text = "int lgx_answer(void) { return 42; }\n"
    monkeypatch.setattr(cbuild, "_LOADED", {})
    assert cbuild.shared_library(text, what="probe").lgx_answer() == 42
    (entry,) = (tmp_path / "cache" / "clib").glob("*.so")
    good = entry.read_bytes()
    bad = bytearray(good)
    i = bad.find(b"\x2a\x00\x00\x00")  # the constant 42 in the machine code
    assert i > 0
    bad[i] = 0x2b  # 43: a planted library would answer 43
    entry.write_bytes(bytes(bad))
    entry.chmod(0o600)
    compiled = []
    real = cbuild._compile
    monkeypatch.setattr(cbuild, "_compile", lambda *a: compiled.append(1) or real(*a))
    monkeypatch.setattr(cbuild, "_LOADED", {})
    assert cbuild.shared_library(text, what="probe").lgx_answer() == 42
    assert compiled == [1] and entry.read_bytes() != bytes(bad)
    # and an entry that is intact is loaded without compiling
    monkeypatch.setattr(cbuild, "_LOADED", {})
    assert cbuild.shared_library(text, what="probe").lgx_answer() == 42
    assert compiled == [1]


@pytest.mark.parametrize("with_cvode", [False, True], ids=["lsoda-kernel", "cvode-driver"])
def test_the_generated_kernel_compiles_without_a_warning(with_cvode, tmp_path):
    """The whole translation unit (model, inputs, ranges, entry points and the CVODE driver)
    under ``-Wall -Wextra -Werror``, for a one-state model without algebraic unknowns and for
    a closed loop with a range and time-varying inputs."""
    import subprocess

    import c_util

    from lgraph.numerics.ckernel import CKernelRun
    from lgraph.numerics.compiled_source import input_template
    from lgraph.numerics.signals import InputSet

    seen = []
    real = __import__("lgraph.numerics.cbuild", fromlist=["shared_library"]).shared_library

    def capture(text, *, what, libraries=()):
        seen.append(text)
        return real(text, what=what, libraries=libraries)

    loop = msd_pd(constraint=True, backend="python")
    cases = [(rc("python"), {"V_s": Sine("s", 1.0, 50.0)}), (loop.model, dict(loop.input_signals))]
    for model, inputs in cases:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr("lgraph.numerics.cbuild.shared_library", capture)
            CKernelRun(model, input_template(InputSet(model, inputs)), cvode=with_cvode,
                       libraries=cvode.libraries() if with_cvode else ())
    for k, text in enumerate(seen):
        src = tmp_path / f"k{k}.c"
        src.write_text(text, encoding="ascii")
        r = subprocess.run([c_util.CC, "-std=c99", "-Wall", "-Wextra", "-Werror",
                            "-Wno-unused-function", "-Wno-unused-parameter",
                            "-Wno-unused-const-variable", "-fsyntax-only", str(src)],
                           capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr[:3000]


def test_runs_with_other_input_values_follow_their_inputs():
    assert_runs_follow_their_inputs("cvode")


_TEXT_HASH = r"""
import hashlib, sys
sys.path.insert(0, sys.argv[1])
from lgraph.cli.target import Target
from lgraph.numerics.ckernel_source import range_code
eqs, model = Target.open("servo-constrained").compile()
print(hashlib.sha256(range_code(model).encode()).hexdigest(), range_code(model).count("rx_"))
"""


def test_the_generated_c_is_the_same_in_every_process():
    """The library cache is keyed by the C text: it must not depend on Python's string-hash
    seed (the servo's range checks read several states and parameters)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    out = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        r = subprocess.run([sys.executable, "-c", _TEXT_HASH, root], capture_output=True,
                           text=True, env=env, check=True)
        out.append(r.stdout.split())
    assert out[0] == out[1] and int(out[0][1]) >= 2


def test_an_input_without_a_c_form_goes_to_todays_path_with_a_note():
    import sympy as sp

    from lgraph.equations.state_equations import t as T

    model = rc("python")
    u = {"V_s": Source("u", sp.gamma(1 + T))}  # no C function for gamma
    old = lgraph.simulate(model, 0.005, inputs=u, t_eval=6)
    with pytest.warns(RuntimeWarning, match=r"engine='cvode' runs this with engine='scipy'.*"
                      r"cannot build 'RC'.*gamma"):
        new = lgraph.simulate(model, 0.005, inputs=u, t_eval=6, engine="cvode")
    assert new.solver.method == "odeint"
    assert np.array_equal(new[model.states[0]], old[model.states[0]])


def test_a_cached_library_that_cannot_be_loaded_is_built_again(tmp_path, monkeypatch):
    """A cached library whose linked libraries moved cannot be loaded: it is compiled again
    (and the new one stored), not an error."""
    from lgraph.numerics import cbuild

    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cbuild, "_LOADED", {})
    text = "int lgx_seven(void) { return 7; }\n"
    assert cbuild.shared_library(text, what="probe").lgx_seven() == 7
    real_load, calls = cbuild._load, []

    def load(data, key):
        calls.append(key)
        if len(calls) == 1:
            raise OSError("libsundials_cvode.so.6: cannot open shared object file")
        return real_load(data, key)

    compiled = []
    real_compile = cbuild._compile
    monkeypatch.setattr(cbuild, "_load", load)
    monkeypatch.setattr(cbuild, "_compile", lambda *a: compiled.append(1) or real_compile(*a))
    monkeypatch.setattr(cbuild, "_LOADED", {})
    assert cbuild.shared_library(text, what="probe").lgx_seven() == 7
    assert len(calls) == 2 and compiled == [1]
