"""Errors of the numeric layer (all derive from :class:`lgraph.errors.LGraphError`).

``SimulationError``
    base of every numeric error.
``CompileError``
    the equations cannot be turned into numeric code (an unsupported function, a symbol
    without a value).
``ParameterError``
    parameters without a value, unknown parameter names, non-numeric values.
``InputError``
    inputs missing, unknown or malformed in a simulation.
``ConvergenceError``
    an algebraic block (or a steady-state search) did not converge; names the block.
``NonFiniteError``
    NaN or inf in the right-hand side: names the time and the variables involved.
``SolverError``
    the integrator failed: says where (time, fastest-moving states) and what to try.
"""

from __future__ import annotations

from lgraph.errors import LGraphError

__all__ = [
    "CompileError",
    "ConvergenceError",
    "InputError",
    "NonFiniteError",
    "ParameterError",
    "SimulationError",
    "SolverError",
]


class SimulationError(LGraphError):
    """Base of the numeric layer's errors.

    Attributes
    ----------
    time : float or None
        Simulation time at which the problem occurred, when there is one.
    variables : dict
        Name -> value of the variables involved (non-finite ones, states that blew up).
    """

    def __init__(self, problems, *, time: float | None = None, variables=None):
        self.time = time
        self.variables = dict(variables or {})
        super().__init__(problems)


class CompileError(SimulationError):
    """The equations cannot be compiled to numeric code."""


class ParameterError(SimulationError):
    """Parameter values missing, unknown or not numeric."""


class InputError(SimulationError):
    """Inputs missing, unknown or malformed."""


class ConvergenceError(SimulationError):
    """An algebraic block or an operating-point search did not converge."""


class NonFiniteError(SimulationError):
    """A NaN or an infinity appeared in the model equations."""


class SolverError(SimulationError):
    """The time integrator failed."""


class RangeError(SimulationError):
    """A run left the range a declared constraint allows (a chamber volume reached zero);
    ``time`` is the first output time where a constraint fails."""
