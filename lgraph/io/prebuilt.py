"""Prebuilt systems: named models that libraries ship, found through entry points.

A library registers a :class:`PrebuiltSystem` under the entry-point group ``lgraph.systems``
(``name = "package.module:object"``, the object being a ``PrebuiltSystem`` or a function
returning one). The core never imports such a library; the command line finds the systems with
:func:`systems` and accepts a system's name wherever it accepts a netlist file.

Examples
--------
>>> import lgraph
>>> from lgraph.io.prebuilt import PrebuiltSystem, Setting
>>> def rc(settings):
...     g = lgraph.LinearGraph("rc")
...     _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
...     _ = g.add_D("R", "electrical", ("a", "b"), "R")
...     _ = g.add_A("C", "electrical", ("b", "ground"), "C")
...     return g.formulate()
>>> sys_rc = PrebuiltSystem("rc", "an RC low-pass", rc,
...                         parameters=(Setting("R", 1e3, "Ohm", "resistance"),
...                                     Setting("C", 1e-6, "F", "capacitance")))
>>> sys_rc.values({"R": 2e3})
{'R': 2000.0, 'C': 1e-06}
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from importlib import metadata
from typing import Any

from lgraph.errors import LGraphError
from lgraph.io.entrypoints import load

__all__ = ["GROUP", "NominalPoint", "PrebuiltSystem", "Setting", "SystemError_", "SystemPoint",
           "get_system", "systems"]

#: The entry-point group that lists prebuilt systems.
GROUP = "lgraph.systems"


class SystemError_(LGraphError):
    """An unknown system, a bad setting, or a system that does not provide what was asked."""


@dataclass(frozen=True)
class Setting:
    """A parameter of a prebuilt system a user may change (``--set NAME=VALUE``).

    Attributes
    ----------
    name : str
    default : float
    unit : str
    description : str
    source : str
        Where the default comes from (a datasheet, a formula, a reference).
    """

    name: str
    default: float
    unit: str
    description: str
    source: str = ""


@dataclass(frozen=True)
class NominalPoint:
    """A system's nominal operating point, as a trim problem.

    Attributes
    ----------
    inputs : mapping
        Known input values.
    fix : mapping
        States held at these values.
    solve_for : tuple of str
        Inputs solved for (:func:`lgraph.trim`).
    guess : mapping
        Starting values of the other states and the solved inputs.
    """

    inputs: Mapping[str, float]
    fix: Mapping[str, float] = field(default_factory=dict)
    solve_for: tuple[str, ...] = ()
    guess: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PrebuiltSystem:
    """A named system: symbolic equations, parameter values and a nominal point.

    Parameters
    ----------
    name : str
        What users type (``lgraph equations NAME``).
    description : str
        One line for ``lgraph systems``.
    equations : callable
        ``equations(settings)`` returns the symbolic :class:`lgraph.StateEquations` (settings
        may choose a variant; parameter values enter through :meth:`values`).
    parameters : sequence of Setting
        The settable primary parameters with their defaults.
    resolve : callable, optional
        ``resolve(settings)`` returns the value of every parameter symbol of the equations
        from the settings (primary name -> value; derived values computed). Default: the
        settings themselves.
    nominal : callable, optional
        ``nominal(settings)`` returns the :class:`NominalPoint`.
    commands : mapping, optional
        Extra command-line actions by name, ``f(settings, format) -> str`` (e.g.
        ``"compare-paper"``).
    graph : callable, optional
        ``graph(settings)`` returns the :class:`lgraph.LinearGraph` (for ``lgraph draw``).
    derived : callable, optional
        ``derived(settings)`` returns the derived values as rows (``name``, ``value`` in SI,
        ``unit``, ``description``, ``formula``) for ``lgraph parameters``.
    display_units : tuple of str, optional
        The units the command line shows this system's values in unless ``--units`` says
        otherwise (``("bar", "L/min", "mm", "N", "mA")``; each applies to every quantity of
        its dimension, see :mod:`lgraph.expressions.display_units`; ``--units si`` shows SI).
    controllers : mapping, optional
        The control laws the system provides, name -> :class:`~lgraph.io.controllers.Controller`
        (``lgraph export c``).
    """

    name: str
    description: str
    equations: Callable[[Mapping[str, float]], Any]
    parameters: Sequence[Setting] = ()
    resolve: Callable[[Mapping[str, float]], dict[str, float]] | None = None
    nominal: Callable[[Mapping[str, float]], NominalPoint] | None = None
    commands: Mapping[str, Callable[[Mapping[str, float], str], str]] = field(
        default_factory=dict)
    graph: Callable[[Mapping[str, float]], Any] | None = None
    derived: Callable[[Mapping[str, float]], list[dict[str, Any]]] | None = None
    display_units: tuple[str, ...] = ()
    controllers: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.display_units:  # a system's own units are checked when it is registered
            from lgraph.expressions.display_units import display_units

            display_units(list(self.display_units),
                          what=f"display units of system {self.name!r}")

    def settings(self, changes: Mapping[str, float] | None = None) -> dict[str, float]:
        """Default settings with ``changes`` applied; every problem reported at once.

        Raises
        ------
        SystemError_
            Naming every unknown or non-finite setting and listing the known ones.
        """
        known = {s.name: float(s.default) for s in self.parameters}
        problems = []
        for k, v in (changes or {}).items():
            if k not in known:
                problems.append(f"system {self.name!r} has no parameter {k!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                problems.append(f"parameter {k!r} of system {self.name!r} must be a finite "
                                f"number, got {v!r}")
            else:
                known[k] = float(v)
        if problems:
            problems.append("settable parameters: " + ", ".join(s.name for s in self.parameters))
            raise SystemError_(problems)
        return known

    def at(self, changes: Mapping[str, float] | None = None) -> SystemPoint:
        """The system at these settings, resolved once: equations, parameter values, nominal
        point and graph of one :class:`SystemPoint` (each computed once, when first asked)."""
        return SystemPoint(self, self.settings(changes))

    def values(self, changes: Mapping[str, float] | None = None) -> dict[str, float]:
        """The value of every parameter symbol of the equations for these settings (only
        those the chosen variant uses)."""
        return self.at(changes).values

    def derive(self, changes: Mapping[str, float] | None = None):
        """The symbolic state equations for these settings."""
        return self.at(changes).equations

    def build_graph(self, changes: Mapping[str, float] | None = None):
        """The linear graph for these settings."""
        return self.at(changes).graph

    def nominal_point(self, changes: Mapping[str, float] | None = None) -> NominalPoint:
        """The nominal operating point for these settings."""
        return self.at(changes).nominal

    def command(self, name: str, changes: Mapping[str, float] | None = None,
                fmt: str = "text") -> str:
        """Run one of :attr:`commands`."""
        return self.at(changes).command(name, fmt)


@dataclass(frozen=True)
class SystemPoint:
    """A :class:`PrebuiltSystem` at one set of settings, validated once (:meth:`PrebuiltSystem.at`).

    Attributes
    ----------
    system : PrebuiltSystem
    settings : dict
        Every primary parameter's value (the defaults with the changes applied).

    Examples
    --------
    >>> import lgraph
    >>> def rc(settings):
    ...     g = lgraph.LinearGraph("rc")
    ...     _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    ...     _ = g.add_D("R", "electrical", ("a", "b"), "R")
    ...     _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    ...     return g.formulate()
    >>> point = PrebuiltSystem("rc", "an RC low-pass", rc,
    ...                        parameters=(Setting("R", 1e3, "Ohm", "resistance"),
    ...                                    Setting("C", 1e-6, "F", "capacitance"))).at({"R": 5})
    >>> point.values
    {'R': 5.0, 'C': 1e-06}
    """

    system: PrebuiltSystem
    settings: Mapping[str, float]

    @cached_property
    def equations(self):
        """The symbolic state equations."""
        return self.system.equations(self.settings)

    @cached_property
    def values(self) -> dict[str, float]:
        """The value of every parameter symbol the equations use."""
        s = dict(self.settings)
        used = {p.name for p in self.equations.parameters}
        resolved = self.system.resolve(s) if self.system.resolve is not None else s
        return {k: v for k, v in resolved.items() if k in used}

    @cached_property
    def nominal(self) -> NominalPoint:
        """The nominal operating point."""
        if self.system.nominal is None:
            raise SystemError_(f"system {self.system.name!r} defines no nominal operating "
                               "point")
        return self.system.nominal(dict(self.settings))

    @cached_property
    def graph(self):
        """The linear graph."""
        if self.system.graph is None:
            raise SystemError_(f"system {self.system.name!r} does not provide its linear graph")
        return self.system.graph(dict(self.settings))

    def sheet(self, changed: frozenset[str] | set[str] = frozenset()) -> list[dict[str, Any]]:
        """The parameter sheet: one row per setting (``name``, ``value`` in SI, ``unit``,
        ``description``, ``source``; ``source`` is ``"--set"`` for the names in
        ``changed``), then one per derived value (``source`` ``"derived"`` and its
        ``formula``) when the system declares them."""
        rows = [{"name": p.name, "value": float(self.settings[p.name]), "unit": p.unit,
                 "description": p.description,
                 "source": "--set" if p.name in changed else p.source}
                for p in self.system.parameters]
        if self.system.derived is not None:
            rows += [{"name": r["name"], "value": float(r["value"]), "unit": r.get("unit", ""),
                      "description": r.get("description", ""), "source": "derived",
                      "formula": r.get("formula", "")}
                     for r in self.system.derived(dict(self.settings))]
        return rows

    def controller(self, name: str):
        """The :class:`~lgraph.io.controllers.ControllerLaw` of the declared controller
        ``name`` at these settings.

        Raises
        ------
        SystemError_
            If the system declares no such controller (the message lists those it declares).
        """
        declared = self.system.controllers
        if name not in declared:
            have = ", ".join(declared) or "none"
            raise SystemError_(f"system {self.system.name!r} has no controller {name!r} "
                               f"(declared controllers: {have})")
        return declared[name].law(dict(self.settings))

    def command(self, name: str, fmt: str = "text") -> str:
        """Run one of the system's :attr:`~PrebuiltSystem.commands`."""
        if name not in self.system.commands:
            have = ", ".join(sorted(self.system.commands)) or "none"
            raise SystemError_(f"system {self.system.name!r} has no {name!r} (it provides: "
                               f"{have})")
        return self.system.commands[name](dict(self.settings), fmt)


def systems() -> dict[str, PrebuiltSystem]:
    """Every prebuilt system registered under :data:`GROUP`, by name.

    Raises
    ------
    SystemError_
        If an entry point does not load or is not a :class:`PrebuiltSystem`.
    """
    out: dict[str, PrebuiltSystem] = {}
    problems = []
    for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: e.name):
        try:
            obj = load(ep)
        except Exception as exc:  # a broken third-party plug-in must not hide the others
            problems.append(f"system {ep.name!r} ({ep.value}) does not load: "
                            f"{type(exc).__name__}: {exc}")
            continue
        if callable(obj) and not isinstance(obj, PrebuiltSystem):
            obj = obj()
        if not isinstance(obj, PrebuiltSystem):
            problems.append(f"system {ep.name!r} ({ep.value}) is a {type(obj).__name__}, "
                            "not a lgraph.io.prebuilt.PrebuiltSystem")
            continue
        out[ep.name] = obj
    if problems:
        raise SystemError_(problems)
    return out


def get_system(name: str) -> PrebuiltSystem:
    """The prebuilt system called ``name``.

    Raises
    ------
    SystemError_
        If there is none (the message lists the systems that exist).
    """
    found = systems()
    if name not in found:
        have = ", ".join(sorted(found)) or "none installed"
        raise SystemError_(f"no netlist file or prebuilt system named {name!r} "
                           f"(systems: {have})")
    return found[name]
