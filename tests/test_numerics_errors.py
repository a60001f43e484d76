"""Errors say what is wrong, where, and what to try (issue 3, items 1, 2 and 6)."""

import math

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph.equations.state_equations import State, StateEquations
from lgraph.errors import LGraphError
from lgraph.numerics import (
    InputError,
    NonFiniteError,
    ParameterError,
    SimulationError,
    SolverError,
    compile,
    simulate,
)


def rc_equations():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g.formulate()


def test_missing_and_unknown_parameters_are_named():
    eqs = rc_equations()
    with pytest.raises(ParameterError) as err:
        compile(eqs, {"R": 1.0})
    assert "C" in str(err.value) and "parameters=" in str(err.value)
    with pytest.raises(ParameterError) as err:
        compile(eqs, {"R": 1.0, "C": 1.0, "Rx": 2.0})
    assert "Rx" in str(err.value)
    assert compile(eqs, {"R": 1.0, "C": 1.0, "Rx": 2.0}, ignore_unknown=True).parameters == {
        "C": 1.0, "R": 1.0}
    assert issubclass(ParameterError, LGraphError)


def test_zero_capacitance_is_a_parameter_error():
    with pytest.raises(ParameterError) as err:
        compile(rc_equations(), {"R": 1.0, "C": 0.0})
    assert "C" in str(err.value)


def test_missing_and_unknown_inputs_are_named():
    m = compile(rc_equations(), {"R": 1.0, "C": 1.0})
    with pytest.raises(InputError) as err:
        simulate(m, 1.0)
    assert "V_s" in str(err.value) and "inputs={" in str(err.value)
    with pytest.raises(InputError) as err:
        simulate(m, 1.0, inputs={"V_s": 1.0, "V_x": 2.0})
    assert "V_x" in str(err.value)
    with pytest.raises(InputError):
        simulate(m, 1.0, inputs={"V_s": "one"})
    with pytest.raises(InputError):
        simulate(m, 1.0, inputs={"V_s": 1.0}, x0={"V_nope": 1.0})


def test_nan_input_stops_the_run_with_time_and_variables():
    m = compile(rc_equations(), {"R": 1.0, "C": 1.0})
    for method in [None, "Radau", "RK45"]:
        with pytest.raises(NonFiniteError) as err:
            simulate(m, 1.0, inputs={"V_s": lambda t: math.nan if t > 0.5 else 1.0},
                     method=method)
        e = err.value
        assert 0.5 < e.time < 0.6
        assert "dV_C/dt" in str(e) and "V_s = nan" in str(e)
        assert "dV_C/dt" in e.variables


def test_math_domain_error_names_the_problem():
    g = lgraph.LinearGraph("badroot")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("drain", "hydraulic", ("a", "ground"), admittance="G*sqrt(across)")
    m = compile(g.formulate(), {"C": 1.0, "G": 1.0})
    with pytest.raises(NonFiniteError) as err:
        simulate(m, 1.0, x0={"P_C": -1.0})
    assert "math domain" in str(err.value) and err.value.time == 0.0
    assert "P_C = -1" in str(err.value)


def test_exact_root_law_gives_a_non_finite_jacobian_error():
    g = lgraph.LinearGraph("exact")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_D("drain", "hydraulic", ("a", "ground"), admittance="G*sign(across)*sqrt(Abs(across))")
    eqs = g.formulate()
    exact = compile(eqs, {"C": 1.0, "G": 1.0}, regularize=False)
    with pytest.raises(NonFiniteError) as err:
        exact.jacobian(0.0, [0.0])  # d sqrt|P| / dP at P = 0
    assert "regulari" in str(err.value) and err.value.time == 0.0
    reg = compile(eqs, {"C": 1.0, "G": 1000.0})
    assert np.all(np.isfinite(reg.jacobian(0.0, [0.0])))
    res = simulate(reg, 5.0, x0={"P_C": 1e6}, method="Radau", t_eval=5001)
    assert np.all(np.isfinite(res["P_C"])) and res.solver.n_steps < 1000
    # P' = -1000 sqrt(P) empties at t = 2 exactly; regularised, it ends in the laminar band
    assert res["P_C"][1000] == pytest.approx(2.5e5, rel=1e-5)
    assert abs(res["P_C"][-1]) < 1.0


def test_solver_failure_says_where_and_what_to_try():
    x = sp.Symbol("x")
    eqs = StateEquations("blowup", (State(x, "C", "across", "electrical", "V"),), (x**2,), (),
                         {}, (), (), ())
    m = compile(eqs)
    for method in [None, "Radau"]:
        with pytest.raises((SolverError, NonFiniteError)) as err:
            simulate(m, 2.0, x0=[1.0], method=method)
        e = err.value
        assert isinstance(e, SimulationError)
        assert e.time is not None and 0.9 < e.time <= 1.0 + 1e-6  # x = 1/(1 - t)
        assert "x" in str(e)
        if isinstance(e, SolverError):
            assert "try" in str(e)


def test_bad_time_span_and_t_eval():
    m = compile(rc_equations(), {"R": 1.0, "C": 1.0})
    with pytest.raises(SimulationError):
        simulate(m, (1.0, 0.0), inputs={"V_s": 1.0})
    with pytest.raises(SimulationError):
        simulate(m, 1.0, inputs={"V_s": 1.0}, t_eval=[0.5, 0.2])
    with pytest.raises(SimulationError):
        simulate(m, 1.0, inputs={"V_s": 1.0}, method="Euler")
    with pytest.raises(SimulationError):
        simulate(rc_equations(), 1.0)
