"""What the model-based controllers' residual errors come from, measured one effect at a time.

``lgraph reproduce effects --out docs/figures`` (or :func:`effects`) reruns Fig. 6b (2 mm,
1-10 Hz, the paper's model-based controller) and Fig. 5a (the force step, the law with
``+ A_p v_p / K_sv``) on the nominal plant with one effect of the plant removed at a time
(:data:`PLANT_EFFECTS`), Fig. 6b at 1 and 4 mm, and ``model_based_full`` with its switches
(:mod:`lgraph.systems.servo.full_control`) turned off one at a time or on one at a time
(:data:`SWITCH_CASES`). Writes ``effects.json`` and ``effects.png``.

Removing an effect is a change of the plant's parameter values only (the loops are not
rebuilt): the piston mass is cut to 1 % (``M_p = 0.05 kg``; a mass state cannot be zero), the
sensor damping ``B_s`` to 1e-6 of its value (the damper must stay positive), the Coulomb
force ``F_c`` is set to zero, the line inertances
``I_L1``, ``I_L2`` are cut to 1e-3 of their values (the lines' R and C stay). "Ports measured"
is the paper's law with the valve's port pressures measured instead of ``P_p = P_s``,
``P_T = 0`` (``model_based_full`` with only ``full_ports`` and ``full_velocity`` on).
"""

from __future__ import annotations

from pathlib import Path

from lgraph.systems.servo.figure_style import FORMATS, save
from lgraph.systems.servo.figures import (
    FIG6B_FREQUENCIES,
    STEP,
    Progress,
    _quiet,
    _tau,
    held,
    rest,
    tracking,
)
from lgraph.systems.servo.full_control import SWITCHES
from lgraph.systems.servo.loops import compiled, loop_values
from lgraph.systems.servo.parameters import ServoParameters

__all__ = ["PLANT_EFFECTS", "SWITCH_CASES", "effects"]

_NOMINAL = ServoParameters()

#: name -> (description, plant fields changed, loop values overridden).
PLANT_EFFECTS: dict[str, tuple[str, dict, dict]] = {
    "nominal": ("the nominal plant", {}, {}),
    "no_piston_mass": ("piston mass cut to 1 % (0.05 kg), sensor damping B_s kept",
                       {"M_p": 0.05}, {"B_s": _NOMINAL.B_s}),
    "no_sensor_damping": ("sensor damping B_s cut to 1e-6 (it must be positive)", {},
                          {"B_s": 1e-6 * _NOMINAL.B_s}),
    "no_coulomb": ("Coulomb friction F_c = 0", {"F_c": 0.0}, {}),
    "no_line_inertance": ("line inertances I_L1, I_L2 cut to 1e-3", {},
                          {"I_L1": 1e-3 * _NOMINAL.I_L1, "I_L2": 1e-3 * _NOMINAL.I_L2}),
}

_OFF = dict.fromkeys(SWITCHES, 0.0)
#: name -> (description, the switches of ``model_based_full``) on the nominal plant.
SWITCH_CASES: dict[str, tuple[str, dict]] = {
    "full": ("model_based_full, every switch on", dict.fromkeys(SWITCHES, 1.0)),
    "full_all_off": ("every switch off (the paper's law with A_p v_p off)", _OFF),
    "paper_law": ("only full_velocity on: the paper's model_based law",
                  {**_OFF, "full_velocity": 1.0}),
    **{f"paper_plus_{k[5:]}": (f"the paper's law plus {k}",
                               {**_OFF, "full_velocity": 1.0, k: 1.0})
       for k in SWITCHES if k != "full_velocity"},
    **{f"full_without_{k[5:]}": (f"model_based_full with {k} = 0",
                                 {**dict.fromkeys(SWITCHES, 1.0), k: 0.0}) for k in SWITCHES},
}


def _plant(fields: dict) -> ServoParameters:
    return ServoParameters(**fields)


def _step_tau(name: str, p: ServoParameters, overrides: dict) -> float:
    spec, model = compiled(name)
    m = model.with_parameters({**loop_values(p), **overrides})
    res = m.simulate(0.4, x0=rest(m, held(p, STEP[0])), t_eval=4001)
    return float(_tau(spec, res))


def effects(out: Path | str | None = None, *, progress: Progress = _quiet,
            frequencies=FIG6B_FREQUENCIES, x_a: float = 0.002, fmt: str = "png") -> dict:
    """Run the study and write ``effects.json`` and ``effects.<fmt>`` into ``out``.

    Parameters
    ----------
    out : path, optional
        Folder to write into (``None``: write nothing).
    progress : callable
        Receives a line per step (``lgraph reproduce`` prints them on stderr).
    frequencies : sequence of float
        The Fig. 6b frequencies [Hz] (default 1-10 Hz).
    x_a : float
        The Fig. 6b amplitude [m] of the effect and switch runs.
    fmt : {"png", "svg", "pdf"}
        Image format of the plot (:data:`lgraph.systems.servo.figure_style.FORMATS`; the
        raster at :data:`~lgraph.systems.servo.figure_style.DPI` dpi).

    Returns
    -------
    dict
        ``{"figure": "effects", "frequencies_hz": [...], "x_a": ..., "fig6b": {name:
        {"description", "controller", "amplitude_ratio", "phase_deg", "peak_error"}},
        "fig5a": {name: {"description", "law", "tau"}}}``.

    Examples
    --------
    >>> list(PLANT_EFFECTS)
    ['nominal', 'no_piston_mass', 'no_sensor_damping', 'no_coulomb', 'no_line_inertance']
    >>> m = effects(frequencies=(3.0,))  # doctest: +SKIP
    >>> m["fig6b"]["no_coulomb"]["amplitude_ratio"][0] > m["fig6b"]["nominal"][
    ...     "amplitude_ratio"][0]  # doctest: +SKIP
    True
    """
    if fmt not in FORMATS:  # said before the runs, not after them
        raise ValueError(f"figure format {fmt!r}: use one of {', '.join(FORMATS)}")
    metrics: dict = {"figure": "effects", "frequencies_hz": [float(f) for f in frequencies],
                     "x_a": x_a, "fig6b": {}, "fig5a": {}}
    rows = metrics["fig6b"]
    for name, (what, fields, over) in PLANT_EFFECTS.items():
        progress(f"effects: fig6b model_based, {what}")
        rows[name] = {"description": what, "controller": "model_based", **tracking(
            "model_based", _plant(fields), x_a=x_a, frequencies=frequencies, overrides=over)}
    for amp in (0.001, 0.004):
        progress(f"effects: fig6b model_based at {amp * 1e3:g} mm")
        rows[f"amplitude_{amp * 1e3:g}mm"] = {
            "description": f"nominal plant, amplitude {amp * 1e3:g} mm",
            "controller": "model_based",
            **tracking("model_based", _NOMINAL, x_a=amp, frequencies=frequencies)}
    progress("effects: fig6b, the paper's law with the port pressures measured")
    rows["ports_measured"] = {
        "description": "the paper's law with P_p, P_T measured (model_based_full, only "
                       "full_ports and full_velocity on)", "controller": "model_based_full",
        **tracking("model_based_full", _NOMINAL, x_a=x_a, frequencies=frequencies,
                   overrides={**_OFF, "full_ports": 1.0, "full_velocity": 1.0})}
    for name, (what, switches) in SWITCH_CASES.items():
        progress(f"effects: fig6b {what}")
        rows[name] = {"description": what, "controller": "model_based_full", **tracking(
            "model_based_full", _NOMINAL, x_a=x_a, frequencies=frequencies,
            overrides=switches)}
    steps = metrics["fig5a"]
    for name, (what, fields, over) in PLANT_EFFECTS.items():
        progress(f"effects: fig5a, law with A_p v_p, {what}")
        steps[name] = {"description": what, "law": "constrained-full",
                       "tau": _step_tau("constrained-full", _plant(fields), over)}
    for name, over in (("model_based_full", {}), ("model_based_full_without_ports",
                                                  {"full_ports": 0.0})):
        progress(f"effects: fig5a, {name}")
        steps[name] = {"description": f"{name} (nominal plant)",
                       "law": "constrained-model_based_full",
                       "tau": _step_tau("constrained-model_based_full", _NOMINAL, over)}
    if out is not None:
        save(out, "effects", metrics, _plot(metrics), fmt=fmt)
    return metrics


def _plot(metrics: dict):
    """The two panels of the effects figure in the paper-figure style
    (:mod:`lgraph.systems.servo.figure_style`: 1,200 px at 150 dpi, legends beside the axes,
    a colour per case); a :class:`matplotlib.figure.Figure` outside pyplot (the user's
    backend untouched, nothing left open)."""
    from lgraph.systems.servo.figure_style import case_colours, figure, legend_outside

    fig, (a, b) = figure(2, height=2.6)
    fs = metrics["frequencies_hz"]
    rows = metrics["fig6b"]
    mb = [k for k, r in rows.items() if r["controller"] == "model_based"] + ["ports_measured"]
    rest = [k for k in rows if k not in mb]
    for ax, keys in ((a, mb), (b, rest)):
        for k, colour in zip(keys, case_colours(len(keys)), strict=True):
            ax.plot(fs, rows[k]["amplitude_ratio"], "o-", ms=3, lw=0.9, color=colour, label=k)
        ax.axhline(1.0, color="k", lw=0.5)
        ax.set_ylabel("amplitude ratio")
        ax.grid(True, alpha=0.3)
        legend_outside(ax, fontsize=7)
    b.set_ylim(0.8, 1.06)  # without the A_p v_p term the ratio is 0.01-0.03 (off the axis)
    b.set_xlabel("frequency [Hz]")
    a.set_title("Fig. 6b model-based, one effect removed at a time (top); model_based_full's "
                "switches (bottom;\nthe cases without A_p v_p, ratio 0.01-0.03, are below "
                "the axis)", fontsize=9)
    return fig
