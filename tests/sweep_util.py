"""Targets shared by the sweep tests (module level, so worker processes can import them)."""

import math
import os
import time

import lgraph

T_END = 5e-3


def rc_model():
    """V_s -> R -> C to ground; V_C(t) = V_s (1 - exp(-t / (R C))) from rest."""
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return lgraph.compile(g.formulate(), {"R": 1e3, "C": 1e-6}, backend="python")


def rc_final(R, C, V_s=1.0, t=T_END):
    return V_s * (1.0 - math.exp(-t / (R * C)))


def quadratic(a, b):
    """A function target: a closed form, failing where the user's model would (b < 0)."""
    if b < 0:
        raise ValueError(f"b = {b} must be >= 0")
    return {"f": a * a + b, "g": math.sqrt(b)}


def slow_quadratic(a, b):
    """Like quadratic, 50 ms per point, and counts its calls in $SWEEP_CALLS (one line each)."""
    time.sleep(0.05)
    path = os.environ.get("SWEEP_CALLS")
    if path:
        with open(path, "a") as f:
            f.write(f"{a} {b}\n")
    return quadratic(a, b)


def crash_at_three(k):
    """Kills its worker process at k == 3 (as a segfault in native code would)."""
    if k == 3 and os.environ.get("SWEEP_IN_WORKER") != "no":
        os._exit(7)
    return {"k2": float(k * k), "pid": float(os.getpid())}
