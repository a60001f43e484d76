"""The paper's robustness study as a sweep: load mass x load angle x frequency, heat map.

The paper varies the load mass (50-500 kg), the cylinder's angle (0-90 deg) and the
frequency of the demanded motion (1-10 Hz) and compares the model-based controller with a
PD controller by their tracking error. :func:`study` runs that full-factorial grid for any
*target function* ``target(M_L, theta_deg, f) -> {metric: number}`` on any executor, into
an optional resumable store; :func:`heatmap` draws one metric over mass and frequency, worst
case over the angles.

The controllers are not part of lgraph yet, so the target shipped here,
:func:`open_loop_servo`, drives the open-loop servo (the prebuilt system ``servo``) from its
trimmed operating point with a sinusoidal valve current of ``AMPLITUDE`` times the rated
current at frequency ``f``, and reports the rod's RMS excursion from ``x_0`` and the peak
head-side pressure. A closed-loop target (model-based or PD) drops in unchanged once it can
be written: it takes the same three keywords and returns its tracking error.

Run ``python docs/robustness.py [--quick] [--workers N] [--store FILE] [--plot FILE]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

import lgraph

MASSES = np.linspace(50.0, 500.0, 10)          # kg
ANGLES = np.linspace(0.0, 90.0, 4)             # deg from the horizontal
FREQUENCIES = np.linspace(1.0, 10.0, 10)       # Hz
AMPLITUDE = 0.05                                # of the rated current i_N
PERIODS = 3                                     # simulated periods per point


def study(target: Callable[..., Mapping[str, float]], *, masses: Sequence[float] = MASSES,
          angles: Sequence[float] = ANGLES, frequencies: Sequence[float] = FREQUENCIES,
          executor: Executor | str | None = None, workers: int | None = None,
          store: str | Path | None = None) -> lgraph.SweepTable:
    """Every combination of mass ``M_L`` [kg], angle ``theta_deg`` [deg] and frequency ``f``
    [Hz] through ``target``; failed points are kept with their error."""
    grid = {"M_L": list(masses), "theta_deg": list(angles), "f": list(frequencies)}
    return lgraph.sweep(target, grid=grid, executor=executor, workers=workers, store=store)


def worst_over_angles(table: lgraph.SweepTable, metric: str):
    """``(masses, frequencies, values)``: ``values[i, j]`` the largest ``metric`` over the
    angles at mass ``i`` and frequency ``j`` (NaN where every angle failed)."""
    m, f, v = table["M_L"], table["f"], table[metric]
    masses, freqs = np.unique(m), np.unique(f)
    out = np.full((len(masses), len(freqs)), np.nan)
    for i, mi in enumerate(masses):
        for j, fj in enumerate(freqs):
            vals = v[(m == mi) & (f == fj)]
            if np.any(np.isfinite(vals)):
                out[i, j] = np.nanmax(vals)
    return masses, freqs, out


def heatmap(table: lgraph.SweepTable, metric: str, path: str | Path | None = None, *,
            label: str | None = None):
    """A heat map of ``metric`` (worst case over the angles) over mass and frequency;
    saved to ``path`` when given. Needs matplotlib."""
    import matplotlib.pyplot as plt

    masses, freqs, values = worst_over_angles(table, metric)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    mesh = ax.pcolormesh(freqs, masses, values, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=label or metric)
    ax.set_xlabel("frequency f [Hz]")
    ax.set_ylabel("load mass M_L [kg]")
    ax.set_title(f"{metric}, worst case over {len(np.unique(table['theta_deg']))} angles")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


# ------------------------------------------------------------------ the open-loop target
_COMPILED: dict[str, Any] = {}


def _servo():
    """The servo compiled once per process (a worker compiles on its first point)."""
    if "model" not in _COMPILED:
        from lgraph.prebuilt import get_system

        system = get_system("servo")
        _COMPILED["system"] = system
        _COMPILED["model"] = lgraph.compile(system.derive(), system.values(),
                                            backend="python")
    return _COMPILED["system"], _COMPILED["model"]


def open_loop_servo(M_L: float, theta_deg: float, f: float) -> dict[str, float]:
    """The open-loop servo at one point: trim, then a sinusoidal valve current around the
    holding current for ``PERIODS`` periods. Returns ``rms_excursion`` [m] (RMS of
    ``x_p - x_0``) and ``peak_P_1`` [Pa]."""
    system, model = _servo()
    settings = system.settings({"M_L": M_L, "theta_deg": theta_deg})
    model = model.with_parameters(system.values(settings))
    nom = system.nominal_point(settings)
    op = lgraph.trim(model, dict(nom.inputs), fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    i_hold, amp = op.u["i_sv"], AMPLITUDE * settings["i_N"]
    t_end = PERIODS / f
    res = lgraph.simulate(model, t_end, x0=op, t_eval=40 * PERIODS + 1, inputs={
        "P_s": op.u["P_s"],
        "i_sv": (lambda t: i_hold + amp * math.sin(2 * math.pi * f * t),
                 lambda t: amp * 2 * math.pi * f * math.cos(2 * math.pi * f * t)),
    })
    e = res["x_p"] - settings["x_0"]
    return {"rms_excursion": float(math.sqrt(np.trapezoid(e * e, res.t) / t_end)),
            "peak_P_1": float(np.max(res["P_1"]))}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 3 x 2 x 3 grid")
    ap.add_argument("--workers", type=int, default=None, help="processes (1: this one)")
    ap.add_argument("--store", help="SQLite store (rerun to resume)")
    ap.add_argument("--plot", help="heat map of the RMS excursion (.png, .svg)")
    args = ap.parse_args(argv)
    grid: dict[str, Any] = {}
    if args.quick:
        grid = dict(masses=[50.0, 250.0, 500.0], angles=[0.0, 90.0],
                    frequencies=[2.0, 5.0, 10.0])
    table = study(open_loop_servo, executor="serial" if args.workers == 1 else None,
                  workers=args.workers, store=args.store, **grid)
    masses, freqs, values = worst_over_angles(table, "rms_excursion")
    print("RMS rod excursion [mm], worst over the angles; rows: M_L [kg], columns: f [Hz]")
    print(f"{'':>8}" + "".join(f"{fj:>9.1f}" for fj in freqs))
    for mi, row in zip(masses, values, strict=True):
        print(f"{mi:>8.0f}" + "".join(f"{1e3 * v:>9.3f}" for v in row))
    failed = table.failed
    print(f"{len(table)} points, {len(failed)} failed", file=sys.stderr)
    if args.plot:
        heatmap(table, "rms_excursion", args.plot, label="RMS excursion [m]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
