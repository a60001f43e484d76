"""The flavours of generated code, one emitter class per file, registered by name in
:data:`FLAVOURS` (see :mod:`lgraph.numerics.flavours.base` for the protocol and
``docs/numerics.md``, "Code generation: stages and flavours", for adding one).

Examples
--------
>>> sorted(FLAVOURS)
['c99', 'numba', 'numpy', 'python']
"""

from __future__ import annotations

from lgraph.numerics.flavours.base import Emitter
from lgraph.numerics.flavours.c99 import CEmitter
from lgraph.numerics.flavours.numba_jit import NumbaEmitter
from lgraph.numerics.flavours.numpy_vector import NumpyEmitter
from lgraph.numerics.flavours.python_scalar import PythonEmitter

__all__ = ["FLAVOURS", "Emitter"]

#: flavour name -> emitter class (a new flavour: a new file and one line here)
FLAVOURS: dict[str, type[Emitter]] = {
    "python": PythonEmitter,
    "numpy": NumpyEmitter,
    "numba": NumbaEmitter,
    "c99": CEmitter,
}
