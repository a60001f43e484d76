"""The numba flavour of a split model (``compile(..., sparse=True, backend="numba")``).

A split model's right-hand side is ``A x + B u`` plus a nonlinear remainder in the rows that
have one (:mod:`lgraph.numerics.linear_split`). Its numba flavour keeps that structure:

- the matrices are data, not code: ``A`` (in CSR) and ``B`` (an entry list sorted by row
  then column) are arrays that one fixed compiled kernel multiplies with ``x`` and ``u``
  (summing as scipy's ``A @ x + B @ u`` does). Their pattern is computed once per compiled
  equations, their values once per parameter vector
  (:meth:`NumericModel.with_parameters <lgraph.numerics.NumericModel.with_parameters>`,
  :meth:`~lgraph.numerics.NumericModel.new_run` with parameters), so the generated code does
  not grow with the number of states and numba compiles it in a time independent of it;
- the remainder ``_nl`` and its Jacobian entries ``_nlj`` are the numba flavour of
  :mod:`lgraph.numerics.codegen` (parameters, hoisted constants and warm starts in arrays,
  results into an array, a status where the Python code would call a fallback solver or
  report a non-finite value), loading only the states, inputs, parameters and constants they
  use;
- the Jacobian's pattern is the union of those of ``A`` and of the remainder's entries,
  computed once: the kernel copies ``A``'s values into a data array of that pattern, adds the
  remainder's entries at precomputed positions, and the integrators get it as a
  ``scipy.sparse.csr_array`` over the precomputed ``indptr``/``indices`` (no sparse
  summation per call; odeint's banded and solve_ivp's dense LSODA forms are made from it by
  :func:`~lgraph.numerics.linear_split.integrator_jacobian`).

The compiled functions are

- ``rhs(t, x, u, P, K, W, F, Ap, Aj, Ax, BIJ, Bx, NLR) -> status``: ``F = A x + B u`` (``A``
  in CSR: ``Ap``, ``Aj``, ``Ax``; ``BIJ`` the rows and columns of ``B``'s entries, shape
  ``(2, nnz)``, ``Bx`` their values) plus the remainder in the rows ``NLR``;
- ``jac(t, x, u, P, K, W, D, base, pos) -> status``: ``D`` the Jacobian's data array, from
  ``base`` (``A`` in the union pattern) and the remainder's entries at ``pos``.

A nonzero status hands that one call to the generated Python code, as for an unsplit model
(:mod:`lgraph.numerics.jit`): it runs the bracketing fallback or raises the usual
:class:`~lgraph.numerics.errors.NonFiniteError`, so results and messages are those of the
Python backend. Both are compiled and cached on disk like an unsplit model's
(:func:`lgraph.numerics.jit.jit_rhs`, same cache folder and permissions).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from scipy import sparse as sps

from lgraph.numerics.run import MATH_ERRORS

__all__ = ["Installed", "Pattern", "emit", "installed", "ode_functions", "pattern",
           "prune_loads", "signature"]

#: The fixed kernels of the numba flavour (after the generated ``_nl`` and ``_nlj``).
KERNELS = '''
from numba.extending import register_jitable as _jitable
import numpy as _np

_nl = _jitable(_nl)
_nlj = _jitable(_nlj)


def rhs(t, x, u, P, K, W, F, Ap, Aj, Ax, BIJ, Bx, NLR):
    # A x row by row (CSR), then B u with each row's sum apart (as scipy's A @ x + B @ u),
    # then the remainder in the rows NLR; indices unsigned (no negative-index fix-up)
    n = F.shape[0]
    for i in range(n):
        acc = 0.0
        for q in range(Ap[i], Ap[i + 1]):
            acc += Ax[q] * x[Aj[q]]
        F[i] = acc
    nb = Bx.shape[0]
    q = 0
    while q < nb:
        r = BIJ[0, q]
        bu = 0.0
        while q < nb and BIJ[0, q] == r:
            bu += Bx[q] * u[BIJ[1, q]]
            q += 1
        F[r] += bu
    m = NLR.shape[0]
    if m:
        G = _np.empty(m)
        s = _nl(t, x, u, P, K, W, G)
        if s:
            return s
        for k in range(m):
            F[NLR[k]] += G[k]
    return _nonfinite(F)


@_jitable
def _nonfinite(v):
    # -1 if an entry is NaN or infinite (all exponent bits set), else 0: an integer max over
    # the bit patterns, which LLVM vectorises (a float comparison loop costs 5x more)
    bits = v.view(_np.uint64)
    top = _np.uint64(0x7FF0000000000000)
    e = _np.uint64(0)
    for i in range(bits.shape[0]):
        e = max(e, bits[i] & top)
    return -1 if e == top else 0


def jac(t, x, u, P, K, W, D, base, pos):
    # A's values in the union pattern, plus the remainder's entries at their positions
    for q in range(D.shape[0]):
        D[q] = base[q]
    m = pos.shape[0]
    if m:
        G = _np.empty(m)
        s = _nlj(t, x, u, P, K, W, G)
        if s:
            return s
        for k in range(m):
            D[pos[k]] += G[k]
    return _nonfinite(D)
'''


def emit(jmod, split, xs, ps, newton, dsteps, jexprs, used, k_loads: str) -> None:
    """Add the numba flavour of the remainder (``_nl``), of its Jacobian entries (``_nlj``)
    and the kernels to the numba module ``jmod``. ``used``: the symbols the remainder and its
    blocks read; ``k_loads``: the placeholder line replaced by the hoisted constants' loads
    (pruned to the used ones afterwards: :func:`prune_loads`)."""
    names = jmod.namer.names
    pro = [f"{names[v]} = x[{i}]" for i, v in enumerate(xs) if v in used]
    pro += [f"{names[v]} = u[{i}]" for i, v in enumerate(split.inputs) if v in used]
    pro += [f"{names[p]} = P[{i}]" for i, p in enumerate(ps)]
    pro.append(k_loads)
    # as the Python flavour: the remainder extrapolates the warm starts along a trajectory,
    # its Jacobian starts from the last solution
    jmod.add_function("_nl", "t, x, u, P, K, W, F", pro, newton, split.remainder,
                      finite_check="_", predict=True)
    jmod.add_function("_nlj", "t, x, u, P, K, W, F", pro, [*newton, *dsteps], jexprs,
                      finite_check="_")
    jmod.lines += KERNELS.splitlines()


_LOAD = re.compile(r"^    ([A-Za-z_]\w*) = [PKxu]\[\d+\]$")
_IDENT = re.compile(r"[A-Za-z_]\w*")


def prune_loads(source: str) -> str:
    """Drop the prologue loads (``name = P[i]``, ``K[i]``, ``x[i]``, ``u[i]``) that a
    function of ``source`` does not read: a model of thousands of parameters must not give
    every compiled function thousands of dead lines."""
    out: list[str] = []
    func: list[str] = []

    def flush() -> None:
        if not func:
            return
        loads = {i: m.group(1) for i, line in enumerate(func) if (m := _LOAD.match(line))}
        read = set()
        for i, line in enumerate(func):
            if i not in loads:
                read.update(_IDENT.findall(line))
        out.extend(line for i, line in enumerate(func) if i not in loads or loads[i] in read)
        func.clear()

    for line in source.splitlines():
        if line.startswith("def "):
            flush()
            func.append(line)
        elif func and (line.startswith(" ") or not line.strip()):
            func.append(line)
        else:
            flush()
            out.append(line)
    flush()
    return "\n".join(out) + "\n"


def signature(numba, which: str):
    """The numba signature of the split flavour's ``rhs`` or ``jac`` (states and inputs may
    be strided, as scipy's numerical Jacobian passes them)."""
    any_ = numba.float64[:]
    vec = numba.float64[::1]
    ind = numba.uintp[::1]  # unsigned: numba then skips the negative-index fix-up
    if which == "jac":
        return numba.int64(numba.float64, any_, any_, vec, vec, vec, vec, vec, ind)
    ij = numba.uintp[:, ::1]
    return numba.int64(numba.float64, any_, any_, vec, vec, vec, vec, ind, ind, vec, ij, vec,
                       ind)


@dataclass(frozen=True)
class Pattern:
    """The structure of a split model's matrices, once per compiled equations: ``A`` in CSR,
    ``B`` as a sorted entry list (row, column; each position once), the Jacobian's union
    pattern in CSR, and where each coefficient goes. The kernels' index arrays are unsigned."""

    Ap: np.ndarray  # A in CSR: row pointers, columns
    Aj: np.ndarray
    a_pos: np.ndarray  # the position of each coefficient of A (linear_split order) in them
    BIJ: np.ndarray  # (2, nnz) rows and columns of B, ascending
    b_pos: np.ndarray
    NLR: np.ndarray  # rows with a remainder
    Jp: np.ndarray  # the Jacobian's union pattern in CSR (scipy's signed indices)
    Jj: np.ndarray
    ja_pos: np.ndarray  # where each coefficient of A goes in the Jacobian's data
    nl_pos: np.ndarray  # where each remainder entry goes in it


def _entries(rows, cols, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ij, pos)``: the distinct positions of the entries ``(rows, cols)``, sorted by row
    then column, as a ``(2, k)`` array, and the index in it of every entry."""
    key = np.asarray(rows, dtype=np.int64) * width + np.asarray(cols, dtype=np.int64)
    uniq, pos = np.unique(key, return_inverse=True)
    ij = np.ascontiguousarray(np.stack([uniq // width, uniq % width]).astype(np.intp))
    return ij, pos.astype(np.intp).ravel()


def _indptr(rows, n: int) -> np.ndarray:
    out = np.zeros(n + 1, dtype=np.intp)
    np.cumsum(np.bincount(rows, minlength=n), out=out[1:])
    return out


def pattern(spec, ns) -> Pattern:
    """The :class:`Pattern` of a split model's spec (``ns``: its scalar namespace, which
    holds the entry rows and columns), computed once and kept in ``spec.cache``."""
    hit = spec.cache.get("split pattern")
    if hit is not None:
        return hit
    n, n_u = ns["_N"], ns["_NU"]
    AI, AJ, BI, BJ, JI, JJ = (ns[k] for k in ("_AI", "_AJ", "_BI", "_BJ", "_JI", "_JJ"))
    AIJ, a_pos = _entries(AI, AJ, max(n, 1))
    BIJ, b_pos = _entries(BI, BJ, max(n_u, 1))
    JIJ, j_pos = _entries(np.concatenate([AI, JI]), np.concatenate([AJ, JJ]), max(n, 1))

    def unsigned(a):
        return np.ascontiguousarray(a, dtype=np.uintp)

    def frozen(a):  # every Jacobian shares these: an in-place edit of one must not spread
        a = np.ascontiguousarray(a)
        a.setflags(write=False)
        return a

    pat = Pattern(unsigned(_indptr(AIJ[0], n)), unsigned(AIJ[1]), a_pos, unsigned(BIJ),
                  b_pos, unsigned(ns["_NLR"]), frozen(_indptr(JIJ[0], n)), frozen(JIJ[1]),
                  j_pos[:len(AI)], unsigned(j_pos[len(AI):]))
    return spec.cache.setdefault("split pattern", pat)


@dataclass(frozen=True)
class Installed:
    """A split model's matrices at one parameter vector, as the kernels take them."""

    pattern: Pattern
    Ax: np.ndarray  # A's values (CSR data)
    Bx: np.ndarray
    base: np.ndarray  # A in the Jacobian's union pattern


def installed(spec, ns, p) -> Installed:
    """The :class:`Installed` arrays of the model with parameter vector ``p`` (``ns``: its
    scalar namespace, whose ``_lin_x`` and ``_lin_u`` give the coefficients)."""
    pat = pattern(spec, ns)
    ax = np.array(ns["_lin_x"](p), dtype=float)
    bu = np.array(ns["_lin_u"](p), dtype=float)

    def place(pos, values, size):
        return np.bincount(pos, weights=values, minlength=size).astype(float)

    return Installed(pat, place(pat.a_pos, ax, len(pat.Aj)),
                     place(pat.b_pos, bu, pat.BIJ.shape[1]), place(pat.ja_pos, ax, len(pat.Jj)))


def ode_functions(model, inst: Installed, rhs_k, jac_k, W, U, vec, recorder, reuse: bool,
                  python_rhs, python_jac):
    """``(fun(t, y), jac(t, y))`` of a split model with the matrices ``inst`` on the
    compiled kernels ``rhs_k`` and ``jac_k`` (``None``: the Python Jacobian), for a run with
    warm starts ``W`` (a float array); ``U`` the constant input vector or ``None`` (then
    ``vec(t)``); a nonzero status hands the call to ``python_rhs`` / ``python_jac`` (the
    run's Python functions, which raise the usual errors). ``reuse``: ``fun`` returns the
    same array at every call."""
    pat = inst.pattern
    P = np.asarray(model.parameter_vector, dtype=float)
    K = np.asarray(model.derived_constants, dtype=float)
    n = model.n_states
    Ap, Aj, Ax, BIJ, Bx, NLR = pat.Ap, pat.Aj, inst.Ax, pat.BIJ, inst.Bx, pat.NLR
    Uc = None if U is None else np.asarray(U, dtype=float)
    out = np.empty(n) if reuse else None
    rec = recorder

    def fun(t, y):
        F = np.empty(n) if out is None else out
        u = Uc if Uc is not None else np.asarray(vec(t), dtype=float)
        try:
            status = rhs_k(t, y, u, P, K, W, F, Ap, Aj, Ax, BIJ, Bx, NLR)
        except MATH_ERRORS:  # a domain or range error where Python raises too
            status = -1
        if status:  # a fallback solve, a non-finite value or an error: Python's turn
            F = python_rhs(t, y)
        if rec is not None and t >= rec.next:
            rec.take(t)
        return F

    if jac_k is None:
        return fun, python_jac
    base, pos, Jj, Jp, nnz = inst.base, pat.nl_pos, pat.Jj, pat.Jp, len(pat.Jj)

    def jac(t, y):
        D = np.empty(nnz)
        u = Uc if Uc is not None else np.asarray(vec(t), dtype=float)
        try:
            status = jac_k(t, y, u, P, K, W, D, base, pos)
        except MATH_ERRORS:
            status = -1
        if status:
            return python_jac(t, y)
        # its own index arrays, as the Python backend's: a caller may edit it in place
        # (eliminate_zeros, sort_indices); a copy is cheap beside the solvers' factorisation
        return sps.csr_array((D, Jj.copy(), Jp.copy()), shape=(n, n))

    return fun, jac
