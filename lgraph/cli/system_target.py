"""The study target of ``lgraph sweep`` for a prebuilt system (a netlist's is
:class:`lgraph.sweeps.targets.ModelTarget` itself).

Kept apart from :mod:`lgraph.cli.sweep` so that parsing the command line loads no sweeps.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lgraph.cli.target import Target, TargetError
from lgraph.sweeps.targets import ModelTarget

__all__ = ["SystemTarget"]


class SystemTarget(ModelTarget):
    """A prebuilt system at one point: its settings changed (parameter values resolved again,
    no recompilation), started at its nominal operating point like ``lgraph simulate``."""

    def __init__(self, target: Target, model, metrics, t_span, given: Mapping[str, float],
                 steady: bool, options: Mapping[str, Any]):
        super().__init__(model, metrics, t_span, None, options)
        self.name, self.settings = target.name, dict(target.settings or {})
        self.given, self.steady = dict(given), steady
        self.settable = {s.name for s in target.system.parameters}
        self._system = target.system

    def __getstate__(self) -> dict[str, Any]:
        # a system's functions may be closures: a worker looks the system up by name
        return {**self.__dict__, "_system": None}

    @property
    def system(self):
        if self._system is None:
            from lgraph.io.prebuilt import get_system

            self._system = get_system(self.name)
        return self._system

    @property
    def description(self) -> str:
        return f"system {self.name!r}"

    def fingerprint_fields(self, swept=()) -> dict[str, Any]:
        """The model target's fields, and the system's ``--set`` and ``--input`` values and
        start (see :mod:`lgraph.sweeps.fingerprint`)."""
        def fixed(d):
            return {k: v for k, v in d.items() if k not in swept}

        return {**super().fingerprint_fields(swept),
                "settings": {"set": fixed(self.settings), "input": fixed(self.given),
                             "start": "operating point" if self.steady else "zero"}}

    def check(self, names) -> None:
        unknown = [n for n in names if n not in self.settable and n not in self.model.inputs]
        if unknown:
            raise TargetError(f"{', '.join(unknown)}: not settings or inputs of the system "
                              f"{self.name!r}; settings: {', '.join(sorted(self.settable))};"
                              f" inputs: {', '.join(self.model.inputs) or 'none'}")

    def run(self, point: Mapping[str, float]):
        from lgraph import numerics

        system = self.system
        settings = {**self.settings,
                    **{k: v for k, v in point.items() if k in self.settable}}
        at = system.at(settings)  # the point's settings, resolved once
        s = dict(at.settings)
        values = system.resolve(s) if system.resolve is not None else s
        model = self.model.with_parameters({k: v for k, v in values.items()
                                            if k in self.model.parameter_names})
        given = {**self.given, **{k: v for k, v in point.items() if k in self.model.inputs}}
        base = {n: 0.0 for n in model.inputs}
        x0: Any = None
        if system.nominal is not None:
            nom = at.nominal
            base.update({k: v for k, v in nom.inputs.items() if k in base})
            if self.steady and not any(u in given for u in nom.solve_for):
                known = {k: v for k, v in {**base, **given}.items() if k not in nom.solve_for}
                x0 = numerics.trim(model, known, fix=dict(nom.fix),
                                   solve_for=list(nom.solve_for), guess=dict(nom.guess))
        inputs = {**base, **given}
        if self.steady and x0 is None:
            x0 = numerics.steady_state(model, inputs)
        if x0 is not None:
            inputs = {**dict(x0.u), **given}
        return numerics.simulate(model, self.t_span, x0=x0, inputs=inputs, **self.options)
