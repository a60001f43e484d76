"""Numerics: compile state equations, simulate, find operating points, linearise.

``compile(eqs, parameters)`` -> :class:`NumericModel`; ``simulate(model, t_span, ...)`` ->
:class:`SimulationResult`; ``steady_state(model, inputs)`` -> :class:`OperatingPoint`;
``trim(model, inputs, fix=..., solve_for=...)`` -> :class:`OperatingPoint` (states prescribed,
inputs solved for);
``linearize(model_or_equations, x0, u0)`` -> :class:`LinearModel`;
``model.new_run()`` -> :class:`Run` (a run's own warm starts, the model's functions on plain
vectors); ``integrate(fun, jac, y0, t_eval, t_span=...)``: the integration driver (segments,
breakpoints, callbacks) under :func:`simulate` and the closed-loop runtime.

Examples
--------
>>> import lgraph
>>> from lgraph.numerics import compile, simulate
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> model = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
>>> res = simulate(model, 5e-3, inputs={"V_s": 1.0})
>>> round(float(res["V_C"][-1]), 4)
0.9933
"""

from lgraph.numerics.compile import compile
from lgraph.numerics.errors import (
    CompileError,
    ConvergenceError,
    InputError,
    NonFiniteError,
    ParameterError,
    RangeError,
    SimulationError,
    SolverError,
)
from lgraph.numerics.linearize import LinearModel, linearize
from lgraph.numerics.model import NumericModel
from lgraph.numerics.regularize import DEFAULT_TRANSITION, regularize
from lgraph.numerics.result import ElementSignals, SimulationResult, SolverRecord
from lgraph.numerics.run import Run
from lgraph.numerics.signals import Constant, FunctionSignal, Signal, as_signal
from lgraph.numerics.simulate import integrate, simulate
from lgraph.numerics.steady import OperatingPoint, steady_state
from lgraph.numerics.trim import trim

__all__ = [
    "DEFAULT_TRANSITION",
    "CompileError",
    "Constant",
    "ConvergenceError",
    "ElementSignals",
    "FunctionSignal",
    "InputError",
    "LinearModel",
    "NonFiniteError",
    "NumericModel",
    "OperatingPoint",
    "ParameterError",
    "RangeError",
    "Run",
    "Signal",
    "SimulationError",
    "SimulationResult",
    "SolverError",
    "SolverRecord",
    "as_signal",
    "compile",
    "integrate",
    "linearize",
    "regularize",
    "simulate",
    "steady_state",
    "trim",
]
