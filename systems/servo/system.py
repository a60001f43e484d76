"""The prebuilt systems ``servo`` and ``servo-constrained`` for the ``lgraph`` command line.

Registered under the entry-point group ``lgraph.systems``. Settings are the primary fields of
:class:`~lgraph.systems.servo.parameters.ServoParameters` (``--set M_L=500``), plus ``ideal_supply``
(``--set ideal_supply=1``: the controller's view, lines removed) and, for the constrained
variant, the contact force ``F_wall`` of its nominal point.

The nominal operating point: the rod at ``x_0`` (mid-stroke), at rest; for free motion the bias
current that holds the load on the incline is solved for (:func:`lgraph.trim`); against the
wall, the current that presses with ``F_wall``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lgraph.io.prebuilt import NominalPoint, PrebuiltSystem, Setting
from lgraph.systems.servo.controllers import CONSTRAINED_CONTROLLERS, CONTROLLERS
from lgraph.systems.servo.parameters import DISPLAY_UNITS, ServoParameters, derived_rows
from lgraph.systems.servo.plant import servo_graph, symbolic_equations

__all__ = ["SERVO", "SERVO_CONSTRAINED", "parameters_of"]

_EXTRA = ("ideal_supply", "F_wall")


def parameters_of(settings: Mapping[str, float]) -> ServoParameters:
    """The :class:`ServoParameters` of command-line settings."""
    return ServoParameters().with_values({k: v for k, v in settings.items() if k not in _EXTRA})


def _settings(constrained: bool) -> tuple[Setting, ...]:
    rows = [Setting(r["name"], r["default"], r["unit"], r["description"], r["source"])
            for r in ServoParameters.describe()]
    rows.append(Setting("ideal_supply", 0.0, "1", "1: the controller's view (P_p = P_s, "
                        "P_T = 0, lines removed); 0: the full model", "the paper, Eqs. 19-21"))
    if constrained:
        rows.append(Setting("F_wall", 2000.0, "N", "sensor force against the wall at the "
                            "nominal point", "assumed"))
    return tuple(rows)


def _equations(variant: str):
    def equations(settings: Mapping[str, float]):
        return symbolic_equations(variant, ideal_supply=bool(settings.get("ideal_supply")))
    return equations


def _graph(variant: str):
    def graph(settings: Mapping[str, float]):
        return servo_graph(variant, ideal_supply=bool(settings.get("ideal_supply")))
    return graph


def _resolve(settings: Mapping[str, float]) -> dict[str, float]:
    return parameters_of(settings).symbol_values()


def _nominal(constrained: bool):
    def nominal(settings: Mapping[str, float]) -> NominalPoint:
        p = parameters_of(settings)
        ideal = bool(settings.get("ideal_supply"))
        guess = {"P_1": p.P_s / 2, "P_2": p.P_s / 2}
        if not ideal:
            guess.update(P_CL1=p.P_s, P_CL2=0.0)
        fix = {"v_p": 0.0, "x_p": p.x_0}
        if constrained:
            fix = {"v_p": 0.0, "x_p": p.x_0, "F_Ks": settings.get("F_wall", 2000.0)}
        return NominalPoint({"P_s": p.P_s}, fix, ("i_sv",), guess)
    return nominal


def _derived(settings: Mapping[str, float]) -> list[dict[str, Any]]:
    """The derived values of :class:`ServoParameters` with the unit and formula their
    docstrings state (:func:`~lgraph.systems.servo.parameters.derived_rows`)."""
    return derived_rows(parameters_of(settings))


def _compare(variant: str):
    def run(settings: Mapping[str, float], fmt: str) -> str:
        from lgraph.systems.servo.report import compare_paper

        return compare_paper(variant, parameters_of(settings), fmt=fmt)
    return run


SERVO = PrebuiltSystem(
    "servo",
    "the paper's electrohydraulic servo (Fig. 3): supply and return lines, four-land valve "
    "bridge, single-rod cylinder, force sensor, load on an incline (10 states)",
    _equations("servo"), _settings(False), _resolve, _nominal(False),
    {"compare-paper": _compare("servo")}, _graph("servo"), _derived,
    display_units=DISPLAY_UNITS, controllers=CONTROLLERS,
)

SERVO_CONSTRAINED = PrebuiltSystem(
    "servo-constrained",
    "the servo with its rod pushing a fixed wall through the force sensor (9 states)",
    _equations("servo-constrained"), _settings(True), _resolve, _nominal(True),
    {"compare-paper": _compare("servo-constrained")}, _graph("servo-constrained"), _derived,
    display_units=DISPLAY_UNITS, controllers=CONSTRAINED_CONTROLLERS,
)
