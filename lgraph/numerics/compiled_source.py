"""The generated numba source of the compiled engine (:mod:`lgraph.numerics.compiled`): the
run's inputs (``_u``), its declared ranges (``_inside``) and the cfunc numbalsoda's LSODA
calls (``_f``) with the output-grid function (``_grid``), in :data:`TEMPLATE`; and the
inputs as expressions of time, which the CVODE engine prints in C
(:mod:`lgraph.numerics.ckernel_source`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lgraph.numerics.errors import SimulationError

__all__ = ["TEMPLATE", "InputTemplate", "constant_symbol", "input_exprs", "input_source",
           "input_template", "range_source"]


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


@dataclass(frozen=True)
class InputTemplate:
    """A run's inputs as generated code sees them: the numbers of the time-varying sources
    (their floats) lifted out as data, so runs whose sources differ only in their numbers (a
    sweep over a step's amplitude or a sine's frequency) share one compiled kernel.

    Attributes
    ----------
    exprs : tuple
        Per input slot (inputs, then input derivatives): the expression of ``t`` with its
        floats replaced by :func:`constant_symbol` ``j`` (``None`` for a constant or held
        slot, which the generated code does not write).
    key : tuple of str
        What the generated code depends on: the templated expressions, ``"const"`` and
        ``"held"``.
    constants : tuple of float
        The value of each constant slot (``nan`` for the others).
    values : tuple of float
        The lifted numbers, in the order of their symbols (the ``C`` vector).
    """

    exprs: tuple
    key: tuple[str, ...]
    constants: tuple[float, ...]
    values: tuple[float, ...]


def constant_symbol(j: int):
    """The symbol of the ``j``-th lifted number of an :class:`InputTemplate`."""
    import sympy as sp

    return sp.Symbol(f"lgc_{j}")


def input_template(inputs, held=()) -> InputTemplate:
    """The :class:`InputTemplate` of a run's inputs (``held``: inputs the caller sets before
    each segment). The floats of each time-varying expression are numbered in the order of
    a preorder walk (equal floats share one number); the key holds the templated text, so a
    run whose inputs give the same key gives its numbers in the same order.

    Examples
    --------
    >>> from lgraph.blocks import Step
    >>> from lgraph.numerics.signals import Constant
    >>> from types import SimpleNamespace
    >>> run = SimpleNamespace(signals=[Step("s", 2.0, time=0.5), Constant(3.0)], derivative_of=())
    >>> tpl = input_template(run)
    >>> tpl.exprs[0], tpl.values, tpl.key[1], tpl.constants[1]
    (Piecewise((lgc_0, lgc_1 > t), (lgc_2, True)), (0.0, 0.5, 2.0), 'const', 3.0)
    """
    import sympy as sp

    exprs, key, constants, values = [], [], [], []
    for e in input_exprs(inputs, held):
        if e is sp.nan:
            exprs.append(None)
            key.append("held")
            constants.append(math.nan)
        elif not e.free_symbols:
            exprs.append(None)
            key.append("const")
            constants.append(float(e))
        else:
            table: dict = {}
            for a in sp.preorder_traversal(e):
                if isinstance(a, sp.Float) and a not in table:
                    table[a] = constant_symbol(len(values))
                    values.append(float(a))
            e = e.xreplace(table)
            exprs.append(e)
            key.append(sp.srepr(e))
            constants.append(math.nan)
    return InputTemplate(tuple(exprs), tuple(key), tuple(constants), tuple(values))


def input_source(template: InputTemplate) -> str:
    """The generated ``_u(t, U, C)`` that fills the time-varying inputs (and input
    derivatives) of ``template`` from the time and the lifted numbers ``C``."""
    from lgraph.equations.state_equations import t as T
    from lgraph.numerics.printer import JitPrinter

    names = {T: "t", **{constant_symbol(j): f"C[{j}]" for j in range(len(template.values))}}
    pr = JitPrinter(names)
    lines = ["def _u(t, U, C):"]
    for k, e in enumerate(template.exprs):
        if e is not None:
            lines.append(f"    U[{k}] = {pr.doprint(e)}")
    lines.append("    return 0")
    return "\n".join(lines) + "\n"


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
        _u(t, U, D[{oc}:{oc_end}])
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
            _u(t, U, D[{oc}:{oc_end}])
            st = _kern(t, Y[k], U, D[{op}:{op_end}], D[{ok}:{ok_end}], D[{ow}:{ow_end}], F)
        except Exception:
            st = -1
        for j in range({nz}):
            G[k, j] = D[{ow} + j] if st == 0 else _np.nan
        for j in range({nu}):
            UG[k, j] = U[j]
'''
