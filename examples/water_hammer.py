"""Water hammer: a long water pipe whose outlet closes at once, against the wave solution.

A reservoir at 20 bar feeds a 200 m steel-free (rigid) water pipe of 100 mm bore carrying 1 m/s.
At t = 0 the outlet valve closes instantly. Wave theory (Joukowsky, 1898) says the pressure at
the valve jumps by ``rho c v0`` (``c = sqrt(beta/rho)``, the speed of sound in the pipe), stays
there for ``2 L/c`` while the wave travels to the reservoir and back, then drops to
``-rho c v0`` below the reservoir pressure for the next ``2 L/c``: a square wave of period
``4 L/c``. The pipe here is an ``hydraulic.Line`` of N lumped Pi-sections (laminar friction,
inertance and compressibility per section) started in the steady flow state.

Run ``python water_hammer.py [--plot FILE] [--sections N]``; it prints the lumped model's
pressure rise and period next to the wave solution.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import lgraph
from lgraph.io import netlist

RHO = 1000.0          # water density [kg/m^3]
BETA = 2.2e9          # bulk modulus of water [Pa]
MU = 1.0e-3           # viscosity [Pa s]
LENGTH = 200.0        # pipe length [m]
BORE = 0.1            # inner diameter [m]
P_SUPPLY = 20.0e5     # reservoir pressure [Pa]
V0 = 1.0              # flow velocity before the closure [m/s]

NETLIST = """
format_version = 1
name = "water hammer"
description = "reservoir, long pipe, outlet closed at t = 0"

[[element]]
name = "reservoir"
kind = "hydraulic.PressureSource"
nodes = ["s", "ground"]
p = "P_s"

[[element]]
name = "pipe"
kind = "hydraulic.Line"
nodes = ["s", "valve"]
config = "Pi"
L = {length!r}
d = {bore!r}
rho = {rho!r}
mu = {mu!r}
beta = {beta!r}
N = {sections}
"""


def wave_solution() -> dict[str, float]:
    """Joukowsky's pressure rise ``rho c v0`` [Pa] and the period ``4 L/c`` [s]."""
    c = math.sqrt(BETA / RHO)
    return {"wave_speed": c, "pressure_rise": RHO * c * V0, "period": 4 * LENGTH / c}


def run(*, sections: int = 40, backend: str = "auto", periods: float = 2.0):
    """Simulate the closure; return the result and the measured and the wave figures."""
    text = NETLIST.format(length=LENGTH, bore=BORE, rho=RHO, mu=MU, beta=BETA,
                          sections=sections)
    nl = netlist.loads(text, source="water_hammer")
    eqs = nl.formulate()
    # the line's shunt capacitance at the valve carries the valve pressure
    (at_valve,) = [el.name for el in nl.graph.elements if el.kind == "A" and
                   "valve" in (el.edge.a, el.edge.b)]
    model = lgraph.compile(eqs, backend=backend)
    q0 = V0 * math.pi * BORE**2 / 4
    # the steady flow before the closure: every section carries q0 at the reservoir pressure
    x0 = {s.name: (q0 if s.variable == "through" else P_SUPPLY) for s in eqs.states}
    wave = wave_solution()
    t_end = periods * wave["period"]
    res = lgraph.simulate(model, (0.0, t_end), inputs={"P_s": P_SUPPLY}, x0=x0,
                          t_eval=4001, rtol=1e-8, atol=1e-6)
    p_valve = res.element(at_valve).across - P_SUPPLY
    half = wave["period"] / 2
    # plateau of the first half period (away from the fronts, where the lumped model rings)
    first = (res.t > 0.2 * half) & (res.t < 0.8 * half)
    second = (res.t > 1.2 * half) & (res.t < 1.8 * half)
    # period: from the first upward zero crossing after the first full cycle's start
    s = np.sign(p_valve)
    ups = res.t[1:][(s[:-1] < 0) & (s[1:] >= 0)]
    measured = {
        "pressure_rise": float(np.mean(p_valve[first])),
        "pressure_drop": float(np.mean(p_valve[second])),
        "period": float(ups[0]) if len(ups) else float("nan"),
    }
    lin = lgraph.linearize(model, lgraph.steady_state(model, {"P_s": P_SUPPLY}),
                           {"P_s": P_SUPPLY})
    ev = lin.eigenvalues()
    slowest = min((abs(z.imag) for z in ev if abs(z.imag) > 1e-9), default=float("nan"))
    measured["period_from_eigenvalues"] = 2 * math.pi / slowest
    return res, p_valve, measured, wave


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", type=int, default=40)
    ap.add_argument("--plot", metavar="FILE", help="save the valve pressure against time")
    ap.add_argument("--backend", choices=("auto", "python", "numba"), default="auto")
    args = ap.parse_args(argv)
    res, p_valve, measured, wave = run(sections=args.sections, backend=args.backend)
    print(f"{'':28}{'lumped line':>14}{'wave solution':>16}")
    print(f"{'pressure rise [bar]':28}{measured['pressure_rise'] / 1e5:14.3f}"
          f"{wave['pressure_rise'] / 1e5:16.3f}")
    print(f"{'pressure drop [bar]':28}{measured['pressure_drop'] / 1e5:14.3f}"
          f"{-wave['pressure_rise'] / 1e5:16.3f}")
    print(f"{'period (zero crossing) [s]':28}{measured['period']:14.5f}{wave['period']:16.5f}")
    print(f"{'period (eigenvalues) [s]':28}{measured['period_from_eigenvalues']:14.5f}"
          f"{wave['period']:16.5f}")
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 3.5), layout="constrained")
        ax = fig.subplots()
        ax.plot(res.t, (p_valve + P_SUPPLY) / 1e5, label=f"lumped line, N = {args.sections}")
        t = res.t
        square = np.where((t % wave["period"]) < wave["period"] / 2, 1.0, -1.0)
        ax.plot(t, (P_SUPPLY + wave["pressure_rise"] * square) / 1e5, "k--", lw=1,
                label="wave solution (Joukowsky)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pressure at the valve [bar]")
        ax.legend(loc="lower right", fontsize="small")
        ax.grid(True, alpha=0.3)
        fig.savefig(args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
