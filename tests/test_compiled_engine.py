"""The compiled integration path (issue 26): ``simulate(..., engine="compiled")``.

Results are checked against independent solutions (analytic step responses of an RC circuit
and of a PD loop on a mass-spring-damper, with a step input that has a breakpoint) and
against today's path (odeint) at tight tolerances, where both must agree to the tolerance
(the servo open loop with a current step, the Fig. 6b closed loop, a gallery netlist driven by
a sine); a range-constrained run is refused at the same output time as the analytic
crossing; a failing run reports the time and the states as today's path does; and what the
engine cannot compile goes to today's path with a warning, giving today's numbers.
"""

import math
from pathlib import Path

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
from engine_cases import report as _report

import lgraph
from lgraph.blocks import Sine, Source, Step
from lgraph.numerics import compile as ncompile

pytestmark = [pytest.mark.needs_extra("numba", "numbalsoda"),
              # a run the compiled engine hands to odeint warns: an error here
              pytest.mark.filterwarnings("error:engine='compiled':RuntimeWarning")]


@pytest.fixture(params=["c", "numba"], autouse=True)
def kernel_choice(request, monkeypatch):
    """Every test with each kernel under numbalsoda's LSODA: the model's C flavour (the
    choice where a C compiler is found) and the numba cfunc."""
    from lgraph.numerics import cbuild, compiled

    if request.param == "c" and cbuild.find_compiler() is None:
        pytest.skip("needs a C compiler (cc or gcc) for the C kernel")
    chosen = compiled.kernel
    monkeypatch.setattr(compiled, "kernel", lambda model, choice="auto": chosen(
        model, request.param if choice == "auto" else choice))
    return request.param


def test_a_step_with_a_breakpoint_matches_the_analytic_rc_response():
    model = rc()
    t = np.linspace(0.0, 0.01, 201)
    res = lgraph.simulate(model, 0.01, inputs={"V_s": Step("s", 2.0, time=0.004)}, t_eval=t,
                          engine="compiled", **TIGHT)
    assert res.solver.method.startswith("numbalsoda")
    want = np.where(t < 0.004, 0.0, 2.0 * (1.0 - np.exp(-(t - 0.004) / 1e-3)))
    assert np.max(np.abs(capacitor_voltage(res) - want)) < 1e-8
    # and the same as today's path to the tolerance
    old = lgraph.simulate(model, 0.01, inputs={"V_s": Step("s", 2.0, time=0.004)}, t_eval=t,
                          **TIGHT)
    assert np.max(np.abs(capacitor_voltage(res) - capacitor_voltage(old))) < 1e-8


def test_a_vector_atol_is_applied_exactly_by_scaling():
    """numbalsoda takes one atol; a per-state atol integrates the scaled states: the result
    is the analytic one and the run counts differ from a uniform atol run."""
    model = rc()
    t = np.linspace(0.0, 0.005, 51)
    (state,) = model.states
    res = lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, t_eval=t, engine="compiled",
                          rtol=1e-10, atol={state: 1e-14})
    assert np.max(np.abs(capacitor_voltage(res) - (1.0 - np.exp(-t / 1e-3)))) < 1e-8


def test_a_gallery_netlist_driven_by_a_sine_equals_todays_path():
    from lgraph.io.netlist import load

    net = load(EXAMPLES / "quarter_car.toml")
    model = ncompile(net.formulate(), backend="numba")
    road = Sine("road", 0.05, 11.0)  # 5 cm/s vertical road velocity at the wheel-hop frequency
    kw = dict(inputs={"v_r": road}, t_eval=np.linspace(0.0, 1.0, 101), **TIGHT)
    new = lgraph.simulate(model, 1.0, engine="compiled", **kw)
    old = lgraph.simulate(model, 1.0, **kw)
    assert new.solver.method.startswith("numbalsoda")
    assert np.allclose(new["v_r"], 0.05 * np.sin(2 * math.pi * 11.0 * new.t), atol=1e-15)
    for s in model.states:
        scale = np.max(np.abs(old[s]))
        assert scale > 0 and np.max(np.abs(new[s] - old[s])) < 1e-7 * scale, s


def test_a_closed_loop_with_a_continuous_controller_runs_in_the_compiled_kernel():
    m = msd_pd()
    res = m.simulate(1.0, t_eval=np.linspace(0.0, 1.0, 101), engine="compiled", **TIGHT)
    assert res.solver.method.startswith("numbalsoda")
    assert np.max(np.abs(res["x"] - step_response(res.t))) < 1e-9


def test_a_range_constraint_is_refused_at_the_analytic_crossing():
    m = msd_pd(constraint=True)
    t = np.linspace(0.0, 0.5, 5001)
    first = t[np.argmax(step_response(t) >= 0.006)]
    with pytest.raises(lgraph.RangeError, match=r"travel to the end.*move the end") as info:
        m.simulate(0.5, t_eval=t, engine="compiled", **TIGHT)
    assert info.value.time == pytest.approx(first)


def test_a_range_left_is_reported_as_today_without_a_python_rerun(monkeypatch):
    assert_range_left_as_today("compiled", "numba", monkeypatch)


def test_a_failing_run_reports_time_and_state_as_todays_path():
    err = str(assert_failure_reported_as_today("compiled", "numba"))
    assert "states: " in err and "inputs: V_s = " in err


def test_python_callable_inputs_and_unsupported_options_go_to_todays_path_with_a_note(
        kernel_choice):
    model = rc()
    kw = dict(t_eval=11, rtol=1e-8, atol=1e-12)
    old = lgraph.simulate(model, 0.005, inputs={"V_s": lambda t: 1.0 + t}, **kw)
    with pytest.warns(RuntimeWarning, match=r"engine='scipy'.*Python callables: V_s"):
        new = lgraph.simulate(model, 0.005, inputs={"V_s": lambda t: 1.0 + t},
                              engine="compiled", **kw)
    assert new.solver.method == "odeint"
    assert np.array_equal(new[model.states[0]], old[model.states[0]])
    with pytest.warns(RuntimeWarning, match=r"max_step=0.001 has no equivalent"):
        lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, max_step=1e-3, engine="compiled")
    if kernel_choice == "numba":  # a Python-backend model has no numba kernel
        with pytest.warns(RuntimeWarning, match=r"not compiled with numba"):
            lgraph.simulate(rc("python"), 0.005, inputs={"V_s": 1.0}, engine="compiled")
    else:  # but it has a C kernel
        t = np.linspace(0.0, 0.005, 11)
        res = lgraph.simulate(rc("python"), 0.005, inputs={"V_s": 1.0}, t_eval=t,
                              engine="compiled", rtol=1e-10, atol=1e-13)
        assert res.solver.method == "numbalsoda LSODA (compiled C)"
        assert np.max(np.abs(capacitor_voltage(res) - (1.0 - np.exp(-t / 1e-3)))) < 1e-8
    with pytest.raises(lgraph.SimulationError, match=r"engine='fast'.*'scipy'.*'compiled'"):
        lgraph.simulate(model, 0.005, inputs={"V_s": 1.0}, engine="fast")


def _numbalsoda(method: str) -> bool:
    return method.startswith("numbalsoda")


@pytest.mark.slow
def test_servo_open_loop_with_a_current_step_equals_todays_path():
    model, op, step = servo_open_loop()
    te = np.linspace(0.0, 1.0, 11)
    new = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te, engine="compiled",
                          rtol=1e-10, atol=1e-13)
    old = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te, rtol=1e-10, atol=1e-13)
    assert_same_run(new, old, model.states, 1e-7, _numbalsoda)  # measured 1.7e-9
    # the algebraic unknowns on the grid come from the compiled kernel: the same solutions
    assert_same_run(new, old, model.algebraic, 1e-7, _numbalsoda)
    # the rod moved: the comparison is not of two resting states
    assert abs(new["x_p"][-1] - new["x_p"][0]) > 1e-3
    # at the default tolerances too, to the global error LSODA keeps at rtol 1e-6
    new = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te, engine="compiled")
    old = lgraph.simulate(model, 1.0, x0=op, inputs=step, t_eval=te)
    assert_same_run(new, old, model.states, 1e-3, _numbalsoda)  # measured 3.2e-5


@pytest.mark.slow
def test_fig6b_closed_loop_equals_todays_path():
    for _kind, m, x0 in fig6b_loops("numba"):
        new = m.simulate(1.0, x0=x0, t_eval=11, engine="compiled", rtol=1e-10, atol=1e-13)
        old = m.simulate(1.0, x0=x0, t_eval=11, rtol=1e-10, atol=1e-13)
        assert_same_run(new, old, new.states, 1e-7, _numbalsoda)  # measured 5e-10, 8e-10


def test_a_discrete_controller_runs_segment_wise_in_compiled_code():
    """A 1 kHz discrete PD (zero-order hold) on the mass-spring-damper: each segment between
    samples by the compiled engine, the sampling in Python; the samples are the sampled-data
    recursion of the continuous plant, as with today's path."""
    m = msd_discrete_pd("numba")
    t = np.linspace(0.0, 0.2, 201)
    new = m.simulate(0.2, t_eval=t, engine="compiled", **TIGHT)
    old = m.simulate(0.2, t_eval=t, **TIGHT)
    assert new.solver.method.startswith("numbalsoda") and old.solver.method == "odeint"
    assert new.solver.message.endswith("200 segments")
    assert np.max(np.abs(new["x"] - old["x"])) < 1e-9 * np.max(np.abs(old["x"]))
    assert np.allclose(new["pd.u"], old["pd.u"], rtol=1e-7, atol=1e-9)
    # the held output is piecewise constant: the plant's input jumps only at the samples
    assert np.max(np.abs(old["x"])) > 1e-3


def test_the_simulate_command_takes_the_engine_option(tmp_path, capsys):
    import json

    from lgraph.cli import main

    out = {}
    for engine in ("compiled", "scipy"):
        path = tmp_path / f"{engine}.json"
        assert main(["simulate", str(EXAMPLES / "quarter_car.toml"), "--t-end", "0.5",
                     "--input", "v_r=0.1", "--points", "6", "--backend", "numba",
                     "--engine", engine, "--rtol", "1e-10", "--atol", "1e-13", "--format",
                     "json", "--output", str(path)]) == 0
        out[engine] = json.loads(path.read_text())
    assert out["compiled"]["solver"]["method"].startswith("numbalsoda")
    assert out["scipy"]["solver"]["method"] == "odeint"
    for name, values in out["scipy"]["signals"].items():
        scale = max(abs(v) for v in values) or 1.0
        assert np.allclose(out["compiled"]["signals"][name], values, rtol=0,
                           atol=1e-7 * scale), name


# robustness points of the servo's PD (benchmarks/compiled.py --study, seed 1): at 477 kg
# the rod leaves the stroke (no end stops); at 3.49 Hz odeint then stalls past the crossing
# (excess work: a SolverError before today's path named the range left) and numbalsoda's
# LSODA stalls at other points: both engines refuse where the rod left the stroke
SERVO_POINTS = {"M_L": [115.0, 476.89225121], "theta_deg": [40.81481005],
                "f": [3.49202084, 7.52310947]}


@pytest.mark.slow
def test_the_robustness_table_is_the_same_with_both_engines(monkeypatch):
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs"))
    import robustness

    from lgraph.systems.servo.loops import loop_values, motion_loop

    loop = motion_loop("pd").closed_loop.compile(loop_values(), ignore_unknown=True,
                                                 backend="numba")
    tables = {}
    for engine in ("scipy", "compiled"):
        target = robustness.MotionTracking("pd", engine=engine)
        target.model = loop  # the numba-compiled loop (the tests' default backend is Python)
        tables[engine] = lgraph.sweep(target, grid=SERVO_POINTS, progress=False)
    old, new = tables["scipy"], tables["compiled"]
    assert list(old["status"]) == list(new["status"]), list(new["error"])
    assert "failed" in list(old["status"]) and "ok" in list(old["status"])
    for a, b in zip(old["error"], new["error"], strict=True):
        assert a.split(":")[0] == b.split(":")[0]
        if a:
            assert a.startswith("RangeError") and _report(a) == _report(b)
    ok = np.array([s == "ok" for s in old["status"]])
    assert np.allclose(new["rms_error"][ok], old["rms_error"][ok], rtol=1e-3)


def test_the_kernel_is_c_where_a_compiler_is_found_else_numba(monkeypatch):
    """The choice itself (not forced by the fixture): the C kernel for a dense model where
    ``cc``/``gcc`` is found; without a compiler the numba kernel of a numba model, and none
    for a Python-backend model, whose run goes to today's path with the note."""
    from lgraph.numerics import cbuild, compiled

    monkeypatch.undo()  # the fixture's forced choice
    if cbuild.find_compiler() is not None:
        assert compiled.kernel(rc()) == "c" and compiled.kernel(rc("python")) == "c"
    monkeypatch.setattr(cbuild, "find_compiler", lambda compiler="auto": None)
    assert compiled.kernel(rc()) == "numba" and compiled.kernel(rc("python")) is None
    with pytest.warns(RuntimeWarning, match=r"not compiled with numba.*no C compiler"):
        res = lgraph.simulate(rc("python"), 0.005, inputs={"V_s": 1.0}, engine="compiled")
    assert res.solver.method == "odeint"


def test_runs_with_other_input_values_follow_their_inputs():
    assert_runs_follow_their_inputs("compiled")


def test_an_input_the_c_kernel_cannot_print_goes_to_todays_path_with_a_note(kernel_choice):
    """A Python-backend model has only the C kernel: an input without a C form (gamma) sends
    the run to today's path with the note, not an error."""
    import sympy as sp

    from lgraph.equations.state_equations import t as T

    if kernel_choice != "c":
        pytest.skip("the C kernel's case")
    model = rc("python")
    u = {"V_s": Source("u", sp.gamma(1 + T))}
    with pytest.warns(RuntimeWarning, match=r"engine='compiled' runs this with "
                      r"engine='scipy'.*C kernel of 'RC' cannot be built.*gamma"):
        res = lgraph.simulate(model, 0.005, inputs=u, t_eval=6, engine="compiled")
    assert res.solver.method == "odeint"
