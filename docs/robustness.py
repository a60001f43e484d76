"""The paper's robustness study as a sweep: model-based vs PD position tracking over load
mass x load angle x frequency, with a heat map of the tracking error.

The paper varies the load mass (50-500 kg), the cylinder's angle (0-90 deg) and the
frequency of the demanded motion (1-10 Hz) and compares its model-based motion controller
(Eq. 32 feeding the force law, Eq. 30) with a PD controller tuned for the nominal load; a
third controller, ``model_based_full`` (beyond the paper: Eq. 32 feeding the force law
generated from the view with measured port pressures, Coulomb friction and piston mass,
:mod:`lgraph.systems.servo.full_control`), runs on the same grid.
Each point here is one run of a compiled closed loop of the prebuilt servo
(:func:`lgraph.systems.servo.loops.compiled`, compiled once per process): the plant's load mass and
angle and the reference frequency change only the loop's parameter vector
(:meth:`ClosedLoopModel.with_parameters` with :func:`lgraph.systems.servo.loops.loop_values`).

The run is set up as Figs. 6a/6b set up theirs (:mod:`lgraph.systems.servo.figures`): the rod starts
at rest at ``x_0`` holding the plant's load, tracks ``x_d = x_0 + X_A sin(2 pi f t)``
(``X_A = 2 mm``, the amplitude of Fig. 6b), and the error ``e = x_p - x_d`` is measured over
the last two periods after a 1 s settling time: ``rms_error`` and ``peak_error`` [m].

What the controller believes about the load is a choice (``beliefs``):

``"plant"``
    the model-based controller's load mass and angle are the plant's (as in Fig. 6a, whose
    cases give it the load it acts on).
``"nominal"``
    the model-based controller keeps the nominal load (100 kg, 30 deg) whatever the plant
    carries.

The PD does not know the load: its gains (``k_p``, ``k_d``), gravity offset and acceleration
estimate are those of the nominal load in both cases (as in Figs. 6a/6b,
``lgraph.systems.servo.figures.motion_values``).
The plant has no end stops: an rms error above half the stroke means the rod left the stroke
in the simulation. A point whose integration fails is kept in the table with its error.

Run ``python docs/robustness.py --out DIR [--quick] [--beliefs plant|nominal]
[--workers N] [--store FILE] [--engine scipy|compiled]``: writes
``DIR/robustness-model_based.csv``, ``DIR/robustness-pd.csv`` and
``DIR/robustness-model_based_full.csv`` (every point), ``DIR/robustness.json`` (ranges and
wall time)
and the heat map ``DIR/robustness.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

import lgraph

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a source checkout: `python docs/robustness.py`
    sys.path.insert(0, str(ROOT))

MASSES = (50.0, 100.0, 200.0, 300.0, 400.0, 500.0)     # kg
ANGLES = (0.0, 30.0, 60.0, 90.0)                        # deg from the horizontal
FREQUENCIES = (1.0, 2.0, 4.0, 6.0, 8.0, 10.0)          # Hz
QUICK = dict(masses=(50.0, 500.0), angles=(0.0, 90.0), frequencies=(1.0, 8.0))
X_A = 0.002                                             # m, amplitude of x_d (Fig. 6b)
SETTLE = 1.0                                            # s before the error is measured
PERIODS = 2                                             # periods measured
SAMPLES_PER_SECOND = 2000                               # output times (as Figs. 6a/6b)
KINDS = ("model_based", "pd", "model_based_full")
OFF_STROKE = 0.1                                        # m, half the stroke
BELIEFS = ("plant", "nominal")


def run_length(f: float) -> float:
    """Simulated time [s] at frequency ``f`` [Hz]: the settling time plus the measured
    periods."""
    return SETTLE + PERIODS / f


def tracking_errors(t: np.ndarray, x: np.ndarray, x_d: np.ndarray, f: float
                    ) -> dict[str, float]:
    """``rms_error`` and ``peak_error`` [m] of ``x - x_d`` over the last ``PERIODS``
    periods of a run at ``f`` [Hz] (the samples at ``t >= t_end - PERIODS / f``)."""
    w = t >= t[-1] - PERIODS / f - 1e-12
    e = x[w] - x_d[w]
    return {"rms_error": float(np.sqrt(np.mean(e * e))),
            "peak_error": float(np.max(np.abs(e)))}


class MotionTracking:
    """One paper controller as a sweep target: ``target(M_L=..., theta_deg=..., f=...)``
    runs the compiled closed loop at that plant load and reference frequency and returns
    its tracking errors.

    The loop is compiled once (in the calling process; a worker process receives it
    pickled and reuses it for all its points); a point only swaps the parameter vector.

    Parameters
    ----------
    kind : {"model_based", "pd", "model_based_full"}
        The motion controller (``model_based_full``: beyond the paper, the force law
        generated from the view with measured port pressures,
        :mod:`lgraph.systems.servo.full_control`).
    beliefs : {"plant", "nominal"}
        The model-based controller's load mass and angle: the plant's, or the nominal
        load's. The PD uses the nominal load with either (it does not know the load).
    engine : {"scipy", "compiled", "cvode"}
        The integration path of ``simulate`` (``"compiled"``: no Python between steps,
        :mod:`lgraph.numerics.compiled`).

    Examples
    --------
    >>> mb = MotionTracking("model_based")                       # doctest: +SKIP
    >>> round(mb(M_L=100.0, theta_deg=30.0, f=1.0)["rms_error"], 6)  # doctest: +SKIP
    0.000213
    """

    def __init__(self, kind: str, *, beliefs: str = "plant", engine: str = "scipy"):
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        if beliefs not in BELIEFS:
            raise ValueError(f"beliefs must be one of {BELIEFS}, got {beliefs!r}")
        from lgraph.systems.servo.loops import compiled

        self.kind, self.beliefs, self.engine = kind, beliefs, engine
        self.model = compiled(kind)[1]

    def setup(self, M_L: float, theta_deg: float, f: float) -> dict[str, Any]:
        """The run at one point: ``{"model", "t_end", "x0", "t_eval"}`` (the model with the
        point's parameter vector, the rest keyword arguments of ``simulate``)."""
        from lgraph.systems.servo.figures import held, motion_values
        from lgraph.systems.servo.loops import ControllerSettings
        from lgraph.systems.servo.parameters import ServoParameters

        plant = ServoParameters(M_L=M_L, theta_deg=theta_deg)
        nominal = ServoParameters()
        beliefs = (None if self.beliefs == "plant" else
                   ControllerSettings(M_L=nominal.M_L, theta_deg=nominal.theta_deg))
        t_end = run_length(f)
        # as in Figs. 6a/6b: the PD never knows the load (nominal a_hat with either beliefs)
        values = motion_values(self.kind, plant, beliefs, x_a=X_A, f_d=f)
        return {"model": self.model.with_parameters(values), "t_end": t_end,
                "x0": held(plant, plant.F_gL),
                "t_eval": round(t_end * SAMPLES_PER_SECOND) + 1}

    def __call__(self, *, M_L: float, theta_deg: float, f: float) -> dict[str, float]:
        run = self.setup(M_L, theta_deg, f)
        res = run["model"].simulate(run["t_end"], x0=run["x0"], t_eval=run["t_eval"],
                                    engine=self.engine)
        return tracking_errors(res.t, res["x_p"], res["x_d.y"], f)


def study(kind: str, *, beliefs: str = "plant", masses: Sequence[float] = MASSES,
          angles: Sequence[float] = ANGLES, frequencies: Sequence[float] = FREQUENCIES,
          executor: Executor | str | None = None, workers: int | None = None,
          store: str | Path | None = None, progress: bool = True,
          engine: str = "scipy") -> lgraph.SweepTable:
    """Every combination of plant load mass ``M_L`` [kg], angle ``theta_deg`` [deg] and
    frequency ``f`` [Hz] for one controller; failed points are kept with their error."""
    grid = {"M_L": [float(m) for m in masses], "theta_deg": [float(a) for a in angles],
            "f": [float(v) for v in frequencies]}
    return lgraph.sweep(MotionTracking(kind, beliefs=beliefs, engine=engine), grid=grid,
                        executor=executor,
                        workers=workers, store=store, progress=progress)


def worst_over_angles(table: lgraph.SweepTable, metric: str):
    """``(masses, frequencies, values)``: ``values[i, j]`` the largest ``metric`` over the
    angles at mass ``i`` and frequency ``j`` (NaN where every angle failed)."""
    m, f, v = table["M_L"], table["f"], np.asarray(table[metric], dtype=float)
    masses, freqs = np.unique(m), np.unique(f)
    out = np.full((len(masses), len(freqs)), np.nan)
    for i, mi in enumerate(masses):
        for j, fj in enumerate(freqs):
            vals = v[(m == mi) & (f == fj)]
            if np.any(np.isfinite(vals)):
                out[i, j] = np.nanmax(vals)
    return masses, freqs, out


def heatmap(tables: Mapping[str, lgraph.SweepTable], metric: str = "rms_error",
            path: str | Path | None = None, *, title: str | None = None):
    """Side-by-side heat maps of ``metric`` [m] (worst case over the angles, drawn in mm)
    over mass and frequency, one per table, on one colour scale (logarithmic when the values
    span more than a decade). Values above ``OFF_STROKE`` (the rod left the stroke: the
    model has no end stops, so the number means only that) are drawn red; cells where an
    angle's run failed are hatched. Saved to ``path`` when given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.patches import Rectangle

    data = {k: (worst_over_angles(t, metric), failed_cells(t)) for k, t in tables.items()}
    finite = np.concatenate([v[np.isfinite(v)].ravel() for (*_, v), _ in data.values()])
    finite = np.minimum(finite, OFF_STROKE) * 1e3
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (1e-3, 1.0)
    norm = (LogNorm(vmin=lo, vmax=hi) if lo > 0 and hi / lo > 10
            else Normalize(vmin=lo, vmax=hi))
    cmap = matplotlib.colormaps["viridis"].with_extremes(over="red", bad="0.85")
    fig, axes = plt.subplots(1, len(data), figsize=(4.2 * len(data) + 1.2, 3.6),
                             sharey=True, squeeze=False)
    mesh = None
    for ax, (name, ((masses, freqs, values), failed)) in zip(axes[0], data.items(),
                                                               strict=True):
        shown = np.where(values > OFF_STROKE, np.inf, values) * 1e3
        mesh = ax.pcolormesh(np.arange(len(freqs) + 1), np.arange(len(masses) + 1),
                             np.ma.masked_invalid(np.where(np.isinf(shown), 1e300, shown)),
                             norm=norm, cmap=cmap)
        for i, j in zip(*np.nonzero(failed), strict=True):
            ax.add_patch(Rectangle((j, i), 1, 1, fill=False, hatch="xx", lw=0))
        ax.set_xticks(np.arange(len(freqs)) + 0.5, [f"{v:g}" for v in freqs])
        ax.set_yticks(np.arange(len(masses)) + 0.5, [f"{v:g}" for v in masses])
        ax.set_xlabel("frequency f [Hz]")
        ax.set_title(name, fontsize=10)
    axes[0][0].set_ylabel("plant load mass M_L [kg]")
    fig.colorbar(mesh, ax=axes[0].tolist(), extend="max",
                 label=f"{metric} [mm], worst over the angles\n"
                       f"red: > {OFF_STROKE * 1e3:g} mm (past an end of the stroke); "
                       "xx: a run failed\n(left the stroke: a chamber volume reached zero, "
                       "or the integrator gave up)")
    if title:
        fig.suptitle(title, fontsize=10)
    if path is not None:
        fig.savefig(path, dpi=80, bbox_inches="tight")
    return fig


def failed_cells(table: lgraph.SweepTable) -> np.ndarray:
    """``failed[i, j]``: some angle's run failed at mass ``i`` and frequency ``j``."""
    m, f = table["M_L"], table["f"]
    bad = np.asarray(table["status"]) != "ok"
    masses, freqs = np.unique(m), np.unique(f)
    return np.array([[bool(np.any(bad[(m == mi) & (f == fj)])) for fj in freqs]
                     for mi in masses])


LABELS = {"model_based": "model-based", "pd": "PD", "model_based_full": "model-based full"}


def summary(tables: Mapping[str, lgraph.SweepTable]) -> dict[str, Any]:
    """Ranges per controller and the points where PD's rms error is not above the
    model-based one (same grid order in both tables)."""
    out: dict[str, Any] = {}
    for kind, t in tables.items():
        rms = np.asarray(t["rms_error"], dtype=float)
        ok = np.isfinite(rms)
        out[kind] = {"points": len(t), "failed": int(np.sum(~ok)),
                     "rms_min": float(np.min(rms[ok])) if ok.any() else math.nan,
                     "rms_median": float(np.median(rms[ok])) if ok.any() else math.nan,
                     "rms_max": float(np.max(rms[ok])) if ok.any() else math.nan,
                     "peak_max": float(np.nanmax(t["peak_error"])) if ok.any() else math.nan,
                     "wall_time": float(np.sum(t["wall_time"]))}
    if {"model_based", "pd"} <= set(tables):
        mb, pd = tables["model_based"], tables["pd"]
        a, b = np.asarray(mb["rms_error"], float), np.asarray(pd["rms_error"], float)
        out["pd_not_worse"] = [
            {"M_L": float(mb["M_L"][i]), "theta_deg": float(mb["theta_deg"][i]),
             "f": float(mb["f"][i]), "model_based": float(a[i]), "pd": float(b[i])}
            for i in range(len(a)) if not (np.isfinite(a[i]) and (np.isnan(b[i]) or a[i] < b[i]))]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="directory for the CSV, JSON and PNG")
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 x 2 grid (seconds)")
    ap.add_argument("--beliefs", choices=BELIEFS, default="plant",
                    help="the controller's load: the plant's (as Fig. 6a) or the nominal one")
    ap.add_argument("--workers", type=int, default=None, help="processes (1: this one)")
    ap.add_argument("--store", help="SQLite store prefix (rerun to resume)")
    ap.add_argument("--engine", choices=("scipy", "compiled", "cvode"), default="scipy",
                    help="integration path (compiled: numbalsoda, extra 'compiled')")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grid = QUICK if args.quick else {}
    tables, start = {}, time.perf_counter()
    for kind in KINDS:
        store = f"{args.store}-{kind}-{args.beliefs}.sqlite" if args.store else None
        tables[kind] = study(kind, beliefs=args.beliefs, workers=args.workers, store=store,
                             executor="serial" if args.workers == 1 else None,
                             engine=args.engine, **grid)
    wall = time.perf_counter() - start
    for kind, t in tables.items():
        t.to_csv(out / f"robustness-{kind}.csv")
    info = {"beliefs": args.beliefs, "x_a": X_A, "grid": {
        "M_L": sorted(set(tables["pd"]["M_L"].tolist())),
        "theta_deg": sorted(set(tables["pd"]["theta_deg"].tolist())),
        "f": sorted(set(tables["pd"]["f"].tolist()))}, "wall_time": wall, **summary(tables)}
    (out / "robustness.json").write_text(json.dumps(info, indent=2) + "\n")
    heatmap({LABELS[k]: t for k, t in tables.items()}, "rms_error", out / "robustness.png",
            title=f"rms tracking error, x_d = x_0 + {X_A * 1e3:g} mm sin(2 pi f t), "
                  f"controller's load: {args.beliefs}")
    for kind in KINDS:
        s = info[kind]
        print(f"{LABELS[kind]:>12}: {s['points']} points, {s['failed']} failed, rms error "
              f"{s['rms_min'] * 1e3:.3g} .. {s['rms_max'] * 1e3:.3g} mm (median "
              f"{s['rms_median'] * 1e3:.3g}), peak up to {s['peak_max'] * 1e3:.3g} mm")
    print(f"PD not worse than model-based at {len(info['pd_not_worse'])} points; "
          f"wall time {wall:.1f} s; wrote {out}/robustness*.{{csv,json,png}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
