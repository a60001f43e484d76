"""The numpy flavour: the same text as the Python flavour over whole time grids (numpy
arrays; ``_where`` for piecewise expressions, element-wise logic). It computes the outputs
and the explicit blocks after a run (:mod:`lgraph.numerics.result`)."""

from __future__ import annotations

from lgraph.numerics.flavours.python_scalar import PythonEmitter
from lgraph.numerics.printer import VectorPrinter

__all__ = ["NumpyEmitter"]


class NumpyEmitter(PythonEmitter):
    """Array code: :class:`PythonEmitter` with the numpy printer.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> NumpyEmitter({x: "x_0"}).printer.doprint(sp.Piecewise((x, x > 0), (0, True)))
    '_where((x_0 > 0.0), x_0, 0.0)'
    """

    printer_class = VectorPrinter
