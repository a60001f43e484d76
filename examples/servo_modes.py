"""The paper's servo: its modes at mid-stroke against the textbook hydraulic natural frequency.

The prebuilt ``servo`` (Fig. 3 of "On model-based control of hydraulic actuators": supply and
return lines, a four-land servovalve bridge, a single-rod cylinder, a force sensor and a load
of 100 kg on an incline) is derived from its components, trimmed at its nominal point (the
bias current that holds the load at rest at mid-stroke) and linearised. The oil columns in
the two chambers act as springs on the moving mass; the textbook figure for that mode
(Merritt, "Hydraulic Control Systems", 1967, sec. 6.2; the "hydraulic natural frequency") is

    omega_h = sqrt( beta A_1^2 / (V_1 M) + beta A_2^2 / (V_2 M) ),

with V_1, V_2 the chamber volumes at the operating point and M = M_p + M_L the mass the oil
moves (the load cell is stiff enough to carry the load along at this frequency). The valve at
its bias point, the lines and the sensor shift the mode a little; the script prints the
derived modes (participation factors name the states of each) and, beside omega_h, the
oscillatory one in which the chamber pressures and the masses take part most: 76.8 Hz
against 77.2 Hz at the nominal 100 kg, 33.8 Hz against 35.2 Hz at 500 kg on a vertical axis.

Run ``python servo_modes.py [--set NAME=VALUE ...] [--plot FILE]``; e.g. ``--set M_L=500``
(the mode drops with the square root of the mass).
"""

from __future__ import annotations

import argparse
import math

import lgraph
from lgraph.cli.target import TargetError, name_values
from lgraph.io.prebuilt import get_system
from lgraph.numerics.modes import modes


def textbook(values: dict[str, float], x_p: float) -> float:
    """Merritt's hydraulic natural frequency [rad/s] at rod position ``x_p`` [m]."""
    v = values
    V_1 = v["V_01"] + v["A_1"] * x_p
    V_2 = v["V_02"] + v["A_2"] * (v["L_s"] - x_p)
    mass = v["M_p"] + v["M_L"]
    return math.sqrt(v["beta"] * v["A_1"] ** 2 / (V_1 * mass)
                     + v["beta"] * v["A_2"] ** 2 / (V_2 * mass))


def run(changes: dict[str, float] | None = None, *, backend: str = "python"):
    """Trim and linearise the servo; return the linear model, the operating point, its
    modes, the piston mode (a :class:`~lgraph.numerics.modes.Mode`) and the textbook
    ``omega_h`` [rad/s]."""
    system = get_system("servo")
    eqs = system.derive(changes)
    values = system.values(changes)
    model = lgraph.compile(eqs, values, backend=backend)
    nom = system.nominal_point(changes)
    op = lgraph.trim(model, dict(nom.inputs), fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    inputs = {**nom.inputs, **{k: op.u[k] for k in nom.solve_for}}
    lin = lgraph.linearize(model, op, inputs)
    all_modes = modes(lin.A, [s.name for s in eqs.states])
    # the piston mode: the oscillatory mode in which the chamber pressures and the moving
    # masses take part most (participation factors, invariant to the states' units)
    moving = ("P_1", "P_2", "v_p", "v_L")

    def share(m):
        return sum(p for name, p in m.dominant if name in moving)

    piston = max((m for m in all_modes if m.oscillatory), key=share)
    return lin, op, all_modes, piston, textbook(values, op.x["x_p"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="change a setting of the servo, e.g. M_L=500 (repeatable)")
    ap.add_argument("--plot", metavar="FILE", help="save the modes (frequency, damping)")
    args = ap.parse_args(argv)
    try:  # the command line's own NAME=VALUE reader: the safe parser, every bad pair at once
        changes = name_values(args.set, "--set", "M_L=500")
    except TargetError as exc:
        ap.error(str(exc))
    _lin, op, all_modes, piston, omega_h = run(changes)
    print(f"operating point: x_p = {op.x['x_p'] * 1e3:.1f} mm, bias current "
          f"i_sv = {op.u['i_sv'] * 1e3:.4f} mA, P_1 = {op.x['P_1'] / 1e5:.2f} bar, "
          f"P_2 = {op.x['P_2'] / 1e5:.2f} bar")
    print(f"{'mode':>4}{'f [Hz]':>12}{'damping':>10}  dominant states (participation)")
    for k, m in enumerate(all_modes, 1):
        dom = ", ".join(f"{name} {p:.2f}" for name, p in m.dominant[:3])
        mark = "  <- piston" if m is piston else ""
        print(f"{k:4d}{m.frequency_hz:12.2f}{m.damping:10.3f}  {dom}{mark}")
    f_model = piston.frequency_hz
    f_book = omega_h / (2 * math.pi)
    print(f"{'':34}{'derived':>10}{'textbook':>10}")
    print(f"{'hydraulic natural frequency [Hz]':34}{f_model:10.2f}{f_book:10.2f}")
    print(f"{'damping ratio of that mode':34}{piston.damping:10.3f}{'':>10}")
    print(f"ratio derived / textbook: {f_model / f_book:.3f}")
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6, 3.5), layout="constrained")
        ax = fig.subplots()
        moving = [m for m in all_modes if m.frequency_hz > 0]
        ax.plot([m.frequency_hz for m in moving], [m.damping for m in moving], "x",
                label="derived modes")
        ax.plot([f_model], [piston.damping], "o", mfc="none", ms=10, label="piston mode")
        ax.axvline(f_book, color="k", ls="--", lw=1, label="textbook hydraulic frequency")
        ax.set_xscale("log")
        ax.set_xlabel("natural frequency [Hz]")
        ax.set_ylabel("damping ratio")
        ax.legend(fontsize="small", loc="lower right")
        ax.grid(True, alpha=0.3)
        fig.savefig(args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
