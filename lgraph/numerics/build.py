"""Generate and compile the code of one set of equations (:func:`build_spec`): the scalar
Python module (right-hand side with the algebraic blocks solved inside, analytic Jacobian with
the implicit derivatives of the blocks, block residuals for the fallbacks), the numpy module for
the outputs on a time grid, and the numba flavour of the right-hand side and the Jacobian.

:func:`build_spec` runs :data:`STAGES` over one :class:`Build`: ``numeric`` (expand, then
regularise and realify, or split off the linear part: the model's :mod:`form
<lgraph.numerics.forms>`), ``check`` (every symbol known, ranges valid), ``name`` (identifiers,
hoisted constants, warm-start layout, prologue), ``blocks`` (the Newton steps), ``emit`` (one
:class:`~lgraph.numerics.codegen.CodeModule` per flavour; ``cse`` runs per function there) and
``assemble`` (the :class:`~lgraph.numerics.spec.Spec`)."""

from __future__ import annotations

import builtins
import keyword
import time as _time
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from lgraph.equations.state_equations import StateEquations
from lgraph.numerics.blocks import BlockInfo
from lgraph.numerics.codegen import CodeModule, Hoister, Namer, Newton, explicit_solution
from lgraph.numerics.errors import CompileError
from lgraph.numerics.forms import FORMS, K_LOADS
from lgraph.numerics.printer import runtime_helpers
from lgraph.numerics.resolve import out_of_range
from lgraph.numerics.roots import two_root_form
from lgraph.numerics.spec import _RUNTIME, Spec, _code_objects
from lgraph.numerics.symbolic import residual_scale
from lgraph.numerics.warmcode import WarmLayout
from lgraph.progress import slow

__all__ = ["STAGES", "Build", "build_spec"]


@dataclass
class Build:
    """What the stages of :func:`build_spec` fill in, in order (see :data:`STAGES`)."""

    eqs: StateEquations
    regularize: bool
    transition: float
    form: Any  # lgraph.numerics.forms.DenseForm or SplitForm
    start: float = field(default_factory=_time.perf_counter)
    # numeric
    expanded: Any = None
    shown: Any = None  # the regularised equations (the model's numeric equations)
    num: Any = None  # realified: the ones the code is generated from
    split: Any = None  # linear_split.Split of a split model
    # check
    xs: list = field(default_factory=list)
    us: list = field(default_factory=list)
    ud_pairs: list = field(default_factory=list)
    uds: list = field(default_factory=list)
    zs: list = field(default_factory=list)
    ps: list = field(default_factory=list)
    # name
    namer: Any = None
    hoister: Any = None
    layout: Any = None
    prologue: list = field(default_factory=list)
    # blocks
    newton: list = field(default_factory=list)
    blocks_sym: list = field(default_factory=list)
    # emit
    mod: Any = None
    vmod: Any = None
    jmod: Any = None
    jit_prologue: list = field(default_factory=list)
    dsteps: list = field(default_factory=list)
    jac_entries: list = field(default_factory=list)
    jit_source: str = ""
    spec: Spec | None = None


def _numeric(b: Build) -> None:
    b.expanded = b.eqs.expand()  # named intermediates substituted; cse computes each once
    b.form.numeric(b)
    num = b.num
    b.xs, b.us = list(num.state_symbols), list(num.inputs)
    b.ud_pairs = [(i, num.input_derivatives[u]) for i, u in enumerate(b.us)
                  if u in num.input_derivatives]
    b.uds = [d for _, d in b.ud_pairs]
    b.zs, b.ps = list(num.algebraic_symbols), list(num.parameters)


def _check(b: Build) -> None:
    num, t = b.num, b.num.time
    known = {t, *b.xs, *b.us, *b.uds, *b.zs, *b.ps}
    problems = []
    seen: set[sp.Symbol] = {t, *b.xs, *b.us, *b.uds, *b.ps}
    for k, blk in enumerate(num.algebraic):
        seen |= set(blk.unknowns)
        for r in blk.residuals:
            extra = r.free_symbols - seen
            if extra:
                problems.append(
                    f"residual of algebraic block {k} uses {sorted(map(str, extra))}, which are "
                    "neither states, inputs, parameters nor unknowns of this or earlier blocks"
                )
    for name, e in [(f"d{s.name}/dt", f) for s, f in zip(num.states, num.rhs, strict=True)] + [
        (o.symbol.name, o.expr) for o in num.outputs
    ]:
        extra = e.free_symbols - known
        if extra:
            problems.append(f"{name} uses unknown symbols {sorted(map(str, extra))}")
    problems += out_of_range(num)
    if problems:
        raise CompileError(problems)


def _name(b: Build) -> None:
    reserved = set(keyword.kwlist) | set(dir(builtins)) | set(runtime_helpers()) | _RUNTIME
    reserved |= {"t", "x", "u", "z", "zb", "zp", "p", "math", "P", "K", "W", "F"}
    namer = b.namer = Namer(reserved)
    namer.names[b.num.time] = "t"
    for prefix, syms in (("x_", b.xs), ("u_", [*b.us, *b.uds]), ("z_", b.zs), ("p_", b.ps)):
        for s in syms:
            namer.add(s, prefix)
    b.hoister = Hoister(b.ps, namer)
    offsets, k = [], 0
    for blk in b.num.algebraic:
        offsets.append(k)
        k += blk.size
    b.layout = WarmLayout(tuple(offsets), k)
    names = namer.names
    if b.xs:
        b.prologue.append(", ".join(names[s] for s in b.xs) + ", = x")
    if b.us:
        b.prologue.append(", ".join(names[s] for s in [*b.us, *b.uds]) + ", = u")


def _blocks(b: Build) -> None:
    earlier: list[sp.Symbol] = []
    for k, blk in enumerate(b.num.algebraic):
        jacobian = [[sp.diff(r, z) for z in blk.unknowns] for r in blk.residuals]
        single = len(blk.unknowns) == 1
        solution = (explicit_solution(blk.residuals[0], blk.unknowns[0], jacobian[0][0])
                    if single else None)
        closed = (two_root_form(blk.residuals[0], blk.unknowns[0])
                  if single and solution is None else None)
        b.newton.append(Newton(k, list(blk.unknowns), list(blk.residuals), jacobian,
                               [residual_scale(r) for r in blk.residuals], list(earlier),
                               closed, solution))
        earlier += list(blk.unknowns)
    b.blocks_sym = [(blk.unknowns, blk.residuals) for blk in b.num.algebraic]


def _block_prologue(b: Build, step: Newton) -> list[str]:
    names = b.namer.names
    pro = [*b.prologue, ", ".join(names[z] for z in step.unknowns) + ", = zb"]
    if step.earlier:
        pro.append(", ".join(names[z] for z in step.earlier) + ", = zp")
    return pro


def _emit(b: Build) -> None:
    """The three modules, in an order that fixes the generated names (temporaries and hoisted
    constants are numbered as the functions are added)."""
    names = b.namer.names
    b.mod = CodeModule(b.namer, b.hoister, layout=b.layout)
    b.form.scalar(b)
    b.mod.add_function("zsolve", "t, x, u, W", b.prologue, b.newton, b.zs)
    for step in b.newton:  # residuals for the fallback solvers
        pro = _block_prologue(b, step)
        b.mod.add_function(f"_g{step.index}", "zb, t, x, u, zp", pro, [], step.residual_exprs())
        b.mod.add_function(f"_r{step.index}", "zb, t, x, u, zp", pro, [], list(step.residuals))

    b.vmod = CodeModule(b.namer, b.hoister, flavour="numpy")
    vpro = list(b.prologue)
    if b.zs:
        vpro.append(", ".join(names[z] for z in b.zs) + ", = z")
    b.form.vector(b, vpro)
    for step in b.newton:
        pro = _block_prologue(b, step)
        b.vmod.add_function(f"_vg{step.index}", "zb, t, x, u, zp", pro, [],
                            step.residual_exprs())
        if step.solution is not None:  # explicit: the unknown over the grid in one call
            b.vmod.add_function(f"_vs{step.index}", "zb, t, x, u, zp", pro, [],
                                [step.solution])

    # the numba flavour (compiled only when a model asks for it)
    b.jmod = CodeModule(b.namer, b.hoister, flavour="numba", layout=b.layout,
                        cse_memo=b.mod.cse_memo)
    b.jit_prologue = [*b.prologue, *(f"{names[p]} = P[{i}]" for i, p in enumerate(b.ps)),
                      K_LOADS]
    b.form.numba(b)
    tail = b.form.scalar_tail(b)
    b.mod.add_prepare(b.ps)
    b.mod.lines += tail
    loads = [f"    {names[c]} = K[{i}]" for i, (c, _) in enumerate(b.hoister.constants)]
    b.jit_source = b.form.jit_text("\n".join(
        ln for line in b.jmod.lines for ln in (loads if line.strip() == K_LOADS else [line])
    ) + "\n")


def _assemble(b: Build) -> None:
    num, names = b.num, b.namer.names
    scalar_source, vector_source = b.mod.source(), b.vmod.source()
    scalar_code, vector_code = _code_objects(b.eqs.name, scalar_source, vector_source)
    b.spec = Spec(
        name=b.eqs.name,
        equations=b.eqs,
        numeric=b.shown,
        states=tuple(s.name for s in num.states),
        units=tuple(s.unit for s in num.states),
        inputs=tuple(u.name for u in b.us),
        input_derivatives=tuple(d.name for d in b.uds),
        derivative_of=tuple(i for i, _ in b.ud_pairs),
        algebraic=tuple(z.name for z in b.zs),
        outputs=b.form.outputs(b),
        parameters=tuple(p.name for p in b.ps),
        blocks=tuple(BlockInfo(k, [z.name for z in blk.unknowns], blk.elements)
                     for k, blk in enumerate(num.algebraic)),
        block_sizes=tuple(blk.size for blk in num.algebraic),
        scalar_source=scalar_source,
        vector_source=vector_source,
        jit_source=b.jit_source,
        warm_layout=b.layout,
        scalar_code=scalar_code,
        vector_code=vector_code,
        constants=tuple(names[s] for s, _ in b.hoister.constants),
        parameter_idents=tuple(names[p] for p in b.ps),
        regularized=bool(b.regularize),
        transition=float(b.transition) if b.regularize else None,
        compile_time=_time.perf_counter() - b.start,
        namer=b.namer,
        split=b.split,
        symbols={"t": num.time, "x": b.xs, "u": b.us, "ud": b.uds, "z": b.zs, "p": b.ps,
                 "units": {o.symbol: o.unit for o in num.outputs}, "prologue": b.prologue,
                 "real": num},
    )


#: the stages of :func:`build_spec`, in order
STAGES = (_numeric, _check, _name, _blocks, _emit, _assemble)


@slow(lambda eqs, **_: f"generating the numeric code of {eqs.name!r}")
def build_spec(eqs: StateEquations, *, regularize: bool, transition: float,
               split: bool = False) -> Spec:
    """Generate and compile the code for ``eqs`` (see :func:`lgraph.numerics.compile`).

    Parameters
    ----------
    eqs : StateEquations
    regularize : bool
        Regularise the roots of laminar/turbulent laws with half-width ``transition``.
    transition : float
    split : bool
        Split off ``A x + B u`` (:class:`lgraph.numerics.forms.SplitForm`).

    Returns
    -------
    Spec
        Frozen: the generated sources, their code objects and the symbol tables.

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> spec = build_spec(g.formulate(), regularize=False, transition=1e-3)
    >>> spec.parameters, spec.scalar_source.splitlines()[0]
    (('C', 'R'), 'def rhs(t, x, u, W):')
    """
    b = Build(eqs, regularize, transition, FORMS[bool(split)])
    for stage in STAGES:
        stage(b)
    return b.spec
