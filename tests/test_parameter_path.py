"""One parameter path (issue 22): ``lgraph.compile``, ``NumericModel.with_parameters`` and
``ClosedLoop.compile`` read parameter values with one function, so they accept and refuse the
same values with the same words; ``--set`` with a unit works in ``sweep`` as in every command."""

import math

import pytest

import lgraph
from lgraph.blocks import PD, Diagram, Step
from lgraph.cli import main
from lgraph.io import gallery


def msd():
    g = lgraph.LinearGraph("msd")
    g.add_through_source("F", "translational", ("ground", "m"), "F_in")
    g.add_A("M", "translational", ("m", "ground"), "m")
    g.add_D("B", "translational", ("m", "ground"), "1/b")
    g.add_T("K", "translational", ("m", "ground"), "1/k")
    g.add_displacement("x", "translational", ("m", "ground"))
    return g.formulate()


def loop():
    d = Diagram("pd")
    plant = d.plant(msd())
    pd = PD("c", 400.0, 40.0, derivative_on="measurement")
    d.connect(Step("r", 0.01), pd["r"])
    d.connect(plant["x"], pd["y"])
    d.connect(pd, plant["F_in"])
    return d.build()


GOOD = {"m": "1/10", "b": "2*3", "k": 50}


def _problems(call) -> list[str]:
    with pytest.raises(lgraph.ParameterError) as info:
        call()
    return [p for p in info.value.problems if "= " in p]  # the per-value problems


def test_the_same_values_are_accepted_everywhere():
    model = lgraph.compile(msd(), GOOD)
    cl = loop().compile(GOOD)
    assert model.parameters["m"] == pytest.approx(0.1) == cl.values["m"]
    assert cl.values["b"] == 6.0 == model.with_parameters(b="6").parameters["b"]


@pytest.mark.parametrize("bad", ["x+", float("nan"), True, "os.system('x')", "1e999"])
def test_the_same_values_are_refused_with_the_same_words(bad):
    values = {**GOOD, "m": bad}
    by_compile = _problems(lambda: lgraph.compile(msd(), values))
    by_loop = _problems(lambda: loop().compile(values))
    by_with = _problems(lambda: lgraph.compile(msd(), GOOD).with_parameters(m=bad))
    assert by_compile and by_compile == by_loop == by_with
    assert by_compile[0].startswith("parameter m = ")


def test_sweep_takes_set_with_a_unit(tmp_path, capsys):
    gallery.write("line_tank", tmp_path)
    net = str(tmp_path / "line_tank.toml")
    args = ["sweep", net, "--grid", "G_drain=1e-7:2e-7:2", "--metric", "final:P_Ctank",
            "--t-end", "0.01", "--input", "P_s=7e6", "--points", "11", "--workers", "1"]
    assert main([*args, "--set", "C_tank=2e-12"]) == 0
    plain = capsys.readouterr().out
    assert main([*args, "--set", "C_tank=2e-12 m^3/Pa"]) == 0
    with_unit = capsys.readouterr().out

    def rows(text):  # the point, the metric and the status (not the wall time)
        return [line.split(",")[:3] for line in text.splitlines()[1:]]

    assert rows(with_unit) == rows(plain) and len(rows(plain)) == 2
    assert all(r[2] == "ok" and not math.isnan(float(r[1])) for r in rows(plain))


def test_a_prebuilt_system_resolves_its_settings_once_per_command(monkeypatch, capsys):
    from lgraph.io.prebuilt import PrebuiltSystem

    calls = []
    original = PrebuiltSystem.settings

    def counted(self, changes=None):
        calls.append(dict(changes or {}))
        return original(self, changes)

    monkeypatch.setattr(PrebuiltSystem, "settings", counted)
    assert main(["simulate", "servo", "--t-end", "0.0005", "--points", "3",
                 "--set", "M_L=300 kg"]) == 0
    assert calls == [{"M_L": 300.0}]
    assert "M_L" not in capsys.readouterr().err
