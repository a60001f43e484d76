"""What a command-line call works on: a netlist file or a prebuilt system, with ``--set``.

Every ``lgraph`` subcommand that takes a netlist file also takes the name of a prebuilt system
(``lgraph systems`` lists them). ``--set NAME=VALUE`` (repeatable) changes a parameter: a
value of the netlist's ``[parameters]`` table, or a setting of the system.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from lgraph.errors import LGraphError

#: Element count from which the command says how long deriving the equations will take.
LARGE = 1000

__all__ = ["Target", "TargetError", "name_values", "open_target"]


class TargetError(LGraphError):
    """A bad ``--set``/``--input`` pair, or an unknown file or system."""


def name_values(pairs: Sequence[str] | None, option: str, example: str, *,
                quantities: bool = False) -> dict[str, float | str]:
    """``["a=1", "b=2e3"]`` -> ``{"a": 1.0, "b": 2000.0}``; every bad pair reported at once.

    Values go through the safe parser (``"2*pi"``). With ``quantities``, a value with a unit
    (``"70 bar"``) is kept as text, to be checked against the parameter's unit and converted
    to SI when the target is opened (:meth:`Target.open`); otherwise a unit is refused.
    """
    from lgraph.expressions.parser import ValueProblem, parse_number, unit_of

    out, problems = {}, []
    for p in pairs or ():
        name, sep, value = p.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            problems.append(f"{option} {p!r}: write NAME=VALUE with a finite number, "
                            f"e.g. {example}")
            continue
        try:
            out[name] = (value.strip() if quantities and unit_of(value) is not None
                         else parse_number(value))
        except ValueProblem as exc:
            also = ' or a quantity such as P_s="70 bar"' if quantities else ""
            problems.append(f"{option} {p!r}: {exc}; write NAME=VALUE with a finite number"
                            f"{also}, e.g. {example}")
    if problems:
        raise TargetError(problems)
    return out


def _to_si(sets: Mapping[str, float | str], units: Mapping[str, str], what: str
           ) -> dict[str, float]:
    """``--set`` values in SI: a text with a unit is checked against the parameter's unit."""
    from lgraph.expressions.parser import ValueProblem, parse_number

    out, problems = {}, []
    for k, v in sets.items():
        try:
            out[k] = parse_number(v, unit=units.get(k)) if isinstance(v, str) else float(v)
        except ValueProblem as exc:
            hint = "" if k in units else (f" ({k!r} has no known unit in {what}: it is not "
                                          "used whole as an element value or a component "
                                          "parameter)")
            problems.append(f"--set {k}: {exc}{hint}")
    if problems:
        raise TargetError(problems)
    return out


@dataclass
class Target:
    """A netlist (``netlist`` set) or a prebuilt system (``system`` set) with its settings.

    Attributes
    ----------
    name : str
        The file path or system name as given.
    netlist : lgraph.io.netlist.Netlist or None
    system : lgraph.io.prebuilt.PrebuiltSystem or None
    settings : dict
        ``--set`` values.
    point : lgraph.io.prebuilt.SystemPoint or None
        A system at its settings, resolved once for the whole command.
    """

    name: str
    netlist: Any = None
    system: Any = None
    settings: dict[str, float] | None = None
    point: Any = None  # a system at its settings, resolved once (PrebuiltSystem.at)

    @classmethod
    def open(cls, name: str, sets: Mapping[str, float] | None = None) -> Target:
        """A netlist file if ``name`` is one, else the prebuilt system of that name."""
        sets = dict(sets or {})
        if os.path.exists(name) or name.endswith((".toml", ".TOML")) or os.sep in name:
            from lgraph.io import netlist

            nl = netlist.load(name)
            sets = _to_si(sets, nl.units, f"netlist {nl.name!r}")
            if sets:
                nl = _with_parameters(nl, sets)
            return cls(name, netlist=nl, settings=sets)
        from lgraph.io.prebuilt import get_system

        system = get_system(name)
        sets = _to_si(sets, {p.name: p.unit for p in system.parameters}, f"system {name!r}")
        point = system.at(sets)  # validated now (every problem at once), and only now
        return cls(name, system=system, settings=sets, point=point)

    # ------------------------------------------------------------------ model
    def equations(self, *, symbolic: bool = False):
        """Netlist: equations with the parameter values (``symbolic``: with the parameters
        as symbols); system: the symbolic equations (whatever ``symbolic`` says)."""
        if self.netlist is not None:
            self._announce()
            return self.netlist.formulate(symbolic=symbolic)
        return self.point.equations

    def _announce(self) -> None:
        n = len(self.netlist.graph.elements)
        if n >= LARGE:  # formulation takes about 7 ms per element: say so before the wait
            print(f"lgraph: {self.name!r} has {n} elements; deriving its equations takes "
                  f"about {max(1, round(n * 0.007))} s", file=sys.stderr, flush=True)

    def graph(self):
        """The linear graph."""
        if self.netlist is not None:
            return self.netlist.graph
        return self.point.graph

    def compile(self, *, backend: str = "auto"):
        """The numeric model (a system's parameter values enter as the runtime vector)."""
        from lgraph import numerics

        if self.netlist is not None:  # parameters as a runtime vector, as for a system
            self._announce()
            eqs, values = self.netlist.parametric()
            missing = [p.name for p in eqs.parameters if p.name not in values]
            if missing:
                raise TargetError(f"{self.name}: needs a number for every parameter; missing: "
                                  f"{', '.join(missing)}. Add them to the netlist's "
                                  "[parameters] table or give them with --set NAME=VALUE")
            return eqs, numerics.compile(eqs, values, backend=backend)
        eqs = self.equations()
        return eqs, numerics.compile(eqs, self.point.values, backend=backend)

    def inputs(self, eqs, given: Mapping[str, float]) -> dict[str, float]:
        """Input values: the given ones; for a system the nominal ones fill in, for a netlist
        the others are zero. Unknown names are refused."""
        names = [u.name for u in eqs.inputs]
        unknown = [k for k in given if k not in names]
        if unknown:
            raise TargetError(f"unknown input(s) {', '.join(unknown)}; the model's inputs are "
                              f"{', '.join(names) or 'none'}")
        base = {n: 0.0 for n in names}
        if self.system is not None and self.system.nominal is not None:
            base.update({k: v for k, v in self.point.nominal.inputs.items()
                         if k in base})
        return {**base, **given}

    def operating_point(self, model, eqs, given: Mapping[str, float]):
        """A system whose solved inputs are not given: its nominal trim; else the steady state
        at the inputs."""
        from lgraph import numerics

        inputs = self.inputs(eqs, given)
        if self.system is not None and self.system.nominal is not None:
            nom = self.point.nominal
            if not any(u in given for u in nom.solve_for):
                known = {k: v for k, v in inputs.items() if k not in nom.solve_for}
                return numerics.trim(model, known, fix=dict(nom.fix),
                                     solve_for=list(nom.solve_for), guess=dict(nom.guess))
        return numerics.steady_state(model, inputs)


def _with_parameters(nl, sets: Mapping[str, float]):
    """The netlist with ``--set`` values replacing or adding ``[parameters]`` entries."""
    from lgraph.constraints import violations

    used = {s.name for s in nl.graph.symbols()}
    inputs = {u.name for u in nl.graph.inputs()}
    problems = []
    for k in sets:
        if k not in used:
            problems.append(f"--set {k}: the netlist {nl.name!r} has no parameter {k!r}; its "
                            f"parameters are {', '.join(sorted(used - inputs)) or 'none'}")
        elif k in inputs:
            problems.append(f"--set {k}: {k!r} is an input; give it with --input {k}=VALUE")
    params = {**nl.parameters, **sets}
    problems += [f"--set: {m}" for m in violations(nl.graph.constraints, params)]
    if problems:
        raise TargetError(problems)
    return replace(nl, parameters=params)


def open_target(args) -> Target:
    """The command's ``file`` (a netlist or a prebuilt system's name) with its ``--set`` values
    (units allowed), as every command opens it."""
    return Target.open(args.file, name_values(getattr(args, "set", None), "--set", "M_L=250",
                                              quantities=True))
