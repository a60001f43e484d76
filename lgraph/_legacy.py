"""Old module paths of the flat layout (before the wings), importable for one release.

``import lgraph.netlist`` or ``from lgraph.units import parse_unit`` still work: a finder on
:data:`sys.meta_path` answers each old name with the module of its new home (the same module
object, so a monkeypatch or an ``isinstance`` check sees one module, not a copy). New code
uses the new paths; this file goes in the release after next.

Examples
--------
>>> import importlib
>>> importlib.import_module("lgraph.netlist") is importlib.import_module("lgraph.io.netlist")
True
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys

__all__ = ["MOVED", "SUBMODULES"]

#: Old dotted module path -> new dotted module path. Old names that are wing faces now
#: (``lgraph.expressions``, ``lgraph.display``, ``lgraph.equations``, ``lgraph.graph``,
#: ``lgraph.cli``) need no entry: the face re-exports the old module's public names.
MOVED: dict[str, str] = {
    "lgraph.expression_builder": "lgraph.expressions.builder",
    "lgraph.expression_quantities": "lgraph.expressions.quantities",
    "lgraph.units": "lgraph.expressions.units",
    "lgraph.dimensions": "lgraph.expressions.dimensions",
    "lgraph.functions": "lgraph.expressions.functions",
    "lgraph.inverse": "lgraph.expressions.inverse",
    "lgraph.draw": "lgraph.display.draw",
    "lgraph.variables": "lgraph.equations.variables",
    "lgraph.intermediates": "lgraph.equations.intermediates",
    "lgraph.derivation": "lgraph.equations.derivation",
    "lgraph.matrices": "lgraph.equations.matrices",
    "lgraph.linear": "lgraph.equations.linear",
    "lgraph.sparse_sympy": "lgraph.equations.sparse_sympy",
    "lgraph.naming": "lgraph.equations.naming",
    "lgraph.graphoptions": "lgraph.graph.options",
    "lgraph.elements": "lgraph.graph.elements",
    "lgraph.validate": "lgraph.graph.validate",
    "lgraph.twoport_loops": "lgraph.graph.twoport_loops",
    "lgraph.tree": "lgraph.formulation.tree",
    "lgraph.formulate": "lgraph.formulation.formulate",
    "lgraph.blt": "lgraph.formulation.blt",
    "lgraph.canonical": "lgraph.formulation.canonical",
    "lgraph.netlist": "lgraph.io.netlist",
    "lgraph.netlist_subsystems": "lgraph.io.subsystems",
    "lgraph.netlist_write": "lgraph.io.netlist_write",
    "lgraph.gallery": "lgraph.io.gallery",
    "lgraph.prebuilt": "lgraph.io.prebuilt",
    "lgraph.shadow": "lgraph.io.entrypoints",
    "lgraph.cli_target": "lgraph.cli.target",
    "lgraph.cli_sweep": "lgraph.cli.sweep",
    "lgraph.cli_reproduce": "lgraph.cli.reproduce",
    "lgraph.clitext": "lgraph.cli.text",
    "lgraph.blocks.store": "lgraph.memo",
    "lgraph.blocks.cache": "lgraph.numerics.loopcache",
}

#: Attribute of the ``lgraph`` package -> module, for ``from lgraph import netlist``.
SUBMODULES: dict[str, str] = {
    old.removeprefix("lgraph."): new for old, new in MOVED.items() if old.count(".") == 1
}


class _Loader(importlib.abc.Loader):
    """Hands out the already imported module of the new home."""

    def __init__(self, target: str) -> None:
        self.target = target

    def create_module(self, spec):  # the new home's module object itself
        return importlib.import_module(self.target)

    def exec_module(self, module) -> None:  # already executed at its new home
        return None


class _Finder(importlib.abc.MetaPathFinder):
    """Finds the old names of :data:`MOVED` and nothing else."""

    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Loader(new))


if not any(isinstance(f, _Finder) for f in sys.meta_path):
    sys.meta_path.append(_Finder())
