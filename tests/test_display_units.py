"""Display units (issue 25): one list of units, one per dimension, applied wherever a value is
shown; JSON stays SI with a ``units`` map; the servo shows bar, L/min, mm, N, mA unless
``--units si``."""

import csv
import io
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lgraph.cli import main
from lgraph.expressions.display_units import SI, display_units, quantity_name
from lgraph.expressions.units import UnitProblem
from lgraph.io import gallery

#: (SI unit, display unit, SI value of one display unit from a published source: bar and
#: L/min by definition, psi = 6894.757293168 Pa (NIST SP 811, B.8), inch = 0.0254 m
#: exactly (international inch), rpm = 2 pi/60 rad/s)
PUBLISHED = [("Pa", "bar", 1e5), ("m^3/s", "L/min", 1e-3 / 60), ("m", "mm", 1e-3),
             ("N", "kN", 1e3), ("A", "mA", 1e-3), ("Pa", "psi", 6894.757293168),
             ("m", "inch", 0.0254), ("rad/s", "rpm", 2 * np.pi / 60), ("Pa", "MPa", 1e6)]

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)


@settings(max_examples=300, deadline=None)
@given(x=finite, which=st.integers(0, len(PUBLISHED) - 1))
def test_display_text_round_trips_to_si_exactly(x, which):
    si, shown, one = PUBLISHED[which]
    du = display_units(shown)
    text = du.text(x, si)
    assert du.to_si(text, si) == x  # bit for bit
    # and the number shown is the value in the display unit (independent factor)
    assert float(text) == pytest.approx(x / one, rel=1e-12, abs=1e-300)
    assert du.unit_of(si) == shown


def test_each_entry_applies_to_its_dimension_only():
    du = display_units("bar,L/min,mm,kN,mA")
    assert [du.unit_of(u) for u in ("Pa", "m^3/s", "m", "N", "A", "m/s", "V", "m^3/Pa")] == [
        "bar", "L/min", "mm", "kN", "mA", "m/s", "V", "m^3/Pa"]
    assert du.show(2537914.667954642, "Pa") == "25.38 bar"
    assert display_units(["mm/s"]).convert("m/s") == ("mm/s", 1000.0)
    # Hz and rad/s share a dimension but not a meaning: no conversion between them
    assert display_units("Hz").unit_of("rad/s") == "rad/s"
    assert display_units("rpm").unit_of("1/s") == "1/s"
    # angles: deg shows rad (an angle is dimensionless to the dimension check), rpm rad/s
    angles = display_units("deg,rpm,Hz")
    assert angles.convert("rad") == ("deg", pytest.approx(180 / np.pi, rel=1e-15))
    assert angles.unit_of("rad/s") == "rpm" and angles.unit_of("1/s") == "Hz"
    assert angles.unit_of("1") == "1" and angles.unit_of("m") == "m"
    assert display_units("si").is_si and display_units(None) is SI
    assert str(display_units(None, default=("bar", "mm"))) == "bar,mm"
    assert quantity_name("Pa") == "pressure" and quantity_name("N m") == "torque"


@pytest.mark.parametrize("spec, words", [
    ("bar,MPa", ["'MPa' is a second unit", "after 'bar'", "valid units:", "psi"]),
    ("bar,furlong", ["'furlong'", "unknown unit", "valid units:", "mbar, psi"]),
    ("1", ["'1' is dimensionless"]),
    ("deg,rad", ["'rad' is a second angular unit"]),
    ("si,bar", ["'si'", "stands alone"]),
    (["bar", 3], ["each entry is a unit name"]),
])
def test_bad_lists_are_refused_naming_the_entry_and_the_choices(spec, words):
    with pytest.raises(UnitProblem) as err:
        display_units(spec)
    for w in words:
        assert w in str(err.value)


def test_every_problem_of_a_list_is_reported_at_once():
    with pytest.raises(UnitProblem) as err:
        display_units("bar,MPa,furlong,mA,uA")
    msg = str(err.value)
    assert "'MPa'" in msg and "'furlong'" in msg and "'uA'" in msg and "'mA' is" not in msg


# ------------------------------------------------------------------ the command line
def _csv(path):
    rows = list(csv.reader(io.StringIO(path.read_text())))
    return rows[0], rows[1:]


def test_simulate_servo_csv_in_the_units_asked_and_in_si(tmp_path, capsys):
    # issue 25, "How we will know it works": the header reads P_1 [bar], about 25.4 at t = 0
    out = tmp_path / "s.csv"
    assert main(["simulate", "servo", "--t-end", "0.05", "--units", "bar,L/min,mm",
                 "--output", str(out)]) == 0
    err = capsys.readouterr().err
    head, rows = _csv(out)
    assert "P_1 [bar]" in head and "Q_L1 [L/min]" in head and "x_p [mm]" in head
    assert "F_Ks [N]" in head and "v_p [m/s]" in head  # N is SI already; no velocity entry
    p1 = float(rows[0][head.index("P_1 [bar]")])
    assert p1 == pytest.approx(25.4, abs=0.05)
    assert "P_1: 25.3791 bar" in err  # the summary on stderr, in display units
    si = tmp_path / "si.csv"
    assert main(["simulate", "servo", "--t-end", "0.05", "--units", "si",
                 "--output", str(si)]) == 0
    head_si, rows_si = _csv(si)
    assert "P_1 [Pa]" in head_si and "x_p [m]" in head_si and "Q_L1 [m^3/s]" in head_si
    du = display_units("bar,L/min,mm")
    for name, unit in (("P_1", "Pa"), ("Q_L1", "m^3/s"), ("x_p", "m")):
        shown = [r[head.index(du.label(name, unit))] for r in rows]
        exact = [float(r[head_si.index(f"{name} [{unit}]")]) for r in rows_si]
        assert [du.to_si(v, unit) for v in shown] == exact  # the same run, exactly
    # with no --units the servo shows its own units (bar, L/min, mm, N, mA)
    default = tmp_path / "d.csv"
    assert main(["simulate", "servo", "--t-end", "0.01", "--points", "3",
                 "--output", str(default)]) == 0
    head_d, _ = _csv(default)
    assert "P_1 [bar]" in head_d and "x_p [mm]" in head_d and "Q_L1 [L/min]" in head_d


def test_simulate_json_stays_si_with_a_units_map(capsys):
    capsys.readouterr()
    assert main(["simulate", "servo", "--t-end", "0.001", "--points", "3", "--format", "json",
                 "--units", "bar,mm"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["units"]["P_1"] == "Pa" and d["units"]["x_p"] == "m"
    assert d["display_units"]["P_1"] == "bar" and d["display_units"]["x_p"] == "mm"
    assert d["signals"]["P_1"][0] == pytest.approx(2.538e6, rel=1e-3)  # SI
    assert d["signals"]["x_p"][0] == pytest.approx(0.1)


def test_linearize_prints_the_operating_point_with_units_and_scaled_matrices(capsys):
    capsys.readouterr()
    assert main(["linearize", "servo", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["units"]["P_1"] == "Pa" and d["units"]["i_sv"] == "A"
    assert d["display_units"]["P_1"] == "bar" and d["display_units"]["i_sv"] == "mA"
    assert d["operating_point"]["P_1"] == pytest.approx(2.538e6, rel=1e-3)
    assert main(["linearize", "servo"]) == 0
    text = capsys.readouterr().out
    p1 = d["operating_point"]["P_1"]
    assert f"  P_1 = {p1 / 1e5:.6g} bar" in text and "  x_p = 100 mm" in text
    a_block = text.split("A (rows")[1].split("B (rows")[0].splitlines()
    row = next(r for r in a_block if r.startswith("x_p "))
    states = d["states"]
    # dx_p/dt = v_p: 1 m/s per m/s in SI, 1000 mm/s per m/s in display units
    assert float(row.split()[1 + states.index("v_p")]) == 1000
    assert main(["linearize", "servo", "--units", "si"]) == 0
    text_si = capsys.readouterr().out
    assert f"  P_1 = {p1:.6g} Pa" in text_si


def test_scaled_matrices_keep_the_eigenvalues():
    from lgraph.cli.units import scaled

    rng = np.random.default_rng(3)
    a = rng.normal(size=(3, 3))
    names, units = ["P", "Q", "x"], {"P": "Pa", "Q": "m^3/s", "x": "m"}
    s = scaled(a, names, names, units, display_units("bar,L/min,mm"))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(s)),
                       np.sort_complex(np.linalg.eigvals(a)))
    assert s[0, 1] == pytest.approx(a[0, 1] * 1e-5 / 60000)


def test_parameters_and_equations_show_display_units(tmp_path, capsys):
    capsys.readouterr()
    assert main(["parameters", "servo"]) == 0
    lines = capsys.readouterr().out.splitlines()
    ps = next(r for r in lines if r.startswith("P_s "))
    assert ps.split()[1:3] == ["70", "bar"]
    assert main(["parameters", "servo", "--units", "si", "--format", "csv"]) == 0
    rows = {r["name"]: r for r in csv.DictReader(io.StringIO(capsys.readouterr().out))}
    assert rows["P_s"]["value"] == "7000000.0" and rows["P_s"]["unit"] == "Pa"
    assert main(["parameters", "servo", "--format", "csv"]) == 0
    rows = {r["name"]: r for r in csv.DictReader(io.StringIO(capsys.readouterr().out))}
    assert rows["Q_N"]["unit"] == "L/min" and float(rows["Q_N"]["value"]) == pytest.approx(19)
    gallery.write("line_tank", tmp_path)
    assert main(["equations", str(tmp_path / "line_tank.toml"), "--units", "bar"]) == 0
    assert "C_tank = 2e-12 m^3/Pa" in capsys.readouterr().out
    assert main(["equations", "servo"]) == 0
    assert "parameter values (display units bar,L/min,mm,N,mA):" in capsys.readouterr().out
    assert main(["equations", "servo", "--format", "json"]) == 0
    units = json.loads(capsys.readouterr().out)["units"]
    assert units["P_1"] == "Pa" and units["x_p"] == "m" and units["i_sv"] == "A"


def test_bad_units_are_refused_before_any_work(capsys):
    capsys.readouterr()
    assert main(["simulate", "servo", "--t-end", "1", "--units", "bar,psi"]) == 2
    err = capsys.readouterr().err
    assert "--units 'bar,psi'" in err and "'psi' is a second unit" in err and "valid units" in err
    assert main(["parameters", "servo", "--units", "parsec"]) == 2
    assert "'parsec'" in capsys.readouterr().err


def test_cli_plot_labels_its_axes_with_quantities_in_display_units(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    seen = []

    def record(fig, *args, **kwargs):
        seen.append([(a.get_ylabel(), a.get_xlabel()) for a in fig.axes])

    monkeypatch.setattr(Figure, "savefig", record)
    assert main(["simulate", "servo", "--t-end", "0.001", "--points", "3", "--plot",
                 str(tmp_path / "p.png"), "--output", str(tmp_path / "s.csv")]) == 0
    labels = [y for y, _ in seen[0]]
    assert "pressure [bar]" in labels  # four pressures: the legend names them
    assert "position x_p [mm]" in labels and "force F_Ks [N]" in labels
    assert seen[0][-1][1] == "time [s]"


# ------------------------------------------------------------------ Python and Jupyter
@pytest.fixture(scope="module")
def servo_run():
    from lgraph import numerics
    from lgraph.cli.target import Target

    t = Target.open("servo")
    eqs, model = t.compile(backend="python")
    op = t.operating_point(model, eqs, {})
    return numerics.simulate(model, (0.0, 0.001), inputs=dict(op.u), x0=op, t_eval=5)


def test_result_tables_and_pandas_take_units(servo_run):
    res = servo_run
    rows = {r["name"]: r for r in res.summary(units="bar,mm")}
    assert rows["P_1"]["unit"] == "bar" and rows["x_p"]["unit"] == "mm"
    assert rows["P_1"]["initial"] == pytest.approx(res["P_1"][0] / 1e5, rel=1e-15)
    html = res._repr_html_()
    assert "<td>P_1</td>" in html and "<td>Pa</td>" in html
    assert "| P_1 | state | Pa |" in res._repr_markdown_()
    pytest.importorskip("pandas")
    df = res.to_pandas(units="bar,L/min")
    assert df.attrs["units"]["P_1"] == "bar" and df.attrs["units"]["Q_L1"] == "L/min"
    assert df["P_1"].iloc[0] == pytest.approx(res["P_1"][0] / 1e5, rel=1e-15)
    assert res.to_pandas(units={"P_1": "MPa"}).attrs["units"]["P_1"] == "MPa"  # older form


def test_servo_parameters_and_a_netlist_show_as_tables_in_jupyter(tmp_path):
    from lgraph.io import netlist
    from lgraph.systems.servo import ServoParameters

    p = ServoParameters(M_L=500.0)
    html = p._repr_html_()
    assert "<td>P_s</td><td>70</td><td>bar</td>" in html and "<td>M_L</td><td>500</td>" in html
    assert "<td>A_1</td>" in html and "pi D^2/4" in html  # derived, with its formula
    md = p._repr_markdown_()
    assert "| Q_N | 19 | L/min |" in md
    assert "| P_s | 7e+06 | Pa |" in p.sheet(units="si").markdown()
    nl = netlist.load(gallery.write("line_tank", tmp_path))
    assert "<td>R_line</td><td>4.53e+08</td>" in nl._repr_html_()
    assert "| C_tank | 2e-12 | m^3/Pa |" in nl.parameter_table(units="bar")._repr_markdown_()


def test_sweep_csv_in_display_units_only_when_asked(capsys):
    args = ["sweep", "servo", "--grid", "M_L=50,500", "--metric", "final:x_p", "--metric",
            "peak:P_1", "--metric", "settling_time:x_p", "--t-end", "0.01", "--backend",
            "python", "--workers", "1", "--points", "11"]
    capsys.readouterr()
    assert main([*args, "--units", "bar,mm"]) == 0
    got = list(csv.DictReader(capsys.readouterr().out.splitlines()))
    assert list(got[0])[:4] == ["M_L [kg]", "final(x_p) [mm]", "peak(P_1) [bar]",
                                "settling_time(x_p) [s]"]
    assert [float(r["M_L [kg]"]) for r in got] == [50.0, 500.0]
    for r in got:
        assert float(r["final(x_p) [mm]"]) == pytest.approx(100, abs=1e-6)
    assert main(args) == 0  # without --units: the plain SI columns of the sweep's interface
    plain = list(csv.DictReader(capsys.readouterr().out.splitlines()))
    assert float(plain[0]["final(x_p)"]) == pytest.approx(0.1, abs=1e-9)
    du = display_units("bar")
    for a, b in zip(plain, got, strict=True):  # the same numbers, exactly, in bar
        assert du.to_si(b["peak(P_1) [bar]"], "Pa") == float(a["peak(P_1)"])
