"""The display wing: what a person sees of a graph, a tree or equations.

:mod:`lgraph.display.render` renders reports (Markdown, LaTeX) of graphs, normal trees,
matrices and derivations; :mod:`lgraph.display.draw` draws a linear graph (matplotlib, an
optional extra). Both take the objects of the higher wings as arguments and import none of
them at module level.

Layer: above the foundation and the expressions wing (``docs/architecture.md``, "Layers").

Examples
--------
>>> from lgraph.display import Report
>>> Report("# A title")._repr_markdown_()
'# A title'
"""

from lgraph.display.render import (
    Report,
    dot_latex,
    element_source,
    graph_markdown,
    matrices_markdown,
    tree_markdown,
)

__all__ = ["Report", "dot_latex", "element_source", "graph_markdown", "matrices_markdown",
           "tree_markdown"]
