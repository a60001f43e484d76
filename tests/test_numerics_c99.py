"""The C99 flavour (``lgraph/numerics/flavours/c99.py``, ``lgraph/numerics/ccode.py``).

The generated C, compiled with the system compiler (warnings are errors) and called through
ctypes, must give the numba flavour's right-hand side, Jacobian, outputs and warm starts, and
the Python flavour's right-hand side, at random states near each model's operating point (the
servo, servo-constrained and every gallery netlist), with the same statuses. Hostile input
cannot put text into the C source: every token of it is an operator, a number, a C keyword or
runtime name, or an identifier of the name table (checked over the hostile corpus).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import c_util
import numpy as np
import pytest

from lgraph.cli.target import Target
from lgraph.io import gallery
from lgraph.numerics.ccode import CNamer
from lgraph.numerics.errors import CompileError
from lgraph.numerics.flavours.c99 import _C_FUNCTIONS, c_safe

pytestmark = pytest.mark.skipif(c_util.CC is None, reason="needs a C compiler (cc or gcc)")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TARGETS = ["servo", "servo-constrained", *(str(EXAMPLES / gallery.filename(n))
                                          for n in gallery.names()
                                          if gallery.filename(n).endswith(".toml"))]


def _rel(a, b) -> float:
    """Largest difference relative to the larger of |b| and 1e-300 (entry by entry)."""
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _setup(name, tmp_path):
    t = Target.open(name)
    eqs, model = t.compile()
    src = model.c_source()
    lib = c_util.build(src.text, tmp_path)
    P = np.array(model._P, dtype=float)
    K = np.empty(max(1, src.n_constants))
    assert lib.lgm_prepare(P, K) == 0
    np.testing.assert_allclose(K[: src.n_constants], model._K, rtol=1e-15, atol=0)
    op = t.operating_point(model, eqs, {})
    return model, src, lib, P, K, op


@pytest.mark.needs_extra("numba")
@pytest.mark.parametrize("name", TARGETS, ids=lambda s: Path(s).stem)
def test_c_equals_numba_and_python_at_random_states(name, tmp_path):
    from lgraph.numerics.jit import jit_jac, jit_rhs

    model, src, lib, P, K, op = _setup(name, tmp_path)
    jr, jj = jit_rhs(model._spec), jit_jac(model._spec)
    x0 = np.array(list(op.x.values()), dtype=float)
    u0 = np.array(list(op.u.values()), dtype=float)
    n, ny, nz = len(x0), len(src.outputs), len(src.algebraic)
    assert (src.states, src.inputs) == (tuple(op.x), tuple(op.u))
    rng = np.random.default_rng(7)
    run = model.new_run()
    Wc, Wn = np.array(src.warm_start), np.array(src.warm_start)  # carried along (predictor)
    ok = fallbacks = 0
    for k in range(40):
        x = x0 * (1 + 0.05 * rng.standard_normal(n)) + 1e-3 * rng.standard_normal(n)
        u = u0 * (1 + 0.05 * rng.standard_normal(u0.size))
        t = 0.01 * k
        Fc, Fn = np.empty(max(1, n)), np.empty(n)
        sc, sn = lib.lgm_rhs(t, x, u, P, K, Wc, Fc), jr(t, x, u, P, model._K, Wn, Fn)
        try:
            fp = run.rhs(t, x, u)  # Python: Newton, then its fallback solver
        except Exception:  # the Python code refuses this state too (no root, a math error)
            assert sc != 0, "C evaluated a state the Python code refuses"
            Wn[:] = Wc
            continue
        assert sc == 0, f"status {sc} where the Python code solves the blocks"
        ok += 1
        assert _rel(Fc[:n], fp) <= 1e-12
        if sn:  # numba hands this call to Python's fallback; C has its own: same root
            fallbacks += 1
            Wn[:] = Wc
            continue
        assert _rel(Fc[:n], Fn) <= 1e-12
        Jc, Jn = np.empty(max(1, n * n)), np.empty((n, n))
        assert lib.lgm_jac(t, x, u, P, K, Wc, Jc) == jj(t, x, u, P, model._K, Wn, Jn) == 0
        assert _rel(Jc[: n * n], Jn) <= 1e-12
        # the same warm starts, times, slopes and windows
        np.testing.assert_allclose(Wc, Wn, rtol=1e-12, atol=0, equal_nan=True)
        Yc = np.empty(max(1, ny))
        assert lib.lgm_outputs(t, x, u, P, K, Wc, Yc) == 0
        Zc = np.empty(max(1, nz))
        assert lib.lgm_algebraic(t, x, u, P, K, Wc, Zc) == 0
        assert _rel(Zc[:nz], run.zsolve(t, x, u)) <= 1e-12
        y = model.evaluate(t, x, u)
        want = np.array([y[o] for o in src.outputs], dtype=float)
        scale = np.max(np.abs(want)) if ny else 0.0
        assert np.all(np.abs(Yc[:ny] - want) <= 1e-12 * np.maximum(np.abs(want), 1e-3 * scale))
        Wn[:] = Wc
    print(f"{name}: {ok} states, {fallbacks} through the fallback solver")
    assert ok >= 30, f"only {ok} of 40 random states evaluated"


def test_namer_gives_only_safe_c_identifiers():
    import sympy as sp

    hostile = ["a*/system(\"rm -rf /\");/*", "P_α", "if", "__x", "_Bad", "lg_sqrt", "sqrt",
               "int", "x\n#include <stdio.h>", "", "0abc", "lgm_rhs"]
    namer = CNamer()
    out = [namer.add(sp.Dummy(h or "empty"), p) for h in hostile for p in ("", "p_", "")]
    assert all(c_safe(o) for o in out), out
    assert len(set(out)) == len(out)
    assert all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", o) for o in out)


# the tokens the generated text may contain besides the name table's identifiers and numbers
_RUNTIME_WORDS = set(re.findall(r"\b[A-Za-z_][A-Za-z0-9_]*\b", __import__(
    "lgraph.numerics.flavours.c99_runtime", fromlist=["RUNTIME"]).RUNTIME))
_FIXED = _RUNTIME_WORDS | {"LGM_N_STATES", "LGM_N_INPUTS", "LGM_N_PARAMETERS", "LGM_N_OUTPUTS",
                           "LGM_N_ALGEBRAIC", "LGM_N_CONSTANTS", "LGM_N_WARM", "lgm_warm_start",
                           "lgm_prepare", "lgm_rhs", "lgm_jac", "lgm_outputs", "lgm_algebraic",
                           "void", "t", "x", "u", "P", "K", "W", "F", "c", "zb", "zp",
                           *(name for name, _ in _C_FUNCTIONS.values())}
#: the emitter's own locals (lgraph/numerics/flavours/c99.py)
_INTERNAL = re.compile(r"_(?:e|it|cv|fb|e0|fbuf|zp|zf|cx|r|d|s|sc|zdt|c|rv|sv|jv|mv|lj|lm|"
                       r"lw|lc|ls|lx|rt_[A-Za-z0-9]+|f\d+|j\d+_\d+)\Z")
_TOKEN = re.compile(r"\s+|/\*[^*]*\*/|\d+\.\d*(?:e[-+]?\d+)?|\d+(?:e[-+]?\d+)?|"
                    r"[A-Za-z_][A-Za-z0-9_]*|&&|\|\||[-+*/]=|[<>=!]=|\+\+|[-+*/%<>=!?:;,.&|(){}\[\]]")


def _foreign_tokens(text: str, names: set[str]) -> list[str]:
    """Tokens of the generated part of ``text`` that are neither fixed, numbers, nor names."""
    body = text.split("#define LGM_N_STATES", 1)[1]
    body = "#define LGM_N_STATES" + body
    pos, bad = 0, []
    for line in body.splitlines():
        if line.startswith("#define LGM_N_"):
            continue
        pos = 0
        while pos < len(line):
            m = _TOKEN.match(line, pos)
            if m is None:
                bad.append(line[pos:pos + 20])
                break
            tok = m.group(0)
            if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", tok) and tok not in _FIXED \
                    and tok not in names and not _INTERNAL.match(tok):
                bad.append(tok)
            pos = m.end()
    return bad


def _hostile_models():
    sys.path.insert(0, str(Path(__file__).parent / "hostile"))
    from lgraph.io import netlist
    from lgraph.numerics import compile as compile_model

    for path in sorted((Path(__file__).parent / "hostile").glob("*.toml")):
        try:
            nl = netlist.load(str(path))
            eqs, values = nl.parametric()
            values = {p.name: values.get(p.name, 1.0) for p in eqs.parameters}
            yield path.stem, compile_model(eqs, values)
        except Exception:  # refused before any code exists: nothing can reach the C text
            continue


def test_hostile_corpus_cannot_inject_c(tmp_path):
    seen = 0
    for stem, model in _hostile_models():
        try:
            src = model.c_source()
        except CompileError:  # a clear refusal (e.g. input derivatives)
            continue
        seen += 1
        names = set(src.identifiers)
        assert all(c_safe(nm) for nm in names)
        bad = _foreign_tokens(src.text, names)
        assert not bad, f"{stem}: foreign text in the C source: {bad[:5]}"
        assert "PWNED" not in src.text and '"' not in src.text.split("LGM_N_STATES", 1)[1]
        c_util.build(src.text, tmp_path, name=f"m_{seen}")
    assert seen >= 3, seen  # most of the corpus is refused before any code exists


def test_unusual_names_reach_c_only_mangled(tmp_path):
    import sympy as sp

    import lgraph
    from lgraph.numerics import compile as compile_model

    # the Python API takes sympy symbols of any name (netlist text is ASCII identifiers only)
    g = lgraph.LinearGraph("RC ünïcode */ #define")
    _ = g.add_across_source("Vs", "electrical", ("a", "ground"), sp.Symbol("V_β"))
    _ = g.add_D("R", "electrical", ("a", "b"), sp.Symbol("R_α") * sp.Symbol("int"))
    _ = g.add_A("C", "electrical", ("b", "ground"), sp.Symbol("C_ü"))
    model = compile_model(g.formulate(), {"R_α": 1e3, "int": 2.0, "C_ü": 1e-6})
    src = model.c_source()
    assert all(c_safe(nm) for nm in src.identifiers)
    assert not _foreign_tokens(src.text, set(src.identifiers))
    assert "*/ #define" not in src.text and not re.search(r"[^\x00-\x7f]", src.text)
    lib = c_util.build(src.text, tmp_path)
    P = np.array(model._P)
    K = np.empty(max(1, src.n_constants))
    assert lib.lgm_prepare(P, K) == 0
    F, W = np.empty(1), np.array(src.warm_start or [0.0])
    assert lib.lgm_rhs(0.0, np.array([0.5]), np.array([1.0]), P, K, W, F) == 0
    assert F[0] == pytest.approx((1.0 - 0.5) / (2e3 * 1e-6), rel=1e-14)


def test_c_of_equations_with_time_equals_python(tmp_path):
    """A closed loop whose reference is a step in time puts ``t`` into the equations: the C
    names it as the functions' argument and gives the Python right-hand side at random times
    on both sides of the step."""
    from engine_cases import msd_pd

    model = msd_pd(backend="python").model
    src = model.c_source()
    assert "(t < 0.0)" in src.text  # the step of the reference, in time
    lib = c_util.build(src.text, tmp_path)
    P = np.array(model._P, dtype=float)
    K = np.empty(max(1, src.n_constants))
    assert lib.lgm_prepare(P, K) == 0
    rng = np.random.default_rng(3)
    W = np.array(src.warm_start)
    u = np.zeros(max(1, len(src.inputs)))
    for t in (-0.5, -1e-9, 0.0, 0.3, 2.0):
        x = rng.standard_normal(model.n_states)
        F = np.empty(model.n_states)
        assert lib.lgm_rhs(t, x, u, P, K, W, F) == 0
        assert _rel(F, model.rhs(t, x, u[: len(src.inputs)])) <= 1e-14
