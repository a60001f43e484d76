"""Progress of long simulations: shown (simulated time as output times reached) for runs
longer than the delay, silent for quick runs, the same numbers either way."""

import math
import time

import numpy as np
import pytest

import lgraph
import lgraph.progress
from lgraph.blocks import Diagram, LowPass, Step, ZeroOrderHold
from lgraph.numerics import compile, simulate
from lgraph.numerics.errors import InputError


def rc_model():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return compile(g.formulate(), {"R": 1e3, "C": 1e-6})


def slow_source(t):  # a deliberately slow, fast-varying input: the run takes about a second
    time.sleep(1e-3)
    return math.sin(2 * math.pi * 2000 * t)


@pytest.fixture
def plain(monkeypatch):
    """The plain stderr display (no tqdm), with a short delay so a ~1 s run counts as long."""
    monkeypatch.setattr(lgraph.progress, "tqdm_available", lambda: False)
    monkeypatch.setattr(lgraph.progress, "DELAY", 0.2)


def test_slow_run_shows_progress_while_it_runs(plain, capsys):
    m = rc_model()
    res = simulate(m, 5e-3, inputs={"V_s": slow_source}, t_eval=501, rtol=1e-8, atol=1e-11)
    assert res.solver.wall_time > 0.4  # really slower than the delay
    # the progress lines (not the log lines of a handler another test may have left)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "output times" in ln]
    assert lines, "a run longer than the delay shows progress"
    assert all("simulating 'RC' to t = 0.005 s" in ln for ln in lines)
    first = lines[0].split(": ")[2].split(" ")[0]
    done, total = map(int, first.split("/"))
    assert total == 501 and 0 < done < 501  # shown while running, part of the way
    assert "501/501 output times (100%) done in" in lines[-1]


def test_quick_run_is_silent_and_progress_changes_no_number(capsys):
    m = rc_model()
    quick = simulate(m, 5e-3, inputs={"V_s": 1.0})
    assert capsys.readouterr().err == ""
    shown = simulate(m, 5e-3, inputs={"V_s": 1.0}, progress=True)
    err = capsys.readouterr().err
    assert "simulating 'RC'" in err and "1001/1001" in err
    assert np.array_equal(quick["V_C"], shown["V_C"])


def test_progress_false_is_silent_even_for_a_slow_run(plain, capsys):
    simulate(rc_model(), 5e-3, inputs={"V_s": slow_source}, t_eval=101, progress=False)
    assert "output times" not in capsys.readouterr().err


def test_closed_loops_show_progress(capsys):
    d = Diagram("lag")
    d.connect(Step("s", 1.0), LowPass("f", "tau"))
    m = d.build().compile({"tau": 0.1})
    m.simulate(0.1, t_eval=11)
    assert capsys.readouterr().err == ""
    m.simulate(0.1, t_eval=11, progress=True)
    assert "simulating 'lag' to t = 0.1 s" in capsys.readouterr().err
    d = Diagram("held lag")
    d.connect(Step("s", 1.0), ZeroOrderHold("h", sample_time=0.01))
    d.connect("h.y", LowPass("f", "tau"))
    held = d.build()
    held.simulate(0.1, parameters={"tau": 0.05}, t_eval=11, progress=True)
    assert "simulating 'held lag' to t = 0.1 s" in capsys.readouterr().err


def test_bad_progress_option_is_refused():
    with pytest.raises(InputError, match="progress='yes'"):
        simulate(rc_model(), 1e-3, inputs={"V_s": 1.0}, progress="yes")
