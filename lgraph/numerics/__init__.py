"""Numerics: compile state equations, simulate, find operating points, linearise (issue 3).

``compile(eqs, parameters)`` -> :class:`NumericModel`; ``simulate(model, t_span, ...)`` ->
:class:`SimulationResult`; ``steady_state(model, inputs)`` -> :class:`OperatingPoint`;
``linearize(model_or_equations, x0, u0)`` -> :class:`LinearModel`.
"""

from .compile import compile
from .errors import (
    CompileError,
    ConvergenceError,
    InputError,
    NonFiniteError,
    ParameterError,
    SimulationError,
    SolverError,
)
from .model import NumericModel
from .regularize import DEFAULT_TRANSITION, regularize
from .signals import Constant, FunctionSignal, Signal, as_signal

__all__ = [
    "DEFAULT_TRANSITION",
    "CompileError",
    "Constant",
    "ConvergenceError",
    "FunctionSignal",
    "InputError",
    "NonFiniteError",
    "NumericModel",
    "ParameterError",
    "Signal",
    "SimulationError",
    "SolverError",
    "as_signal",
    "compile",
    "regularize",
]

from .result import ElementSignals, SimulationResult, SolverRecord
from .simulate import simulate

__all__ += ["ElementSignals", "SimulationResult", "SolverRecord", "simulate"]
from .linearize import LinearModel, linearize  # noqa: E402
from .steady import OperatingPoint, steady_state  # noqa: E402

__all__ += ["LinearModel", "OperatingPoint", "linearize", "steady_state"]
