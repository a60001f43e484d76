"""SimulationResult: signals by name, elements, export, plotting, solver record."""

import io
import math

import numpy as np
import pytest

import lgraph
from lgraph.numerics import compile, simulate


@pytest.fixture(scope="module")
def piston():
    """Pressure source -> orifice -> chamber -> piston (gyrator) -> mass with damper."""
    g = lgraph.LinearGraph("piston")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("O", "hydraulic", ("s", "a"), admittance="G*sign(across)*sqrt(Abs(across))")
    g.add_A("C", "hydraulic", ("a", "ground"), "C")
    g.add_gyrator("pist", ("hydraulic", "translational"), (("a", "ground"), ("v", "ground")), "A")
    g.add_A("M", "translational", ("v", "ground"), "M")
    g.add_D("B", "translational", ("v", "ground"), "1/B")
    params = {"G": 1e-7, "C": 1e-12, "A": 1e-3, "M": 10.0, "B": 2e3}
    m = compile(g.formulate(), params)
    return simulate(m, 0.05, inputs={"P_s": lambda t: 1e6 * (1 - math.exp(-t / 0.01))},
                    t_eval=501, rtol=1e-9, atol=1e-12)


def test_signals_by_name_and_elements(piston):
    res = piston
    assert res["P_C"].shape == res.t.shape == (501,)
    assert np.array_equal(res["time"], res.t)
    o = res.element("O")
    assert np.allclose(o.through, 1e-7 * np.sign(o.across) * np.sqrt(np.abs(o.across)), rtol=1e-9)
    with pytest.raises(KeyError, match="two-port"):
        res.element("pist")
    p1, p2 = res.element("pist", port=1), res.element("pist", port=2)
    # an ideal transducer conserves power
    assert np.allclose(p1.power + p2.power, 0.0, atol=1e-9 * np.max(np.abs(p1.power)))
    assert set(res.elements) >= {"Ps", "O", "C", "pist", "M", "B"}
    with pytest.raises(KeyError, match="P_c"):
        res["P_c"]
    assert res.final()["P_C"] == res["P_C"][-1]
    assert res.at(0.025)["P_C"] == pytest.approx(np.interp(0.025, res.t, res["P_C"]))


def test_solver_record(piston):
    s = piston.solver
    assert s.success and s.method == "odeint"
    assert s.n_steps > 0 and s.n_rhs >= s.n_steps and s.wall_time > 0
    assert "rhs calls" in str(s)


def test_to_csv_columns(piston, tmp_path):
    res = piston
    text = res.to_csv()
    header = text.splitlines()[0].split(",")
    assert header[0] == "time"
    assert header[1 : 1 + len(res.states)] == list(res.states)
    for name in res.outputs:
        assert name in header
    assert len(header) == len(set(header))
    data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    assert data.shape == (len(res.t), len(header))
    assert np.array_equal(data[:, 0], res.t)
    k = header.index("Q_O")
    assert np.array_equal(data[:, k], res["Q_O"])
    path = tmp_path / "run.csv"
    res.to_csv(path)
    assert path.read_text() == text


def test_to_pandas(piston):
    pd = pytest.importorskip("pandas")
    df = piston.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.index.name == "time"
    assert np.array_equal(df["P_C"].to_numpy(), piston["P_C"])
    assert df.attrs["units"]["P_C"] == "Pa"


def test_plot(piston):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    fig = piston.plot("P_C", "P_Ps", "v_M")
    assert len(fig.axes) == 2  # one subplot per unit (Pa, m/s)
    labels = [t.get_text() for ax in fig.axes for t in ax.get_legend().get_texts()]
    assert labels == ["P_C", "P_Ps", "v_M"]


def test_to_dict_is_json_ready(piston):
    import json

    d = piston.to_dict()
    assert json.loads(json.dumps(d))["model"] == "piston"


def test_a_result_is_frozen_and_with_signals_returns_a_new_one(piston):
    import dataclasses

    from lgraph.numerics.result import VariableInfo

    res = piston
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.solver = None
    names = list(res.names)
    extra = np.linspace(0.0, 1.0, len(res.t))
    more = res.with_signals({"ref.y": extra},
                            {"ref.y": VariableInfo("ref.y", "output", "m", "ref")})
    assert list(res.names) == names and "ref.y" not in res  # the original is unchanged
    assert more.names == [*names, "ref.y"]
    assert np.array_equal(more["ref.y"], extra) and more.info["ref.y"].unit == "m"
    assert more.solver is res.solver and np.array_equal(more.t, res.t)
    assert all(np.array_equal(more[n], res[n]) for n in names)
    assert more.with_signals({"ref.y": 2 * extra}).info["ref.y"].element == "ref"
    with pytest.raises(ValueError, match="'bad' has shape"):
        res.with_signals({"bad": [1.0, 2.0]})
