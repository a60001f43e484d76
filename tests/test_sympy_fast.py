"""The guard of the private sympy parts (:mod:`lgraph.equations.sympy_fast`).

- On the sympy installed here the fast paths are in use (both flags true).
- With the flags off (as a sympy that renamed or changed those parts leaves them), the
  formulation and the linear matrices of an RLC ladder and of the paper's servo are the same
  trees as on the fast path, and sums, products and sparse matrices are sympy's own.
- In a fresh interpreter where a private part is missing or builds another tree (a stub
  planted before ``import lgraph``), ``import lgraph`` works, the flag of that group is off,
  one debug line says why, and the ladder's equations and matrices are the fast path's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp
from paper_servo import servo_graph

import lgraph
from lgraph.equations import sympy_fast
from lgraph.equations.sparse_sympy import immutable_sparse
from lgraph.formulation import canonical

ROOT = Path(__file__).resolve().parents[1]


def ladder(sections: int) -> lgraph.LinearGraph:
    g = lgraph.LinearGraph(f"ladder {sections}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), sp.Symbol("V_s"))
    for k in range(1, sections + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"a{k}"), sp.Symbol(f"R{k}"))
        g.add_T(f"L{k}", "electrical", (f"a{k}", f"n{k}"), sp.Symbol(f"L{k}"))
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), sp.Symbol(f"C{k}"))
    return g


def trees(eqs: lgraph.StateEquations) -> dict[str, str]:
    """Every derived expression and (for a linear model) matrix, as ``srepr`` (the whole tree,
    in order)."""
    out = {"rhs": sp.srepr(tuple(eqs.rhs)),
           "outputs": sp.srepr(tuple(o.expr for o in eqs.outputs)),
           "definitions": sp.srepr(tuple(eqs.definitions))}
    if not eqs.linear:
        return out
    m = eqs.to_matrices()
    for k in ("A", "B", "C", "D"):
        out[k] = sp.srepr(getattr(m, k))
    return out


def identical(got, want) -> bool:
    return (type(got) is type(want) and got == want and got.args == want.args
            and hash(got) == hash(want))


def test_fast_paths_in_use_on_this_sympy():
    assert sympy_fast.TREES is True and sympy_fast.SPARSE is True, sp.__version__


@pytest.mark.parametrize("build", [lambda: ladder(8), servo_graph], ids=["ladder", "servo"])
def test_public_constructors_give_the_same_equations(build, monkeypatch):
    fast = trees(build().formulate())
    monkeypatch.setattr(sympy_fast, "TREES", False)
    monkeypatch.setattr(sympy_fast, "SPARSE", False)
    public = trees(build().formulate())
    assert public == fast


def test_fallbacks_are_sympys_constructors(monkeypatch):
    x, y, z = sp.symbols("x y z")
    sums = [[x, -y, sp.Float(2.0) * x * y], [sp.Integer(3), x * y], [sp.Rational(1, 2), x, z]]
    products = [[x + y, sp.Pow(y, -1)], [sp.Float(2.5), x, z**2]]
    entries = {(0, 1): x / y, (1, 0): sp.Integer(2), (1, 1): x + z}
    for flag in (True, False):
        monkeypatch.setattr(sympy_fast, "TREES", flag)
        monkeypatch.setattr(sympy_fast, "SPARSE", flag)
        for terms in sums:
            assert identical(canonical.add(terms), sp.Add(*terms)), (flag, terms)
        for factors in products:
            assert identical(canonical.mul(factors), sp.Mul(*factors)), (flag, factors)
        assert identical(immutable_sparse(2, 2, entries), sp.ImmutableSparseMatrix(2, 2, entries))


# Planted in a fresh interpreter before lgraph is imported: a stub module in ``sys.modules``
# in place of a sympy module (sympy's own code keeps its real module), without a private
# name or with one that orders differently; then the ladder is derived.
_PLANTS = {
    "missing _addsort": ("sympy.core.add", "_addsort", None, "TREES"),
    "_mulsort reverses": ("sympy.core.mul", "_mulsort", "lambda a: a.reverse()", "TREES"),
    "missing _node_count": ("sympy.core.sorting", "_node_count", None, "SPARSE"),
    "_node_count constant": ("sympy.core.sorting", "_node_count", "lambda e: 0", "SPARSE"),
}

_CHILD = """
import json, logging, sys, types
import sympy
logging.basicConfig(level=logging.DEBUG, stream=sys.stderr, format="%(name)s|%(message)s")
stub = types.ModuleType({module!r})
stub.__dict__.update(sys.modules[{module!r}].__dict__)
del stub.__dict__[{name!r}]
if {value!r} is not None:
    stub.__dict__[{name!r}] = eval({value!r})
sys.modules[{module!r}] = stub
import lgraph
from lgraph.equations import sympy_fast
sys.path.insert(0, "tests")
from test_sympy_fast import ladder, trees
print(json.dumps({{"TREES": sympy_fast.TREES, "SPARSE": sympy_fast.SPARSE,
                  "trees": trees(ladder(8).formulate())}}))
"""


@pytest.mark.parametrize("case", list(_PLANTS))
def test_changed_private_part_falls_back(case):
    module, name, value, flag = _PLANTS[case]
    child = _CHILD.format(module=module, name=name, value=value)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-c", child], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(run.stdout)
    other = "SPARSE" if flag == "TREES" else "TREES"
    assert got[flag] is False and got[other] is True
    notes = [ln for ln in run.stderr.splitlines() if ln.startswith("lgraph.equations.sympy_fast|")]
    assert len(notes) == 1 and "public sympy constructors" in notes[0], run.stderr[-2000:]
    assert got["trees"] == trees(ladder(8).formulate())
