"""Generate one Python source module of scalar functions from symbolic model pieces.

A generated function is a straight-line program of *stages*: the prologue unpacks time, states
and inputs into locals; each algebraic block is a Newton loop (warm-started from the block's last
solution, kept in the warm-start vector ``W`` that each such function takes as its last
argument: a run owns its warm starts, the module holds no state); assignment stages
introduce derived quantities (implicit-function derivatives ``dz/dx``); the epilogue returns
the requested expressions.
Common subexpressions are eliminated over the whole function at once and every temporary is
emitted at the earliest stage where its operands exist (inside a Newton loop only when it
depends on that loop's unknowns). Subexpressions that depend on parameters alone are hoisted out
of every function into constants computed once per parameter vector (``_prepare``), so changing
a parameter value never regenerates or recompiles code.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import sympy as sp

from lgraph.numerics.printer import JitPrinter, ScalarPrinter, VectorPrinter
from lgraph.numerics.warmcode import WarmLayout, WarmText, two_root_start

__all__ = ["Assign", "CodeModule", "Hoister", "LinSolve", "Namer", "Newton", "WarmLayout",
           "explicit_solution"]

#: Newton stops when a step is below RTOL*|z| or a residual below RRES*(sum of its |terms|).
RTOL = 1e-11
RRES = 1e-12
#: Newton iterations before the fallback (bracketing for scalar blocks, damped Newton else).
MAXIT = 20


@dataclass
class Newton:
    """Solve block ``index``: ``residuals(unknowns) = 0`` with Jacobian ``jacobian``."""

    index: int
    unknowns: list[sp.Symbol]
    residuals: list[sp.Expr]
    jacobian: list[list[sp.Expr]]
    scales: list[sp.Expr]
    earlier: list[sp.Symbol]  # unknowns of earlier blocks (passed to the fallback)
    #: ``[c0, a1, s1, b1, a2, s2, b2]`` of a two-root scalar block (see ``roots.py``): the
    #: iteration starts from the closed-form root.
    closed: list[sp.Expr] | None = None
    #: The unknown's value, for a one-unknown block explicit in it (:func:`explicit_solution`):
    #: assigned, no iteration (a named intermediate lowered to a block is one).
    solution: sp.Expr | None = None

    def exprs(self) -> list[sp.Expr]:
        if self.solution is not None:
            return [self.solution]
        return [*self.residual_exprs(), *(self.closed or ())]

    def residual_exprs(self) -> list[sp.Expr]:
        """Residuals, their Jacobian (row-major) and the residuals' scales."""
        return [*self.residuals, *(e for row in self.jacobian for e in row), *self.scales]

    def targets(self) -> list[sp.Symbol]:
        return list(self.unknowns)


def explicit_solution(residual: sp.Expr, unknown: sp.Symbol, slope: sp.Expr) -> sp.Expr | None:
    """``z`` from ``residual = slope*z + rest = 0`` when ``slope = d residual/dz`` is a nonzero
    number and ``rest`` is free of ``z`` (one Newton step would be exact), else None."""
    if not (slope.is_Number and slope != 0):
        return None
    value = -(residual - slope * unknown) / slope
    return None if value.has(unknown) else value


@dataclass
class Assign:
    """``targets[i] = exprs[i]``."""

    targets: list[sp.Symbol]
    exprs_: list[sp.Expr]

    def exprs(self) -> list[sp.Expr]:
        return list(self.exprs_)


@dataclass
class LinSolve:
    """``targets`` (n x m, row-major) = ``J^-1 M`` for a small dense ``J`` (n x n)."""

    targets: list[list[sp.Symbol]]
    J: list[list[sp.Expr]]
    M: list[list[sp.Expr]]

    def exprs(self) -> list[sp.Expr]:
        return [e for row in self.J for e in row] + [e for row in self.M for e in row]

    def flat_targets(self) -> list[sp.Symbol]:
        return [s for row in self.targets for s in row]


Step = Newton | Assign | LinSolve


class Namer:
    """Give every symbol a unique, readable Python identifier."""

    def __init__(self, reserved: Iterable[str] = ()):
        self.names: dict[sp.Symbol, str] = {}
        self.used: set[str] = set(reserved)

    def add(self, sym: sp.Symbol, prefix: str, name: str | None = None) -> str:
        if sym in self.names:
            return self.names[sym]
        base = re.sub(r"\W", "_", name if name is not None else sym.name)
        ident = f"{prefix}{base}"
        k = 1
        while ident in self.used or not ident.isidentifier():
            ident = f"{prefix}{base}_{k}"
            k += 1
        self.used.add(ident)
        self.names[sym] = ident
        return ident


class Hoister:
    """Replace subexpressions that depend on parameters alone by constants ``_k<n>``."""

    def __init__(self, parameters: Iterable[sp.Symbol], namer: Namer):
        self.parameters = set(parameters)
        self.namer = namer
        self.constants: list[tuple[sp.Symbol, sp.Expr]] = []
        self._memo: dict[sp.Expr, sp.Symbol] = {}
        self._cache: dict[sp.Expr, sp.Expr] = {}

    def _const(self, e: sp.Expr) -> sp.Symbol:
        s = self._memo.get(e)
        if s is None:
            s = sp.Dummy(f"k{len(self.constants)}")
            self.namer.add(s, "_k", str(len(self.constants)))
            self.constants.append((s, e))
            self._memo[e] = s
        return s

    def __call__(self, e):
        if not isinstance(e, sp.Basic) or e.is_Atom:
            return e
        hit = self._cache.get(e)
        if hit is not None:
            return hit
        out = self._hoist(e)
        self._cache[e] = out
        return out

    def _param_only(self, e) -> bool:
        fs = e.free_symbols
        return bool(fs) and fs <= self.parameters and not e.is_Relational and e.is_Atom is False

    def _hoist(self, e):
        if isinstance(e, sp.Expr) and self._param_only(e):
            return self._const(e)
        if e.is_Add or e.is_Mul:
            fixed, rest = [], []
            for a in e.args:
                fs = a.free_symbols
                (fixed if (fs <= self.parameters) else rest).append(a)
            if len(fixed) >= 2 or (fixed and not fixed[0].is_Atom):
                grouped = e.func(*fixed)
                fixed = [self._const(grouped)] if grouped.free_symbols else [grouped]
            return e.func(*fixed, *(self(a) for a in rest))
        if not e.args:
            return e
        return e.func(*(self(a) for a in e.args))


@dataclass
class CodeModule:
    """Source text of the generated module, built function by function."""

    namer: Namer
    hoister: Hoister
    vector: bool = False
    lines: list[str] = field(default_factory=list)
    #: where the warm starts are in ``W`` (needed by functions that solve blocks)
    layout: WarmLayout | None = None
    #: the numba flavour: parameters and constants in arrays, status codes, no exceptions
    jit: bool = False
    #: ``cse`` results by the expressions they were computed for, shared between the modules
    #: of one compile (the numba flavour repeats the Python module's right-hand side and
    #: Jacobian; the temporaries are registered with the shared namer once)
    cse_memo: dict = field(default_factory=dict)

    @property
    def printer(self) -> ScalarPrinter:
        if self.jit:
            return JitPrinter(self.namer.names)
        cls = VectorPrinter if self.vector else ScalarPrinter
        return cls(self.namer.names)

    def source(self) -> str:
        return "\n".join(self.lines) + "\n"

    # ------------------------------------------------------------------ prepare
    def add_prepare(self, parameters: Sequence[sp.Symbol], name: str = "_prepare") -> None:
        """``name(p)``: the hoisted constants from the parameter vector ``p``."""
        names = self.namer.names
        lines = [f"def {name}(p):"]
        if parameters:
            lines.append("    " + ", ".join(names[s] for s in parameters) + ", = p")
        syms = [s for s, _ in self.hoister.constants]
        exprs = [e for _, e in self.hoister.constants]
        if exprs:
            reps, red = sp.cse(exprs, symbols=_temps(self.namer, "_q"), order="none")
            pr = self.printer
            for s, e in reps:
                lines.append(f"    {names[s]} = {pr.doprint(e)}")
            for s, e in zip(syms, red, strict=True):
                lines.append(f"    {names[s]} = {pr.doprint(e)}")
        lines.append("    return [" + ", ".join(names[s] for s in syms) + "]")
        self.lines += [*lines, ""]

    # ---------------------------------------------------------------- functions
    def add_function(
        self,
        name: str,
        args: str,
        prologue: list[str],
        steps: Sequence[Step],
        final: list[sp.Expr],
        *,
        shape: tuple[int, ...] | None = None,
        finite_check: str | None = None,
        predict: bool = False,
    ) -> None:
        """Emit ``def name(args)``: prologue lines, the stages, ``return final``.

        ``shape`` (rows, cols) returns a nested list; ``finite_check`` names a helper called as
        ``helper(t, x, u, values, W)`` when a returned value is NaN or infinite. ``predict``: the
        Newton loops start from the last solution extrapolated linearly in time (for functions
        an integrator calls along a trajectory); otherwise from the last solution, and the
        extrapolation is switched off for the next call.
        """
        h = self.hoister
        for st in steps:
            for sym in _step_targets(st):
                if sym not in self.namer.names:
                    self.namer.add(sym, "_d")
        steps = [_hoist_step(s, h) for s in steps]
        final = [h(e) for e in final]
        names = self.namer.names
        pr = self.printer

        # ---- one cse over every expression of the function
        groups: list[list[sp.Expr]] = [s.exprs() for s in steps] + [final]
        flat = [e for g in groups for e in g]
        nonzero = [i for i, e in enumerate(flat) if not (e.is_Number or e.is_Atom)]
        key = tuple(flat[i] for i in nonzero)
        if key not in self.cse_memo:
            self.cse_memo[key] = sp.cse(list(key), symbols=_temps(self.namer, "_t"),
                                        order="none")
        reps, red = self.cse_memo[key]
        flat = list(flat)
        for i, e in zip(nonzero, red, strict=True):
            flat[i] = e
        it = iter(flat)
        groups = [[next(it) for _ in g] for g in groups]

        # ---- levels: 0 prologue, k+1 the targets of step k; temps take the max of operands
        level: dict[sp.Symbol, int] = {}
        for k, s in enumerate(steps):
            for sym in _step_targets(s):
                level[sym] = k + 1
        temp_deps: dict[sp.Symbol, set[sp.Symbol]] = {}
        temp_level: dict[sp.Symbol, int] = {}
        for s, e in reps:
            fs = e.free_symbols
            temp_deps[s] = {f for f in fs if f in temp_deps}
            temp_level[s] = max(
                [temp_level[f] if f in temp_level else level.get(f, 0) for f in fs] or [0]
            )
        order = [s for s, _ in reps]
        rep_of = dict(reps)
        closure_memo: dict[sp.Symbol, frozenset] = {}

        def closure(exprs: Iterable[sp.Expr]) -> set[sp.Symbol]:
            out: set[sp.Symbol] = set()
            for e in exprs:
                for f in getattr(e, "free_symbols", ()):
                    if f in temp_deps:
                        out |= _closure_one(f, temp_deps, closure_memo)
            return out

        needed_after: list[set[sp.Symbol]] = [set() for _ in steps]
        acc = closure(groups[-1])
        for k in range(len(steps) - 1, -1, -1):
            needed_after[k] = set(acc)
            acc |= closure(groups[k])

        body: list[str] = [f"def {name}({args}):", *("    " + p for p in prologue)]

        def emit(temps: Iterable[sp.Symbol], indent: str) -> None:
            wanted = set(temps)
            for s in order:
                if s in wanted:
                    body.append(f"{indent}{names[s]} = {pr.doprint(rep_of[s])}")

        emit([s for s in order if temp_level[s] == 0], "    ")
        for k, (step, exprs) in enumerate(zip(steps, groups, strict=False)):
            mine = [s for s in order if temp_level[s] == k + 1]
            if isinstance(step, Newton) and step.solution is not None:
                z = names[step.unknowns[0]]
                body.append(f"    {z} = {pr.doprint(exprs[0])}")
                body += [f"    {line}" for line in WarmText(step.index, 1, self.layout).store([z])]
                emit(mine, "    ")
            elif isinstance(step, Newton):
                nu = len(step.unknowns)
                res_part = exprs[:nu] + exprs[nu + nu * nu:]
                inner_r = [s for s in closure(res_part) if temp_level[s] == k + 1]
                rset = set(inner_r)
                inner_d = [s for s in closure(exprs) if temp_level[s] == k + 1 and s not in rset]
                if nu > 1:  # full Newton: everything every iteration
                    inner_r, inner_d = inner_r + inner_d, []
                    rset = set(inner_r)
                later = [s for s in mine if s in needed_after[k]]
                redo = [s for s in later if s in rset]
                self._newton(body, step, exprs, inner_r, inner_d, redo, emit, predict)
                emit([s for s in later if s not in rset], "    ")
            elif isinstance(step, Assign):
                for sym, e in zip(step.targets, exprs, strict=True):
                    body.append(f"    {names[sym]} = {pr.doprint(e)}")
                emit(mine, "    ")
            else:
                n = len(step.J)
                jj = [exprs[i * n : (i + 1) * n] for i in range(n)]
                m = len(step.targets[0])
                mm = [exprs[n * n + i * m : n * n + (i + 1) * m] for i in range(n)]
                flat_t = [names[s] for s in step.flat_targets()]
                call = f"_lsolve_m({_nested(pr, jj)}, {_nested(pr, mm)})"
                if self.jit:  # an array: indexed (a singular block gives NaN, status -1)
                    body.append(f"    _m = {call}")
                    body += [f"    {tg} = _m[{i}]" for i, tg in enumerate(flat_t)]
                else:
                    body.append(f"    {', '.join(flat_t)}, = {call}")
                emit(mine, "    ")

        fin = groups[-1]
        if self.jit:  # numba flavour: results into F (a vector, or rows x cols), status
            if shape is None:
                slots = [(f"_f{i}", f"F[{i}]", e) for i, e in enumerate(fin)]
            else:
                rows, cols = shape
                slots = [(f"_j{i}_{j}", f"F[{i}, {j}]", fin[i * cols + j])
                         for i in range(rows) for j in range(cols)]
                body.append("    F[:, :] = 0.0")
                slots = [s_ for s_ in slots if not s_[2].is_zero]
            tmp = [t_ for t_, _, _ in slots]
            body += [f"    {t_} = {pr.doprint(e)}" for t_, _, e in slots]
            if finite_check:
                body.append(f"    _c = {' + '.join(tmp) if tmp else '0.0'}")
                body.append("    if _c - _c != 0.0:")
                body.append("        return -1")
            body += [f"    {dst} = {t_}" for t_, dst, _ in slots]
            body.append("    return 0")
            self.lines += [*body, ""]
            return
        if shape is None:
            vals = [pr.doprint(e) for e in fin]
            if finite_check:
                tmp = [f"_f{i}" for i in range(len(vals))]
                for tname, v in zip(tmp, vals, strict=True):
                    body.append(f"    {tname} = {v}")
                check = " + ".join(tmp) if tmp else "0.0"
                body.append(f"    _c = {check}")
                body.append("    if _c - _c != 0.0:")
                body.append(f"        {finite_check}(t, x, u, [{', '.join(tmp)}], W)")
                vals = tmp
            body.append(f"    return [{', '.join(vals)}]")
        else:
            rows, cols = shape
            mat = [fin[i * cols : (i + 1) * cols] for i in range(rows)]
            if finite_check:
                nz = [
                    f"_j{i}_{j}"
                    for i in range(rows)
                    for j in range(cols)
                    if not mat[i][j].is_zero
                ]
                txt = [[pr.doprint(e) if not e.is_zero else "0.0" for e in r] for r in mat]
                for i in range(rows):
                    for j in range(cols):
                        if not mat[i][j].is_zero:
                            body.append(f"    _j{i}_{j} = {txt[i][j]}")
                            txt[i][j] = f"_j{i}_{j}"
                body.append(f"    _c = {' + '.join(nz) if nz else '0.0'}")
                body.append("    if _c - _c != 0.0:")
                body.append(f"        {finite_check}(t, x, u, [{', '.join(nz)}], W)")
                body.append("    return [" + ", ".join("[" + ", ".join(r) + "]" for r in txt) + "]")
            else:
                body.append(f"    return {_nested(pr, mat)}")
        self.lines += [*body, ""]

    def _newton(self, body, step: Newton, exprs, inner, inner_d, redo, emit,
                predict: bool) -> None:
        """Newton loop that always ends with an evaluation at the accepted iterate, so the
        temporaries computed in the loop are valid after it (``redo``: those needed later,
        recomputed only after a fallback). Scalar blocks refresh the derivative on even
        iterations only (Newton-chord: from a warm start the second step reuses the first
        derivative, which is as good as exact there; ``inner_d``: its temporaries).

        Warm start (in ``W``, layout :class:`WarmLayout`): ``z`` is the block's last solution,
        found at time ``zt``; ``zs`` the slope between its last two solutions at distinct times
        and ``zh`` four times their spacing. With ``predict`` the start is ``z + zs (t - zt)``
        when ``t`` is new and within ``zh`` of ``zt`` (an integrator's next step), else ``z``.
        A two-root block starts from its closed-form root instead. Both flavours read and
        write the same ``W``; where the Python code calls the fallback solver the ``numba``
        flavour returns the status ``b + 1``."""
        names = self.namer.names
        pr = self.printer
        n = len(step.unknowns)
        zs = [names[z] for z in step.unknowns]
        res = exprs[:n]
        jac = [exprs[n + i * n : n + (i + 1) * n] for i in range(n)]
        scales = exprs[n + n * n : n + n * n + n]
        closed = exprs[n + n * n + n :]
        b = step.index
        w = WarmText(b, n, self.layout)
        i8, i12 = " " * 8, " " * 12
        body += [f"    {line}" for line in w.load(zs)]
        if predict:
            body.append(f"    _zdt = t - {w.zt}")
            if not closed:
                body.append(f"    if 0.0 < abs(_zdt) <= {w.zh}:")
                body += [f"        {z} += {w.slope(i)}*_zdt" for i, z in enumerate(zs)]
        if closed:
            body += two_root_start(zs[0], [pr.doprint(e) for e in closed])
        body.append("    _cv = False")
        py = not self.jit
        inner_ind = i12 if py else i8
        fail = "raise _NotConverged" if py else f"return {b + 1}"
        loop = i8 if py else "    "
        if py:
            body.append("    try:")
        body.append(f"{loop}for _it in {'_ITER' if py else f'range({MAXIT})'}:")
        emit(inner, inner_ind)
        if n == 1:
            z = zs[0]
            body.append(f"{inner_ind}_r = {pr.doprint(res[0])}")
            body.append(f"{inner_ind}if _cv or abs(_r) <= _RRES*({pr.doprint(scales[0])}) "
                        "< _inf:")
            body.append(f"{inner_ind}    break")
            body.append(f"{inner_ind}if not _it & 1:")
            emit(inner_d, inner_ind + "    ")
            body.append(f"{inner_ind}    _d = {pr.doprint(jac[0][0])}")
            body.append(f"{inner_ind}    if not 0.0 < abs(_d) < _inf:")  # no usable slope
            body.append(f"{inner_ind}        {fail}")
            body.append(f"{inner_ind}_s = _r/_d")
            body.append(f"{inner_ind}{z} -= _s")
            body.append(f"{inner_ind}_cv = abs(_s) <= _RTOL*abs({z}) < _inf")
        else:
            body.append(f"{inner_ind}_r = [{', '.join(pr.doprint(r) for r in res)}]")
            small = " and ".join(
                f"abs(_r[{i}]) <= _RRES*({pr.doprint(scales[i])}) < _inf" for i in range(n)
            )
            body.append(f"{inner_ind}if _cv or ({small}):")
            body.append(f"{inner_ind}    break")
            body.append(f"{inner_ind}_s = _lsolve({_nested(pr, jac)}, _r)")
            body.append(f"{inner_ind}if not abs(_s[0]) < _inf:")  # singular (NaN) or overflow
            body.append(f"{inner_ind}    {fail}")
            body += [f"{inner_ind}{z} -= _s[{i}]" for i, z in enumerate(zs)]
            steps = " and ".join(f"abs(_s[{i}]) <= _RTOL*abs({z}) < _inf"
                                 for i, z in enumerate(zs))
            body.append(f"{inner_ind}_cv = {steps}")
        body.append(f"{loop}else:")
        if py:
            earlier = "[" + ", ".join(names[z] for z in step.earlier) + "]"
            body.append(f"{loop}    {fail}")
            body.append("    except _RECOVER:")
            target = zs[0] if n == 1 else ", ".join(zs) + ","
            body.append(f"{i8}{target} = _fallback({b}, t, x, u, {earlier}, W)")
            emit(redo, i8)
        else:
            body.append(f"{loop}    return {b + 1}")
        if predict:
            body.append("    if _zdt:")
            body += [f"        {line}" for line in w.store_slopes(zs)]
            body.append(f"        {w.zt} = t")
            body.append(f"        {w.zh} = 4.0*abs(_zdt)")
        else:
            body.append(f"    {w.zt} = _nan")
        body += [f"    {line}" for line in w.store(zs)]


def _nested(pr: ScalarPrinter, rows) -> str:
    return "[" + ", ".join("[" + ", ".join(pr.doprint(e) for e in r) + "]" for r in rows) + "]"


def _closure_one(s, deps, memo) -> frozenset:
    hit = memo.get(s)
    if hit is not None:
        return hit
    out = {s}
    stack = [s]
    while stack:
        for d in deps[stack.pop()]:
            if d not in out:
                got = memo.get(d)
                if got is not None:
                    out |= got
                else:
                    out.add(d)
                    stack.append(d)
    fs = frozenset(out)
    memo[s] = fs
    return fs


def _step_targets(s: Step) -> list[sp.Symbol]:
    if isinstance(s, Newton):
        return list(s.unknowns)
    if isinstance(s, Assign):
        return list(s.targets)
    return s.flat_targets()


def _hoist_step(s: Step, h: Hoister) -> Step:
    if isinstance(s, Newton):
        return Newton(
            s.index,
            s.unknowns,
            [h(e) for e in s.residuals],
            [[h(e) for e in r] for r in s.jacobian],
            [h(e) for e in s.scales],
            s.earlier,
            None if s.closed is None else [h(e) for e in s.closed],
            None if s.solution is None else h(s.solution),
        )
    if isinstance(s, Assign):
        return Assign(s.targets, [h(e) for e in s.exprs_])
    return LinSolve(s.targets, [[h(e) for e in r] for r in s.J], [[h(e) for e in r] for r in s.M])


def _temps(namer: Namer, prefix: str):
    """Infinite generator of fresh dummies registered with ``namer``."""
    k = 0
    while True:
        d = sp.Dummy(f"{prefix}{k}")
        namer.add(d, prefix, str(k))
        k += 1
        yield d
