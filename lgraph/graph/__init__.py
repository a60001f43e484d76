"""The graph wing: the :class:`LinearGraph` builder and what it is made of.

:mod:`lgraph.graph.linear_graph` (``LinearGraph``, ``Displacement``; the only mutable object
of the pipeline), :mod:`lgraph.graph.elements` (``Element``, ``Edge``: an element's law in
the form its kind asks for), :mod:`lgraph.graph.options` (formulation options a graph carries),
:mod:`lgraph.graph.validate` (topology problems, collected) and
:mod:`lgraph.graph.twoport_loops` (loops of two-ports that fix a variable twice).

Layer: above the foundation, expressions, display and equations (``docs/architecture.md``,
"Layers"). ``LinearGraph.formulate``, ``.normal_tree`` and ``.draw`` are front doors: they
import the formulation and display wings inside the method.

Examples
--------
>>> from lgraph.graph import LinearGraph
>>> g = LinearGraph("RC")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> [e.name for e in g.elements]
['C']
"""

from lgraph.graph.elements import Edge, Element
from lgraph.graph.linear_graph import Displacement, LinearGraph, name_clashes

__all__ = ["Displacement", "Edge", "Element", "LinearGraph", "name_clashes"]
