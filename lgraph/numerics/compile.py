"""``compile(equations, parameters)``: StateEquations -> NumericModel.

Code is generated once per set of equations: a module of scalar Python functions (right-hand
side with the algebraic blocks solved inside, the analytic Jacobian including the implicit
derivatives ``dz/dx`` of the blocks, the block residuals for the fallbacks) plus a numpy module
for the outputs over a whole time grid. Parameters are a run-time vector: constants derived
from them are recomputed by ``_prepare`` when a value changes, never the code.
"""

from __future__ import annotations

import builtins
import keyword
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import sympy as sp

from ..constraints import violations
from ..equations import StateEquations
from ..expressions import ValueProblem, parse_number
from ..progress import slow
from .blocks import RECOVER, BlockInfo, NotConverged, lsolve, lsolve_m
from .codegen import MAXIT, RRES, RTOL, Assign, CodeModule, Hoister, LinSolve, Namer, Newton
from .errors import CompileError, ParameterError
from .printer import runtime_helpers
from .regularize import DEFAULT_TRANSITION
from .regularize import regularize as _regularize
from .roots import two_root, two_root_form
from .warmcode import WarmLayout

__all__ = ["Spec", "compile", "implicit_derivative", "runtime_namespace"]

#: placeholder line in the numba prologue, replaced by loads of every hoisted constant
_K_LOADS = "#K"


def runtime_namespace(*, fallback=None, nonfinite_rhs=None, nonfinite_jac=None) -> dict[str, Any]:
    """The globals that generated Python code reads besides its own definitions: math helpers,
    the small dense solves, the Newton constants, and the model's fallback solver and
    non-finite reports (bound per model). None of them holds run state: the warm starts are
    the argument ``W`` of each function."""
    ns: dict[str, Any] = runtime_helpers()
    ns.update(
        _lsolve=lsolve,
        _lsolve_m=lsolve_m,
        _NotConverged=NotConverged,
        _RECOVER=RECOVER,
        _ITER=range(MAXIT),
        _RTOL=RTOL,
        _RRES=RRES,
        _two_root=two_root,
        _fallback=fallback,
        _nonfinite_rhs=nonfinite_rhs,
        _nonfinite_jac=nonfinite_jac,
    )
    return ns


#: names the generator must not give to symbols
_RUNTIME = set(runtime_namespace()) | {"_prepare", "rhs", "jac", "zsolve", "outputs"}


@dataclass
class Spec:
    """Everything generated for one set of equations; shared by models that differ only in
    parameter values."""

    name: str
    equations: StateEquations  # as given
    numeric: StateEquations  # regularised (the ones compiled)
    states: tuple[str, ...]
    units: tuple[str, ...]
    inputs: tuple[str, ...]
    input_derivatives: tuple[str, ...]  # <u>_dot names of the derivative slots, input order
    derivative_of: tuple[int, ...]  # index of the input of each derivative slot
    algebraic: tuple[str, ...]
    outputs: tuple[Any, ...]  # Output records
    parameters: tuple[str, ...]
    blocks: tuple[BlockInfo, ...]
    block_sizes: tuple[int, ...]
    scalar_source: str
    vector_source: str
    jit_source: str  # numba flavour of ``rhs`` and ``jac`` (see :mod:`lgraph.numerics.jit`)
    warm_layout: WarmLayout  # where the warm starts are in ``W`` (both flavours)
    scalar_code: Any
    vector_code: Any
    constants: tuple[str, ...]  # generated names of the hoisted constants, _prepare order
    parameter_idents: tuple[str, ...]
    regularized: bool
    transition: float | None
    compile_time: float
    namer: Namer = field(repr=False)
    split: Any = field(repr=False, default=None)  # linear_split.Split of a sparse model
    symbols: dict[str, Any] = field(repr=False, default_factory=dict)
    cache: dict[str, Any] = field(repr=False, default_factory=dict)

    # Pickling: code objects cannot be pickled, so the generated sources travel and are
    # compiled again on arrival (milliseconds); per-spec caches (the numba function, which
    # reloads from numba's disk cache) are rebuilt on first use.
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["scalar_code"] = state["vector_code"] = None
        state["cache"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.scalar_code, self.vector_code = _code_objects(
            self.name, self.scalar_source, self.vector_source
        )


def _code_objects(name: str, scalar_source: str, vector_source: str) -> tuple[Any, Any]:
    try:
        # one file name for all models: code objects keep (and the interpreter interns) their
        # file name, so a name per model would grow memory with every compile
        return (builtins.compile(scalar_source, "<lgraph generated: scalar>", "exec"),
                builtins.compile(vector_source, "<lgraph generated: vector>", "exec"))
    except (SyntaxError, RecursionError, MemoryError) as exc:  # pragma: no cover
        raise CompileError(f"generated code for {name!r} does not compile: {exc}") from exc


def _resolve_parameters(
    eqs: StateEquations, parameters: Mapping | None, ignore_unknown: bool
) -> dict[str, float]:
    given: dict[str, Any] = {}
    for k, v in (parameters or {}).items():
        given[k.name if isinstance(k, sp.Symbol) else str(k)] = v
    names = [p.name for p in eqs.parameters]
    missing = [n for n in names if n not in given]
    unknown = sorted(set(given) - set(names))
    problems = []
    if missing:
        problems.append(
            f"parameters without a value in {eqs.name!r}: {', '.join(missing)}; give them with "
            f"compile(eqs, parameters={{{', '.join(repr(m) + ': ...' for m in missing[:3])}}})"
        )
    special = {s.name: f"a state of {eqs.name!r}" for s in eqs.state_symbols}
    special.update({u.name: f"an input of {eqs.name!r}" for u in eqs.inputs})
    special.update({d.name: "an input derivative" for d in eqs.input_derivatives.values()})
    special[eqs.time.name] = "time"
    for n in [u for u in unknown if u in special]:
        problems.append(f"{n!r} is {special[n]}, not a parameter; give inputs to simulate() "
                        "and initial states as x0")
    unknown = [u for u in unknown if u not in special]
    if unknown and not ignore_unknown:
        problems.append(
            f"not parameters of {eqs.name!r}: {', '.join(unknown)} (parameters are "
            f"{', '.join(names) or 'none'}); pass ignore_unknown=True to allow extra names"
        )
    values: dict[str, float] = {}
    for n in names:
        if n not in given:
            continue
        try:
            values[n] = parse_number(given[n])
        except ValueProblem as exc:
            problems.append(f"parameter {n} = {_shown(given[n])}: {exc}")
    problems += violations(eqs.constraints, values)
    if problems:
        raise ParameterError(problems)
    return values


def _out_of_range(eqs: StateEquations) -> list[str]:
    """Numbers in the equations that a double cannot hold (a product of tiny or huge
    parameter values): they would become 0 or infinity in the generated code."""
    out = []
    named = [(f"d{s.name}/dt", f) for s, f in zip(eqs.states, eqs.rhs, strict=True)]
    named += [(f"residual of block {b}", r) for b, blk in enumerate(eqs.algebraic)
              for r in blk.residuals]
    named += [(o.symbol.name, o.expr) for o in eqs.outputs]
    for name, e in named:
        for num in e.atoms(sp.Number):
            try:
                v = float(num)
            except (TypeError, ValueError, OverflowError):
                v = float("inf")
            if not math.isfinite(v) or (v == 0.0 and not num.is_zero):
                kind = "overflows" if not math.isfinite(v) else "underflows to 0"
                out.append(f"{name}: the number {sp.Float(num, 4)} {kind} in double precision "
                           "(a product of very large or very small parameter values); express "
                           "the parameters in other units so that the coefficients stay "
                           "between 1e-300 and 1e300")
                break
    return out


def _shown(v: object) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:60] + "..."


def _regularized_equations(eqs: StateEquations, transition: float) -> StateEquations:
    def r(e):
        return _regularize(e, transition, eqs.parameters)

    return replace(
        eqs,
        rhs=tuple(r(e) for e in eqs.rhs),
        algebraic=tuple(
            replace(b, residuals=tuple(r(e) for e in b.residuals)) for b in eqs.algebraic
        ),
        outputs=tuple(replace(o, expr=r(o.expr)) for o in eqs.outputs),
    )


def realify(eqs: StateEquations) -> tuple[StateEquations, dict]:
    """The same equations over real symbols (so ``d|x|/dx = sign(x)``, not ``re``/``im``
    terms); returns them and the map real symbol -> original symbol."""
    syms: set[sp.Symbol] = {eqs.time, *eqs.state_symbols, *eqs.inputs, *eqs.parameters,
                            *eqs.input_derivatives.values(), *eqs.algebraic_symbols}
    for e in [*eqs.rhs, *(o.expr for o in eqs.outputs),
              *(r for b in eqs.algebraic for r in b.residuals)]:
        syms |= {f for f in e.free_symbols if isinstance(f, sp.Symbol)}
    rep = {s: sp.Symbol(s.name, real=True) for s in syms if not s.is_real}
    back = {v: k for k, v in rep.items()}

    def r(e):
        return e.xreplace(rep)

    real = replace(
        eqs,
        states=tuple(replace(s, symbol=r(s.symbol)) for s in eqs.states),
        rhs=tuple(r(e) for e in eqs.rhs),
        inputs=tuple(r(u) for u in eqs.inputs),
        input_derivatives={r(k): r(v) for k, v in eqs.input_derivatives.items()},
        parameters=tuple(r(p) for p in eqs.parameters),
        algebraic=tuple(
            replace(b, unknowns=tuple(r(z) for z in b.unknowns),
                    residuals=tuple(r(e) for e in b.residuals))
            for b in eqs.algebraic
        ),
        outputs=tuple(replace(o, expr=r(o.expr)) for o in eqs.outputs),
        time=r(eqs.time),
    )
    return real, back


def _scale(expr: sp.Expr) -> sp.Expr:
    """Sum of the absolute values of the top-level terms (residual scale for convergence)."""
    return sp.Add(*(sp.Abs(a) for a in sp.Add.make_args(expr)))


def implicit_derivative(blocks, targets, variables, *, symbolic: bool = False):
    """Total derivatives of ``targets`` w.r.t. ``variables`` through the algebraic ``blocks``.

    Parameters
    ----------
    blocks : sequence of (unknowns, residuals)
    targets : sequence of sympy.Expr
    variables : sequence of sympy.Symbol
    symbolic : bool
        If true, return ``(None, matrix)`` with ``dz/dv`` substituted symbolically (small block
        inverses); else ``(steps, matrix)`` where ``steps`` compute ``dz/dv`` into dummies.

    Returns
    -------
    steps, rows
        ``rows[i][j] = d targets[i] / d variables[j]``.
    """
    D: dict[sp.Symbol, list[sp.Expr]] = {}
    steps: list = []
    vset = set(variables)
    vindex = {v: j for j, v in enumerate(variables)}

    def total(expr) -> list[sp.Expr]:
        row = [sp.S.Zero] * len(variables)
        fs = expr.free_symbols
        for v in fs & vset:
            row[vindex[v]] = sp.diff(expr, v)
        for z in (f for f in fs if f in D):
            dz = D[z]
            if all(d == 0 for d in dz):
                continue
            c = sp.diff(expr, z)
            if c == 0:
                continue
            for j, d in enumerate(dz):
                if d != 0:
                    row[j] = row[j] + c * d
        return row

    for zs, gs in blocks:
        zs, gs = list(zs), list(gs)
        n = len(zs)
        J = [[sp.diff(g, z) for z in zs] for g in gs]
        M = [total(g) for g in gs]
        cols = [j for j in range(len(variables)) if any(M[i][j] != 0 for i in range(n))]
        if symbolic:
            if cols:
                sol = -sp.Matrix(J).LUsolve(sp.Matrix([[M[i][j] for j in cols] for i in range(n)]))
            for i, z in enumerate(zs):
                D[z] = [sp.S.Zero] * len(variables)
                for k, j in enumerate(cols):
                    D[z][j] = sol[i, k]
            continue
        if not cols:
            for z in zs:
                D[z] = [sp.S.Zero] * len(variables)
            continue
        tg = [[sp.Dummy(f"d{z.name}_{variables[j].name}") for j in cols] for z in zs]
        if n == 1:
            steps.append(Assign(tg[0], [-M[0][j] / J[0][0] for j in cols]))
        else:
            steps.append(LinSolve(tg, J, [[-M[i][j] for j in cols] for i in range(n)]))
        for i, z in enumerate(zs):
            D[z] = [sp.S.Zero] * len(variables)
            for k, j in enumerate(cols):
                D[z][j] = tg[i][k]
    rows = [total(f) for f in targets]
    return (None if symbolic else steps), rows


def compile(
    equations: StateEquations,
    parameters: Mapping[str | sp.Symbol, Any] | None = None,
    *,
    regularize: bool = True,
    transition: float = DEFAULT_TRANSITION,
    algebraic_guess: Mapping[str, float] | None = None,
    ignore_unknown: bool = False,
    backend: str = "auto",
    sparse: bool | None = None,
):
    """Compile state equations into a fast :class:`NumericModel`.

    Parameters
    ----------
    equations : StateEquations
        From ``LinearGraph.formulate()``.
    parameters : mapping, optional
        A value for every parameter (by name or symbol). Values can be changed later without
        recompiling (:meth:`NumericModel.with_parameters`).
    regularize : bool
        Replace ``signed_sqrt`` and ``sign(a)*sqrt(Abs(a))`` by ``reg_signed_sqrt(a, transition)``
        (default) so the Jacobian stays finite when a flow reverses; ``False`` keeps the exact
        law.
    transition : float
        Half-width of the laminar band of the regularised root, in the units of the root's
        argument (Pa for orifices). Default 1e3 Pa; see :mod:`lgraph.numerics.regularize`.
    algebraic_guess : mapping, optional
        Starting values of algebraic unknowns (default 0); later solves warm-start from the last
        solution.
    ignore_unknown : bool
        Accept parameter names that the equations do not use.
    backend : {"auto", "python", "numba"}
        Right-hand side used by :func:`simulate`: the generated Python code, the same code
        compiled by numba (optional extra ``fast``: several times cheaper per call; seconds of
        compilation once per model, then cached on disk; see :mod:`lgraph.numerics.jit`), or
        (default) Python unless the environment variable ``LGRAPH_BACKEND`` says ``numba``
        (chosen by expected cost: :func:`lgraph.numerics.jit.auto_backend`). Results are the
        same to rounding.
    sparse : bool, optional
        Split each right-hand side into ``A x + B u`` (scipy.sparse, coefficients from the
        parameters) plus the nonlinear remainder, with a sparse Jacobian for the implicit
        solvers (:mod:`lgraph.numerics.linear_split`): the form for models of thousands of
        states. Default: split from ``linear_split.THRESHOLD`` (400) states on. A split model
        runs on the Python backend.

    Returns
    -------
    NumericModel

    Raises
    ------
    ParameterError
        Naming every parameter without a value (and every unknown name).
    CompileError
        If an expression cannot be turned into numeric code.
    """
    from .model import NumericModel

    if not isinstance(equations, StateEquations):
        raise CompileError(f"compile() needs StateEquations, got {type(equations).__name__}")
    values = _resolve_parameters(equations, parameters, ignore_unknown)
    if regularize:
        try:
            transition = parse_number(transition)
        except ValueProblem as exc:
            raise ParameterError(f"transition: {exc}") from None
        if not transition > 0:
            raise ParameterError(f"transition must be > 0 (the half-width of the laminar "
                                 f"band), got {transition!r}")
    key = spec_key(equations, regularize=regularize, transition=transition, sparse=sparse)
    split = key[-1]
    cache = _spec_cache(equations)
    spec = cache.get(key)
    if spec is None:
        spec = build_spec(equations, regularize=regularize, transition=transition, split=split)
        cache[key] = spec
    return NumericModel(spec, values, algebraic_guess=algebraic_guess, backend=backend)


class _SpecCache(dict):
    """The specs generated for one equations object, held by that object: they live as long
    as it (or a model) does, so compiling fresh equations again and again does not accumulate
    code. Not pickled or deep-copied (a copy starts empty)."""

    def __reduce__(self):
        return (_SpecCache, ())


_CACHE_ATTRIBUTE = "_lgraph_compiled_specs"


def spec_key(eqs: StateEquations, *, regularize: bool, transition: float | None,
             sparse: bool | None = None) -> tuple:
    """The key under which :func:`compile` keeps the compiled code of ``eqs`` on them: the
    regularisation and whether the model is split (``sparse``, see :func:`compile`)."""
    from .linear_split import wanted

    return ("spec", bool(regularize), float(transition) if regularize else None,
            wanted(eqs.order, sparse))


def _spec_cache(eqs: StateEquations) -> _SpecCache:
    # StateEquations is frozen and compares by its fields only, so an attribute outside the
    # fields changes neither its value nor its equality
    # (dict.setdefault: threads compiling the same equations get the same cache)
    return eqs.__dict__.setdefault(_CACHE_ATTRIBUTE, _SpecCache())


@slow(lambda eqs, **_: f"generating the numeric code of {eqs.name!r}")
def build_spec(eqs: StateEquations, *, regularize: bool, transition: float,
               split: bool = False) -> Spec:
    """Generate and compile the code for ``eqs`` (see :func:`compile`)."""
    start = _time.perf_counter()
    expanded = eqs.expand()  # named intermediates substituted; cse computes each once
    if split:  # large models: A x + B u (scipy.sparse) + the nonlinear remainder
        from . import linear_split

        split, shown, num = linear_split.prepare(
            expanded, realify=realify, regularize=(
                (lambda e: _regularize(e, transition, expanded.parameters)) if regularize
                else (lambda e: e)))
    else:
        shown = _regularized_equations(expanded, transition) if regularize else expanded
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
    problems += _out_of_range(num)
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
        newton.append(
            Newton(
                b,
                list(blk.unknowns),
                list(blk.residuals),
                [[sp.diff(r, z) for z in blk.unknowns] for r in blk.residuals],
                [_scale(r) for r in blk.residuals],
                list(earlier),
                two_root_form(blk.residuals[0], blk.unknowns[0]) if len(blk.unknowns) == 1
                else None,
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
    # the numba flavour of the right-hand side (compiled only when a model asks for it)
    jmod = CodeModule(namer, hoister, layout=layout, jit=True)
    jpro = [*prologue, *(f"{names[p]} = P[{i}]" for i, p in enumerate(ps)), _K_LOADS]
    if not split:  # a split model runs on the Python backend
        jmod.add_function("rhs", "t, x, u, P, K, W, F", jpro, newton, list(num.rhs),
                          finite_check="_", predict=True)
        jmod.add_function("jac", "t, x, u, P, K, W, F", jpro, [*newton, *dsteps],
                          [e for row in dfdx for e in row], shape=(n, n), finite_check="_",
                          predict=True)
    if split:  # its generated functions hoist constants: before _prepare
        wrappers = linear_split.emit_scalar(split, mod, newton, blocks_sym, xs, ps)
    mod.add_prepare(ps)
    if split:
        mod.lines += wrappers  # rhs, jac, and a _prepare that also builds A and B
    loads = [f"    {names[c]} = K[{i}]" for i, (c, _) in enumerate(hoister.constants)]
    jit_source = "\n".join(
        ln for line in jmod.lines for ln in (loads if line.strip() == _K_LOADS else [line])
    ) + "\n"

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
