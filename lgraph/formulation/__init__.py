"""The formulation wing: a linear graph to its state equations, through a normal tree.

:mod:`lgraph.formulation.tree` picks the normal tree (across sources, A-types, D-types, then
T-types) and its fundamental loops and cutsets; :mod:`lgraph.formulation.formulate` writes the
elemental, compatibility and continuity equations and eliminates them in graph order, with
:mod:`lgraph.formulation.blt` sorting what remains into small blocks (block lower triangular
form) and :mod:`lgraph.formulation.canonical` building sympy trees fast.

Layer: above the graph wing (``docs/architecture.md``, "Layers").

Examples
--------
>>> import lgraph
>>> from lgraph.formulation import formulate, normal_tree
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> sorted(normal_tree(g).branches)
['C', 'Vs']
>>> formulate(g, normal_tree(g)).rhs
((-V_C + V_s)/(C*R),)
"""

from lgraph.formulation.formulate import formulate
from lgraph.formulation.tree import NormalTree, normal_tree

__all__ = ["NormalTree", "formulate", "normal_tree"]
