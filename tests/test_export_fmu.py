"""FMU export (``lgraph/export``, ``lgraph export fmu``), checked through fmpy only.

- fmpy's validation (``fmpy.validation.validate_fmu``: schema, names, model structure, start
  values, causality/variability, units) reports no problem for the servo, servo-constrained,
  every gallery netlist and 20 random networks of the oracle tests;
- fmpy simulating the servo's Model Exchange FMU (CVode) from the trimmed rest with a 2 mA
  valve-current step gives P_1, P_2, x_p equal to lgraph's simulation of the same case within
  1e-4 relative (both at rtol 1e-10); changing M_L through the FMU's parameter equals
  ``--set M_L=...``; the Co-Simulation FMU (embedded ROS2) the same; each gallery netlist one
  case (its states, 1e-4 of their range);
- without a C compiler the FMU carries the sources only and the command says so in one line,
  exit 0; bad options are refused together.
"""

from __future__ import annotations

import contextlib
import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from lgraph.cli.main import main
from lgraph.cli.target import Target
from lgraph.export import ExportError, export_fmu
from lgraph.export.fmu import find_compiler, platform_dir
from lgraph.io import gallery
from lgraph.numerics import simulate

pytestmark = pytest.mark.needs_extra("fmpy")
needs_cc = pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler (cc or gcc)")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NETLISTS = [n for n in gallery.names() if gallery.filename(n).endswith(".toml")]
STEP = 2e-3  # the valve-current step [A]


def _validate(path) -> list[str]:
    from fmpy.validation import validate_fmu

    return validate_fmu(str(path))


def _cli(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _rel(a, b) -> float:
    """Largest difference relative to the signal's largest magnitude."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def servo(tmp_path_factory):
    """The servo exported as ME + CS by the command, its model and trimmed rest."""
    path = tmp_path_factory.mktemp("fmu") / "servo.fmu"
    code, out, err = _cli("export", "fmu", "servo", "--out", str(path), "--kind", "both")
    assert code == 0, err
    t = Target.open("servo")
    eqs, model = t.compile()
    op = t.operating_point(model, eqs, {})
    return path, out, model, op


def _fmpy(path, kind, t_end, start, *, rtol=1e-10, outputs=("P_1", "P_2", "x_p"), points=500):
    from fmpy import simulate_fmu

    return simulate_fmu(str(path), fmi_type=kind, start_time=0.0, stop_time=t_end,
                        relative_tolerance=rtol, output_interval=t_end / points,
                        start_values=start, output=list(outputs))


@needs_cc
def test_servo_fmu_validates_and_names_lgraphs_variables(servo):
    from fmpy import read_model_description

    path, out, model, op = servo
    assert out.strip() == (f"{path}: FMI 2.0 Model Exchange and Co-Simulation FMU (servo, "
                           f"binary for {platform_dir()[0]})")
    assert _validate(path) == []
    md = read_model_description(str(path))
    by = {v.name: v for v in md.modelVariables}
    for s in model.states:
        assert by[s].initial == "exact" and float(by[s].start) == pytest.approx(op.x[s])
        assert f"der({s})" in by
    assert by["i_sv"].causality == "input" and by["P_s"].causality == "input"
    assert by["M_L"].causality == "parameter" and by["M_L"].variability == "tunable"
    assert by["M_L"].unit == "kg" and by["P_1"].unit == "Pa" and by["i_sv"].unit == "A"
    units = {u.name: u for u in md.unitDefinitions}
    assert (units["Pa"].baseUnit.kg, units["Pa"].baseUnit.m, units["Pa"].baseUnit.s) == (1, -1, -2)
    # every element's across and through variable is a variable of the FMU
    assert {o.symbol.name for o in model.output_info} <= set(by)
    assert {p for p in model.parameter_names} <= {v.name for v in md.modelVariables
                                                  if v.causality == "parameter"}
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    assert {"sources/model.c", "sources/lgraph_fmu2.c", "sources/fmi2Functions.h",
            "sources/LICENSE.txt", f"binaries/{platform_dir()[0]}/servo{platform_dir()[1]}"
            } <= set(names)


def _lgraph_step(model, op, t_end, **params):
    m = model.with_parameters(params) if params else model
    u = {**op.u, "i_sv": op.u["i_sv"] + STEP}
    return simulate(m, (0.0, t_end), x0=op.x, inputs=u, rtol=1e-10, atol=1e-12,
                    t_eval=np.linspace(0.0, t_end, 501))


@needs_cc
def test_servo_me_step_equals_lgraph_simulate(servo):
    path, _, model, op = servo
    t_end = 0.05
    ref = _lgraph_step(model, op, t_end)
    res = _fmpy(path, "ModelExchange", t_end, {"i_sv": op.u["i_sv"] + STEP})
    np.testing.assert_allclose(res["time"], ref.t, rtol=0, atol=1e-12)
    for s in ("P_1", "P_2", "x_p"):
        assert np.ptp(ref[s]) > 1e-3 * np.max(np.abs(ref[s]))  # the step moves it
        assert _rel(res[s], ref[s]) <= 1e-4, s


@needs_cc
def test_servo_m_l_through_the_fmu_equals_set(servo):
    path, _, model, op = servo
    t_end = 0.05
    base = Target.open("servo").point.values
    target = Target.open("servo", {"M_L": 4 * base["M_L"]})  # what --set M_L=... compiles
    heavy = target.point.values
    _, set_model = target.compile()
    # --set M_L changes the equations' M_L and the load damping derived from it (B_s, from
    # zeta_s, K_s and M_L): the FMU exports values, so both are set through the FMU
    changed = {k: heavy[k] for k in model.parameter_names if heavy[k] != base[k]}
    assert set(changed) == {"M_L", "B_s"}
    ref = _lgraph_step(set_model, op, t_end)
    light = _lgraph_step(model, op, t_end)
    res = _fmpy(path, "ModelExchange", t_end, {"i_sv": op.u["i_sv"] + STEP, **changed})
    assert _rel(light["x_p"], ref["x_p"]) > 1e-3  # the load matters
    for s in ("P_1", "P_2", "x_p"):
        assert _rel(res[s], ref[s]) <= 1e-4, s


@needs_cc
def test_servo_cs_step_equals_lgraph_simulate(servo):
    path, _, model, op = servo
    t_end = 0.05
    ref = _lgraph_step(model, op, t_end)
    res = _fmpy(path, "CoSimulation", t_end, {"i_sv": op.u["i_sv"] + STEP}, rtol=1e-8)
    for s in ("P_1", "P_2", "x_p"):
        assert _rel(res[s], ref[s]) <= 1e-4, s


#: one case per gallery netlist: inputs and end time (from rest, as lgraph simulate starts)
CASES = {"cylinder_relief": ({}, 1.0), "dc_motor_gear": ({"V_in": 24.0}, 1.0),
         "line_tank": ({"P_s": 1e5}, 0.2), "quarter_car": ({"v_r": 0.1}, 2.0)}


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("name", NETLISTS)
def test_gallery_fmu_validates_and_equals_lgraph_simulate(name, tmp_path):
    file = str(EXAMPLES / gallery.filename(name))
    path = tmp_path / f"{name}.fmu"
    inputs, t_end = CASES[name]
    args = [a for k, v in inputs.items() for a in ("--input", f"{k}={v}")]
    code, _, err = _cli("export", "fmu", file, "--out", str(path), *args)
    assert code == 0, err
    assert _validate(path) == []
    t = Target.open(file)
    eqs, model = t.compile()
    params = {}
    if model.parameter_names:  # a [parameters] value changed through the FMU
        k = model.parameter_names[0]
        params = {k: 1.5 * model.parameters[k]}
    ref = simulate(model.with_parameters(params) if params else model, (0.0, t_end),
                   inputs=t.inputs(eqs, inputs), rtol=1e-10, atol=1e-14,
                   t_eval=np.linspace(0.0, t_end, 2001))
    # CVode at 1e-8 (at 1e-10 it exceeds fmpy's 500 steps per output interval on the stiff
    # hose of cylinder_relief)
    res = _fmpy(path, "ModelExchange", t_end, params, outputs=model.states, rtol=1e-8,
                points=2000)
    for s in model.states:  # a state that stays flat must stay flat in the FMU too
        assert np.max(np.abs(res[s] - ref[s])) <= 1e-4 * np.max(np.abs(ref[s])) + 1e-12, s


@needs_cc
@pytest.mark.slow
def test_servo_constrained_fmu_validates(tmp_path):
    path = tmp_path / "sc.fmu"
    code, _, err = _cli("export", "fmu", "servo-constrained", "--out", str(path))
    assert code == 0, err
    assert _validate(path) == []


@needs_cc
@pytest.mark.slow
def test_random_oracle_networks_validate(tmp_path):
    import strategies
    from hypothesis import HealthCheck, given, settings

    from lgraph.io import netlist
    from lgraph.numerics import compile as compile_model

    done = []

    @settings(max_examples=20, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(mapping=strategies.networks())
    def check(mapping):
        nl = netlist.parse(mapping)
        eqs, values = nl.parametric()
        model = compile_model(eqs, values)
        path = tmp_path / f"r{len(done)}.fmu"
        got = export_fmu(model, path)
        assert got.compiled
        assert _validate(path) == [], mapping
        done.append(path)

    check()
    assert len(done) == 20


@needs_cc
def test_failures_reach_the_fmi_logger_and_status(servo):
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    path = servo[0]
    for start, status, category, text in (
            # no valve conductance at all: the bridge nodes have no root
            ({"G_0": 0.0, "K_m": 0.0, "K_l": 0.0}, 2, "logStatusDiscard", "algebraic block 0"),
            ({"x_p": float("nan")}, 3, "logStatusError", "non-finite")):
        got = []
        with pytest.raises(FMICallException) as exc:
            simulate_fmu(str(path), stop_time=0.01, start_values=start,
                         logger=lambda *a, got=got: got.append(a))
        assert exc.value.status == status
        logged = [(a[2], a[3].decode(), a[4].decode()) for a in got]
        assert any(s == status and c == category and text in m for s, c, m in logged), logged


def test_without_a_compiler_the_fmu_has_sources_and_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no cc, no gcc
    path = tmp_path / "lt.fmu"
    code, out, err = _cli("export", "fmu", str(EXAMPLES / "line_tank.toml"), "--out", str(path))
    assert code == 0, err
    assert len(out.strip().splitlines()) == 1 and "no C compiler" in out
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    assert "sources/model.c" in names and not any(n.startswith("binaries/") for n in names)
    assert _validate(path) == []


def test_bad_options_are_refused_together(tmp_path):
    from lgraph.numerics import compile as compile_model

    t = Target.open(str(EXAMPLES / "line_tank.toml"))
    eqs, values = t.netlist.parametric()
    model = compile_model(eqs, values)
    with pytest.raises(ExportError) as exc:
        export_fmu(model, tmp_path / "x.zip", kind="xx", fmi=3)
    msg = str(exc.value)
    assert "kind 'xx'" in msg and "fmi 3" in msg and ".fmu" in msg
    with pytest.raises(ExportError, match="no_such"):
        export_fmu(model, tmp_path / "x.fmu", start={"no_such": 1.0}, compiler=None)


def test_input_values_take_units_as_for_simulate(tmp_path, monkeypatch):
    """``--input 'P_s=1 bar'`` is 1e5 Pa, as ``lgraph simulate`` reads it: the two FMUs'
    model descriptions (the inputs' start values) are the same."""
    monkeypatch.setenv("PATH", str(tmp_path))  # sources only: no compiler needed
    xml = {}
    for given in ("P_s=1 bar", "P_s=1e5"):
        path = tmp_path / f"lt{len(xml)}.fmu"
        code, _, err = _cli("export", "fmu", str(EXAMPLES / "line_tank.toml"), "--out",
                            str(path), "--input", given)
        assert code == 0, err
        with zipfile.ZipFile(path) as zf:
            xml[given] = zf.read("modelDescription.xml")
    assert xml["P_s=1 bar"] == xml["P_s=1e5"]
    assert b'causality="input"' in xml["P_s=1e5"] and b'<Real start="100000.0" unit="Pa"' \
        in xml["P_s=1e5"]
