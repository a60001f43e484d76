"""Loading lgraph's entry points (component kinds, prebuilt systems, reproductions).

Component kinds and prebuilt systems reach the netlist loader and the command line through
entry-point groups (``lgraph.components``, ``lgraph.systems``, ``lgraph.reproductions``), so a
third-party package can register its own. lgraph's own library installs inside the ``lgraph``
package (``lgraph.components``, ``lgraph.systems``), so a user's own ``components/`` or
``systems/`` folder in the working directory cannot stand in for it. :func:`load` loads one
entry point and turns a failure to import it into an error that names the entry point, the
distribution that declares it and the cause.

Examples
--------
>>> from importlib.metadata import entry_points
>>> ep = next(iter(entry_points(group="lgraph.components", name="hydraulic.Orifice")))
>>> load(ep).__name__
'Orifice'
"""

from __future__ import annotations

from importlib.metadata import EntryPoint

from lgraph.errors import LGraphError

__all__ = ["EntryPointError", "load"]


class EntryPointError(LGraphError):
    """An entry point of an installed distribution cannot be imported."""


def load(ep: EntryPoint):
    """``ep.load()``; an import failure raises :class:`EntryPointError` naming the entry point
    (group and name), its target and the distribution that declares it."""
    try:
        return ep.load()
    except (ImportError, AttributeError) as exc:
        dist = getattr(ep, "dist", None)
        who = dist.metadata["Name"] if dist is not None else "an installed distribution"
        raise EntryPointError(
            f"entry point {ep.name!r} of group {ep.group!r} ({ep.value}, declared by {who}) "
            f"cannot be loaded: {exc}. Reinstall that distribution, or remove it") from exc
