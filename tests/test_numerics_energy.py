"""Energy balance on random passive networks (issue 3).

Over a run, the change of stored energy (1/2 C v^2 + 1/2 L i^2, from the capacitor voltages and
inductor currents of the result) equals the energy supplied by the sources minus the energy
dissipated in the resistors (both integrated from element across * through of the result).
"""

import math

import numpy as np
import pytest
from scipy.integrate import simpson

import lgraph
from lgraph.numerics import FunctionSignal, compile, simulate


def random_network(seed: int):
    rng = np.random.default_rng(seed)
    n_nodes = int(rng.integers(2, 5))
    nodes = [f"n{i}" for i in range(1, n_nodes + 1)]
    g = lgraph.LinearGraph(f"random{seed}")
    values = {}
    kinds = {}
    # every node reaches ground through a resistor (no inductor-only cutsets)
    for i, nd in enumerate(nodes):
        g.add_D(f"Rg{i}", "electrical", (nd, "ground"), f"Rg{i}")
        values[f"Rg{i}"] = float(10 ** rng.uniform(0, 1.5))
        kinds[f"Rg{i}"] = "D"
    # a voltage source behind a resistor, a current source into a random node
    g.add_across_source("Vs", "electrical", ("s", "ground"), "V_s")
    g.add_D("Rs", "electrical", ("s", nodes[0]), "Rs")
    values["Rs"] = float(10 ** rng.uniform(0, 1))
    kinds["Rs"] = "D"
    g.add_through_source("Is", "electrical", ("ground", str(rng.choice(nodes))), "I_s")
    # a chain through all nodes, then random extra elements (storage and resistors)
    pairs = [(nodes[i], nodes[i + 1]) for i in range(n_nodes - 1)]
    pairs += [tuple(rng.choice([*nodes, "ground"], size=2, replace=False))
              for _ in range(int(rng.integers(2, 6)))]
    for k, (a, b) in enumerate(pairs):
        kind = str(rng.choice(["A", "T", "D"]))
        name = f"{kind}{k}"
        if kind == "A":
            g.add_A(name, "electrical", (str(a), str(b)), name)
            values[name] = float(10 ** rng.uniform(-2, 0))
        elif kind == "T":
            g.add_T(name, "electrical", (str(a), str(b)), name)
            values[name] = float(10 ** rng.uniform(-2, 0))
        else:
            g.add_D(name, "electrical", (str(a), str(b)), name)
            values[name] = float(10 ** rng.uniform(0, 1.5))
        kinds[name] = kind
    return g, values, kinds


@pytest.mark.parametrize("seed", range(8))
def test_energy_balance(seed):
    g, values, kinds = random_network(seed)
    eqs = g.formulate()
    m = compile(eqs, values)
    w1, w2 = 2 * math.pi * 0.7, 2 * math.pi * 1.3
    vs = FunctionSignal(lambda t: 3.0 * math.sin(w1 * t) + 1.0,
                        lambda t: 3.0 * w1 * math.cos(w1 * t))
    is_ = FunctionSignal(lambda t: 0.2 * math.cos(w2 * t), lambda t: -0.2 * w2 * math.sin(w2 * t))
    x0 = {s: 0.1 * (i + 1) for i, s in enumerate(m.states)}
    res = simulate(m, 2.0, x0=x0, inputs={"V_s": vs, "I_s": is_}, t_eval=8001,
                   rtol=1e-11, atol=1e-13)
    t = res.t

    def energy_stored(k):
        e = 0.0
        for name, kind in kinds.items():
            el = res.element(name)
            if kind == "A":
                e += 0.5 * values[name] * el.across[k] ** 2
            elif kind == "T":
                e += 0.5 * values[name] * el.through[k] ** 2
        return e

    supplied = -simpson(res.element("Vs").power + res.element("Is").power, x=t)
    dissipated = simpson(sum(res.element(n).power for n, k in kinds.items() if k == "D"), x=t)
    stored = energy_stored(-1) - energy_stored(0)
    scale = max(abs(supplied), abs(dissipated), abs(stored))
    assert dissipated > 0
    assert abs(stored - (supplied - dissipated)) <= 1e-6 * scale
