"""The paper's Figs. 5a-5c and 6a-6b reproduced: each function returns the data (and the
matplotlib figure, key ``"figure"``), and writes the figure (``<name>.png``, or ``.svg``/``.pdf``
with ``fmt``) and a JSON of metrics into ``out``. How they look (1,200 px wide at 150 dpi,
legends beside the axes, one colour per case) is :mod:`lgraph.systems.servo.figure_style`.

The loops are built and compiled once per process (:func:`lgraph.systems.servo.loops.compiled`);
load mass, angle and frequency change by parameter values only. Progress goes to ``progress``
(a callable taking a line, e.g. a writer to stderr).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lgraph.blocks import RandomSignal
from lgraph.numerics import RangeError, SolverError
from lgraph.systems.servo.figure_style import case_colours, figure, legend_outside, save
from lgraph.systems.servo.loops import ControllerSettings, compiled, loop_values
from lgraph.systems.servo.parameters import ServoParameters

__all__ = ["FIG6A_CASES", "FIG6B_AMPLITUDES", "FIG6B_FREQUENCIES", "MOTION_KINDS",
           "draw_fig6a", "fig5a", "fig5b", "fig5c", "fig6a", "fig6b", "held", "motion_values",
           "rest", "sine_fit", "tracking"]

Progress = Callable[[str], None]

#: (load mass [kg], angle [deg]) of Fig. 6a; the controller knows the load (its model).
FIG6A_CASES = ((100.0, 30.0), (50.0, 30.0), (500.0, 30.0), (100.0, 0.0), (100.0, 90.0),
               (500.0, 90.0))
#: Frequencies of Fig. 6b [Hz].
FIG6B_FREQUENCIES = tuple(float(f) for f in range(1, 11))
#: Amplitudes of Fig. 6b [m]: the paper's case (first) and the two around it.
FIG6B_AMPLITUDES = (0.002, 0.001, 0.004)
#: The Fig. 6 controllers: the paper's two and, beyond the paper, ``model_based_full``.
MOTION_KINDS = ("model_based", "pd", "model_based_full")
_LABEL = {"model_based": "model-based", "pd": "PD", "model_based_full": "model-based full"}
STEP = (2000.0, 4000.0, 0.2)  # Fig. 5a: desired force before/after [N], step time [s]


def _quiet(_line: str) -> None:
    pass


def held(p: ServoParameters, force: float, *, lines: bool = True) -> dict[str, float]:
    """Rest state with the sensor carrying ``force`` (the load held, or pressed on the wall):
    rod at ``x_0``, ``P_2 = 20 bar`` and ``P_1`` from the force balance, the supply line at
    ``P_s`` (when the plant has ``lines``)."""
    P_2 = 2.0e6
    P_1 = (force + p.F_gp + p.A_2 * P_2) / p.A_1
    out = {"P_1": P_1, "P_2": P_2, "x_p": p.x_0, "F_Ks": force}
    if lines:
        out["P_CL1"] = p.P_s
    return out


def crossing_time(t: np.ndarray, y: np.ndarray, level: float, after: float) -> float:
    """First time after ``after`` at which ``y`` reaches ``level`` (linear interpolation)."""
    k = np.flatnonzero((t > after) & (y >= level))
    if not k.size:
        return math.nan
    j = k[0]
    return float(t[j - 1] + (level - y[j - 1]) * (t[j] - t[j - 1]) / (y[j] - y[j - 1]))


def rest(model, guess: dict[str, float]) -> dict[str, float]:
    """The closed loop's equilibrium at ``t = 0`` (its sources at their initial values),
    solved by :func:`lgraph.steady_state` from ``guess`` (e.g. :func:`held`): every state,
    the chamber pressures where the valve's leakage balances, not the guess's ``P_2``."""
    import lgraph

    return dict(lgraph.steady_state(model.model, model.input_signals, x_guess=guess,
                                    t=0.0).x)


def _constrained_run(progress: Progress, name: str = "constrained"):
    """Fig. 5a-5b's step, from the loop's rest at the initial desired force."""
    progress(f"fig5: building and compiling the {name} force loop")
    spec, model = compiled(name)
    progress(f"fig5: simulating the {name} force step from rest")
    p = ServoParameters()
    res = model.simulate(0.4, x0=rest(model, held(p, STEP[0])), t_eval=4001)
    return spec, res, p


def _tau(spec, res) -> float:
    f0, f1, ts = STEP
    return crossing_time(res.t, res[spec.force], f0 + (1 - math.exp(-1)) * (f1 - f0), ts) - ts


def fig5a(out: Path | str | None = None, *, progress: Progress = _quiet,
          fmt: str = "png") -> dict:
    """Constrained force step with ``K_F = 100`` beside the ideal first-order response.

    Returns ``{"figure": "5a", "K_F": 100.0, "tau_ideal": 0.01, "tau_measured": ...,
    "tau_full": ...}``: the time the load-cell force takes to cover 63.2 % of the step with
    the printed Eq. (27) (``tau_measured``, the figure's law) and with the law as derived,
    ``+ A_p v_p / K_sv`` kept (``tau_full``, drawn beside it). Both start from the loop's rest.
    """
    spec, res, _ = _constrained_run(progress)
    spec_full, res_full, _ = _constrained_run(progress, "constrained-full")
    spec_mbf, res_mbf, _ = _constrained_run(progress, "constrained-model_based_full")
    K_F = float(loop_values()["K_F"])
    f0, f1, ts = STEP
    t, F = res.t, res[spec.force]
    tau, tau_full = _tau(spec, res), _tau(spec_full, res_full)
    tau_mbf = _tau(spec_mbf, res_mbf)
    ideal = np.where(t < ts, f0, f1 + (f0 - f1) * np.exp(-K_F * np.clip(t - ts, 0, None)))
    metrics = {"figure": "5a", "K_F": K_F, "tau_ideal": 1.0 / K_F, "tau_measured": tau,
               "tau_full": tau_full, "model_based_full": {"tau_measured": tau_mbf}}
    fig, (a, b) = figure(2)
    w = (t >= 0.2) & (t <= 0.4)
    F_full = res_full[spec_full.force]
    a.plot(t[w], res["F_d.y"][w], "k--", label="desired $F_d$")
    a.plot(t[w], F[w], label="simulated $F_s$, Eq. (27) as printed")
    a.plot(t[w], F_full[w], "-.", lw=0.9, label="with $+A_p v_p/K_{sv}$ (full derivation)")
    F_mbf = res_mbf[spec_mbf.force]
    a.plot(t[w], F_mbf[w], "--", lw=0.9, label="model_based_full")
    a.plot(t[w], ideal[w], ":", label=f"1st order, tau = {1 / K_F:g} s")
    a.set_ylabel("force [N]")
    legend_outside(a)
    b.plot(t[w], F[w] - res["F_d.y"][w], label="$e_F = F_s - F_d$, Eq. (27)")
    b.plot(t[w], F_full[w] - res_full["F_d.y"][w], "-.", lw=0.9,
           label="with $+A_p v_p/K_{sv}$")
    b.plot(t[w], F_mbf[w] - res_mbf["F_d.y"][w], "--", lw=0.9, label="model_based_full")
    b.plot(t[w], ideal[w] - res["F_d.y"][w], ":", label="1st order")
    b.set_ylabel("force error [N]")
    b.set_xlabel("t [s]")
    legend_outside(b)
    a.set_title(f"Fig. 5a: constrained rod, K_F = {K_F:g}/s, tau = {tau * 1e3:.2f} ms "
                f"(full law {tau_full * 1e3:.2f} ms, model_based_full {tau_mbf * 1e3:.2f} ms)")
    save(out, "fig5a", metrics, fig, fmt=fmt)
    return {"metrics": metrics, "t": t, "F_s": F, "F_d": res["F_d.y"], "ideal": ideal,
            "figure": fig}


def fig5b(out: Path | str | None = None, *, progress: Progress = _quiet,
          fmt: str = "png") -> dict:
    """Chamber pressures and valve command during Fig. 5a (the printed Eq. 27, from the loop's
    rest at 2000 N; saturation limits drawn)."""
    spec, res, p = _constrained_run(progress)
    t, i = res.t, res[spec.command]
    metrics = {"figure": "5b", "i_N": p.i_N, "max_abs_command": float(np.max(np.abs(i))),
               "saturated_fraction": float(np.mean(np.abs(i) >= p.i_N * (1 - 1e-9))),
               "P_1_initial": float(res["P_1"][0]), "P_2_initial": float(res["P_2"][0]),
               "P_1_final": float(res["P_1"][-1]), "P_2_final": float(res["P_2"][-1])}
    fig, (a, b) = figure(2)
    a.plot(t, res["P_1"] / 1e5, label="$P_1$")
    a.plot(t, res["P_2"] / 1e5, label="$P_2$")
    a.set_ylabel("pressure [bar]")
    legend_outside(a)
    b.plot(t, i * 1e3, label="command $i_{sv}$")
    for s in (1, -1):
        b.axhline(s * p.i_N * 1e3, color="r", ls=":", lw=0.8)
    b.set_ylabel("current [mA]")
    b.set_xlabel("t [s]")
    legend_outside(b)
    a.set_title("Fig. 5b: chamber pressures and valve command (limits +-i_N dotted)")
    save(out, "fig5b", metrics, fig, fmt=fmt)
    return {"metrics": metrics, "t": t, "P_1": res["P_1"], "P_2": res["P_2"], "i": i,
            "figure": fig}


def fig5c(out: Path | str | None = None, *, progress: Progress = _quiet,
          t_end: float = 2.0, fmt: str = "png") -> dict:
    """Free motion: a band-limited random desired force (mean: the load's weight along the
    axis, 100 N rms, 1-5 Hz); ``{"figure": "5c", "rms_error": ..., "peak_error": ...,
    "model_based_full": {"rms_error": ..., "peak_error": ...}}`` (the paper's Eq. 30 and, beyond
    the paper, the force law of ``model_based_full``)."""
    p = ServoParameters()
    ref = RandomSignal("F_d", rms=100.0, band=(1.0, 5.0), period=4.0, seed=5,
                       mean=p.F_gL)
    progress("fig5c: building and compiling the free-motion force loop")
    spec, model = compiled("free", ref)
    progress("fig5c: simulating")
    x0 = held(p, float(ref.value(0.0)))
    res = model.simulate(t_end, x0=x0, t_eval=int(t_end * 1000) + 1)
    t, F, Fd = res.t, res[spec.force], res["F_d.y"]
    e = F - Fd
    metrics = {"figure": "5c", "rms_error": float(np.sqrt(np.mean(e**2))),
               "peak_error": float(np.max(np.abs(e))), "rms_desired": float(np.std(Fd))}
    progress("fig5c: building, compiling and simulating the model_based_full force loop")
    spec_f, model_f = compiled("free-model_based_full", ref)
    res_f = model_f.simulate(t_end, x0=x0, t_eval=int(t_end * 1000) + 1)
    e_f = res_f[spec_f.force] - res_f["F_d.y"]
    metrics["model_based_full"] = {"rms_error": float(np.sqrt(np.mean(e_f**2))),
                                   "peak_error": float(np.max(np.abs(e_f)))}
    fig, (a, b, c) = figure(3)
    a.plot(t, Fd, "k--", label="desired $F_d$")
    a.plot(t, F, label="simulated $F_s$")
    a.set_ylabel("force [N]")
    legend_outside(a)
    b.plot(t, e, label="Eq. (30)")
    b.plot(res_f.t, e_f, lw=0.8, label="model_based_full")
    b.set_ylabel("$F_s - F_d$ [N]")
    legend_outside(b)
    c.plot(t, res[spec.command] * 1e3)
    for s in (1, -1):
        c.axhline(s * p.i_N * 1e3, color="r", ls=":", lw=0.8)
    c.set_ylabel("$i_{sv}$ [mA]")
    c.set_xlabel("t [s]")
    a.set_title(f"Fig. 5c: free motion, rms error {metrics['rms_error']:.1f} N")
    save(out, "fig5c", metrics, fig, fmt=fmt)
    return {"metrics": metrics, "t": t, "F_s": F, "F_d": Fd, "figure": fig}


def sine_fit(t: np.ndarray, y: np.ndarray, f: float) -> tuple[float, float]:
    """Amplitude and phase [rad] of the ``f`` [Hz] component of ``y`` (least squares with an
    offset).

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 1001)
    >>> a, ph = sine_fit(t, 2.0 + 0.5 * np.sin(2 * np.pi * 3.0 * t + 0.2), 3.0)
    >>> round(a, 9), round(ph, 9)
    (0.5, 0.2)
    """
    w = 2 * math.pi * f
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(math.hypot(a, b)), float(math.atan2(b, a))


def motion_values(kind: str, plant: ServoParameters, controller: ControllerSettings | None = None,
                  *, x_a: float, f_d: float) -> dict[str, float]:
    """The parameter values of a Fig. 6 run on ``plant``: the model-based controller knows the
    plant's load (its model); the PD does not, and uses the nominal load (100 kg at 30 deg)
    wherever it needs one (its acceleration estimate ``a_hat`` and the force law's
    ``B_p a_hat``), unless ``controller`` says otherwise."""
    if controller is None and kind == "pd":
        nominal = ServoParameters()
        controller = ControllerSettings(M_L=nominal.M_L, theta_deg=nominal.theta_deg)
    return loop_values(plant, controller, x_a=x_a, f_d=f_d)


def _motion(kind: str, plant: ServoParameters, *, x_a: float, f_d: float, t_end: float,
            controller: ControllerSettings | None = None, progress: Progress = _quiet,
            overrides: dict[str, float] | None = None):
    """One motion run with the default method (LSODA); a run LSODA gives up on (a PD loop
    whose current saturates and chatters between the valve's branches) is re-run with BDF,
    and ``progress`` says so. A run that drives the piston out of its stroke (a chamber
    volume reaches zero: the model has no end stops, :class:`~lgraph.numerics.RangeError`)
    is kept up to the last output time before that; ``(spec, result, left)`` with ``left``
    the time it left the stroke, or None. ``overrides``: parameter values of the loop set
    after :func:`motion_values` (one effect removed, a switch of ``model_based_full``)."""
    spec, model = compiled(kind)
    m = model.with_parameters({**motion_values(kind, plant, controller, x_a=x_a, f_d=f_d),
                               **(overrides or {})})
    x0 = held(plant, plant.F_gL)
    rate = 2000.0  # output points per second
    method = None

    def run(until: float):
        n = round(until * rate) + 1
        return m.simulate(until, x0=x0, t_eval=n, **({"method": method} if method else {}))

    try:
        try:
            return spec, run(t_end), None
        except SolverError as err:
            progress(f"  {kind}: {str(err).splitlines()[1].strip(' -')}; re-run with BDF")
            method = "BDF"
            return spec, run(t_end), None
    except RangeError as err:
        left = float(err.time)
        kept = (math.ceil(left * rate - 1e-9) - 1) / rate  # the output time before
        progress(f"  {kind}: the piston leaves its stroke at t = {left:g} s (a chamber "
                 f"volume reaches zero; no end stops); kept up to t = {kept:g} s")
        return spec, run(kept), left


def fig6a(out: Path | str | None = None, *, progress: Progress = _quiet,
          cases=FIG6A_CASES, t_end: float = 2.0, fmt: str = "png") -> dict:
    """Position tracking, model-based vs PD (and ``model_based_full``), under load mass and
    angle changes (1 Hz, 20 mm).

    The rms error is taken after the first 0.5 s (the start-up transient: the rod starts at
    rest while ``v_d(0) != 0``).
    """
    rows, data = [], []
    for M_L, th in cases:
        p = ServoParameters(M_L=M_L, theta_deg=th)
        case = {"M_L": M_L, "theta_deg": th}
        runs = {}
        for kind in MOTION_KINDS:
            progress(f"fig6a: {kind} M_L={M_L:g} kg theta={th:g} deg")
            _spec, res, left = _motion(kind, p, x_a=0.02, f_d=1.0, t_end=t_end,
                                       progress=progress)
            e = res["x_p"] - res["x_d.y"]
            w = res.t >= 0.5
            case[kind] = {"rms_error": float(np.sqrt(np.mean(e[w] ** 2))) if w.any()
                          else math.nan}
            if left is not None:  # the rms is over [0.5 s, left): the model ends there
                case[kind]["left_stroke_at"] = left
            runs[kind] = (res.t, res["x_d.y"], res["x_p"], e)
        rows.append(case)
        data.append(runs)
    metrics = {"figure": "6a", "cases": rows}
    fig = draw_fig6a(cases, data)
    save(out, "fig6a", metrics, fig, fmt=fmt)
    return {"metrics": metrics, "runs": data, "figure": fig}


def draw_fig6a(cases, data):
    """Fig. 6a's figure from its runs: ``data[k][kind] = (t, x_d, x_p, error)`` for case
    ``k`` of ``cases`` and ``kind`` in :data:`MOTION_KINDS`. Top: the nominal case;
    bottom: every case's error, one colour per case, model-based solid, PD dotted and
    model-based full dashed; the legends beside the axes."""
    fig, axes = figure(2, height=2.8)
    colours = case_colours(len(cases))
    t, xd, x, _ = data[0]["model_based"]
    axes[0].plot(t, xd * 1e3, "k--", label="desired")
    axes[0].plot(t, x * 1e3, color=colours[0], label="model-based")
    axes[0].plot(data[0]["pd"][0], data[0]["pd"][2] * 1e3, ":", color=colours[0], lw=1.6,
                 label="PD")
    axes[0].plot(data[0]["model_based_full"][0], data[0]["model_based_full"][2] * 1e3, "--",
                 color=colours[0], lw=0.9, label="model-based full")
    axes[0].set_ylabel("x_p [mm]")
    legend_outside(axes[0])
    for (M_L, th), runs, colour in zip(cases, data, colours, strict=True):
        for kind, ls, lw, short in (("model_based", "-", 0.9, "MB"), ("pd", ":", 1.4, "PD"),
                                    ("model_based_full", "--", 0.9, "MBF")):
            tt, *_, e = runs[kind]
            axes[1].plot(tt, e * 1e3, ls, lw=lw, color=colour,
                         label=f"{short} {M_L:g} kg {th:g} deg")
    axes[1].set_ylim(-60, 60)  # PD runs that leave the stroke run off the axis
    axes[1].set_ylabel("error [mm] (clipped at +-60)")
    axes[1].set_xlabel("t [s]")
    legend_outside(axes[1], fontsize=7)
    axes[0].set_title("Fig. 6a: position tracking, model-based vs PD (top: nominal load)")
    return fig


def tracking(kind: str, plant: ServoParameters, *, x_a: float, frequencies=FIG6B_FREQUENCIES,
             progress: Progress = _quiet, overrides: dict[str, float] | None = None) -> dict:
    """Fig. 6b's measurement for one controller at one amplitude.

    Parameters
    ----------
    kind : {"model_based", "pd", "model_based_full"}
        The motion controller (:data:`MOTION_KINDS`).
    plant : ServoParameters
        The plant's values.
    x_a : float
        Amplitude of ``x_d = x_0 + x_a sin(2 pi f t)`` [m].
    frequencies : sequence of float
        [Hz].
    progress : callable
        Receives a line per run.
    overrides : dict, optional
        Loop parameter values set after :func:`motion_values` (an effect removed, a switch of
        ``model_based_full``).

    Returns
    -------
    dict
        ``{"amplitude_ratio", "phase_deg", "peak_error", "saturated_fraction"}``, one value
        per frequency: the fundamental of ``x_p`` against ``x_d`` over the last two periods
        after a 1 s settling time, the peak error [m] there, and the fraction of that window
        the command spends at its limit ``+-i_N``.

    Examples
    --------
    >>> r = tracking("model_based_full", ServoParameters(), x_a=0.002,
    ...              frequencies=(5.0,))  # doctest: +SKIP
    >>> round(r["amplitude_ratio"][0], 3)  # doctest: +SKIP
    0.999
    """
    ratio, phase, peak, saturated = [], [], [], []
    for f in frequencies:
        progress(f"fig6b: {kind} {x_a * 1e3:g} mm {f:g} Hz")
        t_end = 1.0 + 2.0 / f
        spec, res, left = _motion(kind, plant, x_a=x_a, f_d=f, t_end=t_end,
                                  progress=progress, overrides=overrides)
        if left is not None:
            raise RangeError(f"fig6b: the {kind} run at {f:g} Hz leaves the piston's "
                             f"stroke at t = {left:g} s; its amplitude and phase are not "
                             "defined", time=left)
        w = res.t >= t_end - 2.0 / f
        t, xd, x = res.t[w], res["x_d.y"][w], res["x_p"][w]
        ad, pd_ = sine_fit(t, xd, f)
        ax, px = sine_fit(t, x, f)
        ratio.append(ax / ad)
        phase.append(math.degrees((px - pd_ + math.pi) % (2 * math.pi) - math.pi))
        peak.append(float(np.max(np.abs(x - xd))))
        limit = ServoParameters().i_N * (1 - 1e-9)  # the controller's limit (nominal model)
        saturated.append(float(np.mean(np.abs(res[spec.command][w]) >= limit)))
    return {"amplitude_ratio": ratio, "phase_deg": phase, "peak_error": peak,
            "saturated_fraction": saturated}


def fig6b(out: Path | str | None = None, *, progress: Progress = _quiet,
          frequencies=FIG6B_FREQUENCIES, x_a: float = 0.002,
          amplitudes: tuple[float, ...] = FIG6B_AMPLITUDES[1:], fmt: str = "png") -> dict:
    """Tracking vs frequency (1-10 Hz, 2 mm): amplitude ratio, phase [deg] and peak error
    over the last two periods after a 1 s settling time, for the three controllers
    (:data:`MOTION_KINDS`); and at each of ``amplitudes`` [m] (default 1 and 4 mm) for the
    two model-based ones, under ``"amplitudes"`` (``x_a`` first)."""
    p = ServoParameters()
    metrics: dict = {"figure": "6b", "frequencies_hz": [float(f) for f in frequencies]}
    for kind in MOTION_KINDS:
        metrics[kind] = tracking(kind, p, x_a=x_a, frequencies=frequencies, progress=progress)
    levels = [{"x_a": x_a, **{k: metrics[k] for k in ("model_based", "model_based_full")}}]
    for amp in (a for a in amplitudes if a != x_a):
        levels.append({"x_a": amp, **{k: tracking(k, p, x_a=amp, frequencies=frequencies,
                                                   progress=progress)
                                      for k in ("model_based", "model_based_full")}})
    metrics["amplitudes"] = levels
    fig, (a, b) = figure(2)
    fs = metrics["frequencies_hz"]
    for kind in MOTION_KINDS:
        a.plot(fs, metrics[kind]["amplitude_ratio"], "o-", label=f"{_LABEL[kind]} "
               f"{x_a * 1e3:g} mm")
        b.plot(fs, metrics[kind]["phase_deg"], "o-", label=_LABEL[kind])
    for level, ls in zip(levels[1:], ("--", ":", "-."), strict=False):
        for kind, color in (("model_based", "C0"), ("model_based_full", "C2")):
            a.plot(fs, level[kind]["amplitude_ratio"], ls, color=color, lw=0.9,
                   label=f"{_LABEL[kind]} {level['x_a'] * 1e3:g} mm")
            b.plot(fs, level[kind]["phase_deg"], ls, color=color, lw=0.9)
    a.axhline(1.0, color="k", lw=0.5)
    a.set_ylabel("amplitude ratio")
    legend_outside(a)
    b.set_ylabel("phase [deg]")
    b.set_xlabel("frequency [Hz]")
    legend_outside(b)
    others = ", ".join(f"{lv['x_a'] * 1e3:g}" for lv in levels[1:])
    a.set_title(f"Fig. 6b: tracking of x_d = x_0 + x_a sin(2 pi f t), x_a = {x_a * 1e3:g} mm"
                + (f" (and {others} mm)" if others else ""))
    save(out, "fig6b", metrics, fig, fmt=fmt)
    return {"metrics": metrics, "figure": fig}
