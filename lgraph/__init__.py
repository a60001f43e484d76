"""lgraph: linear graphs of physical systems to state equations, symbolically and fast.

The pipeline is ``LinearGraph`` -> ``NormalTree`` -> ``StateEquations`` (-> numerics); the
wings of the package follow it (``docs/architecture.md``): :mod:`lgraph.expressions`,
:mod:`lgraph.display`, :mod:`lgraph.equations`, :mod:`lgraph.graph`,
:mod:`lgraph.formulation`, :mod:`lgraph.io`, :mod:`lgraph.numerics`, :mod:`lgraph.blocks`,
:mod:`lgraph.sweeps`, :mod:`lgraph.export`, :mod:`lgraph.cli`, over a small foundation
(errors, kinds, domains, constraints, progress, collector, cache folders, memo).

This face is lazy (PEP 562): a name is imported from its wing when it is first used, so
``import lgraph`` (and importing a component) loads neither scipy nor the numerics.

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

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from lgraph import _legacy
from lgraph.version import __version__ as __version__

#: Public name -> (module, attribute); attribute None for a module.
_EXPORTS: dict[str, tuple[str, str | None]] = {
    # foundation
    "DOMAINS": ("lgraph.domains", "DOMAINS"),
    "Domain": ("lgraph.domains", "Domain"),
    "KINDS": ("lgraph.kinds", "KINDS"),
    "Kind": ("lgraph.kinds", "Kind"),
    "ElementError": ("lgraph.errors", "ElementError"),
    "FormulationError": ("lgraph.errors", "FormulationError"),
    "LGraphError": ("lgraph.errors", "LGraphError"),
    "NetlistError": ("lgraph.errors", "NetlistError"),
    "TopologyError": ("lgraph.errors", "TopologyError"),
    "ValidationError": ("lgraph.errors", "ValidationError"),
    # expressions
    "across": ("lgraph.expressions.parser", "ACROSS"),
    "through": ("lgraph.expressions.parser", "THROUGH"),
    "parse_value": ("lgraph.expressions.parser", "parse_value"),
    "functions": ("lgraph.expressions.functions", None),
    # equations
    "AlgebraicBlock": ("lgraph.equations.variables", "AlgebraicBlock"),
    "Definition": ("lgraph.equations.intermediates", "Definition"),
    "LinearMatrices": ("lgraph.equations.matrices", "LinearMatrices"),
    "Output": ("lgraph.equations.variables", "Output"),
    "State": ("lgraph.equations.variables", "State"),
    "StateEquations": ("lgraph.equations.state_equations", "StateEquations"),
    "t": ("lgraph.equations.variables", "t"),
    "NamingError": ("lgraph.equations.naming", "NamingError"),
    # graph
    "Displacement": ("lgraph.graph.linear_graph", "Displacement"),
    "LinearGraph": ("lgraph.graph.linear_graph", "LinearGraph"),
    "Edge": ("lgraph.graph.elements", "Edge"),
    "Element": ("lgraph.graph.elements", "Element"),
    # formulation
    "NormalTree": ("lgraph.formulation.tree", "NormalTree"),
    "normal_tree": ("lgraph.formulation.tree", "normal_tree"),
    "formulate": ("lgraph.formulation.formulate", "formulate"),
    # numerics
    "numerics": ("lgraph.numerics", None),
    "CompileError": ("lgraph.numerics.errors", "CompileError"),
    "ConvergenceError": ("lgraph.numerics.errors", "ConvergenceError"),
    "InputError": ("lgraph.numerics.errors", "InputError"),
    "NonFiniteError": ("lgraph.numerics.errors", "NonFiniteError"),
    "ParameterError": ("lgraph.numerics.errors", "ParameterError"),
    "RangeError": ("lgraph.numerics.errors", "RangeError"),
    "SimulationError": ("lgraph.numerics.errors", "SimulationError"),
    "SolverError": ("lgraph.numerics.errors", "SolverError"),
    "LinearModel": ("lgraph.numerics", "LinearModel"),
    "NumericModel": ("lgraph.numerics", "NumericModel"),
    "OperatingPoint": ("lgraph.numerics", "OperatingPoint"),
    "SimulationResult": ("lgraph.numerics", "SimulationResult"),
    "compile": ("lgraph.numerics", "compile"),
    "linearize": ("lgraph.numerics", "linearize"),
    "simulate": ("lgraph.numerics", "simulate"),
    "steady_state": ("lgraph.numerics", "steady_state"),
    "trim": ("lgraph.numerics", "trim"),
    # blocks
    "blocks": ("lgraph.blocks", None),
    "BlockError": ("lgraph.blocks", "BlockError"),
    "ClosedLoop": ("lgraph.blocks", "ClosedLoop"),
    "ClosedLoopModel": ("lgraph.blocks", "ClosedLoopModel"),
    "Diagram": ("lgraph.blocks", "Diagram"),
    "Plant": ("lgraph.blocks", "Plant"),
    # sweeps
    "SweepError": ("lgraph.sweeps", "SweepError"),
    "SweepTable": ("lgraph.sweeps", "SweepTable"),
    "sweep": ("lgraph.sweeps", "sweep"),
    # export
    "export_c": ("lgraph.export", "export_c"),
    "export_fmu": ("lgraph.export", "export_fmu"),
}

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
    "export_c",
    "export_fmu",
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


def __getattr__(name: str) -> Any:
    """Import a public name from its wing on first use (PEP 562), and old module paths."""
    if name in _EXPORTS:
        module, attr = _EXPORTS[name]
        mod = importlib.import_module(module)
        value = mod if attr is None else getattr(mod, attr)
    elif name in _legacy.SUBMODULES:
        value = importlib.import_module(_legacy.SUBMODULES[name])
    else:
        raise AttributeError(f"module 'lgraph' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:  # for type checkers and IDEs: the same names, eagerly
    from lgraph import blocks, numerics
    from lgraph.blocks import BlockError, ClosedLoop, ClosedLoopModel, Diagram, Plant
    from lgraph.domains import DOMAINS, Domain
    from lgraph.equations.intermediates import Definition
    from lgraph.equations.matrices import LinearMatrices
    from lgraph.equations.naming import NamingError
    from lgraph.equations.state_equations import StateEquations
    from lgraph.equations.variables import AlgebraicBlock, Output, State, t
    from lgraph.errors import (
        ElementError,
        FormulationError,
        LGraphError,
        NetlistError,
        TopologyError,
        ValidationError,
    )
    from lgraph.export import export_c, export_fmu
    from lgraph.expressions import functions
    from lgraph.expressions.parser import ACROSS as across
    from lgraph.expressions.parser import THROUGH as through
    from lgraph.expressions.parser import parse_value
    from lgraph.formulation.formulate import formulate
    from lgraph.formulation.tree import NormalTree, normal_tree
    from lgraph.graph.elements import Edge, Element
    from lgraph.graph.linear_graph import Displacement, LinearGraph
    from lgraph.kinds import KINDS, Kind
    from lgraph.numerics import (
        LinearModel,
        NumericModel,
        OperatingPoint,
        SimulationResult,
        compile,
        linearize,
        simulate,
        steady_state,
        trim,
    )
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
    from lgraph.sweeps import SweepError, SweepTable, sweep
