"""``to_matrices()`` reads A, B, C, D, E, F off the linear structure; here it is checked against
an independent reference: symbolic differentiation of every right-hand side and output
(``d f_i / d v_j`` for every variable, the offset required to vanish), the way the matrices were
computed before. Symbolic entries must be identical (``expand(a - b) == 0``); numeric ones equal
to a few units in the last place (the same floating-point factors multiplied in another order).

Cases: every equation formulated by the textbook tests (all four domains, dependent storage,
input derivatives, two-ports), the gallery netlists, the oracle's hand-picked networks, random
networks from :mod:`strategies`, and long fluid lines and RLC ladders; each both symbolic and
with numbers, dense and ``sparse=True``.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import strategies
import sympy as sp
import test_textbook
from hypothesis import HealthCheck, given, settings
from scipy import sparse as sps
from test_oracle_property import DEPENDENT, KNOWN

import lgraph
from lgraph.equations.linear import Nonlinear, linear_form, split_linear
from lgraph.errors import FormulationError
from lgraph.io import gallery, netlist

NAMES = ("A", "B", "C", "D", "E", "F")


def reference(eqs):
    """The matrices by differentiation (dense sympy matrices), or None if not linear."""
    eqs = eqs.expand()
    if eqs.algebraic:
        return None
    x, u = list(eqs.state_symbols), list(eqs.inputs)
    ud = [eqs.input_derivatives.get(s, sp.Symbol(f"{s.name}_dot")) for s in u]
    cols = {"A": x, "B": u, "E": ud}
    ys = [o.expr for o in eqs.outputs]
    out = {}
    for rows, names in ((list(eqs.rhs), ("A", "B", "E")), (ys, ("C", "D", "F"))):
        for e in rows:
            if eqs.time in e.free_symbols or e.has(sp.Derivative):
                return None
            rest = e.xreplace(dict.fromkeys([*x, *u, *ud], 0))
            if sp.simplify(rest) != 0:
                return None
            for v in [*x, *u, *ud]:
                if sp.diff(e, v).free_symbols & {*x, *u, *ud}:
                    return None
        for name, key in zip(names, ("A", "B", "E"), strict=True):
            out[name] = sp.Matrix(len(rows), len(cols[key]),
                                  lambda i, j, rows=rows, key=key: sp.diff(rows[i], cols[key][j]))
    return out


def assert_equal_matrices(eqs, values=None):
    """to_matrices (symbolic, numeric dense, numeric sparse) equals the reference."""
    ref = reference(eqs.subs(values) if values else eqs)
    if ref is None:
        with pytest.raises(FormulationError):
            eqs.to_matrices(values)
        return False
    m = eqs.to_matrices(values)
    numeric = not (eqs.subs(values) if values else eqs).parameters
    for k in NAMES:
        got, want = getattr(m, k), ref[k]
        assert tuple(got.shape) == tuple(want.shape), k
        if not numeric:
            diff = [sp.expand(a - b) for a, b in zip(sp.Matrix(got), want, strict=True)]
            assert all(d == 0 for d in diff), (k, got, want)
        else:
            w = np.array(want.tolist(), dtype=float).reshape(want.shape)
            assert isinstance(got, np.ndarray)
            np.testing.assert_allclose(got, w, rtol=4e-16, atol=0, err_msg=k)
            s = getattr(eqs.to_matrices(values, sparse=True), k)
            assert sps.issparse(s)
            np.testing.assert_array_equal(s.toarray(), got, err_msg=k)
            assert s.nnz == np.count_nonzero(w), k
    return True


def textbook_equations():
    """Every StateEquations the textbook tests formulate (recorded while running them)."""
    seen = []
    original = lgraph.LinearGraph.formulate

    def recording(self, *args, **kwargs):
        eqs = original(self, *args, **kwargs)
        seen.append(eqs)
        return eqs

    lgraph.LinearGraph.formulate = recording
    try:
        for name, fn in inspect.getmembers(test_textbook, inspect.isfunction):
            if name.startswith("test_") and not inspect.signature(fn).parameters:
                fn()
    finally:
        lgraph.LinearGraph.formulate = original
    return seen


def test_every_textbook_case():
    eqs = textbook_equations()
    assert len(eqs) >= 20
    linear = sum(assert_equal_matrices(e) for e in eqs)
    assert linear >= 15


@pytest.mark.parametrize("name", [n for n in gallery.names() if gallery.filename(n).endswith(
    ".toml")])
def test_gallery_netlists(name):
    nl = netlist.loads(gallery.text(name))
    eqs = nl.graph.formulate()
    assert_equal_matrices(eqs)
    assert_equal_matrices(eqs, nl.parameters)


@pytest.mark.parametrize("name", [*KNOWN, *DEPENDENT])
def test_oracle_networks(name):
    mapping = KNOWN[name][0] if name in KNOWN else DEPENDENT[name]
    nl = netlist.parse(mapping)
    eqs = nl.graph.formulate()
    assert assert_equal_matrices(eqs)
    assert_equal_matrices(eqs, nl.parameters)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mapping=strategies.networks())
def test_random_networks(mapping):
    nl = netlist.parse(mapping)
    try:
        eqs = nl.graph.formulate()
    except lgraph.LGraphError:
        return  # ill-posed draws are the oracle tests' business
    assert_equal_matrices(eqs)
    assert_equal_matrices(eqs, nl.parameters)


def _line(n, numeric):
    g = lgraph.LinearGraph(f"line {n}")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), "P_s")
    for k in range(1, n + 1):
        r, i, c = (1.731e7 / n, 4.327e6 / n, 2.011e-13 / n) if numeric else (
            f"R_{k}", f"I_{k}", f"C_{k}")
        g.add_D(f"R{k}", "hydraulic", (f"n{k - 1}", f"m{k}"), r)
        g.add_T(f"L{k}", "hydraulic", (f"m{k}", f"n{k}"), i)
        g.add_A(f"C{k}", "hydraulic", (f"n{k}", "ground"), c)
    return g.formulate()


@pytest.mark.parametrize("numeric", [False, True])
def test_long_line(numeric):
    eqs = _line(40, numeric)
    assert assert_equal_matrices(eqs)
    if not numeric:  # numbers for every parameter; A has 5n - 2 entries: dQ_k/dt uses
        # P_{k-1}, P_k, Q_k (the first no P_0), dP_k/dt uses Q_k, Q_{k+1} (the last no Q_{n+1})
        vals = {p.name: 1.0 + k % 7 for k, p in enumerate(eqs.parameters)}
        m = eqs.to_matrices(vals, sparse=True)
        assert m.A.nnz == 5 * 40 - 2 and m.A.shape == (80, 80)
        assert_equal_matrices(eqs, vals)


def test_linear_form_refuses_and_splits():
    x, y, k, t = sp.symbols("x y k t")
    assert linear_form(k * (x - 2 * y) + k, {x, y}) == ({x: k, y: -2 * k}, k)
    for bad in (x * y, sp.sin(x), x**2, sp.sqrt(k * x), sp.Derivative(sp.Function("f")(x), x)):
        with pytest.raises(Nonlinear):
            linear_form(bad, {x, y})
    with pytest.raises(Nonlinear):
        linear_form(x + t, {x}, forbidden={t})
    e = (k * x + sp.sqrt(y) + t * x - 3) / k
    coeffs, rest = split_linear(e, {x, y}, constant={k})
    assert coeffs == {x: 1}
    assert sp.simplify(rest - (sp.sqrt(y) + t * x - 3) / k) == 0
    assert sp.expand(sum(c * v for v, c in coeffs.items()) + rest - e) == 0


def test_sparse_matrices_display_like_dense():
    eqs = _line(2, True)
    dense, sparse = eqs.to_matrices(), eqs.to_matrices(sparse=True)
    assert sparse._repr_markdown_() == dense._repr_markdown_()
    assert "matrices" in eqs.to_dict()
