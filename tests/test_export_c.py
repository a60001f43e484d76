"""``lgraph export c``: the servo's controllers as standalone C99 (lgraph/export/ccontroller.py).

The exported sources are compiled with the system compiler as strict C99 (``-std=c99 -Wall
-Wextra -Werror -pedantic``: no unused helper, nothing outside the standard) and called
through ctypes. They must equal the Python law, evaluated independently (sympy's ``lambdify``
of the closed loops' own blocks, the position law composed numerically from its two blocks),
at 1,000 random points of the operating region to 1e-12 relative; a closed loop that runs
the C force law as a :class:`lgraph.blocks.FunctionBlock` in place of the symbolic block must
reproduce Fig. 5a; hostile names and descriptions cannot put text into the C files.
"""

from __future__ import annotations

import ctypes
import math
import re
import subprocess
from pathlib import Path

import c_util
import numpy as np
import pytest
import sympy as sp

from lgraph.export import ExportError, c_controller, export_c
from lgraph.io.controllers import ControllerLaw, LawVariable
from lgraph.numerics.flavours.c99 import _C_FUNCTIONS

pytestmark = pytest.mark.skipif(c_util.CC is None, reason="needs a C compiler (cc or gcc)")

FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC", "-shared"]


def _struct(fields):
    return type("S", (ctypes.Structure,), {"_fields_": [(f, ctypes.c_double) for _, f in fields]})


def build(cc, folder: Path):
    """Compile an exported controller (its header and source as written) and load it."""
    (folder / f"{cc.prefix}.h").write_text(cc.header, encoding="ascii")
    src = folder / f"{cc.prefix}.c"
    src.write_text(cc.source, encoding="ascii")
    lib_path = folder / f"{cc.prefix}.so"
    r = subprocess.run([c_util.CC, *FLAGS, "-o", str(lib_path), str(src), "-lm"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr[:4000]
    lib = ctypes.CDLL(str(lib_path))
    Prm, Inp, Out = _struct(cc.parameters), _struct(cc.inputs), _struct(cc.outputs)
    law = getattr(lib, f"{cc.prefix}_law")
    law.restype = ctypes.c_int
    law.argtypes = [ctypes.POINTER(Prm), ctypes.POINTER(Inp), ctypes.POINTER(Out)]
    default = getattr(lib, f"{cc.prefix}_params_default")
    default.restype = Prm
    default.argtypes = []
    return law, default, Prm, Inp, Out


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cexport")
    out = export_c("servo", folder)
    assert sorted(out.controllers) == ["force", "model_based_full", "position"]
    assert {p.name for p in out.files} == {f"servo_{c}.{e}" for c in out.controllers
                                           for e in "ch"}
    return folder, out


def _ssqrt(a):
    return math.sqrt(a) if a >= 0 else -math.sqrt(-a)


def _python(block, output: str):
    """The block's output as a Python function of its ports' and parameters' values by name
    (sympy's lambdify over the math module: independent of lgraph's printers)."""
    e = block.outputs[output][0]
    syms = sorted(e.free_symbols, key=lambda s: s.name)
    names = [s.name.rsplit(".", 1)[-1] for s in syms]
    f = sp.lambdify(syms, e, modules=[{"signed_sqrt": _ssqrt, "Min": min, "Max": max}, "math"])
    return lambda v: f(*(v[n] for n in names))


def _points(rng, n: int):
    from lgraph.systems.servo.parameters import ServoParameters

    p = ServoParameters()
    for k in range(n):
        u = rng.uniform
        x_p = u(0.1, 0.9) * p.stroke
        F_s = u(-4000.0, 6000.0)
        big = 1e4 if k % 20 == 0 else 1.0  # one point in 20 drives the current limit
        yield {"P_1": u(0.05, 0.95) * p.P_s, "P_2": u(0.05, 0.95) * p.P_s,
               "P_s": p.P_s * u(0.9, 1.1), "P_p": p.P_s * u(0.9, 1.0), "P_T": p.P_s * u(0, 0.05),
               "x_p": x_p, "v_p": u(-0.05, 0.05), "F_s": F_s,
               "F_d": F_s + big * u(-200.0, 200.0), "F_d_rate": big * u(-2e4, 2e4),
               "x_d": x_p + u(-1e-3, 1e-3), "v_d": u(-0.05, 0.05),
               "a_d": big * u(-1.0, 1.0), "a_d_dot": 100 * big * u(-10.0, 10.0)}


def _reference(name: str):
    """The Python law of each controller, from the loops' own blocks."""
    from lgraph.systems.servo.force_control import servo_force_law
    from lgraph.systems.servo.full_control import full_force_law
    from lgraph.systems.servo.motion_control import model_based_motion

    if name == "force":
        law = _python(servo_force_law("mbfc", feedback="sensor", velocity_term=False), "i")
        return lambda v: {"i": law(v)}
    pos = model_based_motion("pos")
    fd, fdr = _python(pos, "F_d"), _python(pos, "F_d_rate")
    block = (full_force_law("mbfc", free_motion=True) if name == "model_based_full"
             else servo_force_law("mbfc", free_motion=True))
    law = _python(block, "i")

    def run(v):
        w = {**v, "F_d": fd(v), "F_d_rate": fdr(v)}
        return {"i": law(w), "F_d": w["F_d"], "F_d_rate": w["F_d_rate"]}
    return run


@pytest.mark.parametrize("name", ["force", "position", "model_based_full"])
def test_c_law_equals_python_law_at_random_points(exported, name, tmp_path):
    from lgraph.systems.servo.loops import loop_values

    _, out = exported
    cc = out.controllers[name]
    law, default, Prm, Inp, Out = build(cc, tmp_path)
    d = default()
    values = loop_values()
    for pname, field in cc.parameters:  # the struct initialiser holds the loops' values
        assert getattr(d, field) == values[pname], pname
    ref = _reference(name)
    rng = np.random.default_rng(23)
    got: dict[str, list[float]] = {o: [] for o, _ in cc.outputs}
    want: dict[str, list[float]] = {o: [] for o, _ in cc.outputs}
    for k, v in enumerate(_points(rng, 1000)):
        prm = {pn: values[pn] * rng.uniform(0.5, 1.5) for pn, _ in cc.parameters}
        for s in ("full_ports", "full_velocity", "full_coulomb", "full_piston_mass"):
            if s in prm:
                prm[s] = float(rng.integers(0, 2)) if k % 2 else 1.0
        y = Out()
        status = law(Prm(*(prm[pn] for pn, _ in cc.parameters)),
                     Inp(*(v[n] for n, _ in cc.inputs)), ctypes.byref(y))
        assert status == 0, (k, status)
        exp = ref({**v, **prm})
        for oname, field in cc.outputs:
            got[oname].append(getattr(y, field))
            want[oname].append(exp[oname])
    i_N = 0.04
    inside = int(np.sum(np.abs(want["i"]) < i_N))
    for oname in got:
        g, w = np.array(got[oname]), np.array(want[oname])
        # relative to the value; where the law's terms cancel to below 1e-3 of the output's
        # range, relative to that (both evaluations lose the same digits there)
        floor = 1e-3 * np.max(np.abs(w))
        rel = np.abs(g - w) / np.maximum(np.abs(w), floor)
        print(f"{name}.{oname}: largest relative difference {rel.max():.2e} "
              f"({int(np.sum(np.abs(w) >= floor))} of 1000 points above the floor), "
              f"{inside} inside the current limit")
        assert rel.max() <= 1e-12, oname
    assert 500 <= inside <= 990  # most points test the law, some its limiter


def test_math_error_is_a_status_not_a_crash(exported, tmp_path):
    _, out = exported
    cc = out.controllers["force"]
    law, default, _, Inp, Out = build(cc, tmp_path)
    v = next(_points(np.random.default_rng(1), 1))
    y = Out()
    y.i = 123.0
    # a chamber pressure of NaN (a failed sensor) is refused: the limiter would pass it
    status = law(ctypes.byref(default()), Inp(*(math.nan if n == "P_1" else v[n]
                                              for n, _ in cc.inputs)), ctypes.byref(y))
    assert status in (-1, -2) and y.i == 123.0


def test_header_documents_units_and_source(exported):
    folder, _ = exported
    h = (folder / "servo_force.h").read_text()
    assert "Eq. (27)" in h and "P_1 [Pa]" in h and "K_F [1/s]" in h and "i [A]" in h
    assert "servo_force_params servo_force_params_default(void);" in h
    c = (folder / "servo_force.c").read_text()
    includes = re.findall(r"#include\s*(\S+)", c)
    assert includes == ["<math.h>", '"servo_force.h"']
    assert not re.search(r"\b(malloc|calloc|free|printf|extern)\b", c)
    # no object outside a function: every top-level line is a helper, a macro or a function
    assert not re.search(r"^(double|int|const|static const)\b[^(]*[=;]", c, re.M)


def test_unknown_controller_lists_the_declared_ones(tmp_path):
    with pytest.raises(ExportError, match="declared controllers: force, position, "
                                          "model_based_full"):
        export_c("servo", tmp_path, controllers=["nope"])
    with pytest.raises(ExportError, match="K_X"):
        export_c("servo", tmp_path, controllers=["force"], defaults={"K_X": 1.0})
    law = ControllerLaw("u = k e", (LawVariable("u", "A", "command",
                                                expression=sp.sympify("k*e")),),
                        (LawVariable("e", "N", "error"),), (LawVariable("k", "A/N", "gain",
                                                                          default=2.0),))
    with pytest.raises(ExportError, match="settings apply to a prebuilt system"):
        export_c(law, tmp_path, settings={"M_L": 1.0})
    assert export_c(law, tmp_path, name="demo", defaults={"k": 3.0}).controllers[
        "demo"].defaults == (3.0,)


def test_cli_export_c_writes_the_pair_and_sets_defaults(tmp_path, capsys):
    from lgraph.cli.main import main

    assert main(["export", "c", "servo", "--controller", "force", "--out", str(tmp_path),
                 "--set", "K_F=250"]) == 0
    assert capsys.readouterr().out.strip() == (f"{tmp_path}: C99 controller servo_force.h/.c "
                                               "(system 'servo')")
    assert "d = {250.0};" in (tmp_path / "servo_force.c").read_text()
    assert main(["export", "c", "servo", "--controller", "nope", "--out", str(tmp_path)]) != 0
    assert "declared controllers: force, position, model_based_full" in capsys.readouterr().err
    # a value with a unit, checked against the parameter's (K_F is in 1/s)
    assert main(["export", "c", "servo", "--controller", "force", "--out", str(tmp_path),
                 "--set", "K_F=0.25 kHz"]) == 0
    assert "d = {250.0};" in (tmp_path / "servo_force.c").read_text()
    assert main(["export", "c", "servo", "--controller", "force", "--out", str(tmp_path),
                 "--set", "K_F=2 bar"]) != 0
    assert "expected unit is 1/s" in capsys.readouterr().err


HOSTILE = ['a*/system("rm -rf /");/*', "P_α", "if", "__x", "_Bad", "lg_sqrt", "sqrt", "prm",
           "in", "out", "x y", "#define", "??/", "servo_law", ""]
_RUNTIME_WORDS = set(re.findall(r"\b[A-Za-z_][A-Za-z0-9_]*\b", __import__(
    "lgraph.numerics.flavours.c99_runtime", fromlist=["RUNTIME"]).RUNTIME))
_C_WORDS = {"typedef", "struct", "double", "int", "const", "static", "return", "if", "void",
            "extern", "ifdef", "ifndef", "endif", "define", "include", "__cplusplus", "math", "h",
            *(name for name, _ in _C_FUNCTIONS.values())}
_TOKEN = re.compile(r"\s+|\d+\.\d*(?:e[-+]?\d+)?|\d+(?:e[-+]?\d+)?|[A-Za-z_][A-Za-z0-9_]*|"
                    r"&&|\|\||->|[<>=!]=|[-+*/%<>=!?:;,.&|(){}\[\]#]")


def _foreign(text: str, names: set[str], prefix: str) -> list[str]:
    """What the compiler sees outside comments that is not C syntax, a number, a fixed word
    or one of ``names`` (comments end at the first ``*/``, as in C)."""
    code = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    code = code.replace(f'#include "{prefix}.h"', "").replace('extern "C"', "")
    code = code.replace("<math.h>", "")
    bad, pos = [], 0
    while pos < len(code):
        m = _TOKEN.match(code, pos)
        if m is None:
            bad.append(code[pos:pos + 20])
            break
        tok = m.group(0)
        if re.fullmatch(r"[A-Za-z_]\w*", tok) and not (
                tok in names or tok in _RUNTIME_WORDS or tok in _C_WORDS
                or re.fullmatch(r"LGRAPH_\w+_H", tok)):
            bad.append(tok)
        pos = m.end()
    return bad


def test_hostile_names_cannot_inject_c(tmp_path):
    from lgraph.numerics.flavours.c99 import c_safe

    ins = [LawVariable(h or "empty", 'Pa */ #include "evil.h" /*', f"in {h} */ PWNED() /*")
           for h in HOSTILE[:8]]
    pars = [LawVariable(h or "empty", "1", "??/ gain \\", default=2.0) for h in HOSTILE[8:]]
    e = sum((sp.Symbol(v.name) * (k + 1) for k, v in enumerate([*ins, *pars])), sp.Integer(0))
    law = ControllerLaw('evil */ int PWNED; /* \n #define x', (LawVariable(
        "u*/", "A", "out", expression=sp.sqrt(sp.Abs(e)) + sp.Symbol(ins[0].name)),), tuple(ins),
        tuple(pars))
    cc = c_controller(law, 'pre*/fix "x"')
    fields = [f for _, f in (*cc.parameters, *cc.inputs, *cc.outputs)]
    assert all(c_safe(f) for f in fields) and len(set(fields)) == len(fields)
    assert c_safe(cc.prefix)
    names = {*fields, cc.prefix, *(f"{cc.prefix}_{k}" for k in
                                   ("params", "inputs", "outputs", "law", "params_default"))}
    names |= {"prm", "in", "out", "d", "_e", *re.findall(r"\b_[qy]\d+\b", cc.source)}
    for text in (cc.header, cc.source):
        assert not _foreign(text, names, cc.prefix)
        code = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
        assert "PWNED" not in code and "evil" not in code and "??" not in text
        assert "\\" not in text and not re.search(r"[^\x00-\x7f]", text)
    law_fn, default, _, Inp, Out = build(cc, tmp_path)
    y = Out()
    v = [float(k + 1) for k in range(len(ins))]
    assert law_fn(ctypes.byref(default()), Inp(*v), ctypes.byref(y)) == 0
    total = sum((k + 1) * x for k, x in enumerate(v)) + sum(
        (len(ins) + k + 1) * 2.0 for k in range(len(pars)))
    assert getattr(y, cc.outputs[0][1]) == pytest.approx(math.sqrt(total) + v[0], rel=1e-15)


def test_generated_servo_code_has_only_known_tokens(exported):
    _, out = exported
    for cc in out.controllers.values():
        names = {f for _, f in (*cc.parameters, *cc.inputs, *cc.outputs)}
        names |= {cc.prefix, "prm", "in", "out", "d", "_e",
                  *(f"{cc.prefix}_{k}" for k in ("params", "inputs", "outputs", "law",
                                                 "params_default")),
                  *re.findall(r"\b_[qy]\d+\b", cc.source)}
        for text in (cc.header, cc.source):
            assert not _foreign(text, names, cc.prefix), cc.prefix


@pytest.mark.slow
def test_c_force_law_in_the_loop_reproduces_fig5a(exported, tmp_path):
    """Fig. 5a with the C law as a FunctionBlock: the same load-cell step response."""
    from lgraph.blocks import Constant, Diagram, FunctionBlock, Step
    from lgraph.systems.servo.figures import STEP, _tau, held, rest
    from lgraph.systems.servo.loops import _drive, _plant, _wire_law, compiled, loop_values
    from lgraph.systems.servo.parameters import ServoParameters

    _, out = exported
    cc = out.controllers["force"]
    law, default, _, Inp, Out = build(cc, tmp_path)
    prm, y = default(), Out()
    names = [n for n, _ in cc.inputs]
    calls = [0]

    def c_law(t, x, u):
        calls[0] += 1
        assert law(ctypes.byref(prm), Inp(*u), ctypes.byref(y)) == 0
        return [y.i]

    d = Diagram("constrained-force-c")
    plant = _plant(d, "servo-constrained", False)
    F_s = plant.output("F_Ks + F_FS_B", name="F_s")
    block = FunctionBlock("mbfc", inputs=names, outputs=["i"], output=c_law)
    f0, f1, ts = STEP
    d.connect(Step("F_d", f1 - f0, time=ts, initial=f0)["y"], block["F_d"])
    d.connect(Constant("F_d_rate", 0.0), block["F_d_rate"])
    _wire_law(d, block, plant, F_s)
    _drive(d, block, plant)
    spec_py, model_py = compiled("constrained")
    model_c = d.build().compile(loop_values(), ignore_unknown=True, backend="python")
    p = ServoParameters()
    tol = {"rtol": 1e-9, "atol": 1e-12}
    # the Python loop's rest is the C loop's too (the laws agree to 1e-12; lgraph's
    # steady_state does not evaluate a FunctionBlock, which only the closed loop's run does)
    x0 = rest(model_py, held(p, f0))
    assert model_c.state_names() == model_py.state_names()
    res_py = model_py.simulate(0.4, x0=x0, t_eval=4001, **tol)
    res_c = model_c.simulate(0.4, x0=x0, t_eval=4001, **tol)
    tau_py, tau_c = _tau(spec_py, res_py), _tau(spec_py, res_c)
    F_py, F_c = res_py[spec_py.force], res_c[spec_py.force]
    dF = float(np.max(np.abs(F_c - F_py)) / np.max(np.abs(F_py)))
    print(f"Fig. 5a: tau {tau_py * 1e3:.6f} ms (Python law) vs {tau_c * 1e3:.6f} ms (C law), "
          f"relative {abs(tau_c - tau_py) / tau_py:.2e}; largest force difference {dF:.2e} "
          f"of the largest force; {calls[0]} calls of the C law")
    assert abs(tau_c - tau_py) <= 1e-6 * tau_py
    assert dF <= 1e-6
    assert 0.009 < tau_py < 0.012  # the figure's first-order response, tau near 1/K_F


def test_incomplete_law_is_refused_with_every_problem():
    from lgraph.io.controllers import ControllerError

    law = ControllerLaw("bad", (LawVariable("u", "A", "command", expression=sp.sympify(
        "k*e + z")),), (LawVariable("e", "N", "error"), LawVariable("e", "N", "again")),
        (LawVariable("k", "A/N", "gain"),))
    with pytest.raises(ControllerError) as info:
        c_controller(law, "bad")
    text = str(info.value)
    assert "declared more than once: e" in text and "'k' needs a finite default" in text
    assert "undeclared names z" in text
