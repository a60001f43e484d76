"""The servo's controllers as exportable laws (``lgraph export c servo``).

Each law is the expression the closed loops of :mod:`lgraph.systems.servo.loops` run, taken
from the same blocks (generated from the graph by :func:`lgraph.blocks.linearizing_controller`),
with the block's port symbols renamed to plain names:

- ``force``: the printed Eq. (27) (``K_sv``, ``K_sv,o``, load-cell feedback, ``v_p = 0``),
  the law of Figs. 5a-5b (:func:`~lgraph.systems.servo.force_control.servo_force_law`);
- ``position``: Eq. (32) feeding Eq. (30) with the acceleration estimate of Eq. (31), the
  model-based law of Fig. 6 (:mod:`lgraph.systems.servo.motion_control`);
- ``model_based_full``: Eq. (32) feeding the force law of ``model_based_full``
  (:mod:`lgraph.systems.servo.full_control`), its switches parameters.

Parameter defaults are the loops' (:func:`~lgraph.systems.servo.loops.loop_values` at the
settings); the controller's model numbers (areas, volumes, valve gains, ``i_N``) are the
settings' values, substituted when the law is generated.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from lgraph.io.controllers import Controller, ControllerLaw, LawVariable

__all__ = ["CONSTRAINED_CONTROLLERS", "CONTROLLERS", "block_law"]

_SIGNALS: dict[str, tuple[str, str]] = {
    "F_d": ("N", "desired load-cell force"),
    "F_d_rate": ("N/s", "time derivative of the desired force"),
    "P_1": ("Pa", "cap-side chamber pressure (measured)"),
    "P_2": ("Pa", "rod-side chamber pressure (measured)"),
    "P_s": ("Pa", "supply pressure the controller assumes"),
    "P_p": ("Pa", "pressure at the valve's P port (measured)"),
    "P_T": ("Pa", "pressure at the valve's T port (measured)"),
    "x_p": ("m", "piston position (measured)"),
    "v_p": ("m/s", "piston velocity (measured)"),
    "F_s": ("N", "load-cell force (measured)"),
    "x_d": ("m", "desired piston position"),
    "v_d": ("m/s", "desired velocity"),
    "a_d": ("m/s^2", "desired acceleration"),
    "a_d_dot": ("m/s^3", "desired jerk (time derivative of a_d)"),
}
_PARAMETERS: dict[str, tuple[str, str]] = {
    "K_F": ("1/s", "force error gain"),
    "K_P": ("1/s^2", "position error gain"),
    "K_V": ("1/s", "velocity error gain"),
    "M_L_c": ("kg", "the controller's load mass"),
    "F_gL_c": ("N", "the controller's load weight along the incline"),
    "B_p_c": ("N*s/m", "the controller's viscous friction coefficient"),
    "full_ports": ("1", "1: use the measured port pressures P_p, P_T; 0: P_p = P_s, P_T = 0"),
    "full_velocity": ("1", "1: keep + A_p v_p / K_sv; 0: v_p = 0 in the law"),
    "full_coulomb": ("1", "1: add the Coulomb friction slope times a_hat"),
    "full_piston_mass": ("1", "1: add the piston mass's share of the reference rate"),
}
_OUTPUTS: dict[str, tuple[str, str]] = {
    "i": ("A", "valve current command, limited to +-i_N"),
    "F_d": ("N", "desired load-cell force of Eq. (32)"),
    "F_d_rate": ("N/s", "its time derivative"),
}


def block_law(block, output: str) -> sp.Expr:
    """A symbolic block's output with its port symbols renamed to the ports' names (an input
    ``u``'s derivative to ``u_dot``).

    Examples
    --------
    >>> from lgraph.systems.servo.motion_control import model_based_motion
    >>> sorted(s.name for s in block_law(model_based_motion("pos"), "F_d").free_symbols)
    ['F_gL_c', 'K_P', 'K_V', 'M_L_c', 'a_d', 'v_d', 'v_p', 'x_d', 'x_p']
    """
    plain: dict[sp.Symbol, sp.Symbol] = {}
    for p in block.input_ports:
        plain[block.input_symbols(p.name)[0]] = sp.Symbol(p.name)
        plain[block.input_derivative_symbols(p.name)[0]] = sp.Symbol(f"{p.name}_dot")
    return block.outputs[output][0].xreplace(plain)


def _law(description: str, outputs: Mapping[str, sp.Expr], settings) -> ControllerLaw:
    from lgraph.systems.servo.loops import loop_values
    from lgraph.systems.servo.system import parameters_of

    defaults = loop_values(parameters_of(settings))
    used = set().union(*(e.free_symbols for e in outputs.values()))
    names = {s.name for s in used}
    ins = [LawVariable(n, *_SIGNALS[n]) for n in _SIGNALS if n in names]
    pars = [LawVariable(n, *_PARAMETERS[n], default=float(defaults[n])) for n in _PARAMETERS
            if n in names]
    outs = [LawVariable(n, *_OUTPUTS[n], expression=e) for n, e in outputs.items()]
    law = ControllerLaw(description, tuple(outs), tuple(ins), tuple(pars))
    law.check()
    return law


def _force(settings) -> ControllerLaw:
    from lgraph.systems.servo.force_control import servo_force_law
    from lgraph.systems.servo.system import parameters_of

    b = servo_force_law("mbfc", model=parameters_of(settings), feedback="sensor",
                        velocity_term=False)
    return _law("The model-based force law of Eq. (27), i = (F_d' + K_F (F_d - F_s) - K_sv,o)"
                "/K_sv, as printed (v_p = 0, the rod against a wall), load-cell feedback, "
                "limited to +-i_N; K_sv and K_sv,o generated by lgraph from the servo's graph "
                "(lgraph.systems.servo.force_control.servo_force_law, the law of Fig. 5a).",
                {"i": block_law(b, "i")}, settings)


def _motion(settings, full: bool) -> ControllerLaw:
    from lgraph.systems.servo.force_control import servo_force_law
    from lgraph.systems.servo.full_control import full_force_law
    from lgraph.systems.servo.motion_control import model_based_motion
    from lgraph.systems.servo.system import parameters_of

    p = parameters_of(settings)
    pos = model_based_motion("pos")
    force = (full_force_law("mbfc", model=p, free_motion=True) if full
             else servo_force_law("mbfc", model=p, free_motion=True))
    F_d, F_d_rate = block_law(pos, "F_d"), block_law(pos, "F_d_rate")
    i = block_law(force, "i").xreplace({sp.Symbol("F_d"): F_d, sp.Symbol("F_d_rate"): F_d_rate})
    outs = {"i": i, "F_d": F_d, "F_d_rate": F_d_rate}
    if full:
        return _law("Beyond the paper: Eq. (32) feeding the force law of model_based_full "
                    "(generated by lgraph from the servo's graph with the valve's port "
                    "pressures measured, the friction slope and the piston mass; "
                    "lgraph.systems.servo.full_control), its parts switched by the full_* "
                    "parameters (1 on, 0 off).", outs, settings)
    return _law("The model-based position law: Eq. (32), F_d = M_L_c (a_d + K_V (v_d - v_p) + "
                "K_P (x_d - x_p)) + F_gL_c, feeding the force law of Eq. (30) with the "
                "acceleration estimate of Eq. (31), a_hat = (F_s - F_gL_c)/M_L_c; K_sv and "
                "K_sv,o generated by lgraph from the servo's graph, limited to +-i_N "
                "(lgraph.systems.servo.motion_control, the model-based law of Fig. 6).",
                outs, settings)


def _position(settings) -> ControllerLaw:
    return _motion(settings, False)


def _full(settings) -> ControllerLaw:
    return _motion(settings, True)


_FORCE = Controller("force", "Eq. (27): the model-based force law (K_sv, K_sv,o), Fig. 5a",
                    _force)

#: The controllers of the prebuilt ``servo``.
CONTROLLERS: dict[str, Controller] = {
    "force": _FORCE,
    "position": Controller("position", "Eqs. (30)-(32): the model-based position law feeding "
                           "the force law (Fig. 6)", _position),
    "model_based_full": Controller("model_based_full", "Eq. (32) feeding the force law of "
                                   "model_based_full (beyond the paper)", _full),
}

#: The controllers of the prebuilt ``servo-constrained``.
CONSTRAINED_CONTROLLERS: dict[str, Controller] = {"force": _FORCE}
