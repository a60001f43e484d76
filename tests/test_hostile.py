"""Hostile and bad input: no code runs, no silently wrong model, bounded work, true exit codes.

Two corpora, each case with its expected outcome:

- netlists (``tests/hostile/*.toml``, written by ``tests/hostile/make_corpus.py``, which is
  also the table the test reads): run through the ``lgraph`` command in-process; each must
  exit with the status its header says (2: refused, with a message naming the element or
  parameter; 0: a correct result, checked by the output text);
- Python calls (below): each must raise the expected error family naming the culprit, or give
  the right numbers.

Payloads try to create a marker file; every case checks that it does not exist. Every case
runs under a 10 s CPU-time alarm (a bound on the work, not a speed measurement; a 60 s
wall-clock alarm catches a hang that does no work).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lgraph
from lgraph import ElementError, LinearGraph, NetlistError, parse_value
from lgraph.cli.main import main
from lgraph.expressions.parser import ValueProblem, parse_number
from lgraph.numerics import compile, linearize, simulate
from lgraph.numerics.errors import ConvergenceError, InputError, ParameterError

sys.path.insert(0, str(Path(__file__).parent / "hostile"))
import make_corpus

HOSTILE = Path(__file__).parent / "hostile"
LIMIT_S = 10


#: The wall-clock guard against a block that hangs without working (waiting, sleeping).
HANG_S = 60


@contextlib.contextmanager
def bounded(seconds: int = LIMIT_S):
    """Fail (instead of hanging) if the block uses more than ``seconds`` of CPU time (the
    bound on the work: a loaded machine does not make it fail) or more than :data:`HANG_S`
    of wall time."""
    if not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        what = "CPU" if signum == signal.SIGPROF else "wall-clock"
        limit = seconds if signum == signal.SIGPROF else HANG_S
        raise TimeoutError(f"took longer than {limit} s of {what} time")

    old = signal.signal(signal.SIGALRM, stop)
    old_prof = signal.signal(signal.SIGPROF, stop)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    signal.alarm(HANG_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, old)
        signal.signal(signal.SIGPROF, old_prof)


@pytest.fixture
def marker(tmp_path):
    """Path of the file payloads try to create; asserted absent after the case."""
    path = tmp_path / "PWNED"
    yield path
    assert not path.exists(), "a payload ran code"


def _header(data: bytes) -> tuple[int, list[str], list[str]]:
    expect, command, messages = 2, ["equations"], []
    for line in data.decode("utf-8", "replace").splitlines():
        if not line.startswith("# "):
            break
        key, _, value = line[2:].partition(": ")
        if key == "expect":
            expect = int(value)
        elif key == "command":
            command = value.split()
        elif key == "message":
            messages.append(value)
    return expect, command, messages


# ------------------------------------------------------------------ netlist corpus
def test_corpus_files_match_the_table():
    """The committed files are what make_corpus.py writes (the table is the source)."""
    files = {p.stem for p in HOSTILE.glob("*.toml")}
    small = {n for n in make_corpus.names() if len(make_corpus.text(n)) <= make_corpus.LARGE}
    assert files == small
    for n in small:
        assert (HOSTILE / f"{n}.toml").read_bytes() == make_corpus.text(n), n


@pytest.mark.parametrize("name", make_corpus.names())
def test_hostile_netlist(name, tmp_path, marker, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = make_corpus.text(name).replace(b"{PWNED}", str(marker).encode())
    path = tmp_path / f"{name}.toml"
    path.write_bytes(data)
    expect, command, messages = _header(data)
    with bounded():
        status = main([command[0], str(path), *command[1:]])
    out, err = capsys.readouterr()
    shown = err if expect else out
    assert status == expect, f"exit {status}, stderr: {err[:2000]}"
    assert "Traceback" not in err and "internal error" not in err
    for m in messages:
        assert m in shown, f"{m!r} not in: {shown[:3000]}"


def test_corpus_size():
    assert len(make_corpus.names()) >= 100


# ------------------------------------------------------------------ Python calls
def rc_equations():
    g = LinearGraph("rc")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g.formulate()


RC = {"R": 1e3, "C": 1e-6}
PAYLOAD = "__import__('os').system('touch {m}')"
STRING_PAYLOADS = [
    "__import__('os').system('touch {m}')",
    "open('{m}', 'w')",
    "sin(\"open('{m}', 'w')\")",
    "(lambda: open('{m}', 'w'))()",
    "().__class__.__bases__[0].__subclasses__()",
    "exec(\"open('{m}', 'w')\")",
    "S(\"open('{m}', 'w')\")",
    "[open('{m}', 'w') for _ in (1,)]",
    "x if open('{m}', 'w') else y",
    "f'{{open(\"{m}\", \"w\")}}'",
]


@pytest.mark.parametrize("payload", STRING_PAYLOADS)
def test_parse_value_payloads(payload, marker):
    with bounded(), pytest.raises(ValueProblem):
        parse_value(payload.format(m=marker))


@pytest.mark.parametrize("payload", STRING_PAYLOADS[:5])
def test_compile_parameter_payloads(payload, marker):
    eqs = rc_equations()
    with bounded(), pytest.raises(ParameterError, match="parameter C"):
        compile(eqs, {"R": 1e3, "C": payload.format(m=marker)})


def test_compile_transition_payload(marker):
    with pytest.raises(ParameterError, match="transition"):
        compile(rc_equations(), RC, transition=PAYLOAD.format(m=marker))


def test_subs_payload(marker):
    with pytest.raises(ElementError, match="parameter C"):
        rc_equations().subs({"C": PAYLOAD.format(m=marker)})


def test_with_parameters_and_simulate_payload(marker):
    m = compile(rc_equations(), RC)
    with pytest.raises(ParameterError, match="parameter C"):
        m.with_parameters(C=PAYLOAD.format(m=marker))
    with pytest.raises(ParameterError, match="parameter R"):
        simulate(m, (0, 1), inputs={"V_s": 1.0}, parameters={"R": PAYLOAD.format(m=marker)})


def test_symbolic_linearize_point_payload(marker):
    with pytest.raises(InputError, match="V_C"):
        linearize(rc_equations(), x0={"V_C": PAYLOAD.format(m=marker)})


def test_graph_builder_payloads(marker):
    g = LinearGraph()
    with pytest.raises(ElementError, match="element 'R'"):
        g.add_D("R", "electrical", ("a", "ground"), PAYLOAD.format(m=marker))
    with pytest.raises(ElementError, match="element 'D'"):
        g.add_D("D", "electrical", ("a", "ground"), law=PAYLOAD.format(m=marker))


def test_component_parameter_payload(marker):
    from lgraph.components.hydraulic import Orifice

    with pytest.raises(ElementError, match=r"'O1'.*parameter 'C_R'"):
        Orifice("O1", ("a", "b"), C_R=PAYLOAD.format(m=marker))


def test_component_helpers_payload(marker):
    from lgraph.components.hydraulic import Servovalve
    from lgraph.components.smooth import ramp

    with pytest.raises(ValueProblem):
        ramp(PAYLOAD.format(m=marker))
    sv = Servovalve.example()
    with pytest.raises(ValueProblem):
        sv.conductance_PA(PAYLOAD.format(m=marker))


@pytest.mark.parametrize("value, why", [
    (-1e-6, "capacitance C must be positive, got C = -1e-06"),
    (0.0, "capacitance C must be positive"),
    (float("inf"), "not finite"),
    (float("nan"), "not finite"),
    ("1e400", "floating-point range"),
    (1j, "not a real number"),
    ("x", "not a number"),
    (True, "expected a number"),
    (None, "expected a number"),
    ([1.0], "expected a number"),
])
def test_compile_checks_values_where_they_enter(value, why):
    with pytest.raises(ParameterError) as info:
        compile(rc_equations(), {"R": 1e3, "C": value})
    assert why in str(info.value)


def test_simulate_and_with_parameters_check_ranges():
    m = compile(rc_equations(), RC)
    with pytest.raises(ParameterError, match="element 'R': resistance R must be positive"):
        simulate(m, (0, 1), inputs={"V_s": 1.0}, parameters={"R": -5.0})
    with pytest.raises(ParameterError, match="element 'C'"):
        m.with_parameters([1e3, -1.0] if m.parameter_names == ("R", "C") else [-1.0, 1e3])
    with pytest.raises(ElementError, match="element 'C'"):
        rc_equations().subs({"C": -2})


@pytest.mark.parametrize("name, why", [
    ("t", "time"), ("V_C", "a state"), ("V_s", "an input"),
])
def test_compile_refuses_names_that_are_not_parameters(name, why):
    with pytest.raises(ParameterError, match=why):
        compile(rc_equations(), {**RC, name: 1.0}, ignore_unknown=True)


def test_component_constraint_reaches_compile():
    from lgraph.components.hydraulic import Capacitance, Line, PressureSource

    g = LinearGraph("line")
    PressureSource("Ps", ("s", "ground"), p="P_s").add_to(g)
    Line("L1", ["s", "e"], L="Lx", d=0.016, rho=870.0, mu=0.02784, beta=1e9, N=2).add_to(g)
    Capacitance("Ct", ("e", "ground"), V=2e-4, beta=1e9).add_to(g)
    eqs = g.formulate()
    with pytest.raises(ParameterError, match=r"'L1' \(hydraulic.Line\): parameter 'L'"):
        compile(eqs, {"Lx": -1.0})
    assert compile(eqs, {"Lx": 1.0}).parameters["Lx"] == 1.0


def test_graph_name_clashes():
    g = LinearGraph()
    g.add_A("C", "electrical", ("a", "ground"), 1.0)
    with pytest.raises(ElementError, match="displacement 'V_C'"):
        g.add_displacement("V_C", "electrical", ("a", "ground"))
    g.add_transformer("X", "electrical", (("a", "ground"), ("b", "ground")), 2.0)
    with pytest.raises(ElementError, match="V_X_1 is also the across variable of element 'X'"):
        g.add_A("X_1", "electrical", ("b", "c"), 1.0)
    with pytest.raises(ElementError, match="own variable"):
        g.add_across_source("Vs", "electrical", ("b", "ground"), "V_Vs + 1")
    with pytest.raises(ElementError, match="'ground@hydraulic'"):
        g.add_A("C2", "electrical", ("a", "ground@hydraulic"), 1.0)


def test_graph_name_clashes_follow_changes():
    """The variable names an element takes are checked against the graph as it is now:
    after a removal the name is free again, a displacement's name is taken, and a graph of
    many elements still finds a clash with its first element."""
    g = LinearGraph()
    g.add_A("C", "electrical", ("a", "ground"), 1.0)
    g.remove("C")
    g.add_displacement("V_C", "electrical", ("a", "ground"))  # V_C is free again
    with pytest.raises(ElementError, match="V_C is also displacement 'V_C'"):
        g.add_A("C", "electrical", ("a", "ground"), 1.0)
    g.remove("V_C")
    g.add_A("C", "electrical", ("a", "ground"), 1.0)
    for k in range(200):
        g.add_D(f"R{k}", "electrical", ("a", f"n{k}"), 1.0)
    g.add_transformer("X", "electrical", (("a", "ground"), ("b", "ground")), 2.0)
    with pytest.raises(ElementError, match="I_X_1 is also the through variable of element 'X'"):
        g.add_D("X_1", "electrical", ("b", "c"), 1.0)
    with pytest.raises(ElementError, match="'V_R0': the name is already the across variable of "
                       "element 'R0'"):
        g.add_displacement("V_R0", "electrical", ("a", "ground"))


def test_source_naming_another_variable_is_a_controlled_source_not_an_input():
    """Vs2 = V_C (a state): the graph has no input V_C; the model is the right one."""
    g = LinearGraph()
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), 1.0)
    g.add_A("C", "electrical", ("b", "ground"), 1.0)
    g.add_through_source("Is", "electrical", ("ground", "b"), "V_C")
    eqs = g.formulate()
    assert [u.name for u in eqs.inputs] == ["V_s"]
    v, vs = sp.symbols("V_C V_s")
    assert sp.simplify(eqs.derivative("V_C") - (vs - v + v)) == 0


def test_netlist_element_limit():
    el = ('[[element]]\nname = "R{i}"\nkind = "D"\ndomain = "electrical"\n'
          'nodes = ["a", "ground"]\nvalue = 1.0\n')
    text = "".join(el.format(i=i) for i in range(lgraph.io.netlist.LIMITS["elements"] + 1))
    with bounded(), pytest.raises(NetlistError, match="the limit is"):
        lgraph.io.netlist.loads(text)


def test_threads_give_the_numbers_of_a_serial_run():
    g = LinearGraph("bridge")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O1", "hydraulic", ("s", "n"), admittance="G1*signed_sqrt(across)")
    g.add_D("O2", "hydraulic", ("n", "m"), admittance="G2*signed_sqrt(across)")
    g.add_D("O3", "hydraulic", ("n", "ground"), admittance="G3*signed_sqrt(across)")
    g.add_A("C", "hydraulic", ("m", "ground"), 1e-12)
    g.add_D("O4", "hydraulic", ("m", "ground"), admittance="G3*signed_sqrt(across)")
    m = compile(g.formulate(), {"G1": 1e-7, "G2": 2e-7, "G3": 1.5e-7})
    inputs = {"P_s": lambda t: 1e6 * (1 + 0.5 * math.sin(50 * t))}
    serial = simulate(m, (0, 0.05), inputs=inputs)["P_C"]
    out = [None] * 8

    def run(i):
        out[i] = simulate(m, (0, 0.05), inputs=inputs)["P_C"]

    threads = [threading.Thread(target=run, args=(i,)) for i in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for o in out:
        assert np.array_equal(o, serial)


def test_failure_time_ignores_entries_odeint_never_wrote():
    from lgraph.numerics.simulate import _reached

    times = np.linspace(0.0, 1.0, 6)
    garbage = np.array([0.2, 0.4, 0.47, 1.5e308, np.nan])
    assert _reached(garbage, times) == (3, 0.47)
    assert _reached(np.array([0.2, 1e-310, 7.0, 0.1, 0.0]), times) == (2, 0.2)
    assert _reached(np.array([]), times) == (1, 0.0)


def test_bracketing_failure_is_a_convergence_error():
    from lgraph.numerics.blocks import BlockInfo, BlockSolver

    solver = BlockSolver({}, [BlockInfo(0, ["z"], ["E1"])], ["x"])

    def f(z):
        return math.nan if 0.4 < z < 0.6 else z - 0.5

    with pytest.raises(ConvergenceError, match="no root in"):
        solver._brent(f, 0.0, 1.0, -0.5, 0.5, 0.1, [1.0], solver.blocks[0])


def test_parse_number():
    assert parse_number("2*pi") == pytest.approx(2 * math.pi)
    for bad in ("x", "1e400", "sqrt(-1)", True):
        with pytest.raises(ValueProblem):
            parse_number(bad)


def test_legitimate_expressions_still_read():
    x, k = sp.symbols("x k")
    assert parse_value("2*x^2 + 1") == 2 * x**2 + 1  # ^ binds like **
    assert parse_value("-x**2") == -(x**2)
    assert parse_value("Piecewise((k*x, x > 0), (0, True))") == sp.Piecewise((k * x, x > 0),
                                                                             (0, True))
    assert parse_value(" + ".join(f"c{i}*x**{i}" for i in range(200))).is_polynomial(x)
    assert parse_value("1e-300") == sp.Float(1e-300)
    assert parse_value("t") == sp.Symbol("t")


# ------------------------------------------------------------------ numba cache
def test_cache_dir_empty_variable_means_default(monkeypatch):
    from lgraph.numerics import jit

    monkeypatch.setenv("LGRAPH_CACHE_DIR", "")
    assert jit.cache_dir() == Path.home() / ".cache" / "lgraph" / "numba"


@pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX permissions")
def test_cache_folder_is_made_private(tmp_path):
    from lgraph import cachedir

    shared = tmp_path / "shared"
    shared.mkdir(mode=0o777)
    os.chmod(shared, 0o777)
    assert cachedir.private(shared, "numba cache")
    assert shared.stat().st_mode & 0o777 == 0o700
    fresh = tmp_path / "fresh" / "numba"
    assert cachedir.private(fresh, "numba cache")
    assert fresh.stat().st_mode & 0o777 == 0o700


def test_corrupted_numba_cache_is_replaced(tmp_path, monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path))
    want = simulate(compile(rc_equations(), RC, backend="python"), (0, 0.01),
                    inputs={"V_s": 1.0})["V_C"]
    first = simulate(compile(rc_equations(), RC, backend="numba"), (0, 0.01),
                     inputs={"V_s": 1.0})["V_C"]
    entries = list((tmp_path / "numba" / "__pycache__").glob("lgraph_jit_*.nb*"))
    assert entries
    for f in entries:
        f.write_bytes(b"garbage")
    again = simulate(compile(rc_equations(), RC, backend="numba"), (0, 0.01),
                     inputs={"V_s": 1.0})["V_C"]
    assert np.array_equal(first, want) and np.array_equal(again, want)
    assert all(f.read_bytes() != b"garbage" for f in entries if f.exists())


def test_renamed_position_keeps_its_chamber_check():
    from lgraph.components.hydraulic import Cylinder, FlowSource, Orifice
    from lgraph.components.mechanical import Damper

    g = LinearGraph("push")
    FlowSource("Q", ("ground", "a"), q=1e-4).add_to(g)
    Cylinder("cyl", {"A": "a", "B": "b", "rod": "r"}, D=0.05, d=0.035, L=0.2, V_01=3e-5,
             V_02=3e-5, beta=1e9, M_p=5.0, x="x_p").add_to(g)
    Damper("B", ("r", "ground"), B=1e4).add_to(g)
    Orifice("O", ("b", "ground"), C_R=1e12).add_to(g)
    g.name_variables({"x_p": "pos"})
    m = compile(g.formulate())
    with pytest.raises(lgraph.numerics.SimulationError, match="rod-chamber volume") as info:
        simulate(m, (0, 10), x0={"pos": 0.1})
    # the piston moves at v = Q/A_1 from x = 0.1 m; the rod chamber is empty at
    # x = L + V_02/A_2 (the first output time after that is reported)
    a1, a2 = math.pi * 0.05**2 / 4, math.pi * (0.05**2 - 0.035**2) / 4
    empty = (0.2 + 3e-5 / a2 - 0.1) / (1e-4 / a1)
    t = float(str(info.value).split("at t = ")[1].split(" s")[0])
    assert empty <= t < empty + 0.03
