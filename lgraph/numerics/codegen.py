"""Generate one Python source module of functions from symbolic model pieces.

A generated function is a straight-line program of *steps* (:mod:`lgraph.numerics.steps`):
the prologue unpacks time, states and inputs into locals; each algebraic block is a Newton
loop (warm-started from the block's last solution, kept in the warm-start vector ``W`` that
each such function takes as its last argument: a run owns its warm starts, the module holds no
state); assignment steps introduce derived quantities (implicit-function derivatives
``dz/dx``); the epilogue returns the requested expressions.

:meth:`CodeModule.add_function` runs stages that every flavour shares (name the targets, hoist,
one ``cse``, levels: :class:`FunctionPlan`) and hands the plan to the emitter of the module's
flavour (:data:`lgraph.numerics.flavours.FLAVOURS`: Python, numpy, numba), which writes the
text. Common subexpressions are eliminated over the whole function at once and every temporary
is emitted at the earliest step where its operands exist (inside a Newton loop only when it
depends on that loop's unknowns). Subexpressions that depend on parameters alone are hoisted out
of every function into constants computed once per parameter vector (``_prepare``), so changing
a parameter value never regenerates or recompiles code.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import sympy as sp

from lgraph.numerics.flavours import FLAVOURS, Emitter
from lgraph.numerics.printer import ScalarPrinter
from lgraph.numerics.steps import (
    MAXIT,
    RRES,
    RTOL,
    Assign,
    LinSolve,
    Newton,
    Step,
    explicit_solution,
)
from lgraph.numerics.warmcode import WarmLayout

__all__ = ["MAXIT", "RRES", "RTOL", "Assign", "CodeModule", "FunctionPlan", "Hoister",
           "LinSolve", "Namer", "Newton", "Step", "WarmLayout", "explicit_solution",
           "temporaries"]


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
class FunctionPlan:
    """One function after the shared stages: its steps and result (``groups``: the expressions
    of each step, then the result, after ``cse``), the temporaries in order with their
    definitions and levels (0 the prologue, ``k + 1`` the targets of step ``k``: a temporary
    takes the highest level of its operands), and the temporaries still needed after each
    step."""

    steps: list[Step]
    groups: list[list[sp.Expr]]
    order: list[sp.Symbol]
    rep_of: dict[sp.Symbol, sp.Expr]
    temp_level: dict[sp.Symbol, int]
    temp_deps: dict[sp.Symbol, set[sp.Symbol]]
    needed_after: list[set[sp.Symbol]] = field(default_factory=list)
    _memo: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, steps: list[Step], reps, red_groups) -> FunctionPlan:
        level: dict[sp.Symbol, int] = {}
        for k, s in enumerate(steps):
            for sym in s.assigned():
                level[sym] = k + 1
        temp_deps: dict[sp.Symbol, set[sp.Symbol]] = {}
        temp_level: dict[sp.Symbol, int] = {}
        for s, e in reps:
            fs = e.free_symbols
            temp_deps[s] = {f for f in fs if f in temp_deps}
            temp_level[s] = max(
                [temp_level[f] if f in temp_level else level.get(f, 0) for f in fs] or [0]
            )
        plan = cls(steps, red_groups, [s for s, _ in reps], dict(reps), temp_level, temp_deps)
        needed_after: list[set[sp.Symbol]] = [set() for _ in steps]
        acc = plan.closure(red_groups[-1])
        for k in range(len(steps) - 1, -1, -1):
            needed_after[k] = set(acc)
            acc |= plan.closure(red_groups[k])
        plan.needed_after = needed_after
        return plan

    def closure(self, exprs: Iterable[sp.Expr]) -> set[sp.Symbol]:
        """The temporaries that ``exprs`` read, directly or through other temporaries."""
        out: set[sp.Symbol] = set()
        for e in exprs:
            for f in getattr(e, "free_symbols", ()):
                if f in self.temp_deps:
                    out |= _closure_one(f, self.temp_deps, self._memo)
        return out

    def at_level(self, k: int) -> list[sp.Symbol]:
        """The temporaries of level ``k``, in order."""
        return [s for s in self.order if self.temp_level[s] == k]


@dataclass
class CodeModule:
    """Source text of one generated module of a flavour, built function by function.

    Examples
    --------
    >>> import sympy as sp
    >>> x, p = sp.symbols("x p")
    >>> namer = Namer({"t", "x", "u", "W"})
    >>> _ = namer.add(x, "x_"), namer.add(p, "p_")
    >>> mod = CodeModule(namer, Hoister([p], namer))
    >>> mod.add_function("f", "t, x, u, W", ["x_x, = x"], [], [p**2*x])
    >>> print(mod.source().strip())
    def f(t, x, u, W):
        x_x, = x
        return [x_x*_k0]
    """

    namer: Namer
    hoister: Hoister
    #: the flavour of the code: a key of :data:`lgraph.numerics.flavours.FLAVOURS`
    flavour: str = "python"
    lines: list[str] = field(default_factory=list)
    #: where the warm starts are in ``W`` (needed by functions that solve blocks)
    layout: WarmLayout | None = None
    #: ``cse`` results by the expressions they were computed for, shared between the modules
    #: of one compile (the numba flavour repeats the Python module's right-hand side and
    #: Jacobian; the temporaries are registered with the shared namer once)
    cse_memo: dict = field(default_factory=dict)

    def emitter(self) -> Emitter:
        """A fresh emitter of this module's flavour."""
        return FLAVOURS[self.flavour](self.namer.names, self.layout)

    @property
    def printer(self) -> ScalarPrinter:
        return self.emitter().printer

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
            reps, red = sp.cse(exprs, symbols=temporaries(self.namer, "_q"), order="none")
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
        """Emit ``def name(args)``: prologue lines, the steps, ``return final``.

        ``shape`` (rows, cols) returns a nested list; ``finite_check`` names a helper called as
        ``helper(t, x, u, values, W)`` when a returned value is NaN or infinite (the numba
        flavour returns the status -1 instead). ``predict``: the Newton loops start from the
        last solution extrapolated linearly in time (for functions an integrator calls along a
        trajectory); otherwise from the last solution, and the extrapolation is switched off
        for the next call.
        """
        plan = self.plan(steps, final)
        self.lines += self.emitter().function(name, args, prologue, plan, shape=shape,
                                              finite_check=finite_check, predict=predict)

    def plan(self, steps: Sequence[Step], final: list[sp.Expr]) -> FunctionPlan:
        """The shared stages of a function: name the step targets, hoist the parameter-only
        subexpressions, one ``cse`` over every expression (memoised in :attr:`cse_memo`),
        the levels of the temporaries."""
        for st in steps:
            for sym in st.assigned():
                if sym not in self.namer.names:
                    self.namer.add(sym, "_d")
        h = self.hoister
        hoisted = [s.hoisted(h) for s in steps]
        final = [h(e) for e in final]
        groups: list[list[sp.Expr]] = [s.exprs() for s in hoisted] + [final]
        flat = [e for g in groups for e in g]
        nonzero = [i for i, e in enumerate(flat) if not (e.is_Number or e.is_Atom)]
        key = tuple(flat[i] for i in nonzero)
        if key not in self.cse_memo:
            self.cse_memo[key] = sp.cse(list(key), symbols=temporaries(self.namer, "_t"),
                                        order="none")
        reps, red = self.cse_memo[key]
        for i, e in zip(nonzero, red, strict=True):
            flat[i] = e
        it = iter(flat)
        groups = [[next(it) for _ in g] for g in groups]
        return FunctionPlan.build(hoisted, reps, groups)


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


def temporaries(namer: Namer, prefix: str):
    """Infinite generator of fresh dummies registered with ``namer``."""
    k = 0
    while True:
        d = sp.Dummy(f"{prefix}{k}")
        namer.add(d, prefix, str(k))
        k += 1
        yield d
