"""Display units of results: CSV headers with units, tables and plots in bar, L/min, mm."""

from __future__ import annotations

import numpy as np
import pytest

from lgraph import numerics
from lgraph.expressions.units import UnitProblem
from lgraph.io import netlist

TANK = """
[parameters]
P_s = "70 bar"
R1 = "1 bar/(L/min)"
C1 = "2e-12 m^3/Pa"

[[element]]
name = "Ps"
kind = "across_source"
domain = "hydraulic"
nodes = ["s", "ground"]
value = "P_s"

[[element]]
name = "R"
kind = "D"
domain = "hydraulic"
nodes = ["s", "a"]
value = "R1"

[[element]]
name = "C"
kind = "A"
domain = "hydraulic"
nodes = ["a", "ground"]
value = "C1"
"""


@pytest.fixture(scope="module")
def res():
    nl = netlist.loads(TANK)
    model = numerics.compile(nl.formulate(), backend="python")
    return numerics.simulate(model, (0.0, 0.05), t_eval=11)


def _table(text):
    rows = [ln.split(",") for ln in text.splitlines()]
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_csv_headers_carry_si_units(res):
    head, data = _table(res.to_csv(units=True))
    assert head[0] == "time [s]"
    assert "P_C [Pa]" in head and "Q_R [m^3/s]" in head
    names = [h.split(" [")[0] for h in head]
    assert names[1:] == res.columns()  # the name is the text before " ["
    np.testing.assert_array_equal(data[:, head.index("P_C [Pa]")], res["P_C"])
    assert res.to_csv().splitlines()[0].split(",")[0] == "time"  # plain names by default


def test_csv_in_display_units(res):
    head, data = _table(res.to_csv(units={"Pa": "bar", "Q_R": "L/min"}))
    np.testing.assert_allclose(data[:, head.index("P_C [bar]")], res["P_C"] / 1e5, rtol=1e-15)
    np.testing.assert_allclose(data[:, head.index("Q_R [L/min]")], res["Q_R"] * 60e3,
                               rtol=1e-14)
    # the tank fills towards the supply: 70 bar, at 1/(R C) = 1/(6e9 * 2e-12) s^-1
    tau = 6e9 * 2e-12
    t = data[:, 0]
    np.testing.assert_allclose(data[:, head.index("P_C [bar]")], 70 * (1 - np.exp(-t / tau)),
                               rtol=1e-4, atol=1e-4)


def test_plot_in_display_units(res):
    pytest.importorskip("matplotlib")
    fig = res.plot("P_C", "Q_R", units={"P_C": "bar", "m^3/s": "L/min"})
    labels = sorted(ax.get_ylabel() for ax in fig.axes)
    assert labels == ["flow rate Q_R [L/min]", "pressure P_C [bar]"]  # quantity, name, unit
    ax = next(a for a in fig.axes if a.get_ylabel() == "pressure P_C [bar]")
    np.testing.assert_allclose(ax.lines[0].get_ydata(), res["P_C"] / 1e5)


def test_bad_display_units_are_refused(res):
    with pytest.raises(UnitProblem, match="display unit 'mm' of 'P_C'"):
        res.to_csv(units={"P_C": "mm"})
    with pytest.raises(UnitProblem, match="neither a shown signal nor the SI unit"):
        res.to_csv(units={"P_X": "bar"})
    with pytest.raises(UnitProblem, match="calls are not allowed"):
        res.to_csv(units={"P_C": "__import__('os')"})
