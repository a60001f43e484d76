"""A compiled model's functions as one C99 source (the ``c99`` flavour,
:mod:`lgraph.numerics.flavours.c99`): what FMU export compiles.

:func:`c_source` generates, from the equations a model was compiled from (the same realified
equations, algebraic blocks and warm-start layout as its Python and numba code), a C file with

``int lgm_prepare(const double *P, double *K)``
    the hoisted constants ``K`` from the parameter vector ``P`` (status ``-2``: a math error);
``int lgm_rhs(double t, const double *x, const double *u, const double *P, const double *K,
double *W, double *F)``
    the state derivatives into ``F``;
``int lgm_jac(...)``
    the analytic Jacobian ``dx'/dx`` into ``F`` (row-major);
``int lgm_outputs(...)``
    the model's outputs (every element's across and through variable) into ``F``;
``int lgm_algebraic(...)``
    the algebraic unknowns into ``F``;
``int lgm_g<b>(const lg_ctx *c, const double *zb, double *F)``
    block ``b``'s residuals, Jacobian and scales at ``zb`` (what the fallback solvers of the
    runtime call when Newton fails);

all with the numba flavour's statuses and warm starts ``W``
(:class:`lgraph.numerics.warmcode.WarmLayout`), plus the static helpers they call and
``LGM_N_*`` size macros. Define ``LG_API`` (e.g. ``static``) before including it to change
the functions' linkage.

Example
-------
>>> import lgraph
>>> from lgraph.numerics import compile
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> src = compile(g.formulate(), {"R": 1e3, "C": 1e-6}).c_source()
>>> "LG_API int lgm_rhs(" in src.text, src.states
(True, ('V_C',))
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from types import SimpleNamespace

import sympy as sp

from lgraph.numerics.codegen import CodeModule, Hoister, Namer, temporaries
from lgraph.numerics.errors import CompileError
from lgraph.numerics.flavours.c99 import C_RESERVED, CPrinter, c_ident, c_safe
from lgraph.numerics.flavours.c99_runtime import RUNTIME

__all__ = ["CNamer", "CSource", "c_source"]

_ARGS = ("double t, const double *x, const double *u, const double *P, const double *K, "
         "double *W, double *F")
_LOADS = "/* loads */"


@dataclass(frozen=True)
class CSource:
    """The generated C text and the orders of its vectors.

    Attributes
    ----------
    text : str
        The C99 source.
    states, inputs, parameters, outputs, algebraic : tuple of str
        lgraph's names, in the order of ``x``, ``u`` (inputs, then the input derivatives the
        equations use), ``P``, the outputs and the unknowns.
    derivative_of : tuple of str
        For each input derivative (the last entries of ``inputs``), the input it belongs to.
    n_constants, n_warm : int
        Sizes of ``K`` and ``W``.
    warm_start : tuple of float
        ``W`` at the start of a run.
    identifiers : tuple of str
        Every identifier the name table gave (the only names of the model in the text).
    """

    text: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[str, ...]
    outputs: tuple[str, ...]
    algebraic: tuple[str, ...]
    n_constants: int
    n_warm: int
    warm_start: tuple[float, ...]
    identifiers: tuple[str, ...] = ()
    derivative_of: tuple[str, ...] = ()


class CNamer(Namer):
    """A :class:`~lgraph.numerics.codegen.Namer` whose identifiers are safe C: the name's
    ASCII letters, digits and underscores (any other character becomes ``_``), never a C
    keyword, a math.h name or a runtime name (``lg...``), never two symbols alike.

    Examples
    --------
    >>> import sympy as sp
    >>> n = CNamer()
    >>> n.add(sp.Symbol("P_α"), "p_"), n.add(sp.Symbol("P__"), "p_"), n.add(sp.Symbol("if"), "")
    ('p_P__', 'p_P___1', 's_if')
    """

    def __init__(self, reserved: Iterable[str] = ()):
        super().__init__(set(reserved) | C_RESERVED)

    def add(self, sym: sp.Symbol, prefix: str, name: str | None = None) -> str:
        if sym in self.names:
            return self.names[sym]
        base = re.sub(r"[^A-Za-z0-9_]", "_", name if name is not None else sym.name)
        ident = f"{prefix}{base}"
        k = 1
        if not c_safe(ident):
            ident = f"s_{ident}"
        stem = ident
        while ident in self.used or not c_safe(ident):
            ident = f"{stem}_{k}"
            k += 1
        self.used.add(ident)
        self.names[sym] = c_ident(ident)
        return ident


def _newton_steps(num):
    """The model's Newton steps, as :func:`lgraph.numerics.build._blocks` makes them."""
    from lgraph.numerics.build import _blocks

    b = SimpleNamespace(num=num, newton=[], blocks_sym=[])
    _blocks(b)
    return b.newton, b.blocks_sym


def c_source(spec, warm_start) -> CSource:
    """The C99 source of a compiled model's code (``model.c_source()`` calls it).

    Parameters
    ----------
    spec : lgraph.numerics.spec.Spec
        What was generated for the equations, compiled dense (a model compiled sparse is
        refused: compile it with ``sparse=False``). Input derivatives the equations use
        follow the inputs in ``u`` (:attr:`CSource.inputs`, as the model's input vector has
        them).
    warm_start : sequence of float
        ``W`` at the start of a run (a new run's ``W``).

    Returns
    -------
    CSource
    """
    from lgraph.numerics.symbolic import implicit_derivative

    problems = []
    if spec.split:
        problems.append(f"{spec.name!r} is compiled sparse (linear split); compile it with "
                        "sparse=False for C code")
    if problems:
        raise CompileError(problems)
    sy = spec.symbols
    num = sy["real"]
    # u: the inputs, then the derivatives of those the equations differentiate
    xs, us, zs, ps = list(sy["x"]), [*sy["u"], *sy["ud"]], list(sy["z"]), list(sy["p"])
    namer = CNamer()
    namer.names[num.time] = "t"
    for prefix, syms in (("x_", xs), ("u_", us), ("z_", zs), ("p_", ps)):
        for s in syms:
            namer.add(s, prefix)
    names = namer.names
    hoister = Hoister(ps, namer)
    mod = CodeModule(namer, hoister, flavour="c99", layout=spec.warm_layout)
    newton, blocks_sym = _newton_steps(num)
    prologue = [_LOADS]
    n = len(xs)
    outs = list(num.outputs)
    for step in newton:  # the residual functions the fallback solvers call
        if step.solution is not None:
            continue
        pro = ["const double t = c->t;",
               "const double *x = c->x, *u = c->u, *P = c->P, *K = c->K, *zp = c->zp;",
               "(void)t; (void)x; (void)u; (void)P; (void)K; (void)zp;", _LOADS]
        pro += [f"const double {names[z]} = zb[{i}];" for i, z in enumerate(step.unknowns)]
        pro += [f"const double {names[z]} = zp[{i}]; (void){names[z]};"
                for i, z in enumerate(step.earlier)]
        mod.add_function(f"lgm_g{step.index}", "const lg_ctx *c, const double *zb, double *F",
                         pro, [], step.residual_exprs())
    mod.add_function("lgm_rhs", _ARGS, prologue, newton, list(num.rhs), finite_check="_",
                     predict=True)
    dsteps, dfdx = implicit_derivative(blocks_sym, num.rhs, xs)
    mod.add_function("lgm_jac", _ARGS, prologue, [*newton, *dsteps],
                     [e for row in dfdx for e in row], shape=(n, n), finite_check="_",
                     predict=True)
    mod.add_function("lgm_outputs", _ARGS, prologue, newton, [o.expr for o in outs],
                     finite_check="_", predict=True)
    mod.add_function("lgm_algebraic", _ARGS, prologue, newton, list(zs), finite_check="_",
                     predict=True)
    body = _prepare(namer, hoister, ps) + mod.lines
    consts = [names[s] for s, _ in hoister.constants]
    loads = [("x", [names[s] for s in xs]), ("u", [names[s] for s in us]),
             ("P", [names[p] for p in ps]), ("K", consts)]
    text = "\n".join(_with_loads(body, loads))
    lay = spec.warm_layout
    start = tuple(float(w) for w in warm_start)
    head = [
        f"/* generated by lgraph from {_comment(spec.name)}: C99, no globals, no allocation */",
        RUNTIME,
        f"#define LGM_N_STATES {n}",
        f"#define LGM_N_INPUTS {len(us)}",
        f"#define LGM_N_PARAMETERS {len(ps)}",
        f"#define LGM_N_OUTPUTS {len(outs)}",
        f"#define LGM_N_ALGEBRAIC {len(zs)}",
        f"#define LGM_N_CONSTANTS {len(consts)}",
        f"#define LGM_N_WARM {lay.size}",
        "",
        "/* W at the start of a run (the unknowns' guesses, no times, no slopes) */",
        f"static const double lgm_warm_start[{max(1, lay.size)}] = "
        f"{{{', '.join(CPrinter({}).number(v) for v in start) or '0.0'}}};",
        "",
    ]
    return CSource(
        text="\n".join(head) + "\n" + text + "\n",
        states=tuple(s.name for s in xs), inputs=tuple(u.name for u in us),
        parameters=tuple(p.name for p in ps), outputs=tuple(o.symbol.name for o in outs),
        algebraic=tuple(z.name for z in zs), n_constants=len(consts), n_warm=lay.size,
        warm_start=start, identifiers=tuple(sorted(set(names.values()) - {"t"})),
        derivative_of=tuple(spec.inputs[i] for i in spec.derivative_of))


def _comment(name: str) -> str:
    """A model name inside a C comment: ASCII letters, digits, ``_-. `` only."""
    return re.sub(r"[^A-Za-z0-9_. -]", "_", name)[:80]


def _prepare(namer: CNamer, hoister: Hoister, ps: list[sp.Symbol]) -> list[str]:
    """``lgm_prepare``: the hoisted constants, after every function has hoisted its own."""
    names = namer.names
    pr = CPrinter(names)
    lines = ["LG_API int lgm_prepare(const double *P, double *K) {", "    int _e = 0;",
             _LOADS]
    syms = [s for s, _ in hoister.constants]
    exprs = [e for _, e in hoister.constants]
    if exprs:
        reps, red = sp.cse(exprs, symbols=temporaries(namer, "_q"), order="none")
        for s, e in reps:
            lines.append(f"    const double {c_ident(names[s])} = {pr.doprint(e)};")
        for i, e in enumerate(red):
            lines.append(f"    K[{i}] = {pr.doprint(e)};")
    lines += ["    (void)P; (void)K; (void)_e;",
              "    return _e ? LG_MATH : 0;", "}", ""]
    del syms
    return lines


def _with_loads(lines: list[str], vectors: list[tuple[str, list[str]]]) -> list[str]:
    """Replace each function's load marker by the loads of the states, inputs, parameters
    and constants (``(vector, names)``) its body reads."""
    out: list[str] = []
    func: list[str] = []
    for line in [*lines, ""]:
        func.append(line)
        if line == "}" or line == "":
            if any(ln.strip() == _LOADS for ln in func):
                used = set(re.findall(r"\b[A-Za-z_][A-Za-z0-9_]*\b", "\n".join(func)))
                loads = [f"    const double {nm} = {vec}[{i}];" for vec, nms in vectors
                         for i, nm in enumerate(nms) if nm in used]
                func = [ln for f_ in func for ln in (loads if f_.strip() == _LOADS else [f_])]
            out += func
            func = []
    return out
