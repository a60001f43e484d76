"""A user's own ``components/`` or ``systems/`` folder must not stand in for lgraph's.

lgraph's component library and prebuilt systems install as the top-level packages
``components`` and ``systems`` and are found through entry points. Python imports a top-level
name from the first place on ``sys.path``, and the current folder comes first (``python -c``,
notebooks): a folder ``components/`` there, with an ``__init__.py`` or without (a namespace
package), would be imported instead of the library, and every component netlist would fail
with ``No module named 'components.hydraulic'``. :func:`load` checks where the package of an
lgraph entry point comes from before importing it and refuses with the folder that shadows it
and how to fix it.

Examples
--------
>>> from importlib.metadata import entry_points
>>> ep = next(iter(entry_points(group="lgraph.components", name="hydraulic.Orifice")))
>>> shadowing(ep) is None
True
"""

from __future__ import annotations

import importlib.util
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

from .errors import LGraphError

__all__ = ["ShadowedPackageError", "load", "shadowing"]

#: Top-level packages that lgraph's distribution installs besides ``lgraph``.
PACKAGES = ("components", "systems")


class ShadowedPackageError(LGraphError):
    """A folder of the user's is imported in place of lgraph's ``components``/``systems``."""


def _home(top: str) -> Path:
    """Where lgraph's own ``top`` package is: next to the ``lgraph`` package (site-packages
    of a wheel install, the repository of an editable one)."""
    return Path(__file__).resolve().parent.parent / top


def _locations(top: str) -> list[Path] | None:
    mod = sys.modules.get(top)
    if mod is not None:
        paths = list(getattr(mod, "__path__", []) or [])
        if not paths and getattr(mod, "__file__", None):
            paths = [str(Path(mod.__file__).parent)]
    else:
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            return None
        if spec is None:
            return None
        paths = list(spec.submodule_search_locations or [])
        if not paths and spec.origin:
            paths = [str(Path(spec.origin).parent)]
    return [Path(p).resolve() for p in paths]


def shadowing(ep: EntryPoint) -> str | None:
    """The problem if the package of ``ep`` (one of lgraph's own) would be imported from
    somewhere else than lgraph's installation, else ``None``."""
    top = ep.value.split(":")[0].split(".")[0]
    dist = getattr(ep, "dist", None)
    name = dist.metadata["Name"] if dist is not None else "lgraph"
    if top not in PACKAGES or (name or "").lower() != "lgraph":
        return None
    home = _home(top)
    if not (home / "__init__.py").exists():  # an unusual installation: nothing to compare
        return None
    found = _locations(top)
    if found is None or home in found:
        return None
    where = ", ".join(repr(str(p)) for p in found) or "a module without a folder"
    return (f"the folder {where} shadows lgraph's package {top!r} ({str(home)!r}): Python "
            f"imports a top-level {top!r} from the current folder or sys.path first, so "
            f"lgraph's {'component library' if top == 'components' else 'prebuilt systems'} "
            f"cannot load. Rename your folder (e.g. to my_{top}), or run from another folder")


def load(ep: EntryPoint):
    """``ep.load()``, refusing with :class:`ShadowedPackageError` when a user's folder would
    be imported in place of lgraph's own package."""
    problem = shadowing(ep)
    if problem:
        raise ShadowedPackageError(problem)
    return ep.load()
