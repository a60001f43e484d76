"""The paper's closed loops on the prebuilt servo: built once, compiled once, varied by values.

- :func:`constrained_force_loop`: Eq. (27) on the rod pushing a wall (Figs. 5a, 5b);
- :func:`free_force_loop`: Eq. (30) with Eq. (31) in free motion (Fig. 5c);
- :func:`motion_loop`: Eq. (32) (``kind="model_based"``) or the PD baseline (``kind="pd"``)
  feeding the free-motion force law (Figs. 6a, 6b);
- beyond the paper, ``law="full"`` of the force loops and ``kind="model_based_full"``: the
  force law generated from a richer view (:mod:`lgraph.systems.servo.full_control`), its
  switches ``full_*`` parameters of the loop.

Every loop's parameters are the plant's (paper names, :meth:`ServoParameters.symbol_values`),
the supply ``p_s`` the plant sees, ``p_s_c`` the controller assumes, the gains and load
estimates of the controller (``K_F``, ``K_P``, ``K_V``, ``M_L_c``, ``F_gL_c``, ``B_p_c``,
``k_p``, ``k_d``, ``F_g_nom``) and the reference's (``x_a`` amplitude, ``f_d`` frequency).
:func:`loop_values` gives them all; a change of load mass, angle or frequency is
:meth:`ClosedLoopModel.with_parameters`, never a recompilation.

The controller's command is the valve current ``i_sv`` (connected directly, as in the paper,
which has no current-amplifier dynamics); the closed loop keeps the controller's output as a
named intermediate computed once per evaluation (:mod:`lgraph.blocks.lowering`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache

from lgraph.blocks import Constant, Diagram, LowPass, Sine, Step
from lgraph.blocks.closedloop import ClosedLoop, ClosedLoopModel
from lgraph.memo import remember
from lgraph.systems.servo.force_control import servo_force_law
from lgraph.systems.servo.full_control import SWITCHES, full_force_law
from lgraph.systems.servo.motion_control import model_based_motion, pd_motion
from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.plant import SOURCES, symbolic_equations

__all__ = [
    "ControllerSettings",
    "LoopSpec",
    "compiled",
    "constrained_force_loop",
    "free_force_loop",
    "loop_values",
    "motion_loop",
]

#: Time constant of the port pressure transducers of ``model_based_full`` [s] (a bandwidth of
#: 1.6 kHz; strain-gauge and piezoresistive transducers reach several kHz).
TAU_PT = 1.0e-4


@dataclass(frozen=True)
class ControllerSettings:
    """Gains and the controller's beliefs about the load (its own, not the plant's).

    Attributes
    ----------
    K_F : float
        Force error gain [1/s] (the paper: 100).
    K_P, K_V : float
        Position and velocity error gains [1/s^2], [1/s] (the paper: 100, 20).
    omega_n, zeta : float
        The PD baseline's target (the paper: 10 rad/s, critical damping).
    M_L, theta_deg, B_p, P_s : float or None
        The controller's load mass, angle, viscous friction and supply pressure; ``None``:
        the plant's value.
    """

    K_F: float = 100.0
    K_P: float = 100.0
    K_V: float = 20.0
    omega_n: float = 10.0
    zeta: float = 1.0
    M_L: float | None = None
    theta_deg: float | None = None
    B_p: float | None = None
    P_s: float | None = None


def loop_values(plant: ServoParameters | None = None,
                controller: ControllerSettings | None = None, *,
                nominal: ServoParameters | None = None, x_a: float = 0.02, f_d: float = 1.0
                ) -> dict[str, float]:
    """Every parameter value of the paper's loops.

    Parameters
    ----------
    plant : ServoParameters
        The plant's values.
    controller : ControllerSettings
        Gains and the controller's beliefs (``None`` fields take the plant's values).
    nominal : ServoParameters
        The load the PD gains are fixed for (default: the nominal set).
    x_a, f_d : float
        Amplitude [m] and frequency [Hz] of the desired motion.

    Examples
    --------
    >>> v = loop_values(ServoParameters(M_L=500.0))
    >>> v["M_L"], v["M_L_c"], round(v["k_p"])
    (500.0, 500.0, 10500)
    """
    p = plant or ServoParameters()
    c = controller or ControllerSettings()
    nom = nominal or ServoParameters()
    m_l = p.M_L if c.M_L is None else c.M_L
    th = p.theta_deg if c.theta_deg is None else c.theta_deg
    m_nom = nom.M_L + nom.M_p
    out = dict(p.symbol_values())
    out.update(
        p_s=p.P_s, p_s_c=p.P_s if c.P_s is None else c.P_s, K_F=c.K_F, K_P=c.K_P, K_V=c.K_V,
        M_L_c=m_l, F_gL_c=m_l * p.g * math.sin(math.radians(th)),
        B_p_c=p.B_p if c.B_p is None else c.B_p,
        k_p=m_nom * c.omega_n**2, k_d=2 * c.zeta * m_nom * c.omega_n,
        F_g_nom=nom.F_gL, x_a=x_a, f_d=f_d, tau_Pt=TAU_PT, **dict.fromkeys(SWITCHES, 1.0))
    return out


@dataclass(frozen=True)
class LoopSpec:
    """A built closed loop and the names the figures read."""

    closed_loop: ClosedLoop
    force: str  # the force the figure plots (load cell)
    command: str  # the controller's current command


def _plant(d: Diagram, variant: str, ideal: bool):
    plant = d.plant(symbolic_equations(variant, ideal_supply=ideal), name="servo")
    d.connect(Constant("supply", "p_s"), plant["P_s"])
    return plant


def _drive(d: Diagram, law, plant) -> None:
    d.connect(law["i"], plant["i_sv"])


def _wire_law(d: Diagram, law, plant, F_s) -> None:
    ports = {p.name for p in law.input_ports}
    for n in ("P_1", "P_2", "x_p", "v_p"):
        if n in ports:
            d.connect(plant[n], law[n])
    if "P_p" in ports:  # the valve's port pressures (chamber pressure and its land's drop),
        # algebraic in the valve current: read through first-order transducers (tau_Pt)
        for n, expr, start in (("P_p", "P_1 + P_R1", "p_s"), ("P_T", "P_2 - P_R3", 0.0)):
            sensor = LowPass(f"{n}_sensor", "tau_Pt", initial=start)
            d.connect(plant.output(expr, name=n), sensor["u"])
            d.connect(sensor["y"], law[n])
    d.connect(Constant("supply_c", "p_s_c"), law["P_s"])
    if any(p.name == "F_s" for p in law.input_ports):
        d.connect(F_s, law["F_s"])


def constrained_force_loop(*, model: ServoParameters | None = None, feedback: str = "sensor",
                           ideal_supply: bool = False, step: tuple[float, float, float] = (
                               2000.0, 4000.0, 0.2), velocity_term: bool = False,
                           law: str = "paper") -> LoopSpec:
    """Eq. (27) on the constrained servo, tracking a step of desired force.

    Parameters
    ----------
    model : ServoParameters
        The controller's model (default nominal).
    feedback : {"sensor", "pressure"}
        See :func:`~lgraph.systems.servo.force_control.servo_force_law`.
    ideal_supply : bool
        Plant without lines (the controller's own view).
    step : (initial, final, time)
        The desired force [N] before and after the step time [s].
    velocity_term : bool
        ``False`` (default): the printed Eq. (27), ``v_p = 0`` in the law; ``True``: the law
        as derived, with ``+ A_p v_p / K_sv`` (see
        :func:`~lgraph.systems.servo.force_control.servo_force_law`).
    law : {"paper", "full"}
        ``"full"``: :func:`~lgraph.systems.servo.full_control.full_force_law` (sensor
        feedback; its velocity term is the loop parameter ``full_velocity``, so
        ``feedback="pressure"`` and ``velocity_term=True`` are refused with it).
    """
    _check_law(law, ideal_supply, feedback=feedback, velocity_term=velocity_term)
    args = (model, feedback, ideal_supply, step, velocity_term) + (
        (law,) if law != "paper" else ())
    return _remembered("constrained force loop", args, lambda: _constrained(*args))


def _remembered(kind: str, arguments: tuple, build) -> LoopSpec:
    """``build()`` (a LoopSpec), or the same closed loop stored by an earlier process: its
    diagram, assembly and the equations ``compile`` needs (lgraph.memo)."""
    def make():
        spec = build()
        spec.closed_loop.numeric_equations  # noqa: B018 - derived now, stored with the loop
        return spec

    return remember(kind, arguments, make, sources=SOURCES, expect=LoopSpec)


def _check_law(law: str, ideal_supply: bool, *, feedback: str = "sensor",
               velocity_term: bool = False) -> None:
    from lgraph.blocks import BlockError

    if law not in ("paper", "full"):
        raise BlockError(f"force loop: law must be 'paper' or 'full', got {law!r}")
    if law != "full":
        return
    problems = []
    if ideal_supply:
        problems.append("law='full' measures the valve's port pressures, which a plant "
                        "without lines (ideal_supply=True) does not have; give "
                        "ideal_supply=False")
    if feedback != "sensor":
        problems.append(f"law='full' feeds back the force sensor; feedback={feedback!r} is "
                        "for law='paper' (give feedback='sensor' or leave it out)")
    if velocity_term:
        problems.append("law='full' has its velocity term as the loop parameter "
                        "full_velocity (on by default; set it with with_parameters); "
                        "velocity_term=True is for law='paper' (leave it out)")
    if problems:
        raise BlockError("force loop: " + "; ".join(problems))


def _law(law: str, model, **options):
    if law == "full":
        return full_force_law("mbfc", model=model,
                              free_motion=options.get("free_motion", False))
    return servo_force_law("mbfc", model=model, **options)


def _constrained(model, feedback, ideal_supply, step, velocity_term, law="paper") -> LoopSpec:
    d = Diagram("constrained-force" + ("-full" if law == "full" else ""))
    plant = _plant(d, "servo-constrained", ideal_supply)
    F_s = plant.output("F_Ks + F_FS_B", name="F_s")
    law = _law(law, model, feedback=feedback, velocity_term=velocity_term)
    f0, f1, ts = step
    ref = Step("F_d", f1 - f0, time=ts, initial=f0)
    d.connect(ref["y"], law["F_d"])
    d.connect(Constant("F_d_rate", 0.0), law["F_d_rate"])
    _wire_law(d, law, plant, F_s)
    _drive(d, law, plant)
    return LoopSpec(d.build(), "servo.F_s", "mbfc.i")


def free_force_loop(reference, *, model: ServoParameters | None = None,
                    law: str = "paper") -> LoopSpec:
    """Eq. (30) with Eq. (31) on the free servo, tracking ``reference`` (a source whose
    ``y`` is the desired force and ``y_dot`` its derivative, e.g. a ``RandomSignal``);
    ``law="full"``: the force law of ``model_based_full``.

    A reference with :attr:`~lgraph.blocks.numeric.SignalSource.content` (a ``RandomSignal``)
    is stored with the loop across processes; another one is built every time."""
    _check_law(law, False)
    content = getattr(reference, "content", None)
    if content is None:
        return _free(reference, model, law)
    key = (content, model) + ((law,) if law != "paper" else ())
    return _remembered("free force loop", key, lambda: _free(reference, model, law))


def _free(reference, model, law="paper") -> LoopSpec:
    d = Diagram("free-force" + ("-full" if law == "full" else ""))
    plant = _plant(d, "servo", False)
    F_s = plant.output("F_Ks + F_FS_B", name="F_s")
    law = _law(law, model, free_motion=True)
    d.connect(reference["y"], law["F_d"])
    d.connect(reference["y_dot"], law["F_d_rate"])
    _wire_law(d, law, plant, F_s)
    _drive(d, law, plant)
    return LoopSpec(d.build(), "servo.F_s", "mbfc.i")


def motion_loop(kind: str = "model_based", *, model: ServoParameters | None = None,
                ideal_supply: bool = False) -> LoopSpec:
    """Eq. (32) or the PD baseline feeding Eq. (30), tracking
    ``x_d = x_0 + x_a sin(2 pi f_d t)`` (``x_0`` the plant's nominal rod position);
    ``kind="model_based_full"``: Eq. (32) feeding the force law of ``model_based_full``."""
    if kind not in ("model_based", "pd", "model_based_full"):
        from lgraph.blocks import BlockError

        raise BlockError(f"motion loop: kind must be 'model_based', 'pd' or "
                         f"'model_based_full', got {kind!r}")
    if kind == "model_based_full":
        _check_law("full", ideal_supply)
    return _remembered("motion loop", (kind, model, ideal_supply),
                       lambda: _motion(kind, model, ideal_supply))


def _motion(kind, model, ideal_supply) -> LoopSpec:
    p = model or ServoParameters()
    d = Diagram(f"motion-{kind}")
    plant = _plant(d, "servo", ideal_supply)
    F_s = plant.output("F_Ks + F_FS_B", name="F_s")
    pos = pd_motion("pos") if kind == "pd" else model_based_motion("pos")
    law = _law("full" if kind == "model_based_full" else "paper", model, free_motion=True)
    xd = Sine("x_d", "x_a", "f_d", offset=p.x_0)
    d.connect(xd["y"], pos["x_d"])
    d.connect(xd["y_dot"], pos["v_d"])
    d.connect(xd["y_ddot"], pos["a_d"])
    d.connect(plant["x_p"], pos["x_p"])
    d.connect(plant["v_p"], pos["v_p"])
    d.connect(F_s, pos["F_s"])
    d.connect(pos["F_d"], law["F_d"])
    d.connect(pos["F_d_rate"], law["F_d_rate"])
    _wire_law(d, law, plant, F_s)
    _drive(d, law, plant)
    return LoopSpec(d.build(), "servo.F_s", "mbfc.i")


def backend() -> str:
    """The backend the paper's loops compile with: ``"numba"`` when installed, else Python.

    ``backend="auto"`` means Python, because one short run never repays numba's fixed cost;
    the figures run each loop many times (cases, frequencies) and one saturating PD run needs
    about 10^6 right-hand-side calls, which is where numba pays. ``$LGRAPH_BACKEND`` overrides.
    """
    from lgraph.numerics import jit

    if os.environ.get(jit.ENV, "").strip():
        return jit.auto_backend()
    return "numba" if jit.available() else "python"


@lru_cache(maxsize=16)
def compiled(name: str, *args) -> tuple[LoopSpec, ClosedLoopModel]:
    """Build and compile one of the loops once per process, with the nominal values.

    ``name``: ``"constrained"`` (Figs. 5a-5b, the printed Eq. 27), ``"constrained-full"``
    (the law as derived, with ``+ A_p v_p / K_sv``), ``"constrained-ideal"`` and
    ``"constrained-pressure-ideal"`` (no lines; the latter with pressure feedback, the
    generated law verbatim), ``"free"`` (Fig. 5c; ``args``: the reference source),
    ``"model_based"``, ``"pd"`` (Fig. 6) and ``"model_based-ideal"``, ``"pd-ideal"``; beyond
    the paper ``"constrained-model_based_full"``, ``"free-model_based_full"`` and
    ``"model_based_full"`` (:mod:`lgraph.systems.servo.full_control`).
    Change values with :meth:`ClosedLoopModel.with_parameters` and :func:`loop_values`.
    """
    if name == "constrained":
        spec = constrained_force_loop()
    elif name == "constrained-full":
        spec = constrained_force_loop(velocity_term=True)
    elif name == "constrained-pressure-ideal":
        spec = constrained_force_loop(feedback="pressure", ideal_supply=True, velocity_term=True)
    elif name == "constrained-ideal":
        spec = constrained_force_loop(ideal_supply=True)
    elif name == "constrained-model_based_full":
        spec = constrained_force_loop(law="full")
    elif name == "free":
        spec = free_force_loop(*args)
    elif name == "free-model_based_full":
        spec = free_force_loop(*args, law="full")
    elif name in ("model_based", "pd", "model_based_full"):
        spec = motion_loop(name)
    elif name in ("model_based-ideal", "pd-ideal"):
        spec = motion_loop(name.split("-")[0], ideal_supply=True)
    else:
        raise KeyError(name)
    return spec, spec.closed_loop.compile(loop_values(), ignore_unknown=True,
                                          backend=backend())
