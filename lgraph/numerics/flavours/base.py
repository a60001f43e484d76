"""The emitter protocol: what a flavour of generated code writes for each part of a function.

:meth:`lgraph.numerics.codegen.CodeModule.add_function` runs the flavour-independent stages
(name the step targets, hoist parameter-only subexpressions, one ``cse`` over the function,
the level of every temporary: :class:`lgraph.numerics.codegen.FunctionPlan`) and hands the
plan to an :class:`Emitter`, which writes the text:

``header``
    ``def name(args):`` and the prologue lines;
``temps``
    the temporaries of a level (shared by every flavour);
``step_<kind>``
    one method per kind of step (:mod:`lgraph.numerics.steps`): ``step_newton`` (the explicit
    solution or the Newton loop, whose parts are the hooks ``loop_open``, ``fail`` and
    ``loop_close``), ``step_assign``, ``step_linsolve``;
``result``
    the returned values (and the non-finite check).

A flavour is a subclass that sets :attr:`Emitter.printer_class` and writes what differs; it is
registered by name in :data:`lgraph.numerics.flavours.FLAVOURS`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, ClassVar

import sympy as sp

from lgraph.numerics.printer import ScalarPrinter
from lgraph.numerics.steps import Assign, LinSolve, Newton
from lgraph.numerics.warmcode import WarmLayout, WarmText, two_root_start

if TYPE_CHECKING:
    from lgraph.numerics.codegen import FunctionPlan

__all__ = ["Emitter", "nested", "newton_parts", "result_slots"]

I4, I8, I12 = " " * 4, " " * 8, " " * 12


def nested(pr: ScalarPrinter, rows) -> str:
    """``[[a, b], [c, d]]``: rows of printed expressions."""
    return "[" + ", ".join("[" + ", ".join(pr.doprint(e) for e in r) + "]" for r in rows) + "]"


def newton_parts(n: int, exprs: Sequence) -> tuple[list, list[list], list, list]:
    """A Newton step's expressions (as :class:`lgraph.numerics.steps.Newton` orders them) cut
    into the residuals, the rows of their Jacobian, the scales and the closed-form parts."""
    exprs = list(exprs)
    return (exprs[:n], [exprs[n + i * n : n + (i + 1) * n] for i in range(n)],
            exprs[n + n * n : n + n * n + n], exprs[n + n * n + n :])


def result_slots(fin: Sequence, shape: tuple[int, int] | None, cell) -> list[tuple]:
    """``(temporary, target, expression)`` per result: a vector's ``F[i]``, or a matrix's
    nonzero entries with the target ``cell(i, j)`` of the flavour's indexing."""
    if shape is None:
        return [(f"_f{i}", f"F[{i}]", e) for i, e in enumerate(fin)]
    rows, cols = shape
    slots = [(f"_j{i}_{j}", cell(i, j), fin[i * cols + j])
             for i in range(rows) for j in range(cols)]
    return [s_ for s_ in slots if not s_[2].is_zero]


class Emitter:
    """Writes one generated function of a flavour (a fresh emitter per function).

    Parameters
    ----------
    names : dict
        Symbol -> identifier (the module's :class:`~lgraph.numerics.codegen.Namer` table).
    layout : WarmLayout, optional
        Where the warm starts of the blocks are in ``W`` (functions that solve blocks).

    Examples
    --------
    >>> import sympy as sp
    >>> from lgraph.numerics.flavours import FLAVOURS
    >>> x = sp.Symbol("x")
    >>> em = FLAVOURS["python"]({x: "x_0"})
    >>> em.printer.doprint(x**2 + 1)
    '(x_0*x_0) + 1.0'
    """

    #: the printer of this flavour's expressions
    printer_class: ClassVar[type[ScalarPrinter]] = ScalarPrinter

    def __init__(self, names: dict[sp.Symbol, str], layout: WarmLayout | None = None):
        self.names = names
        self.layout = layout
        self.pr = self.printer_class(names)
        self.body: list[str] = []

    @property
    def printer(self) -> ScalarPrinter:
        """A fresh printer of this flavour (its ``:=`` names count from zero)."""
        return self.printer_class(self.names)

    # ------------------------------------------------------------------ the function
    def function(self, name: str, args: str, prologue: Sequence[str], plan: FunctionPlan, *,
                 shape: tuple[int, ...] | None, finite_check: str | None,
                 predict: bool) -> list[str]:
        """The lines of ``def name(args)`` (ending with an empty line)."""
        self.plan, self.predict = plan, predict
        self.header(name, args, prologue)
        self.temps(plan.at_level(0), I4)
        for k, (step, exprs) in enumerate(zip(plan.steps, plan.groups, strict=False)):
            getattr(self, f"step_{step.kind}")(k, step, exprs)
        self.result(plan.groups[-1], shape, finite_check)
        return [*self.body, ""]

    def header(self, name: str, args: str, prologue: Sequence[str]) -> None:
        self.body += [f"def {name}({args}):", *(I4 + p for p in prologue)]

    def temps(self, temps: Iterable[sp.Symbol], indent: str) -> None:
        """Assign the temporaries ``temps`` (in the plan's order) at ``indent``."""
        wanted = set(temps)
        rep_of = self.plan.rep_of
        for s in self.plan.order:
            if s in wanted:
                self.body.append(f"{indent}{self.names[s]} = {self.pr.doprint(rep_of[s])}")

    # ------------------------------------------------------------------ the steps
    def step_assign(self, k: int, step: Assign, exprs: list[sp.Expr]) -> None:
        for sym, e in zip(step.targets, exprs, strict=True):
            self.body.append(f"{I4}{self.names[sym]} = {self.pr.doprint(e)}")
        self.temps(self.plan.at_level(k + 1), I4)

    def step_linsolve(self, k: int, step: LinSolve, exprs: list[sp.Expr]) -> None:
        n = len(step.J)
        jj = [exprs[i * n : (i + 1) * n] for i in range(n)]
        m = len(step.targets[0])
        mm = [exprs[n * n + i * m : n * n + (i + 1) * m] for i in range(n)]
        flat_t = [self.names[s] for s in step.flat_targets()]
        self.linsolve(f"_lsolve_m({nested(self.pr, jj)}, {nested(self.pr, mm)})", flat_t)
        self.temps(self.plan.at_level(k + 1), I4)

    def linsolve(self, call: str, targets: list[str]) -> None:
        """``targets = call`` (the call returns the solution, row-major)."""
        self.body.append(f"{I4}{', '.join(targets)}, = {call}")

    def step_newton(self, k: int, step: Newton, exprs: list[sp.Expr]) -> None:
        plan = self.plan
        mine = plan.at_level(k + 1)
        if step.solution is not None:  # explicit: assigned, stored as the warm start
            z = self.names[step.unknowns[0]]
            self.body.append(f"{I4}{z} = {self.pr.doprint(exprs[0])}")
            self.body += [I4 + line for line in WarmText(step.index, 1, self.layout).store([z])]
            self.temps(mine, I4)
            return
        nu = len(step.unknowns)
        res_part = exprs[:nu] + exprs[nu + nu * nu:]
        inner_r = [s for s in plan.closure(res_part) if plan.temp_level[s] == k + 1]
        rset = set(inner_r)
        inner_d = [s for s in plan.closure(exprs) if plan.temp_level[s] == k + 1 and s not in rset]
        if nu > 1:  # full Newton: everything every iteration
            inner_r, inner_d = inner_r + inner_d, []
            rset = set(inner_r)
        later = [s for s in mine if s in plan.needed_after[k]]
        redo = [s for s in later if s in rset]
        self.newton_loop(step, exprs, inner_r, inner_d, redo)
        self.temps([s for s in later if s not in rset], I4)

    def newton_loop(self, step: Newton, exprs, inner, inner_d, redo) -> None:
        """Newton loop that always ends with an evaluation at the accepted iterate, so the
        temporaries computed in the loop are valid after it (``redo``: those needed later,
        recomputed only after a fallback). Scalar blocks refresh the derivative on even
        iterations only (Newton-chord: from a warm start the second step reuses the first
        derivative, which is as good as exact there; ``inner_d``: its temporaries).

        Warm start (in ``W``, layout :class:`WarmLayout`): ``z`` is the block's last solution,
        found at time ``zt``; ``zs`` the slope between its last two solutions at distinct times
        and ``zh`` four times their spacing. With ``predict`` the start is ``z + zs (t - zt)``
        when ``t`` is new and within ``zh`` of ``zt`` (an integrator's next step), else ``z``.
        A two-root block starts from its closed-form root instead. Every flavour reads and
        writes the same ``W``; what happens when the iteration fails is the flavour's
        (:meth:`fail`, :meth:`loop_close`)."""
        body, names = self.body, self.names
        pr = self.printer  # the loop's own printer (its ``:=`` names count from zero)
        n = len(step.unknowns)
        zs = [names[z] for z in step.unknowns]
        res, jac, scales, closed = newton_parts(n, exprs)
        b = step.index
        w = WarmText(b, n, self.layout)
        body += [I4 + line for line in w.load(zs)]
        if self.predict:
            body.append(f"{I4}_zdt = t - {w.zt}")
            if not closed:
                body.append(f"{I4}if 0.0 < abs(_zdt) <= {w.zh}:")
                body += [f"{I8}{z} += {w.slope(i)}*_zdt" for i, z in enumerate(zs)]
        if closed:
            body += two_root_start(zs[0], [pr.doprint(e) for e in closed])
        body.append(f"{I4}_cv = False")
        loop, ind = self.loop_open()
        self.temps(inner, ind)
        fail = self.fail(b)
        if n == 1:
            z = zs[0]
            body.append(f"{ind}_r = {pr.doprint(res[0])}")
            body.append(f"{ind}if _cv or abs(_r) <= _RRES*({pr.doprint(scales[0])}) < _inf:")
            body.append(f"{ind}    break")
            body.append(f"{ind}if not _it & 1:")
            self.temps(inner_d, ind + I4)
            body.append(f"{ind}    _d = {pr.doprint(jac[0][0])}")
            body.append(f"{ind}    if not 0.0 < abs(_d) < _inf:")  # no usable slope
            body.append(f"{ind}        {fail}")
            body.append(f"{ind}_s = _r/_d")
            body.append(f"{ind}{z} -= _s")
            body.append(f"{ind}_cv = abs(_s) <= _RTOL*abs({z}) < _inf")
        else:
            body.append(f"{ind}_r = [{', '.join(pr.doprint(r) for r in res)}]")
            small = " and ".join(
                f"abs(_r[{i}]) <= _RRES*({pr.doprint(scales[i])}) < _inf" for i in range(n)
            )
            body.append(f"{ind}if _cv or ({small}):")
            body.append(f"{ind}    break")
            body.append(f"{ind}_s = _lsolve({nested(pr, jac)}, _r)")
            body.append(f"{ind}if not abs(_s[0]) < _inf:")  # singular (NaN) or overflow
            body.append(f"{ind}    {fail}")
            body += [f"{ind}{z} -= _s[{i}]" for i, z in enumerate(zs)]
            steps = " and ".join(f"abs(_s[{i}]) <= _RTOL*abs({z}) < _inf"
                                 for i, z in enumerate(zs))
            body.append(f"{ind}_cv = {steps}")
        body.append(f"{loop}else:")
        self.loop_close(step, zs, redo, loop)
        if self.predict:
            body.append(f"{I4}if _zdt:")
            body += [I8 + line for line in w.store_slopes(zs)]
            body.append(f"{I8}{w.zt} = t")
            body.append(f"{I8}{w.zh} = 4.0*abs(_zdt)")
        else:
            body.append(f"{I4}{w.zt} = _nan")
        body += [I4 + line for line in w.store(zs)]

    # ------------------------------------------------------------------ hooks
    def loop_open(self) -> tuple[str, str]:
        """Open the iteration; ``(indent of the for, indent of its body)``."""
        raise NotImplementedError

    def fail(self, block: int) -> str:
        """The statement that gives up the iteration of ``block``."""
        raise NotImplementedError

    def loop_close(self, step: Newton, zs: list[str], redo, loop: str) -> None:
        """The ``for ... else:`` branch (no convergence) and what follows a failure."""
        raise NotImplementedError

    def result(self, fin: list[sp.Expr], shape: tuple[int, ...] | None,
               finite_check: str | None) -> None:
        """Return ``fin`` (a vector, or ``shape`` = (rows, cols) row-major)."""
        raise NotImplementedError
