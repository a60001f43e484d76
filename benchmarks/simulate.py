"""Benchmark: a stiff 10-state electrohydraulic servo through lgraph vs the same equations by hand.

Model (SI units, parameters after shared/servo-parameters.md): a voltage-driven servovalve coil
(R_c, L_c: the valve current is a state), a supply hose (R_h, C_h) and line inertance (I_L1, R_L1)
feeding the valve inlet node, a four-land bridge whose conductances follow the coil current
(Eq. 17 of the paper), two chambers whose capacitances depend on the piston position, a piston
(two area gyrators) with viscous and smooth Coulomb friction, a force sensor (spring and damper)
and a load mass with gravity, the return line (R_L2, I_L2) from the valve outlet node. The inlet
and outlet nodes have no capacitance: their pressures are algebraic unknowns solved by Newton in
the right-hand side. States: I_Lc, P_Ch, Q_L1, Q_L2, P_CA, P_CB, v_Mp, F_Ks, v_ML, x_p.

The hand-written model implements the same equations (regularised orifice law, transition
1e3 Pa) with its own warm-started Newton for both nodes and its own analytic Jacobian including
the implicit derivatives; it is checked against lgraph's right-hand side and Jacobian first.

Both right-hand-side backends are measured: the generated Python code and, when numba (the
optional extra ``fast``) is installed, the same code compiled by numba; ``backend="auto"``,
compile()'s default, is Python unless LGRAPH_BACKEND says numba.

Run: ``python benchmarks/simulate.py`` (``--repeat N``, ``--quick``). Prints one table.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import timeit
from pathlib import Path

import numpy as np
from scipy.integrate import odeint, solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sympy as sp

import lgraph
from lgraph.expressions.functions import signed_sqrt
from lgraph.numerics import compile, jit, simulate
from lgraph.numerics.signals import InputSet

P = dict(
    P_s=7e6, R_h=2e9, C_h=1e-12, R_L1=1.731e7, I_L1=4.327e6, R_L2=7.089e6, I_L2=2.769e6,
    R_c=250.0, L_c=0.5, G_0=2.227e-9, K_m=4.176e-6, K_l=2.784e-8, V_01=3e-5, V_02=3e-5,
    A_1=1.9635e-3, A_2=1.0014e-3, beta=1e9, L_s=0.2, M_p=5.0, B_p=1000.0, F_c=50.0, v_s=1e-3,
    B_s=4.32e4, K_s=2e8, M_L=100.0, F_g=100 * 9.81 * 0.5,
)
STATES = ("I_Lc", "P_Ch", "Q_L1", "Q_L2", "P_CA", "P_CB", "v_Mp", "F_Ks", "v_ML", "x_p")
X0 = dict(I_Lc=0.0, P_Ch=6.95e6, Q_L1=2.2e-5, Q_L2=2.2e-5, P_CA=2.2e6, P_CB=4.0e6, v_Mp=0.0,
          F_Ks=490.5, v_ML=0.0, x_p=0.1)
DELTA = 1e3


def u_of_t(t: float) -> float:
    """Amplifier voltage: 1 V (4 mA, 10 % of rated current) at 2 Hz."""
    return math.sin(2 * math.pi * 2 * t)


def servo_graph() -> lgraph.LinearGraph:
    g = lgraph.LinearGraph("servo10")
    i = sp.Symbol("I_Lc")
    G0, Km, Kl = sp.symbols("G_0 K_m K_l")
    g_open = G0 + Km * sp.Max(i, 0) - Kl * sp.Max(-i, 0)
    g_close = G0 - Kl * sp.Max(i, 0) + Km * sp.Max(-i, 0)
    A = lgraph.across
    g.add_across_source("Us", "electrical", ("e", "ground"), "u_sv")
    g.add_D("Rc", "electrical", ("e", "f"), "R_c")
    g.add_T("Lc", "electrical", ("f", "ground"), "L_c")
    g.add_across_source("Ps", "hydraulic", ("sup", "ground"), "P_s")
    g.add_D("Rh", "hydraulic", ("sup", "h"), "R_h")
    g.add_A("Ch", "hydraulic", ("h", "ground"), "C_h")
    g.add_T("L1", "hydraulic", ("h", "m1"), "I_L1")
    g.add_D("R1", "hydraulic", ("m1", "v"), "R_L1")
    g.add_D("O1", "hydraulic", ("v", "a"), admittance=g_open * signed_sqrt(A))
    g.add_D("O2", "hydraulic", ("v", "b"), admittance=g_close * signed_sqrt(A))
    g.add_D("O3", "hydraulic", ("b", "r"), admittance=g_open * signed_sqrt(A))
    g.add_D("O4", "hydraulic", ("a", "r"), admittance=g_close * signed_sqrt(A))
    g.add_D("R2", "hydraulic", ("r", "m3"), "R_L2")
    g.add_T("L2", "hydraulic", ("m3", "ground"), "I_L2")
    g.add_A("CA", "hydraulic", ("a", "ground"), "(V_01 + A_1*x_p)/beta")
    g.add_A("CB", "hydraulic", ("b", "ground"), "(V_02 + A_2*(L_s - x_p))/beta")
    g.add_gyrator("PA", ("hydraulic", "translational"), (("a", "ground"), ("vp", "ground")), "A_1")
    g.add_gyrator("PB", ("hydraulic", "translational"), (("b", "ground"), ("ground", "vp")), "A_2")
    g.add_A("Mp", "translational", ("vp", "ground"), "M_p")
    g.add_D("Bp", "translational", ("vp", "ground"), "1/B_p")
    g.add_D("Fc", "translational", ("vp", "ground"), admittance="F_c*tanh(across/v_s)")
    g.add_D("Bs", "translational", ("vp", "vL"), "1/B_s")
    g.add_T("Ks", "translational", ("vp", "vL"), "1/K_s")
    g.add_A("ML", "translational", ("vL", "ground"), "M_L")
    g.add_through_source("Fg", "translational", ("vL", "ground"), "F_g")
    g.add_displacement("x_p", "translational", ("vp", "ground"))
    return g


# ------------------------------------------------------------------ the hand-written model
def hand_model(style: str = "numpy"):
    """``(rhs(t, y), jac(t, y))`` written by hand; ``style`` "numpy" or "math" (floats)."""
    p = P
    Ps, Rh, Ch, R1, I1, R2, I2 = (p[k] for k in ("P_s", "R_h", "C_h", "R_L1", "I_L1", "R_L2",
                                                 "I_L2"))
    Rc, Lc, G0, Km, Kl = p["R_c"], p["L_c"], p["G_0"], p["K_m"], p["K_l"]
    V01, V02, A1, A2, beta, Ls = p["V_01"], p["V_02"], p["A_1"], p["A_2"], p["beta"], p["L_s"]
    Mp, Bp, Fc, vs, Bs, Ks, ML, Fg = (p[k] for k in ("M_p", "B_p", "F_c", "v_s", "B_s", "K_s",
                                                     "M_L", "F_g"))
    d = DELTA
    sd = math.sqrt(d)
    sqrt = np.sqrt if style == "numpy" else math.sqrt
    tanh = np.tanh if style == "numpy" else math.tanh
    z = [6.9e6, 1e5]  # warm starts of the two node pressures

    def phi(x):
        if x >= d:
            return sqrt(x)
        if x <= -d:
            return -sqrt(-x)
        s = x / d
        return sd * (45 * s - 18 * s**3 + 5 * s**5) / 32

    def dphi(x):
        if abs(x) >= d:
            return 0.5 / sqrt(abs(x))
        s = x / d
        return (45 - 54 * s**2 + 25 * s**4) / (32 * sd)

    def nodes(i, q1, q2, pa, pb):
        go = G0 + Km * max(i, 0.0) - Kl * max(-i, 0.0)
        gc = G0 - Kl * max(i, 0.0) + Km * max(-i, 0.0)
        pv = z[0]
        for _ in range(50):
            r = q1 - go * phi(pv - pa) - gc * phi(pv - pb)
            step = r / (go * dphi(pv - pa) + gc * dphi(pv - pb))
            pv += step
            if abs(step) <= 1e-12 * abs(pv):
                break
        pr = z[1]
        for _ in range(50):
            r = gc * phi(pa - pr) + go * phi(pb - pr) - q2
            step = r / (gc * dphi(pa - pr) + go * dphi(pb - pr))
            pr += step
            if abs(step) <= 1e-12 * abs(pr) + 1e-9:
                break
        z[0], z[1] = pv, pr
        return go, gc, pv, pr

    def rhs(t, y):
        i, ph, q1, q2, pa, pb, vp, fs, vl, xp = y.tolist() if style == "math" else y
        go, gc, pv, pr = nodes(i, q1, q2, pa, pb)
        qo1, qo2 = go * phi(pv - pa), gc * phi(pv - pb)
        qo3, qo4 = go * phi(pb - pr), gc * phi(pa - pr)
        dv = vp - vl
        out = [
            (u_of_t(t) - Rc * i) / Lc,
            ((Ps - ph) / Rh - q1) / Ch,
            (ph - R1 * q1 - pv) / I1,
            (pr - R2 * q2) / I2,
            beta * (qo1 - qo4 - A1 * vp) / (V01 + A1 * xp),
            beta * (qo2 - qo3 + A2 * vp) / (V02 + A2 * (Ls - xp)),
            (A1 * pa - A2 * pb - Bp * vp - Bs * dv - fs - Fc * tanh(vp / vs)) / Mp,
            Ks * dv,
            (Bs * dv + fs - Fg) / ML,
            vp,
        ]
        return np.array(out) if style == "numpy" else out

    def jac(t, y):
        i, _ph, q1, q2, pa, pb, vp, _fs, _vl, xp = y.tolist() if style == "math" else y
        go, gc, pv, pr = nodes(i, q1, q2, pa, pb)
        dgo = Km if i > 0 else Kl
        dgc = -Kl if i > 0 else -Km
        a, b, c, e = pv - pa, pv - pb, pa - pr, pb - pr
        fa, fb, fc, fe = phi(a), phi(b), phi(c), phi(e)
        da, db, dc, de = dphi(a), dphi(b), dphi(c), dphi(e)
        Dv, Dr = go * da + gc * db, gc * dc + go * de
        # implicit derivatives of the node pressures (index: I, Q1, Q2, PA, PB)
        pv_i, pv_q1, pv_pa, pv_pb = -(dgo * fa + dgc * fb) / Dv, 1 / Dv, go * da / Dv, gc * db / Dv
        pr_i, pr_q2, pr_pa, pr_pb = (dgc * fc + dgo * fe) / Dr, -1 / Dr, gc * dc / Dr, go * de / Dr
        # flow derivatives
        qo1 = dict(I=go * da * pv_i + dgo * fa, Q1=go * da * pv_q1, PA=go * da * (pv_pa - 1),
                   PB=go * da * pv_pb, Q2=0.0)
        qo2 = dict(I=gc * db * pv_i + dgc * fb, Q1=gc * db * pv_q1, PA=gc * db * pv_pa,
                   PB=gc * db * (pv_pb - 1), Q2=0.0)
        qo3 = dict(I=go * de * (-pr_i) + dgo * fe, Q2=-go * de * pr_q2, PA=-go * de * pr_pa,
                   PB=go * de * (1 - pr_pb), Q1=0.0)
        qo4 = dict(I=gc * dc * (-pr_i) + dgc * fc, Q2=-gc * dc * pr_q2, PA=gc * dc * (1 - pr_pa),
                   PB=-gc * dc * pr_pb, Q1=0.0)
        VA, VB = V01 + A1 * xp, V02 + A2 * (Ls - xp)
        NA = go * fa - gc * fc - A1 * vp
        NB = gc * fb - go * fe + A2 * vp
        J = np.zeros((10, 10))
        col = dict(I=0, Q1=2, Q2=3, PA=4, PB=5)
        J[0, 0] = -Rc / Lc
        J[1, 1], J[1, 2] = -1 / (Rh * Ch), -1 / Ch
        J[2, 1], J[2, 2] = 1 / I1, (-R1 - pv_q1) / I1
        J[2, 4], J[2, 5], J[2, 0] = -pv_pa / I1, -pv_pb / I1, -pv_i / I1
        J[3, 3], J[3, 4], J[3, 5], J[3, 0] = (pr_q2 - R2) / I2, pr_pa / I2, pr_pb / I2, pr_i / I2
        for k, c_ in col.items():
            J[4, c_] = beta * (qo1[k] - qo4[k]) / VA
            J[5, c_] = beta * (qo2[k] - qo3[k]) / VB
        J[4, 6], J[4, 9] = -beta * A1 / VA, -beta * NA * A1 / VA**2
        J[5, 6], J[5, 9] = beta * A2 / VB, beta * NB * A2 / VB**2
        J[6, 4], J[6, 5], J[6, 7], J[6, 8] = A1 / Mp, -A2 / Mp, -1 / Mp, Bs / Mp
        J[6, 6] = (-Bp - Bs - Fc / vs / math.cosh(vp / vs) ** 2) / Mp
        J[7, 6], J[7, 8] = Ks, -Ks
        J[8, 6], J[8, 7], J[8, 8] = Bs / ML, 1 / ML, -Bs / ML
        J[9, 6] = 1.0
        return J

    return rhs, jac


# ------------------------------------------------------------------ measurement
def _best(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="odeint and LSODA only")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    eqs = servo_graph().formulate(parameters=P)
    t_form = time.perf_counter() - t0
    backends = ["python", "numba"] if jit.available() else ["python"]
    models, t_comp = {}, {}
    for b in backends:
        t0 = time.perf_counter()
        models[b] = compile(eqs, P, backend=b)
        if b == "numba":
            models[b].compiled_rhs()  # numba compiles (or loads its cache) here
        t_comp[b] = time.perf_counter() - t0
    model = models["python"]
    assert model.states == STATES, model.states
    inputs = {"u_sv": u_of_t}
    fun, dfun = model.ode_functions(InputSet(model, inputs))
    y0 = np.array([X0[s] for s in STATES])
    te = np.linspace(0.0, 1.0, 1001)

    # the two implementations compute the same thing
    worst_f = worst_j = 0.0
    rng = np.random.default_rng(1)
    hand = {s: hand_model(s) for s in ("numpy", "math")}
    for _ in range(20):
        y = y0 * (1 + 0.2 * rng.standard_normal(10)) + 1e-3 * rng.standard_normal(10) * [
            1e-2, 0, 1e-5, 1e-5, 0, 0, 1, 0, 1, 0]
        tt = float(rng.uniform(0, 1))
        f1, j1 = np.asarray(fun(tt, y)), np.asarray(dfun(tt, y))
        for f, j in hand.values():
            worst_f = max(worst_f, float(np.max(np.abs(f(tt, y) - f1) / (np.abs(f1) + 1e-9))))
            rel = np.abs(j(tt, y) - j1) / (np.abs(j1) + 1e-6 * np.abs(j1).max())
            worst_j = max(worst_j, float(np.max(rel)))
    comp = ", ".join(f"{b} {v:.2f} s" for b, v in t_comp.items())
    print(f"servo10: formulate {t_form:.2f} s, compile {comp}; hand vs lgraph: rhs "
          f"rel. diff {worst_f:.1e}, Jacobian {worst_j:.1e}")

    ref = simulate(model, 1.0, x0=X0, inputs=inputs, t_eval=te)
    yk = np.array([ref[s][500] for s in STATES])
    cost = {}
    n = 20000
    for b, m in models.items():
        f_b, _ = m.ode_functions(InputSet(m, inputs))
        f_b(0.5, yk)
        cost[f"lgraph {b}"] = timeit.timeit(lambda f_b=f_b: f_b(0.5, yk), number=n) / n
    for s, (f, _) in hand.items():
        cost[f"hand ({s})"] = timeit.timeit(lambda f=f: f(0.5, yk), number=n) / n

    methods = ["odeint", "LSODA"] if args.quick else ["odeint", "LSODA", "BDF", "Radau"]
    rows = []
    for meth in methods:
        for b, m in models.items():
            times: dict = {}
            stats: dict = {}

            def run_lgraph(meth=meth, stats=stats, times=times, m=m, b=b):
                r = simulate(m, 1.0, x0=X0, inputs=inputs, t_eval=te,
                             method=None if meth == "odeint" else meth)
                stats["lgraph"] = r.solver
                times.setdefault("lgraph_int", []).append(r.solver.wall_time)
                dev = max(float(np.max(np.abs(r[s] - ref[s])) / np.max(np.abs(ref[s])))
                          for s in STATES) if meth == "odeint" else 0.0
                stats["dev"] = max(stats.get("dev", 0.0), dev)

            def run_hand(style, meth=meth, stats=stats):
                f, j = hand[style]
                if meth == "odeint":
                    _, info = odeint(f, y0, te, Dfun=j, tfirst=True, full_output=True,
                                     rtol=1e-6, atol=1e-9, mxstep=1_000_000)
                    stats[style] = (int(info["nst"][-1]), int(info["nfe"][-1]))
                else:
                    sol = solve_ivp(f, (0.0, 1.0), y0, method=meth, t_eval=te, jac=j,
                                    rtol=1e-6, atol=1e-9)
                    stats[style] = (len(sol.t), sol.nfev)

            for _ in range(args.repeat):  # interleave, keep the best of each
                times.setdefault("lgraph", []).append(_best(run_lgraph, 1))
                for s in hand:
                    times.setdefault(s, []).append(_best(lambda s=s: run_hand(s), 1))
            best = {k: min(v) for k, v in times.items()}
            rows.append((meth, b, best, stats))

    print()
    hdr = (f"{'method':8s} {'backend':7s} {'lgraph s':>9s} {'(integr.)':>9s} {'RT x':>6s} "
           f"{'steps':>6s} {'rhs':>6s} | {'hand np s':>9s} {'RT x':>6s} {'ratio':>6s} | "
           f"{'hand math s':>11s} {'RT x':>6s} {'ratio':>6s}")
    print(hdr)
    print("-" * len(hdr))
    for meth, b, best, stats in rows:
        s = stats["lgraph"]
        lg, lgi = best["lgraph"], best["lgraph_int"]
        hn, hm = best["numpy"], best["math"]
        print(f"{meth:8s} {b:7s} {lg:9.3f} {lgi:9.3f} {1 / lg:6.1f} {s.n_steps:6d} "
              f"{s.n_rhs:6d} | {hn:9.3f} {1 / hn:6.1f} {lgi / hn:6.2f} | {hm:11.3f} "
              f"{1 / hm:6.1f} {lgi / hm:6.2f}")
    print()
    print("right-hand side cost per call (at a fixed point, warm): " + ", ".join(
        f"{k} {v * 1e6:.1f} us" for k, v in cost.items()))
    devs = ", ".join(f"{b} {st['dev']:.1e}" for meth, b, _, st in rows if meth == "odeint")
    print(f"odeint runs vs the first python run (max rel. deviation over states): {devs}")
    print("RT x = real-time factor for 1 s of simulated time (lgraph: whole simulate() call, "
          "including outputs); ratio = lgraph integration time / hand-written, same solver, "
          "rtol 1e-6, atol 1e-9, analytic Jacobians; odeint = lgraph's default method; "
          f"compile()'s default backend 'auto' is {jit.auto_backend()!r} here")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
