"""The equations wing: :class:`StateEquations`, the frozen contract between the wings.

The formulation produces a :class:`StateEquations` (states, outputs, algebraic blocks,
constraints, named intermediates, derivation records); numerics, blocks, sweeps and the
command line consume it. Its parts: :mod:`lgraph.equations.variables` (``State``,
``Output``, ``AlgebraicBlock``), :mod:`lgraph.equations.intermediates` (``Definition``),
:mod:`lgraph.equations.derivation` (the records of "show your work"),
:mod:`lgraph.equations.matrices` with :mod:`lgraph.equations.linear` and
:mod:`lgraph.equations.sparse_sympy` (the linear matrices ``A, B, C, D, E``),
:mod:`lgraph.equations.naming` (renaming variables) and :mod:`lgraph.equations.sympy_fast`
(the guarded private sympy parts behind the fast sums, products and sparse matrices, with
their fallback to sympy's public constructors).

Layer: above the foundation, expressions and display (``docs/architecture.md``, "Layers").

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> from lgraph.equations import StateEquations
>>> isinstance(g.formulate(), StateEquations)
True
"""

from lgraph.equations.state_equations import (
    AlgebraicBlock,
    Definition,
    LinearMatrices,
    Output,
    State,
    StateEquations,
)
from lgraph.equations.variables import t

__all__ = ["AlgebraicBlock", "Definition", "LinearMatrices", "Output", "State",
           "StateEquations", "t"]
