"""The generated numba source of the compiled engine (:mod:`lgraph.numerics.compiled`): the
run's inputs (``_u``), its declared ranges (``_inside``) and the cfunc numbalsoda's LSODA
calls (``_f``) with the output-grid function (``_grid``), in :data:`TEMPLATE`; and the
inputs as expressions of time, which the CVODE engine prints in C
(:mod:`lgraph.numerics.ckernel_source`).
"""

from __future__ import annotations

import math

from lgraph.numerics.errors import SimulationError

__all__ = ["TEMPLATE", "input_exprs", "input_source", "range_source"]


def input_exprs(inputs, held=()) -> list:
    """The run's inputs, then the input derivatives the equations use, as sympy expressions
    of ``t`` (``nan`` for the ``held`` inputs, which the caller sets before each segment;
    a source's ``DiracDelta`` is zero, as the sources' own derivatives)."""
    import sympy as sp

    from lgraph.equations.state_equations import t as T
    from lgraph.numerics.signals import symbolic_form

    forms = [sp.nan if k in held else symbolic_form(s) for k, s in enumerate(inputs.signals)]
    if any(i in held for i in inputs.derivative_of):  # pragma: no cover - never requested
        raise SimulationError("a held input has no derivative")
    exprs = forms + [sp.diff(forms[i], T) for i in inputs.derivative_of]
    return [e.replace(sp.DiracDelta, lambda *a: sp.S.Zero) for e in exprs]


def input_source(inputs, held=()) -> tuple[str, list[float]]:
    """The generated ``_u(t, U)`` that fills the time-varying inputs (and input
    derivatives), and the values of the constant ones (``nan`` where ``_u`` writes, and for
    the ``held`` inputs, which the caller sets before each segment)."""
    import sympy as sp

    from lgraph.equations.state_equations import t as T
    from lgraph.numerics.printer import JitPrinter

    pr = JitPrinter({T: "t"})
    lines, const = ["def _u(t, U):"], []
    for k, e in enumerate(input_exprs(inputs, held)):
        if e.free_symbols:
            lines.append(f"    U[{k}] = {pr.doprint(e)}")
            const.append(math.nan)
        elif e is sp.nan:
            const.append(math.nan)
        else:
            const.append(float(e))
    lines.append("    return 0")
    return "\n".join(lines) + "\n", const


#: A declared range in generated code: the test of its value ``v``.
_RANGE_TESTS = {"positive": "v > 0.0", "nonnegative": "v >= 0.0", "nonzero": "v != 0.0",
                "fraction": "0.0 < v <= 1.0"}


def range_source(model) -> str:
    """The generated ``_inside(t, x, U, P)``: False once a declared range constraint of the
    run fails (a chamber volume at zero), so the compiled run stops there (status -2) and
    :func:`lgraph.numerics.simulate` locates the first output time where it fails.
    Constraints of other variables than the states, inputs, parameters and time are
    checked on the result only, as today."""
    import sympy as sp

    from lgraph.equations.state_equations import t as T
    from lgraph.numerics.printer import JitPrinter

    names = {T.name: "t"}
    names.update({s: f"x[{i}]" for i, s in enumerate(model.states)})
    names.update({u: f"U[{j}]" for j, u in enumerate(model.inputs)})
    names.update({p: f"P[{k}]" for k, p in enumerate(model.parameter_names)})
    lines = ["def _inside(t, x, U, P):"]
    for c, used, _fn in model.run_constraints:
        if c.kind not in _RANGE_TESTS or not set(used) <= set(names):
            continue
        table = {s: names[s.name] for s in c.expr.free_symbols}
        code = JitPrinter({sp.Symbol(s.name): v for s, v in table.items()}).doprint(
            c.expr.xreplace({s: sp.Symbol(s.name) for s in c.expr.free_symbols}))
        lines += [f"    v = {code}", f"    if not ({_RANGE_TESTS[c.kind]}):",
                  "        return False"]
    lines.append("    return True")
    return "\n".join(lines) + "\n"


TEMPLATE = '''
# kernel: {kernel}
import numpy as _np
from numba import carray as _carray

_kern = None  # the model's compiled right-hand side, set before compilation


{inputs}

{ranges}

def _f(t, z, dz, data):
    D = _carray(data, ({nd},))
    dZ = _carray(dz, ({m},))
    Z = _carray(z, ({m},))
    if D[0] != 0.0:  # the run is handed back: let LSODA finish at once
        for i in range({m}):
            dZ[i] = 0.0
        return
    x = D[{ox}:{ox_end}]
    F = D[{of}:{of_end}]
    for i in range({m}):
        x[i] = Z[i]{scale_in}
    U = D[{ou}:{ou_end}]
    D[1] += 1.0
    D[3] = t
    st = -1
    try:
        _u(t, U)
        st = _kern(t, x, U, D[{op}:{op_end}], D[{ok}:{ok_end}], D[{ow}:{ow_end}], F)
    except Exception:
        st = -1
    if st == 0 and D[4] == 0.0 and not _inside(t, x, U, D[{op}:{op_end}]):
        st = -2
    if st != 0:
        D[0] = st
        D[2] = t
        for i in range({m}):
            dZ[i] = 0.0
    else:
        for i in range({m}):
            dZ[i] = F[i]{scale_out}


def _grid(te, Y, D, G, UG):
    """The algebraic unknowns (``G``, NaN where the kernel fails: the warm starts after a
    kernel call are the block solutions) and the inputs (``UG``) at the output points."""
    U = D[{ou}:{ou_end}]
    F = _np.empty({n})
    for k in range(len(te)):
        t = te[k]
        st = -1
        try:
            _u(t, U)
            st = _kern(t, Y[k], U, D[{op}:{op_end}], D[{ok}:{ok_end}], D[{ow}:{ow_end}], F)
        except Exception:
            st = -1
        for j in range({nz}):
            G[k, j] = D[{ow} + j] if st == 0 else _np.nan
        for j in range({nu}):
            UG[k, j] = U[j]
'''
