"""The derivation's law records are made on first read, and are the same records whenever,
wherever and however they are read (pickled, copied, renamed, inside ``sympy.evaluate(False)``);
the formulation leaves Python's garbage collector as it found it."""

import copy
import gc
import pickle

import sympy as sp

import lgraph
from lgraph import collector


def line(n: int = 3) -> lgraph.LinearGraph:
    """Pressure source and ``n`` sections R -> I -> C with numbers (placeholders inserted)."""
    g = lgraph.LinearGraph("line")
    g.add_across_source("Ps", "hydraulic", ("n0", "ground"), "P_s")
    for k in range(1, n + 1):
        g.add_D(f"R{k}", "hydraulic", (f"n{k - 1}", f"m{k}"), 2.0e9 * k)
        g.add_T(f"L{k}", "hydraulic", (f"m{k}", f"n{k}"), 3.0e7 / k)
        g.add_A(f"C{k}", "hydraulic", (f"n{k}", "ground"), 1.5e-12 * k)
    return g


def laws(eqs):
    return [(q.element, q.role, sp.srepr(q.lhs), sp.srepr(q.rhs)) for q in eqs.derivation.equations]


def test_records_are_made_on_first_read_and_kept():
    d = line().formulate().derivation
    assert "_equations" in d.__dict__ and not isinstance(d.__dict__["_equations"], tuple)
    first = d.equations
    assert isinstance(first, tuple) and d.equations is first
    assert {q.element for q in first} >= {"Ps", "R1", "L3", "C2"}
    # each record holds: the law of C1 is dP_C1/dt = (Q_L1 - Q_L2)/C1 with C1's number
    c1 = next(q for q in first if q.element == "C1")
    P, Q1, Q2 = sp.symbols("P_C1 Q_L1 Q_L2")
    assert c1.lhs == sp.Derivative(P, lgraph.t)
    assert sp.simplify(c1.rhs - (Q1 - Q2) / sp.Float(1.5e-12)) == 0


def test_records_survive_pickle_and_copy_as_if_read_before():
    """A copy made before the records were read holds the records a copy made after reading
    them holds (pickling rebuilds sympy expressions evaluated: both copies alike)."""
    for make in (lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy, copy.copy):
        read = line().formulate()
        laws(read)
        assert laws(make(line().formulate())) == laws(make(read))


def test_records_do_not_depend_on_sympys_switches_at_read_time():
    want = laws(line().formulate())
    eqs = line().formulate()
    with sp.evaluate(False):
        got = laws(eqs)
    assert got == want


def test_renamed_records_are_the_renamed_originals():
    eqs = line().formulate()
    renamed = eqs.rename({"P_C1": "p1", "Q_L2": "q2"})
    rep = {sp.Symbol("P_C1"): sp.Symbol("p1"), sp.Symbol("Q_L2"): sp.Symbol("q2")}
    with sp.evaluate(False):
        want = [(q.element, q.role, q.lhs.xreplace(rep), q.rhs.xreplace(rep))
                for q in eqs.derivation.equations]
    got = [(q.element, q.role, q.lhs, q.rhs) for q in renamed.derivation.equations]
    assert got == want
    assert "p_{1}" in renamed.derivation.report(renamed)  # LaTeX of p1


def test_collector_is_left_as_it_was():
    assert gc.isenabled()
    line().formulate()
    assert gc.isenabled()
    gc.disable()
    try:
        line().formulate()
        assert not gc.isenabled()
    finally:
        gc.enable()
    with collector.collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()


def test_collector_pauses_overlap_across_threads():
    # thread A enters, B enters, A leaves: the collector stays off until B leaves too
    import threading

    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen = {}

    def first():
        with collector.collector_paused():
            a_in.set()
            b_in.wait(5)
        a_out.set()

    def second():
        a_in.wait(5)
        with collector.collector_paused():
            b_in.set()
            a_out.wait(5)
            seen["inside after A left"] = gc.isenabled()
        seen["after both"] = gc.isenabled()

    threads = [threading.Thread(target=f) for f in (first, second)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(10)
    assert seen == {"inside after A left": False, "after both": True}
    try:  # an error inside nested pauses restores the collector once, at the outermost
        with collector.collector_paused():
            with collector.collector_paused():
                raise RuntimeError("inside")
    except RuntimeError:
        pass
    assert gc.isenabled()
