"""The paper's model-based force controllers, Eqs. (27) and (30)-(31), generated from the model.

The servo gain ``K_sv`` and offset ``K_sv,o`` (Eqs. 19-21) are not typed in: they come from
:func:`lgraph.blocks.linearizing_controller` applied to the controller's own model of the servo
(the ideal-supply view, ``P_p = P_s``, ``P_T = 0``, no cross-port leakage, the paper's
assumptions), with the cylinder force ``F_p = A_1 P_1 - A_2 P_2`` as output and ``i_sv`` as
input. On each side of ``i_sv = 0`` this gives ``F_p' = a i_sv + b`` with ``a = K_sv`` and
``b = K_sv,o - A_p v_p`` (Eq. 18).

Force law (one block, ``servo_force_law``)::

    i_sv = (v - b(x)) / a(x),      v = F_d' + K_F (F_d - F) + B_p a_hat

- ``F`` is the measured force: the load cell ``F_s`` (``feedback="sensor"``, the paper's
  Eqs. 27 and 30) or the cylinder force from the chamber pressures (``feedback="pressure"``,
  the generated law of ``linearizing_controller`` verbatim, exact on the controller's model).
- ``a_hat = (F_s - F_gL_hat)/M_L_hat``, the load acceleration from Newton's law and the force
  sensor (Eq. 31), enters only in free motion (``free_motion=True``, Eq. 30); against a wall
  ``v_p = a_p = 0`` and the law is Eq. (27). The paper's Eq. (27) also drops the ``- A_p v_p``
  of ``b`` (``v_p = 0``); ``velocity_term=False`` gives that printed law, the default keeps
  what the derivation gives (the rod moves by the sensor's deflection, ``F/K_s``).
- The law is ``linearizing_controller``'s own, verbatim: its ``Piecewise`` picks the branch
  whose command has that branch's sign (``u_+`` if ``u_+ > 0``, ``u_-`` if ``u_- < 0``, else
  0), then the current limit ``+-i_N``. Sensor feedback and the feedforward of Eq. (30) enter
  through its reference: ``y_d = F_d + F_p - F`` and ``y_d' = F_d' + B_p a_hat`` make its
  ``y_d' + K_F (y_d - F_p)`` the ``v`` above.

The controller's parameters are its own (a :class:`~lgraph.systems.servo.parameters.ServoParameters`
of its own, possibly different from the plant's). The load estimates used at run time stay
parameters of the closed loop so a sweep never recompiles: ``M_L_c`` (estimated load mass),
``F_gL_c`` (estimated load gravity along the axis), ``B_p_c`` (estimated viscous friction),
``K_F``.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from lgraph.blocks import UserBlock, linearizing_controller
from lgraph.memo import remember
from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.plant import SOURCES, symbolic_equations

__all__ = ["FORCE", "force_branches", "servo_force_law"]

#: The controlled force: the cylinder force from the chamber pressures.
FORCE = "A_1*P_1 - A_2*P_2"


@lru_cache(maxsize=8)
def _generated(variant: str, model: ServoParameters):
    """``(law, branches)``: the generated ``i_sv = ...`` in ``y_d``, ``y_d_dot``, ``K_F`` and
    the plant symbols, and ``F_p' = a i_sv + b`` per side, the controller's numbers in
    (derived once per content, then loaded: :func:`lgraph.memo.remember`)."""
    return remember("servo force law", (variant, model), lambda: _generate(variant, model),
                    sources=SOURCES, expect=tuple)


def _generate(variant: str, model: ServoParameters):
    eqs = symbolic_equations(variant, ideal_supply=True)
    names = {q.name for q in eqs.parameters}
    values = {k: v for k, v in model.symbol_values().items() if k in names}
    c = linearizing_controller("mbfc", eqs, output=FORCE, input="i_sv", gain="K_F",
                               assumptions={"G_in": 0}, u_max=model.i_N,
                               parameters=values, shared=["K_F"])
    sub = {sp.Symbol(k): sp.Float(v) for k, v in values.items()}
    branches = tuple((a.xreplace(sub), b.xreplace(sub))
                     for a, b in (c.branches["i_sv > 0"], c.branches["i_sv < 0"]))
    return c.law.rhs.xreplace(sub), branches


def _branches(variant: str, model: ServoParameters) -> tuple[tuple[sp.Expr, sp.Expr], ...]:
    return _generated(variant, model)[1]


def force_branches(model: ServoParameters | None = None, *, variant: str = "servo"
                   ) -> dict[str, tuple[sp.Expr, sp.Expr]]:
    """``F_p' = a i_sv + b`` on each side of ``i_sv = 0``, derived from the controller's model.

    Parameters
    ----------
    model : ServoParameters, optional
        The controller's values of the servo (default: the nominal set).
    variant : {"servo", "servo-constrained"}

    Returns
    -------
    dict
        ``{"i_sv > 0": (K_sv, K_sv,o - A_p v_p), "i_sv < 0": (...)}`` in the symbols
        ``P_1, P_2, P_s, x_p, v_p`` with the controller's numbers substituted.

    Examples
    --------
    >>> br = force_branches()
    >>> sorted(s.name for s in br["i_sv > 0"][0].free_symbols)
    ['P_1', 'P_2', 'P_s', 'x_p']
    """
    pos, neg = _branches(variant, model or ServoParameters())
    return {"i_sv > 0": pos, "i_sv < 0": neg}


def servo_force_law(name: str, *, model: ServoParameters | None = None,
                    feedback: str = "sensor", free_motion: bool = False,
                    variant: str | None = None, velocity_term: bool = True) -> UserBlock:
    """The model-based force controller as a symbolic block.

    Parameters
    ----------
    name : str
        Block name.
    model : ServoParameters, optional
        The controller's model of the servo (its own areas, volumes, valve gains, supply
        pressure and current limit ``i_N``).
    feedback : {"sensor", "pressure"}
        The force fed back: the load cell ``F_s`` (the paper) or ``A_1 P_1 - A_2 P_2``.
    free_motion : bool
        Add the friction feedforward ``B_p a_hat`` of Eq. (30) with ``a_hat`` of Eq. (31).
    variant : str, optional
        Which ideal-supply servo the law is derived on (default: ``"servo"`` in free motion,
        ``"servo-constrained"`` otherwise; the valve and cylinder are the same).
    velocity_term : bool
        Keep the derivation's ``+ A_p v_p / K_sv`` (the ``- A_p v_p`` of ``b``, Eq. 18; default,
        the generated law verbatim). ``False`` sets ``v_p = 0`` in the law: the printed
        Eq. (27), which assumes the constrained rod does not move (it moves by the sensor's
        deflection); the block then has no ``v_p`` input.

    Returns
    -------
    UserBlock
        Inputs ``F_d``, ``F_d_rate`` (the desired force's derivative, given as a signal),
        ``P_1``, ``P_2``, ``P_s`` (the supply pressure the controller assumes), ``x_p``,
        ``v_p`` and, with sensor feedback or in free motion, ``F_s``; output ``i`` [A].
        Parameters of the closed loop: ``K_F`` and, in free motion, ``M_L_c``, ``F_gL_c``,
        ``B_p_c``.

    Examples
    --------
    >>> law = servo_force_law("mbfc", feedback="pressure")
    >>> [p.name for p in law.input_ports]
    ['F_d', 'F_d_rate', 'P_1', 'P_2', 'P_s', 'x_p', 'v_p']
    """
    if feedback not in ("sensor", "pressure"):
        from lgraph.blocks import BlockError

        raise BlockError(f"force law {name!r}: feedback must be 'sensor' or 'pressure', got "
                         f"{feedback!r}")
    model = model or ServoParameters()
    variant = variant or ("servo" if free_motion else "servo-constrained")
    law, _ = _generated(variant, model)
    s = sp.Symbol
    if not velocity_term:
        law = law.xreplace({s("v_p"): sp.Integer(0)})
    F_s = s("F_s")
    F_p = sp.Float(model.A_1) * s("P_1") - sp.Float(model.A_2) * s("P_2")
    y_d, y_d_dot = s("F_d"), s("F_d_rate")
    if feedback == "sensor":
        y_d = y_d + F_p - F_s  # y_d - F_p = F_d - F_s
    if free_motion:
        a_hat = (F_s - s("F_gL_c")) / s("M_L_c")  # Eq. (31)
        y_d_dot = y_d_dot + s("B_p_c") * a_hat
    u = law.xreplace({s("y_d"): y_d, s("y_d_dot"): y_d_dot})
    lim = sp.Float(model.i_N)
    # unevaluated: sympy would compare the large branches with the limits (seconds, no gain)
    u = sp.Min(lim, sp.Max(-lim, u, evaluate=False), evaluate=False)
    inputs = ["F_d", "F_d_rate", "P_1", "P_2", "P_s", "x_p"] + (["v_p"] if velocity_term else [])
    if feedback == "sensor" or free_motion:
        inputs.append("F_s")
    return UserBlock(name, inputs=inputs, outputs={"i": u})
