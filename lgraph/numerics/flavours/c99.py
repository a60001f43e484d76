"""The C99 flavour: the numba flavour's functions as C (:mod:`lgraph.numerics.ccode` builds
the module; FMU export compiles it).

Every generated function is ``int name(double t, const double *x, const double *u, const
double *P, const double *K, double *W, double *F)``: states, inputs, parameters, hoisted
constants and warm starts in, results into ``F``; it returns the numba flavour's status (``0``
done, ``b + 1`` block ``b`` did not converge, ``-1`` a non-finite result) or ``-2`` where the
Python code raises a math error (a checked helper of
:mod:`lgraph.numerics.flavours.c99_runtime` sets the local flag ``_e``; numba raises there).
No globals, no allocation: every local is a ``double`` (or a small fixed-size array) declared
at the top of the function.

What reaches the C text: identifiers from the name table only
(:class:`lgraph.numerics.ccode.CNamer` admits ``[A-Za-z_][A-Za-z0-9_]*`` that is neither a C
keyword nor a name of the runtime, checked again when printed), numbers printed by
:meth:`CPrinter.number` (``repr`` of a finite float, checked against a float pattern),
operators and the runtime's function names. Nothing of a netlist's text is copied.
"""

from __future__ import annotations

import math
import re

import sympy as sp

from lgraph.expressions import functions as lf
from lgraph.numerics.errors import CompileError
from lgraph.numerics.flavours.base import Emitter, newton_parts, result_slots
from lgraph.numerics.printer import _FUNCTIONS, JitPrinter, _band
from lgraph.numerics.steps import Assign, LinSolve, Newton
from lgraph.numerics.warmcode import WarmText

__all__ = ["C_IDENT", "C_RESERVED", "CEmitter", "CPrinter", "c_ident", "c_safe"]

#: what an identifier in generated C may look like
C_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_FLOAT = re.compile(r"-?(\d+\.\d*|\d+)(e[-+]?\d+)?\Z")

#: C99 keywords, the names math.h may define and the names the generated code itself uses
C_RESERVED = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary
t x u P K W F e c zb zp main errno NAN INFINITY HUGE_VAL
sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp exp2 expm1 log log2
log10 log1p sqrt cbrt pow fabs floor ceil round trunc fmod fmin fmax copysign erf erfc tgamma
lgamma hypot isfinite isnan isinf signbit nan
""".split())

I4, I8, I12 = " " * 4, " " * 8, " " * 12


def c_safe(name: str) -> bool:
    """True if ``name`` may name a value in generated C: the identifier pattern, not a C
    keyword or math.h name, not the runtime's ``lg...``, not reserved by C (``_X``, ``__``)."""
    return bool(C_IDENT.match(name)) and name not in C_RESERVED and not name.startswith(
        "lg") and not (len(name) > 1 and name[0] == "_" and (name[1].isupper() or name[1] == "_"))


def c_ident(name: str) -> str:
    """``name`` if it may appear in the C text (:func:`c_safe`), else CompileError (the last
    guard before the text)."""
    if not c_safe(name):
        raise CompileError(f"internal: {name!r} is not a safe C identifier")
    return name


#: function -> C name; True when the helper takes the error flag first
_C_FUNCTIONS: dict[str, tuple[str, bool]] = {
    "sin": ("sin", False), "cos": ("cos", False), "tan": ("tan", False),
    "asin": ("lg_asin", True), "acos": ("lg_acos", True), "atan": ("atan", False),
    "atan2": ("atan2", False), "sinh": ("lg_sinh", True), "cosh": ("lg_cosh", True),
    "tanh": ("tanh", False), "asinh": ("asinh", False), "acosh": ("lg_acosh", True),
    "atanh": ("lg_atanh", True), "exp": ("lg_exp", True), "abs": ("fabs", False),
    "_sign": ("lg_sign", False), "floor": ("lg_floor", True), "ceil": ("lg_ceil", True),
    "erf": ("erf", False), "erfc": ("erfc", False), "_heaviside": ("lg_heaviside", False),
    "_ssqrt": ("lg_ssqrt", False), "_ssq": ("lg_ssq", False), "_rss": ("lg_rss", True),
    "_rss_slope": ("lg_rss_slope", True),
}


class CPrinter(JitPrinter):
    """C expressions with the numba flavour's arithmetic (:class:`JitPrinter`): the same
    helpers as static C functions, checked math and division through the error flag ``_e``.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> pr = CPrinter({x: "x_0", y: "y_0"})
    >>> pr.doprint(sp.sqrt(x)/y + sp.Piecewise((x, x > 0), (0, True)))
    'lg_div(&_e, (lg_sqrt(&_e, x_0)), y_0) + (((x_0 > 0.0)) ? (x_0) : (0.0))'
    """

    def number(self, value) -> str:
        v = complex(value)
        if v.imag != 0:
            raise CompileError(f"complex constant {value} in a real model")
        f = float(v.real)
        if math.isnan(f):
            return "NAN"
        if math.isinf(f):
            return "INFINITY" if f > 0 else "(-INFINITY)"
        s = repr(f)
        if not _FLOAT.match(s):  # pragma: no cover - repr of a finite float
            raise CompileError(f"internal: cannot print {value!r} as a C number")
        return s if ("." in s or "e" in s) else s + ".0"

    def _leaf(self, e) -> str | None:
        if isinstance(e, bool | sp.logic.boolalg.BooleanAtom):
            return "1" if bool(e) else "0"
        if isinstance(e, sp.Symbol):
            got = super()._leaf(e)
            if got == "t":  # time: the functions' argument (reserved for it alone)
                return got
            return c_ident(got) if got is not None else None
        got = super()._leaf(e)
        return {"_nan": "NAN", "_inf": "INFINITY", "(-_inf)": "(-INFINITY)"}.get(got, got)

    def atom(self, e) -> str:
        s = self.doprint(e)
        if C_IDENT.match(s) or _FLOAT.match(s) or s in ("NAN", "INFINITY"):
            return s
        return f"({s})"

    def _logic(self, e) -> str | None:
        if isinstance(e, sp.And):
            return "(" + " && ".join(self.doprint(a) for a in e.args) + ")"
        if isinstance(e, sp.Or):
            return "(" + " || ".join(self.doprint(a) for a in e.args) + ")"
        if isinstance(e, sp.Not):
            return f"(!{self.doprint(e.args[0])})"
        return None

    def _piecewise(self, e) -> str:
        out = "NAN"
        for expr, cond in reversed(e.args):
            if cond is sp.true:
                out = self.doprint(expr)
            else:
                out = f"(({self.doprint(cond)}) ? ({self.doprint(expr)}) : ({out}))"
        return out

    def _divide(self, num: str, den: str) -> str:
        return f"lg_div(&_e, {num}, {den})"

    def _reciprocal(self, x: str) -> str:
        return f"lg_div(&_e, 1.0, {x})"

    def _sqrt(self, x: str) -> str:
        return f"lg_sqrt(&_e, {x})"

    def _real_pow(self, b: str, e: str) -> str:
        return f"lg_pow(&_e, {b}, {e})"

    def _inlined(self, e) -> str | None:
        f = type(e)
        if f is sp.sign:
            return f"lg_sign({self.doprint(e.args[0])})"
        if f is lf.signed_sqrt:
            return f"lg_ssqrt({self.doprint(e.args[0])})"
        if f is lf.signed_square:
            return f"lg_ssq({self.doprint(e.args[0])})"
        if f in (lf.reg_signed_sqrt, lf.reg_signed_sqrt_slope) and e.args[1].is_Number:
            d, c = _band(e)
            helper = "lg_rss_i" if f is lf.reg_signed_sqrt else "lg_rss_slope_i"
            nums = ", ".join(self.number(v) for v in (d, *c))
            return f"{helper}({self.doprint(e.args[0])}, {nums})"
        return None

    def _call(self, e) -> str | None:
        if isinstance(e, sp.DiracDelta):
            return "0.0"
        if isinstance(e, sp.Min | sp.Max):
            fn = "lg_min2" if isinstance(e, sp.Min) else "lg_max2"
            args = [self.doprint(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = f"{fn}({out}, {a})"
            return out
        if isinstance(e, sp.log):
            args = [self.doprint(a) for a in e.args]
            return f"lg_log(&_e, {args[0]}, {args[1] if len(args) > 1 else '0.0'})"
        if not isinstance(e, sp.Function):
            return None
        got = self._inlined(e)
        if got is not None:
            return got
        name = _FUNCTIONS.get(type(e)) or next(
            (n for cls, n in _FUNCTIONS.items() if isinstance(e, cls)), None)
        if name not in _C_FUNCTIONS:
            raise CompileError(f"function {type(e).__name__} in {e} has no C implementation")
        cname, checked = _C_FUNCTIONS[name]
        args = [self.doprint(a) for a in e.args]
        if name == "_heaviside" and len(args) == 1:
            args.append("0.5")
        return f"{cname}({', '.join((['&_e'] if checked else []) + args)})"


class CEmitter(Emitter):
    """Writes one C function of the model (see the module docstring).

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> CEmitter({x: "x_0"}).printer.doprint(sp.exp(x)**2)
    'lg_exp(&_e, 2.0*x_0)'
    """

    printer_class = CPrinter

    def __init__(self, names, layout=None):
        super().__init__(names, layout)
        self.decl: dict[str, int] = {}  # local -> array size (0: a scalar)
        self.closing: list[str] = []

    def local(self, name: str, size: int = 0) -> str:
        c_ident(name)
        self.decl[name] = max(self.decl.get(name, 0), size)
        return name

    def set(self, indent: str, name: str, value: str) -> None:
        self.local(name)
        self.body.append(f"{indent}{name} = {value};")

    # ------------------------------------------------------------------ the function
    def function(self, name, args, prologue, plan, *, shape, finite_check, predict):
        lines = super().function(name, args, prologue, plan, shape=shape,
                                 finite_check=finite_check, predict=predict)
        head, rest = lines[:1 + len(prologue)], lines[1 + len(prologue):]
        scalars = sorted(k for k, v in self.decl.items() if v == 0)
        arrays = sorted(k for k, v in self.decl.items() if v > 0)
        decl = [f"{I4}int _e = 0, _it = 0, _cv = 0, _fb = 0, _e0 = 0;"]
        decl += [f"{I4}double {' = 0.0, '.join(scalars[i:i + 6])} = 0.0;"
                 for i in range(0, len(scalars), 6)]
        decl += [f"{I4}double {a}[{self.decl[a]}];" for a in arrays]
        decl += [f"{I4}(void)_e; (void)_it; (void)_cv; (void)_fb; (void)_e0;"]
        return [*head, *decl, *rest[:-1], "}", ""]

    def header(self, name, args, prologue) -> None:
        if not C_IDENT.match(name):  # pragma: no cover - lgraph's own function names
            raise CompileError(f"internal: {name!r} is not a C identifier")
        self.body += [f"LG_API int {name}({args}) {{", *(I4 + p for p in prologue)]

    def temps(self, temps, indent) -> None:
        wanted = set(temps)
        rep_of = self.plan.rep_of
        for s in self.plan.order:
            if s in wanted:
                self.set(indent, self.names[s], self.pr.doprint(rep_of[s]))

    # ------------------------------------------------------------------ the steps
    def step_assign(self, k: int, step: Assign, exprs) -> None:
        for sym, e in zip(step.targets, exprs, strict=True):
            self.set(I4, self.names[sym], self.pr.doprint(e))
        self.temps(self.plan.at_level(k + 1), I4)

    def step_linsolve(self, k: int, step: LinSolve, exprs) -> None:
        n = len(step.J)
        m = len(step.targets[0])
        body, pr = self.body, self.pr
        for a, size in (("_lj", n * n), ("_lm", n * m), ("_lw", n * (n + 1)), ("_lc", n),
                        ("_ls", n), ("_lx", n * m)):
            self.local(a, size)
        for i in range(n * n):
            body.append(f"{I4}_lj[{i}] = {pr.doprint(exprs[i])};")
        for i in range(n * m):
            body.append(f"{I4}_lm[{i}] = {pr.doprint(exprs[n * n + i])};")
        body.append(f"{I4}lg_lsolve_m({n}, {m}, _lj, _lm, _lw, _lc, _ls, _lx);")
        for i, s in enumerate(step.flat_targets()):
            self.set(I4, self.names[s], f"_lx[{i}]")
        self.temps(self.plan.at_level(k + 1), I4)

    def step_newton(self, k: int, step: Newton, exprs) -> None:
        if step.solution is not None:  # explicit: assigned, stored as the warm start
            z = self.names[step.unknowns[0]]
            self.set(I4, z, self.pr.doprint(exprs[0]))
            self.body += [f"{I4}{ln};" for ln in WarmText(step.index, 1, self.layout).store([z])]
            self.temps(self.plan.at_level(k + 1), I4)
            return
        super().step_newton(k, step, exprs)

    def newton_loop(self, step: Newton, exprs, inner, inner_d, redo) -> None:
        """The Newton loop of :meth:`Emitter.newton_loop`, statement for statement in C."""
        body, names = self.body, self.names
        pr = self.printer
        n = len(step.unknowns)
        zs = [names[z] for z in step.unknowns]
        res, jac, scales, closed = newton_parts(n, exprs)
        b = step.index
        w = WarmText(b, n, self.layout)
        for line in w.load(zs):
            z, _, val = line.partition(" = ")
            self.set(I4, z, val)
        if self.predict:
            self.set(I4, "_zdt", f"t - {w.zt}")
            if not closed:
                body.append(f"{I4}if (0.0 < fabs(_zdt) && fabs(_zdt) <= {w.zh}) {{")
                body += [f"{I8}{z} += {w.slope(i)}*_zdt;" for i, z in enumerate(zs)]
                body.append(f"{I4}}}")
        if closed:
            self.two_root_start(zs[0], [pr.doprint(e) for e in closed])
        body.append(f"{I4}_cv = 0; _fb = 0; _e0 = _e; _e = 0;")
        loop, ind = self.loop_open()
        self.temps(inner, ind)
        fail = self.fail(b)
        if n == 1:
            z = zs[0]
            self.local("_r"), self.local("_d"), self.local("_s"), self.local("_sc")
            body.append(f"{ind}_r = {pr.doprint(res[0])};")
            body.append(f"{ind}if (_cv) break;")
            body.append(f"{ind}_sc = LG_RRES*({pr.doprint(scales[0])});")
            body.append(f"{ind}if (fabs(_r) <= _sc && _sc < INFINITY) break;")
            body.append(f"{ind}if (!(_it & 1)) {{")
            self.temps(inner_d, ind + I4)
            body.append(f"{ind}    _d = {pr.doprint(jac[0][0])};")
            body.append(f"{ind}    if (!(0.0 < fabs(_d) && fabs(_d) < INFINITY)) {fail}")
            body.append(f"{ind}}}")
            body.append(f"{ind}_s = _r/_d;")
            body.append(f"{ind}{z} -= _s;")
            body.append(f"{ind}_cv = fabs(_s) <= LG_RTOL*fabs({z}) && "
                        f"LG_RTOL*fabs({z}) < INFINITY;")
        else:
            for a, size in (("_rv", n), ("_sv", n), ("_jv", n * n), ("_mv", n * (n + 1))):
                self.local(a, size)
            self.local("_sc")
            for i, r in enumerate(res):
                body.append(f"{ind}_rv[{i}] = {pr.doprint(r)};")
            body.append(f"{ind}if (_cv) break;")
            body.append(f"{ind}_cv = 1;")
            for i in range(n):
                body.append(f"{ind}_sc = LG_RRES*({pr.doprint(scales[i])});")
                body.append(f"{ind}_cv = _cv && fabs(_rv[{i}]) <= _sc && _sc < INFINITY;")
            body.append(f"{ind}if (_cv) break;")
            for i in range(n):
                for j in range(n):
                    body.append(f"{ind}_jv[{i * n + j}] = {pr.doprint(jac[i][j])};")
            body.append(f"{ind}lg_lsolve({n}, _jv, _rv, _mv, _sv);")
            body.append(f"{ind}if (!(fabs(_sv[0]) < INFINITY)) {fail}")
            body += [f"{ind}{z} -= _sv[{i}];" for i, z in enumerate(zs)]
            body.append(f"{ind}_cv = 1;")
            body += [f"{ind}_cv = _cv && fabs(_sv[{i}]) <= LG_RTOL*fabs({z}) && "
                     f"LG_RTOL*fabs({z}) < INFINITY;" for i, z in enumerate(zs)]
        self.loop_close(step, zs, redo, loop)
        if self.predict:
            body.append(f"{I4}if (_zdt != 0.0) {{")
            body += [f"{I8}{ln};" for ln in w.store_slopes(zs)]
            body.append(f"{I8}{w.zt} = t;")
            body.append(f"{I8}{w.zh} = 4.0*fabs(_zdt);")
            body.append(f"{I4}}}")
        else:
            body.append(f"{I4}{w.zt} = NAN;")
        body += [f"{I4}{ln};" for ln in w.store(zs)]

    # ------------------------------------------------------------------ hooks
    def loop_open(self) -> tuple[str, str]:
        self.body.append(f"{I4}for (_it = 0; _it < LG_MAXIT; ++_it) {{")
        return I4, I8

    def fail(self, block: int) -> str:
        return "{ _fb = 1; break; }"

    def loop_close(self, step, zs, redo, loop) -> None:
        """After the loop: a failed iteration (no usable slope, no convergence in
        ``LG_MAXIT`` iterations, a math error inside) goes to the fallback solver of the
        runtime (``lg_fallback1``/``lg_fallbackn`` over the block's residual function
        ``lgm_g<b>``, from the warm start in ``W``) as the Python flavour's does; if that
        fails too, the function returns ``b + 1``. The temporaries needed later are then
        recomputed at the fallback's root."""
        body, b, n = self.body, step.index, len(zs)
        earlier = [self.names[z] for z in step.earlier]
        off = self.layout.offsets[b]
        body.append(f"{loop}}}")
        body.append(f"{loop}if (_fb || _it == LG_MAXIT || _e) {{")
        self.local("_fbuf", 3 * n * n + 10 * n)
        body.append(f"{loop}    lg_ctx _cx;")
        if earlier:
            self.local("_zp", len(earlier))
            body += [f"{loop}    _zp[{i}] = {z};" for i, z in enumerate(earlier)]
        body.append(f"{loop}    _cx.t = t; _cx.x = x; _cx.u = u; _cx.P = P; _cx.K = K; "
                    f"_cx.zp = {'_zp' if earlier else '0'};")
        if n == 1:
            body.append(f"{loop}    if (lg_fallback1(lgm_g{b}, &_cx, W[{off}], &{zs[0]}, _fbuf)) "
                        f"return {b + 1};")
        else:
            self.local("_zf", n)
            body.append(f"{loop}    if (lg_fallbackn(lgm_g{b}, &_cx, {n}, W + {off}, _zf, _fbuf)) "
                        f"return {b + 1};")
            body += [f"{loop}    {z} = _zf[{i}];" for i, z in enumerate(zs)]
        body.append(f"{loop}    _e = 0;")
        self.temps(redo, loop + I4)
        body.append(f"{loop}}}")
        body.append(f"{loop}_e |= _e0;")

    def two_root_start(self, z: str, coeffs: list[str]) -> None:
        """:func:`lgraph.numerics.warmcode.two_root_start` in C."""
        names = ["_rt_c0", "_rt_a1", "_rt_s1", "_rt_b1", "_rt_a2", "_rt_s2", "_rt_b2"]
        for nm, c in zip(names, coeffs, strict=True):
            self.set(I4, nm, c)
        for nm in ("_rt_z", "_rt_g1", "_rt_g2", "_rt_A1", "_rt_A2", "_rt_k", "_rt_qa", "_rt_qb",
                   "_rt_qc", "_rt_d", "_rt_q", "_rt_w", "_rt_v"):
            self.local(nm)
        self.body += [
            "    _rt_z = NAN;",
            "    if (_rt_a1*_rt_s1*_rt_a2*_rt_s2 > 0.0) {",
            f"        _rt_g1 = _rt_s1*{z} + _rt_b1 >= 0.0 ? 1.0 : -1.0;",
            f"        _rt_g2 = _rt_s2*{z} + _rt_b2 >= 0.0 ? 1.0 : -1.0;",
            "        _rt_A1 = _rt_a1*_rt_g1;",
            "        _rt_A2 = _rt_a2*_rt_g2;",
            "        _rt_k = _rt_s2/_rt_s1;",
            "        _rt_qa = _rt_A1*_rt_A1 - _rt_g1*_rt_g2*_rt_k*_rt_A2*_rt_A2;",
            "        _rt_qb = 2.0*_rt_c0*_rt_A1;",
            "        _rt_qc = _rt_c0*_rt_c0 - _rt_g2*(_rt_b2 - _rt_k*_rt_b1)*_rt_A2*_rt_A2;",
            "        _rt_d = _rt_qb*_rt_qb - 4.0*_rt_qa*_rt_qc;",
            "        if (_rt_d >= 0.0) {",
            "            _rt_q = _rt_qb >= 0.0 ? -0.5*(_rt_qb + sqrt(_rt_d)) : "
            "-0.5*(_rt_qb - sqrt(_rt_d));",
            "            if (_rt_q != 0.0) {",
            "                _rt_w = _rt_qc/_rt_q;",
            "                _rt_v = _rt_c0 + _rt_A1*_rt_w;",
            "                if (_rt_w >= 0.0 && (_rt_A2 > 0.0 ? _rt_v <= 0.0 : _rt_v >= 0.0)) {",
            "                    _rt_z = (_rt_g1*_rt_w*_rt_w - _rt_b1)/_rt_s1;",
            "                    if (!(_rt_g1*(_rt_s1*_rt_z + _rt_b1) >= 0.0 && "
            "0.0 <= _rt_g2*(_rt_s2*_rt_z + _rt_b2)))",
            "                        _rt_z = NAN;",
            "                }",
            "            }",
            "        }",
            "    }",
            f"    {z} = _rt_z == _rt_z ? _rt_z : lg_two_root(_rt_c0, _rt_a1, _rt_s1, _rt_b1, "
            f"_rt_a2, _rt_s2, _rt_b2, {z});",
        ]

    # ------------------------------------------------------------------ the result
    def result(self, fin, shape, finite_check) -> None:
        body = self.body
        slots = result_slots(fin, shape, lambda i, j: f"F[{i * shape[1] + j}]")
        if shape is not None:
            body.append(f"{I4}for (_it = 0; _it < {shape[0] * shape[1]}; ++_it) F[_it] = 0.0;")
        for t_, _, e in slots:
            self.set(I4, t_, self.pr.doprint(e))
        body.append(f"{I4}if (_e) return LG_MATH;")
        if finite_check:
            self.local("_c")
            body.append(f"{I4}_c = {' + '.join(t_ for t_, _, _ in slots) if slots else '0.0'};")
            body.append(f"{I4}if (_c - _c != 0.0) return LG_NONFINITE;")
        body += [f"{I4}{dst} = {t_};" for t_, dst, _ in slots]
        body.append(f"{I4}return 0;")
