"""The private disk memo of derived symbolic data (lgraph.memo) and the closed-loop
cache's keys across processes."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import sympy as sp

import lgraph
from lgraph import memo as store

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv(store.ENV, raising=False)
    return tmp_path / "derived"


def _tree(e):
    """The expression tree node by node: a symbol by its name and its full assumptions
    (``assumptions0``), every other node by its class and children. ``srepr`` also records how
    a symbol was first spelt (``Symbol('x')`` or ``Symbol('x', commutative=True)``, the same
    symbol), which sympy's cache passes from one equal tree to another, so it depends on what
    ran before in the process."""
    if isinstance(e, sp.Symbol):
        return ("Symbol", e.name, tuple(sorted(e.assumptions0.items())))
    if not e.args:
        return (type(e).__name__, sp.srepr(e))
    return (type(e).__name__, tuple(_tree(a) for a in e.args))


def _fields(eqs):
    return [_tree(e) for e in (*eqs.rhs, *(o.expr for o in eqs.outputs),
                               *(d.expr for d in eqs.definitions),
                               *(r for b in eqs.algebraic for r in b.residuals))]


def test_fast_pickle_rebuilds_the_same_expression_trees():
    """Unevaluated rebuilding gives the stored trees exactly (srepr), Min, Max, Piecewise,
    relations and the project's own functions included, and the equations compare equal."""
    from lgraph.systems.servo import symbolic_equations

    x, y = sp.symbols("x y", real=True)
    odd = [sp.Min(x, 2 * y + 1, evaluate=False), sp.Max(x, y) + sp.Abs(x - y),
           sp.Piecewise((x, x > y), (y, True)), sp.And(x > 0, sp.Not(y < 1)),
           lgraph.expressions.functions.signed_sqrt(x - y) * sp.Heaviside(x),
           sp.Rational(3, 7) * x ** -2,
           sp.Add(x, x, evaluate=False)]
    for e in odd:
        back = store.loads(store.dumps(e))
        assert sp.srepr(back) == sp.srepr(e) and back == e
    eqs = symbolic_equations("servo")
    back = store.loads(store.dumps(eqs))
    assert back == eqs and _fields(back) == _fields(eqs)


def test_remember_derives_once_and_keys_by_content(cache):
    calls = []
    x = sp.Symbol("x")

    def make(k):
        def go():
            calls.append(k)
            return (x + k) ** 2
        return go

    assert store.remember("test square", (1,), make(1)) == (x + 1) ** 2
    assert store.remember("test square", (1,), make(1)) == (x + 1) ** 2
    assert calls == [1]  # the second came from the disk
    assert store.remember("test square", (2,), make(2)) == (x + 2) ** 2
    assert store.remember("other kind", (1,), make(1)) == (x + 1) ** 2
    assert calls == [1, 2, 1]
    files = list(cache.glob("*.pickle"))
    assert len(files) == 3
    assert all(f.stat().st_mode & 0o777 == 0o600 for f in files)
    assert cache.stat().st_mode & 0o777 == 0o700
    with pytest.raises(TypeError, match="not content"):
        store.remember("test square", (object(),), make(3))


def test_remember_never_loads_a_file_that_is_not_private(cache):
    calls = []

    def make():
        calls.append(1)
        return sp.Symbol("y")

    store.remember("test private", ("a",), make)
    (f,) = cache.glob("*.pickle")
    f.chmod(0o644)  # readable by others: could have been replaced by someone else
    store.remember("test private", ("a",), make)
    assert calls == [1, 1]
    f.write_bytes(b"not a pickle")
    f.chmod(0o600)
    assert store.remember("test private", ("a",), make) == sp.Symbol("y")  # replaced
    assert calls == [1, 1, 1]
    assert store.remember("test private", ("a",), make) == sp.Symbol("y")
    assert calls == [1, 1, 1]


def test_remember_makes_its_own_folder_private_before_use(cache):
    cache.mkdir(mode=0o700)
    cache.chmod(0o777)  # writable by others: entries could be planted
    assert store.remember("test shared", (), lambda: 1) == 1
    assert cache.stat().st_mode & 0o777 == 0o700


def test_remember_is_off_with_the_environment_switch(cache, monkeypatch):
    monkeypatch.setenv(store.ENV, "0")
    calls = []
    for _ in range(2):
        store.remember("test off", (), lambda: calls.append(1) or 1)
    assert calls == [1, 1] and not cache.exists()


CHILD = textwrap.dedent('''
    from lgraph.blocks import Constant, Diagram, PD, Sine, UserBlock
    from lgraph.numerics.loopcache import key
    import lgraph
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    d = Diagram("keys")
    plant = d.plant(g.formulate())
    r = Sine("r", 0.01, 2.0)
    ff = UserBlock("ff", inputs=["a", "v"], outputs={"f": "m*a + b*v", "g": "k*a"})
    pd = PD("pd", "k_p", "k_d", derivative_on="measurement")
    sum_ = UserBlock("sum", inputs=["u", "f", "g"], outputs={"F": "u + f + g"})
    d.connect(r["y"], pd["r"])
    d.connect(plant["x"], pd["y"])
    d.connect(r["y_ddot"], ff["a"])
    d.connect(r["y_dot"], ff["v"])
    d.connect(pd, sum_["u"])
    d.connect(ff["f"], sum_["f"])
    d.connect(ff["g"], sum_["g"])
    d.connect(sum_, plant["F_in"])
    print(key(d.build().numeric_equations, regularize=True, transition=1e3))
''')


@pytest.mark.slow
def test_closed_loop_cache_key_does_not_depend_on_string_hashing():
    """The order of a closed loop's named outputs (hence its generated code and cache key) is
    the same in every process: otherwise the cache never hits in a second process."""
    keys = set()
    for seed in ("1", "2", "3"):
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=str(ROOT))
        out = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=ROOT, check=True,
                             capture_output=True, text=True)
        keys.add(out.stdout.strip().splitlines()[-1])
    assert len(keys) == 1


def test_free_force_loop_is_stored_by_the_content_of_its_reference(cache):
    """Fig. 5c's loop is stored with its random reference: a second build with the same
    content loads it (the same signal), one with another seed is its own loop, never the
    stored one with the other signal."""
    from lgraph.blocks import RandomSignal
    from lgraph.systems.servo.loops import free_force_loop

    def ref(seed):
        return RandomSignal("F_d", rms=100.0, band=(1.0, 5.0), period=4.0, seed=seed)

    def signal(spec):
        return spec.closed_loop.diagram.blocks["F_d"]

    first = free_force_loop(ref(5))
    stored = sorted(cache.glob("*.pickle"))
    again = free_force_loop(ref(5))
    assert sorted(cache.glob("*.pickle")) == stored  # loaded, nothing new derived
    assert signal(again) is not signal(first)
    other = free_force_loop(ref(6))
    assert len(list(cache.glob("*.pickle"))) == len(stored) + 1
    for t in (0.1, 0.77, 2.3):
        assert signal(again).value(t) == signal(first).value(t) == ref(5).value(t)
        assert signal(other).value(t) == ref(6).value(t) != ref(5).value(t)
