"""Large models: the right-hand side as ``A x + B u`` (scipy.sparse) plus a nonlinear remainder.

A model of thousands of states is almost all linear (a long fluid line, a shaft chain, a cable),
and printing every state equation as its own expression, differentiating it against every state
and running one common-subexpression elimination over the whole system does not scale (Python's
compiler overflows on a dense Jacobian literal or a sum of thousands of names). Here each
right-hand side and output is split once (:func:`lgraph.equations.linear.split_linear`) into

- a linear part ``A x + B u`` (``B`` covering the inputs and their derivative slots) whose
  coefficients depend on the parameters only: they are computed when the parameters are
  installed, and evaluated as scipy sparse matrix products;
- a nonlinear remainder (algebraic blocks, roots, time): generated as scalar code for the rows
  that have one, with its own cse, and differentiated only against the states it uses (the
  implicit derivatives of the blocks included).

The Jacobian is ``A`` plus the remainder's sparse Jacobian, a ``scipy.sparse.csr_array`` handed
as it is to Radau and BDF (sparse LU); LSODA (``odeint``, the default) gets it in banded form when
the band is narrow, else dense (:func:`integrator_jacobian`, used by
:func:`lgraph.numerics.integrate`). Linearisation adds the linear part (:func:`linear_matrix`)
to the remainder's derivatives. With ``backend="numba"`` the right-hand side and the sparse
Jacobian the integrators call run as compiled kernels over ``A`` and ``B`` as data plus the
remainder's numba flavour (:mod:`lgraph.numerics.jit_split`).

:func:`wanted` decides: ``compile(..., sparse=None)`` splits models of at least
:data:`THRESHOLD` states.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from lgraph.equations.linear import split_linear

__all__ = ["THRESHOLD", "Split", "integrator_jacobian", "jacobian_pattern", "linear_matrix",
           "narrow_band", "prepare", "wanted"]

log = logging.getLogger("lgraph")

#: Models with at least this many states are split by default.
THRESHOLD = 400


def wanted(n_states: int, sparse: bool | None) -> bool:
    """Whether to split: ``sparse`` if given, else ``n_states >= THRESHOLD``."""
    return bool(sparse) if sparse is not None else n_states >= THRESHOLD


@dataclass
class Split:
    """The linear/nonlinear split of a model's right-hand sides and outputs."""

    n: int
    n_u: int
    n_y: int
    lin_x: list  # (row, col, coefficient) of A
    lin_u: list  # (row, col, coefficient) of B (inputs then derivative slots)
    rows: list[int]  # rows of x' with a remainder
    remainder: list[sp.Expr]
    out_x: list
    out_u: list
    out_rows: list[int]
    out_remainder: list[sp.Expr]
    nl_vars: list[sp.Symbol]  # states the remainder (or a block it uses) depends on
    inputs: list[sp.Symbol]  # inputs then derivative slots (the layout of u)

    def describe(self) -> str:
        return (f"linear part {len(self.lin_x)} + {len(self.lin_u)} entries, nonlinear "
                f"remainder in {len(self.rows)} of {self.n} rows ({len(self.nl_vars)} states)")


def prepare(expanded, *, regularize, realify):
    """Split the expanded equations, then regularise and realify only what stays symbolic.

    Returns ``(split, shown, num)``: ``shown`` the regularised equations (the model's
    ``numeric_equations``), ``num`` the realified equations whose right-hand sides and outputs
    are the remainders only (zero where a row is linear), the ones the code is generated from.
    The linear part needs neither step (no roots, no derivatives): leaving it out keeps sympy's
    assumption system off thousands of expressions.
    """
    start = time.perf_counter()
    log.info("compiling %r (%d states) sparse: splitting off the linear part", expanded.name,
             expanded.order)
    variables = frozenset([*expanded.state_symbols, *expanded.inputs,
                           *expanded.input_derivative_symbols])
    constant = frozenset(expanded.parameters)

    def split_rows(exprs):
        coeffs, rest = [], []
        for e in exprs:
            c, r = split_linear(e, variables, constant=constant)
            coeffs.append({v: k for v, k in c.items() if k != 0})
            rest.append(regularize(r) if r != 0 else r)
        return coeffs, rest

    cx, rx = split_rows(expanded.rhs)
    cy, ry = split_rows([o.expr for o in expanded.outputs])
    # the regularised equations: every expression but the rows found linear (no remainder)
    linear = {e for e, r in zip(expanded.rhs, rx, strict=True) if r == 0}
    linear |= {o.expr for o, r in zip(expanded.outputs, ry, strict=True) if r == 0}
    shown = expanded.map(lambda e: e if e in linear else regularize(e))
    reduced = replace(shown, rhs=tuple(rx),
                      outputs=tuple(replace(o, expr=r) for o, r in zip(shown.outputs, ry,
                                                                        strict=True)))
    num, back = realify(reduced)
    rep = {v: k for k, v in back.items()}
    xs, us = list(num.state_symbols), [*num.inputs, *num.input_derivative_symbols]
    col = {back.get(v, v): j for j, v in enumerate(xs)}
    ucol = {back.get(v, v): j for j, v in enumerate(us)}

    def entries(coeffs):
        lx, lu = [], []
        for i, c in enumerate(coeffs):
            for v, k in c.items():
                (lx.append((i, col[v], k.xreplace(rep))) if v in col
                 else lu.append((i, ucol[v], k.xreplace(rep))))
        return lx, lu

    lx, lu = entries(cx)
    ox, ou = entries(cy)
    rows = [i for i, r in enumerate(num.rhs) if r != 0]
    orows = [i for i, o in enumerate(num.outputs) if o.expr != 0]
    used: set = set()
    for i in rows:
        used |= num.rhs[i].free_symbols
    for blk in num.algebraic:
        if set(blk.unknowns) & used:
            for g in blk.residuals:
                used |= g.free_symbols
    nl_vars = [x for x in xs if x in used]
    split = Split(len(xs), len(us), len(num.outputs), lx, lu, rows, [num.rhs[i] for i in rows],
                  ox, ou, orows, [num.outputs[i].expr for i in orows], nl_vars, us)
    log.info("%r: %s (%.2f s)", expanded.name, split.describe(), time.perf_counter() - start)
    return split, shown, num


def _entries_source(pr, name, entries, parameters, names, *, unpack: bool):
    """``def name(p)``: the coefficient values, in entry order."""
    lines = [f"def {name}(p):"]
    if unpack and parameters:
        lines.append("    " + ", ".join(names[s] for s in parameters) + ", = p")
    lines.append("    return [")
    lines += [f"        {_number(c) if _plain_number(c) else pr.doprint(c)},"
              for _, _, c in entries]
    lines.append("    ]")
    return lines


def _plain_number(c) -> bool:
    """A finite real number (Integer, Rational, Float): printed as ``repr(float(c))``, the
    printer's form, without its complex conversion (thousands of matrix entries)."""
    return bool((c.is_Rational or c.is_Float) and c.is_finite)


def _number(c) -> str:
    return repr(float(c))


def _ints(name, values) -> str:
    return f"{name} = _np.array([{', '.join(map(str, values))}], dtype=_np.intp)"


def emit_scalar(split: Split, mod, newton, blocks, xs, ps, jmod=None,
                k_loads: str = "") -> list[str]:
    """Add the remainder ``_nl`` and its Jacobian entries ``_nlj`` to the scalar module
    ``mod`` (before its ``_prepare``: they hoist constants); return the source lines to append
    after it: ``rhs``, ``jac`` (dense), ``_sjac`` (sparse) and a ``_prepare`` that also builds
    ``A`` and ``B`` from the parameter vector. ``jmod``: the numba module, which gets the
    numba flavour of both and the kernels (:func:`lgraph.numerics.jit_split.emit`; ``k_loads``
    its placeholder for the loads of the hoisted constants)."""
    from lgraph.numerics.symbolic import implicit_derivative

    names = mod.namer.names
    pr = mod.printer
    n = split.n
    # load only the states and inputs the remainder and its blocks use (not all n of them)
    used: set = set()
    for e in [*split.remainder, *(g for _, gs in blocks for g in gs)]:
        used |= e.free_symbols
    prologue = [f"{names[v]} = x[{i}]" for i, v in enumerate(xs) if v in used]
    prologue += [f"{names[v]} = u[{i}]" for i, v in enumerate(split.inputs) if v in used]
    mod.add_function("_nl", "t, x, u, W", prologue, newton, split.remainder, predict=True)
    dsteps, rows = implicit_derivative(blocks, split.remainder, split.nl_vars)
    vcol = [xs.index(v) for v in split.nl_vars]
    ji, jj, jexprs = [], [], []
    for r, row in zip(split.rows, rows, strict=True):
        for k, e in enumerate(row):
            if e != 0:
                ji.append(r)
                jj.append(vcol[k])
                jexprs.append(e)
    mod.add_function("_nlj", "t, x, u, W", prologue, [*newton, *dsteps], jexprs)
    if jmod is not None:
        from lgraph.numerics.jit_split import emit

        emit(jmod, split, xs, ps, newton, dsteps, jexprs, used, k_loads)
    text = ["import numpy as _np", "from scipy import sparse as _sps", "_LIN = {}"]
    text += _entries_source(pr, "_lin_x", split.lin_x, ps, names, unpack=True)
    text += _entries_source(pr, "_lin_u", split.lin_u, ps, names, unpack=True)
    text += [
        _ints("_AI", [i for i, _, _ in split.lin_x]), _ints("_AJ", [j for _, j, _ in split.lin_x]),
        _ints("_BI", [i for i, _, _ in split.lin_u]), _ints("_BJ", [j for _, j, _ in split.lin_u]),
        _ints("_NLR", split.rows), _ints("_JI", ji), _ints("_JJ", jj),
        f"_N, _NU = {n}, {split.n_u}",
        "_prepare_base = _prepare",
        "def _prepare(p):",
        "    _LIN['A'] = _sps.csr_array((_np.array(_lin_x(p), dtype=float), (_AI, _AJ)),"
        " shape=(_N, _N))",
        "    _LIN['B'] = _sps.csr_array((_np.array(_lin_u(p), dtype=float), (_BI, _BJ)),"
        " shape=(_N, _NU))",
        "    _LIN['Bu'] = (None, None)",
        "    return _prepare_base(p)",
        # B u for the last input values (one tuple, replaced whole: safe between threads);
        # inputs constant over a run cost one comparison per call instead of a product
        "def _bu(u):",
        "    key = tuple(u)",
        "    last = _LIN['Bu']",
        "    if last[0] != key:",
        "        last = (key, _LIN['B'] @ _np.asarray(u, dtype=float))",
        "        _LIN['Bu'] = last",
        "    return last[1]",
        # x, u: lists or float arrays; the remainder's scalar code gets Python floats
        "def rhs(t, x, u, W):",
        "    f = _LIN['A'] @ _np.asarray(x, dtype=float)",
        "    if _NU:",
        "        f += _bu(u)",
        "    if len(_NLR):",
        "        f[_NLR] += _nl(t, _plain(x), _plain(u), W)",
        "    if not _np.isfinite(f).all():",
        "        _nonfinite_rhs(t, _plain(x), _plain(u), f.tolist(), W)",
        "    return f",
        "def _sjac(t, x, u, W):",
        "    if len(_JI):",
        "        J = _LIN['A'] + _sps.csr_array((_np.array(_nlj(t, _plain(x), _plain(u), W),"
        " dtype=float), (_JI, _JJ)), shape=(_N, _N))",
        "    else:",
        "        J = _LIN['A'].copy()",
        "    if not _np.isfinite(J.data).all():",
        "        _nonfinite_jac(t, _plain(x), _plain(u), J.toarray().ravel().tolist(), W)",
        "    return J",
        "def jac(t, x, u, W):",
        "    return _sjac(t, x, u, W).toarray()",
        "def _plain(v):",
        "    return v.tolist() if isinstance(v, _np.ndarray) else v",
        "",
    ]
    log.debug("sparse linear split of %d states: %s", n, split.describe())
    return text


def emit_vector(split: Split, vmod, vprologue, ps) -> None:
    """Add ``outputs(t, x, u, z)`` (arrays over a time grid: ``x`` is ``(n_x, n_t)``) to the
    vector module: ``C x + D u`` plus the nonlinear rows. The matrices are built from the
    parameter values installed in the module (one call per simulation)."""
    names = vmod.namer.names
    pr = vmod.printer
    vmod.add_function("_nlout", "t, x, u, z", vprologue, [], split.out_remainder)
    text = ["import numpy as _np", "from scipy import sparse as _sps"]
    text += _entries_source(pr, "_lin_cx", split.out_x, ps, names, unpack=False)
    text += _entries_source(pr, "_lin_cu", split.out_u, ps, names, unpack=False)
    text += [
        _ints("_CI", [i for i, _, _ in split.out_x]), _ints("_CJ", [j for _, j, _ in split.out_x]),
        _ints("_DI", [i for i, _, _ in split.out_u]), _ints("_DJ", [j for _, j, _ in split.out_u]),
        f"_NLO = {split.out_rows!r}",
        f"_N, _NU, _NY = {split.n}, {split.n_u}, {split.n_y}",
        "def outputs(t, x, u, z):",
        "    x = _np.asarray(x, dtype=float).reshape(_N, -1)",
        "    C = _sps.csr_array((_np.array(_lin_cx(None), dtype=float), (_CI, _CJ)),"
        " shape=(_NY, _N))",
        "    y = C @ x",
        "    if _NU:",
        "        D = _sps.csr_array((_np.array(_lin_cu(None), dtype=float), (_DI, _DJ)),"
        " shape=(_NY, _NU))",
        "        y = y + D @ _np.asarray(u, dtype=float).reshape(_NU, -1)",
        "    y = [row for row in y]",
        "    for i, v in zip(_NLO, _nlout(t, x, u, z)):",
        "        y[i] = y[i] + v",
        "    return y",
        "",
    ]
    vmod.lines += text


def integrator_jacobian(jac, kind: str, band: tuple[int, int] | None = None):
    """The Jacobian callable (and options) an integrator gets from ``jac(t, y)``, which may
    return a dense array or a ``scipy.sparse`` matrix (a split model's).

    ``kind``: ``"sparse"`` (Radau, BDF: a sparse matrix as it is), ``"odeint"`` (LSODA
    through odeint: banded with ``ml``/``mu`` when ``band`` is given and narrow, else dense)
    or ``"dense"`` (LSODA through solve_ivp). Returns ``(jac, options)``.
    """
    if jac is None or kind == "sparse":
        return jac, {}
    from scipy import sparse as sps  # here, not at the top: importing lgraph.numerics stays light

    if kind == "odeint" and band is not None:
        ml, mu = band
        log.debug("odeint gets a banded Jacobian (ml=%d, mu=%d)", ml, mu)

        def banded(t, y):
            J = jac(t, y)
            J = J.tocoo() if sps.issparse(J) else sps.coo_array(np.asarray(J))
            out = np.zeros((ml + mu + 1, J.shape[1]))
            np.add.at(out, (J.row - J.col + mu, J.col), J.data)
            return out

        return banded, {"ml": ml, "mu": mu}

    def dense(t, y):
        J = jac(t, y)
        return J.toarray() if sps.issparse(J) else J

    return dense, {}


def narrow_band(rows, cols, n: int) -> tuple[int, int] | None:
    """``(ml, mu)`` of a sparsity pattern (entry rows and columns) when the band is narrow
    enough for a banded LU to pay (at most ``max(4, n // 8)`` diagonals), else ``None``."""
    i, j = np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)
    ml = int(max(0, (i - j).max())) if len(i) else 0
    mu = int(max(0, (j - i).max())) if len(i) else 0
    return (ml, mu) if ml + mu + 1 <= max(4, n // 8) else None


def jacobian_pattern(ns) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the Jacobian entries of a split model (its scalar namespace ``ns``):
    those of ``A`` and of the remainder (entries may repeat)."""
    return (np.concatenate([ns["_AI"], ns["_JI"]]), np.concatenate([ns["_AJ"], ns["_JJ"]]))


def linear_matrix(split: Split, ns, vns, p) -> np.ndarray:
    """``[[A, B], [C, D]]`` dense (rows ``x'`` then outputs, columns ``x`` then ``u``) at the
    parameter vector ``p`` (installed in the vector namespace ``vns`` too): what the
    linearisation of a split model adds to the remainder's derivatives."""
    n = split.n
    M = np.zeros((n + split.n_y, n + split.n_u))
    np.add.at(M, (ns["_AI"], ns["_AJ"]), np.array(ns["_lin_x"](p), dtype=float))
    np.add.at(M, (ns["_BI"], n + ns["_BJ"]), np.array(ns["_lin_u"](p), dtype=float))
    np.add.at(M, (n + vns["_CI"], vns["_CJ"]), np.array(vns["_lin_cx"](None), dtype=float))
    np.add.at(M, (n + vns["_DI"], n + vns["_DJ"]), np.array(vns["_lin_cu"](None), dtype=float))
    return M
