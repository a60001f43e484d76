"""Generate and compile the code of one set of equations (:func:`build_spec`): the scalar
Python module (right-hand side with the algebraic blocks solved inside, analytic Jacobian with
the implicit derivatives of the blocks, block residuals for the fallbacks), the numpy module for
the outputs on a time grid, and the numba flavour of the right-hand side and the Jacobian."""

from __future__ import annotations

import builtins
import keyword
import time as _time

import sympy as sp

from lgraph.equations.state_equations import StateEquations
from lgraph.numerics.blocks import BlockInfo
from lgraph.numerics.codegen import CodeModule, Hoister, Namer, Newton, explicit_solution
from lgraph.numerics.errors import CompileError
from lgraph.numerics.printer import runtime_helpers
from lgraph.numerics.regularize import regularize as _regularize
from lgraph.numerics.resolve import out_of_range
from lgraph.numerics.roots import two_root_form
from lgraph.numerics.spec import _RUNTIME, Spec, _code_objects
from lgraph.numerics.symbolic import (
    implicit_derivative,
    realify,
    regularized_equations,
    residual_scale,
)
from lgraph.numerics.warmcode import WarmLayout
from lgraph.progress import slow

__all__ = ["build_spec"]

#: placeholder line in the numba prologue, replaced by loads of every hoisted constant
_K_LOADS = "#K"


@slow(lambda eqs, **_: f"generating the numeric code of {eqs.name!r}")
def build_spec(eqs: StateEquations, *, regularize: bool, transition: float,
               split: bool = False) -> Spec:
    """Generate and compile the code for ``eqs`` (see :func:`compile`)."""
    start = _time.perf_counter()
    expanded = eqs.expand()  # named intermediates substituted; cse computes each once
    if split:  # large models: A x + B u (scipy.sparse) + the nonlinear remainder
        from lgraph.numerics import linear_split

        split, shown, num = linear_split.prepare(
            expanded, realify=realify, regularize=(
                (lambda e: _regularize(e, transition, expanded.parameters)) if regularize
                else (lambda e: e)))
    else:
        shown = regularized_equations(expanded, transition) if regularize else expanded
        num, _ = realify(shown)
    t = num.time
    xs = list(num.state_symbols)
    us = list(num.inputs)
    ud_pairs = [
        (i, num.input_derivatives[u]) for i, u in enumerate(us) if u in num.input_derivatives
    ]
    uds = [d for _, d in ud_pairs]
    zs = list(num.algebraic_symbols)
    ps = list(num.parameters)

    known = {t, *xs, *us, *uds, *zs, *ps}
    problems = []
    seen: set[sp.Symbol] = {t, *xs, *us, *uds, *ps}
    for b, blk in enumerate(num.algebraic):
        seen |= set(blk.unknowns)
        for r in blk.residuals:
            extra = r.free_symbols - seen
            if extra:
                problems.append(
                    f"residual of algebraic block {b} uses {sorted(map(str, extra))}, which are "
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

    reserved = set(keyword.kwlist) | set(dir(builtins)) | set(runtime_helpers()) | _RUNTIME
    reserved |= {"t", "x", "u", "z", "zb", "zp", "p", "math", "P", "K", "W", "F"}
    namer = Namer(reserved)
    namer.names[t] = "t"
    for s in xs:
        namer.add(s, "x_")
    for s in [*us, *uds]:
        namer.add(s, "u_")
    for s in zs:
        namer.add(s, "z_")
    for s in ps:
        namer.add(s, "p_")
    hoister = Hoister(ps, namer)
    offsets, k = [], 0
    for blk in num.algebraic:
        offsets.append(k)
        k += blk.size
    layout = WarmLayout(tuple(offsets), k)
    mod = CodeModule(namer, hoister, layout=layout)
    names = namer.names

    prologue = []
    if xs:
        prologue.append(", ".join(names[s] for s in xs) + ", = x")
    if us:
        prologue.append(", ".join(names[s] for s in [*us, *uds]) + ", = u")

    newton: list[Newton] = []
    earlier: list[sp.Symbol] = []
    for b, blk in enumerate(num.algebraic):
        jacobian = [[sp.diff(r, z) for z in blk.unknowns] for r in blk.residuals]
        solution = (explicit_solution(blk.residuals[0], blk.unknowns[0], jacobian[0][0])
                    if len(blk.unknowns) == 1 else None)
        newton.append(
            Newton(
                b,
                list(blk.unknowns),
                list(blk.residuals),
                jacobian,
                [residual_scale(r) for r in blk.residuals],
                list(earlier),
                two_root_form(blk.residuals[0], blk.unknowns[0])
                if len(blk.unknowns) == 1 and solution is None else None,
                solution,
            )
        )
        earlier += list(blk.unknowns)
    blocks_sym = [(blk.unknowns, blk.residuals) for blk in num.algebraic]

    n = len(xs)
    if not split:
        mod.add_function(
            "rhs", "t, x, u, W", prologue, newton, list(num.rhs), finite_check="_nonfinite_rhs",
            predict=True,
        )
        dsteps, dfdx = implicit_derivative(blocks_sym, num.rhs, xs)
        mod.add_function(
            "jac",
            "t, x, u, W",
            prologue,
            [*newton, *dsteps],
            [e for row in dfdx for e in row],
            shape=(n, n),
            finite_check="_nonfinite_jac",
            predict=True,
        )
    mod.add_function("zsolve", "t, x, u, W", prologue, newton, zs)
    for step in newton:
        pro = list(prologue)
        pro.append(", ".join(names[z] for z in step.unknowns) + ", = zb")
        if step.earlier:
            pro.append(", ".join(names[z] for z in step.earlier) + ", = zp")
        mod.add_function(f"_g{step.index}", "zb, t, x, u, zp", pro, [], step.residual_exprs())
        mod.add_function(f"_r{step.index}", "zb, t, x, u, zp", pro, [], list(step.residuals))

    vmod = CodeModule(namer, hoister, vector=True)
    vpro = list(prologue)
    if zs:
        vpro.append(", ".join(names[z] for z in zs) + ", = z")
    if split:
        linear_split.emit_vector(split, vmod, vpro, ps)
    else:
        vmod.add_function("outputs", "t, x, u, z", vpro, [], [o.expr for o in num.outputs])
    for step in newton:
        pro = list(prologue)
        pro.append(", ".join(names[z] for z in step.unknowns) + ", = zb")
        if step.earlier:
            pro.append(", ".join(names[z] for z in step.earlier) + ", = zp")
        vmod.add_function(f"_vg{step.index}", "zb, t, x, u, zp", pro, [],
                          step.residual_exprs())
        if step.solution is not None:  # explicit: the unknown over the grid in one call
            vmod.add_function(f"_vs{step.index}", "zb, t, x, u, zp", pro, [],
                              [step.solution])
    # the numba flavour of the right-hand side (compiled only when a model asks for it)
    jmod = CodeModule(namer, hoister, layout=layout, jit=True, cse_memo=mod.cse_memo)
    jpro = [*prologue, *(f"{names[p]} = P[{i}]" for i, p in enumerate(ps)), _K_LOADS]
    if not split:  # a split model's numba flavour: linear_split.emit_scalar
        jmod.add_function("rhs", "t, x, u, P, K, W, F", jpro, newton, list(num.rhs),
                          finite_check="_", predict=True)
        jmod.add_function("jac", "t, x, u, P, K, W, F", jpro, [*newton, *dsteps],
                          [e for row in dfdx for e in row], shape=(n, n), finite_check="_",
                          predict=True)
    if split:  # its generated functions hoist constants: before _prepare
        wrappers = linear_split.emit_scalar(split, mod, newton, blocks_sym, xs, ps, jmod,
                                            _K_LOADS)
    mod.add_prepare(ps)
    if split:
        mod.lines += wrappers  # rhs, jac, and a _prepare that also builds A and B
    loads = [f"    {names[c]} = K[{i}]" for i, (c, _) in enumerate(hoister.constants)]
    jit_source = "\n".join(
        ln for line in jmod.lines for ln in (loads if line.strip() == _K_LOADS else [line])
    ) + "\n"
    if split:  # only the loads each function reads (not every parameter of a large model)
        from lgraph.numerics.jit_split import prune_loads

        jit_source = prune_loads(jit_source)

    scalar_source = mod.source()
    vector_source = vmod.source()
    scalar_code, vector_code = _code_objects(eqs.name, scalar_source, vector_source)

    out_units = {o.symbol: o.unit for o in num.outputs}
    return Spec(
        name=eqs.name,
        equations=eqs,
        numeric=shown,
        states=tuple(s.name for s in num.states),
        units=tuple(s.unit for s in num.states),
        inputs=tuple(u.name for u in us),
        input_derivatives=tuple(d.name for d in uds),
        derivative_of=tuple(i for i, _ in ud_pairs),
        algebraic=tuple(z.name for z in zs),
        outputs=tuple((shown if split else num).outputs),
        parameters=tuple(p.name for p in ps),
        blocks=tuple(
            BlockInfo(b, [z.name for z in blk.unknowns], blk.elements)
            for b, blk in enumerate(num.algebraic)
        ),
        block_sizes=tuple(blk.size for blk in num.algebraic),
        scalar_source=scalar_source,
        vector_source=vector_source,
        jit_source=jit_source,
        warm_layout=layout,
        scalar_code=scalar_code,
        vector_code=vector_code,
        constants=tuple(names[s] for s, _ in hoister.constants),
        parameter_idents=tuple(names[p] for p in ps),
        regularized=bool(regularize),
        transition=float(transition) if regularize else None,
        compile_time=_time.perf_counter() - start,
        namer=namer,
        split=split or None,
        symbols={
            "t": t,
            "x": xs,
            "u": us,
            "ud": uds,
            "z": zs,
            "p": ps,
            "units": out_units,
            "prologue": prologue,
            "real": num,
        },
    )
