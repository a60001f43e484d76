"""Review findings on SimulationResult's display units: time in the display unit of time
(CSV, plot, ``lgraph simulate --units ms``), short y labels that fit their panels with four
or more signals, and ``units=True`` meaning SI on every output."""

import numpy as np
import pytest

from lgraph.cli.main import main
from lgraph.numerics.result import SimulationResult, VariableInfo

T = np.array([0.0, 0.0015, 0.25])


def _result(n=1):
    names = [f"P_{k}" for k in range(1, n + 1)]
    sig = {p: np.array([1e5, 2e5, 3e5]) * (k + 1) for k, p in enumerate(names)}
    info = {p: VariableInfo(p, "state", "Pa") for p in names}
    return SimulationResult(T, sig, info, None, states=tuple(names))


def test_csv_time_column_in_the_display_unit_of_time():
    text = _result().to_csv(units="ms,bar")
    lines = text.strip().splitlines()
    assert lines[0] == "time [ms],P_1 [bar]"
    assert [r.split(",")[0] for r in lines[1:]] == ["0.0", "1.5", "250.0"]
    # SI output unchanged when no time unit is given
    assert _result().to_csv(units="bar").splitlines()[1].startswith("0.0,")
    assert _result().to_csv(units="bar").splitlines()[3].startswith("0.25,")
    assert _result().to_csv(units=True).splitlines()[0] == "time [s],P_1 [Pa]"
    assert _result().to_csv().splitlines()[0] == "time,P_1"
    # the mapping form converts time too
    assert _result().to_csv(units={"s": "ms"}).splitlines()[0] == "time [ms],P_1 [Pa]"
    assert _result().to_csv(units={"s": "ms"}).splitlines()[2].startswith("1.5,")


def test_units_true_means_si_everywhere():
    pytest.importorskip("pandas")
    r = _result()
    df = r.to_pandas(units=True)
    assert df.attrs["units"] == {"P_1": "Pa"} and df["P_1"].tolist() == [1e5, 2e5, 3e5]
    assert r.summary(units=True)[0]["unit"] == "Pa"
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    fig = r.plot(units=True)
    try:
        assert fig.axes[0].get_ylabel() == "pressure P_1 [Pa]"
    finally:
        plt.close(fig)


def test_plot_time_axis_in_display_units_and_labels_that_fit():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = _result(5).plot(units="bar,ms")
    try:
        a = fig.axes[0]
        assert a.get_xlabel() == "time [ms]" and a.get_ylabel() == "pressure [bar]"
        assert a.get_lines()[0].get_xdata().tolist() == pytest.approx([0.0, 1.5, 250.0])
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        box = a.yaxis.label.get_window_extent(r)
        assert box.height <= a.get_window_extent(r).height  # the label fits its panel
    finally:
        plt.close(fig)
    assert _result(2).plot(units="bar").axes[0].get_ylabel() == "pressure P_1, P_2 [bar]"
    plt.close("all")


def test_servo_plot_labels_do_not_intersect(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    boxes = []
    real = Figure.savefig

    def record(fig, *args, **kwargs):
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        boxes.extend(a.yaxis.label.get_window_extent(r) for a in fig.axes)
        boxes.extend(a.xaxis.label.get_window_extent(r) for a in fig.axes
                     if a.get_xlabel())
        return real(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    assert main(["simulate", "servo", "--t-end", "0.001", "--points", "3", "--plot",
                 str(tmp_path / "p.png"), "--output", str(tmp_path / "s.csv")]) == 0
    assert len(boxes) >= 4
    for i, b in enumerate(boxes):
        for c in boxes[i + 1:]:
            assert not b.overlaps(c), (b, c)


def test_cli_simulate_writes_time_in_the_chosen_unit(tmp_path):
    out = tmp_path / "m.csv"
    assert main(["simulate", "examples/dc_motor_gear.toml", "--t-end", "0.01", "--points",
                 "3", "--units", "ms,rpm,mA", "--output", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("time [ms],")
    assert [r.split(",")[0] for r in lines[1:]] == ["0.0", "5.0", "10.0"]
    si = tmp_path / "s.csv"
    assert main(["simulate", "examples/dc_motor_gear.toml", "--t-end", "0.01", "--points",
                 "3", "--units", "rpm,mA", "--output", str(si)]) == 0
    assert si.read_text().splitlines()[0].startswith("time [s],")
    assert si.read_text().splitlines()[3].startswith("0.01,")
