"""lgraph: linear graphs of physical systems to state equations, symbolically and fast.

The pipeline is ``LinearGraph`` -> ``NormalTree`` -> ``StateEquations`` (-> numerics).

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> g.formulate().rhs
((-V_C + V_s)/(C*R),)
"""

from . import blocks, functions, numerics
from .blocks import BlockError, ClosedLoop, ClosedLoopModel, Diagram, Plant
from .domains import DOMAINS, Domain
from .elements import KINDS, Edge, Element, Kind
from .equations import (
    AlgebraicBlock,
    Definition,
    LinearMatrices,
    Output,
    State,
    StateEquations,
    t,
)
from .errors import (
    ElementError,
    FormulationError,
    LGraphError,
    NetlistError,
    TopologyError,
    ValidationError,
)
from .expressions import ACROSS as across
from .expressions import THROUGH as through
from .expressions import parse_value
from .formulate import formulate
from .graph import Displacement, LinearGraph
from .naming import NamingError
from .numerics import (
    CompileError,
    ConvergenceError,
    InputError,
    LinearModel,
    NonFiniteError,
    NumericModel,
    OperatingPoint,
    ParameterError,
    RangeError,
    SimulationError,
    SimulationResult,
    SolverError,
    compile,
    linearize,
    simulate,
    steady_state,
    trim,
)
from .sweeps import SweepError, SweepTable, sweep
from .tree import NormalTree, normal_tree

__version__ = "0.1.0"

__all__ = [
    "DOMAINS",
    "KINDS",
    "AlgebraicBlock",
    "BlockError",
    "ClosedLoop",
    "ClosedLoopModel",
    "CompileError",
    "ConvergenceError",
    "Definition",
    "Diagram",
    "Displacement",
    "Domain",
    "Edge",
    "Element",
    "ElementError",
    "FormulationError",
    "InputError",
    "Kind",
    "LGraphError",
    "LinearGraph",
    "LinearMatrices",
    "LinearModel",
    "NamingError",
    "NetlistError",
    "NonFiniteError",
    "NormalTree",
    "NumericModel",
    "OperatingPoint",
    "Output",
    "ParameterError",
    "Plant",
    "RangeError",
    "SimulationError",
    "SimulationResult",
    "SolverError",
    "State",
    "StateEquations",
    "SweepError",
    "SweepTable",
    "TopologyError",
    "ValidationError",
    "across",
    "blocks",
    "compile",
    "formulate",
    "functions",
    "linearize",
    "normal_tree",
    "numerics",
    "parse_value",
    "simulate",
    "steady_state",
    "sweep",
    "t",
    "through",
    "trim",
]
