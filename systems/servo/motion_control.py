"""Position controllers that feed the force law: the paper's Eq. (32) and the PD baseline.

Both produce a desired force ``F_d`` and its rate ``F_d_rate`` for
:func:`~lgraph.systems.servo.force_control.servo_force_law` (free motion). The rate is computed with
the load acceleration of Eq. (31), ``a_hat = (F_s - F_gL_c)/M_L_c``, so no signal is
differentiated numerically and the plant's acceleration is not used.

Model-based (Eq. 32), error dynamics ``e'' + K_V e' + K_P e = 0`` (Eq. 33) when the force
tracks::

    F_d = M_L_c (x_d'' + K_V (v_d - v_p) + K_P (x_d - x_p)) + F_gL_c

PD baseline (fixed gains for the nominal load, no model terms of the load): the paper asks for
"critical damping and natural frequency omega_n = 10 rad/s". We read it as the same
second-order target for the nominal load mass ``M_nom``, without the acceleration feedforward
and with the nominal gravity estimate ``F_g_nom`` (so the comparison isolates what depends on
the load model)::

    F_d = k_p (x_d - x_p) + k_d (v_d - v_p) + F_g_nom,
    k_p = M_nom omega_n^2,  k_d = 2 zeta M_nom omega_n   (zeta = 1)

``F_d`` is a desired *load-cell* force, and the load cell carries the load's weight only (the
piston's weight is carried by the chamber pressures), so ``F_g_nom = M_L,nom g sin(theta_nom)``
of the nominal load, without the piston's. The PD does not know the load: its acceleration
estimate ``a_hat`` (``M_L_c``, ``F_gL_c``) is the nominal load's too
(:func:`lgraph.systems.servo.figures.motion_values`).

``docs/reproduction.md`` explains why a PD acting on the valve current cannot meet that
specification on this servo.
"""

from __future__ import annotations

from lgraph.blocks import UserBlock

__all__ = ["model_based_motion", "pd_motion"]

_INPUTS = ["x_d", "v_d", "a_d", "x_p", "v_p", "F_s"]
_A_HAT = "(F_s - F_gL_c)/M_L_c"


def model_based_motion(name: str) -> UserBlock:
    """Eq. (32) as a block.

    Inputs ``x_d, v_d, a_d`` (desired position and its first two derivatives; the third,
    ``a_d_dot``, is the exact derivative of the signal wired to ``a_d``),
    ``x_p, v_p`` (measured piston position and velocity), ``F_s`` (load cell); outputs
    ``F_d`` and ``F_d_rate``. Parameters: ``M_L_c``, ``F_gL_c``, ``K_P``, ``K_V``.

    Examples
    --------
    >>> b = model_based_motion("pos")
    >>> sorted(p.name for p in b.parameters)
    ['F_gL_c', 'K_P', 'K_V', 'M_L_c']
    """
    return UserBlock(name, inputs=_INPUTS, outputs={
        "F_d": "M_L_c*(a_d + K_V*(v_d - v_p) + K_P*(x_d - x_p)) + F_gL_c",
        "F_d_rate": f"M_L_c*(a_d_dot + K_V*(a_d - {_A_HAT}) + K_P*(v_d - v_p))",
    })


def pd_motion(name: str) -> UserBlock:
    """The fixed-gain PD baseline as a block.

    Same ports as :func:`model_based_motion`; parameters ``k_p`` [N/m], ``k_d`` [N s/m],
    ``F_g_nom`` [N] and, for the rate, ``M_L_c``, ``F_gL_c``.

    Examples
    --------
    >>> sorted(p.name for p in pd_motion("pd").parameters)
    ['F_gL_c', 'F_g_nom', 'M_L_c', 'k_d', 'k_p']
    """
    return UserBlock(name, inputs=_INPUTS, outputs={
        "F_d": "k_p*(x_d - x_p) + k_d*(v_d - v_p) + F_g_nom",
        "F_d_rate": f"k_p*(v_d - v_p) + k_d*(a_d - {_A_HAT})",
    })
