"""Print sympy expressions as plain-float Python scalar code (``math`` functions, no numpy).

For the small dense systems of lumped physics, scalar code on Python floats is several times
faster per call than numpy array code. The printer maps every symbol through a name table, prints
numbers as float literals, integer powers as products, ``sqrt`` as ``sqrt`` and other fractional
powers through ``math.pow`` (which raises on a negative base instead of silently returning a
complex number as ``**`` would).
"""

from __future__ import annotations

import math

import sympy as sp

from lgraph.expressions import functions as lf
from lgraph.numerics.errors import CompileError

__all__ = ["JitPrinter", "ScalarPrinter", "VectorPrinter", "runtime_helpers", "vector_helpers"]

#: sympy function class -> name of the helper or math function in the generated module.
_FUNCTIONS: dict[type, str] = {
    sp.sin: "sin",
    sp.cos: "cos",
    sp.tan: "tan",
    sp.asin: "asin",
    sp.acos: "acos",
    sp.atan: "atan",
    sp.atan2: "atan2",
    sp.sinh: "sinh",
    sp.cosh: "cosh",
    sp.tanh: "tanh",
    sp.asinh: "asinh",
    sp.acosh: "acosh",
    sp.atanh: "atanh",
    sp.exp: "exp",
    sp.Abs: "abs",
    sp.sign: "_sign",
    sp.floor: "floor",
    sp.ceiling: "ceil",
    sp.Min: "min",
    sp.Max: "max",
    sp.erf: "erf",
    sp.erfc: "erfc",
    sp.Heaviside: "_heaviside",
    lf.signed_sqrt: "_ssqrt",
    lf.signed_square: "_ssq",
    lf.reg_signed_sqrt: "_rss",
    lf.reg_signed_sqrt_slope: "_rss_slope",
}

_RELATIONS = {"<": "<", "<=": "<=", ">": ">", ">=": ">=", "==": "==", "!=": "!="}


def _sign(x):
    return (x > 0.0) - (x < 0.0)


def _heaviside(x, h0=0.5):
    return 1.0 if x > 0.0 else (0.0 if x < 0.0 else h0)


def _ssqrt(x):
    return math.copysign(math.sqrt(abs(x)), x)


def _ssq(x):
    return x * abs(x)


def _rss(x, d):
    a = abs(x)
    if a >= d:
        return math.copysign(math.sqrt(a), x)
    s = x / d
    s2 = s * s
    return math.sqrt(d) * s * (45.0 + s2 * (-18.0 + 5.0 * s2)) * 0.03125


def _rss_slope(x, d):
    a = abs(x)
    if a >= d:
        return 0.5 / math.sqrt(a)
    s2 = (x / d) ** 2
    return (45.0 + s2 * (-54.0 + 25.0 * s2)) * 0.03125 / math.sqrt(d)


def _log(x, base=None):
    return math.log(x) if base is None else math.log(x, base)


#: math functions generated code calls by name
_MATH = tuple(
    "sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp sqrt floor ceil "
    "erf erfc".split()
)


def runtime_helpers() -> dict[str, object]:
    """Names available to generated code (math functions and the helpers above)."""
    names = {n: getattr(math, n) for n in _MATH}
    names.update(
        _sign=_sign,
        _heaviside=_heaviside,
        _ssqrt=_ssqrt,
        _ssq=_ssq,
        _rss=_rss,
        _rss_slope=_rss_slope,
        _log=_log,
        _pow=math.pow,
        _nan=math.nan,
        _inf=math.inf,
    )
    return names


def _band(e) -> tuple[float, tuple[float, float, float]]:
    """Transition ``d`` of a regularised root (or its slope) and the coefficients of its
    laminar-band polynomial in ``x``: ``x (c1 + x^2 (c3 + c5 x^2))`` for the root,
    ``c0 + x^2 (c2 + c4 x^2)`` for the slope (see :mod:`lgraph.expressions.functions`)."""
    d = float(e.args[1])
    if not d > 0.0:
        raise CompileError(f"{e}: the transition must be > 0")
    sd = math.sqrt(d)
    if type(e) is lf.reg_signed_sqrt:
        return d, (45 / (32 * sd), -18 / (32 * sd * d**2), 5 / (32 * sd * d**4))
    return d, (45 / (32 * sd), -54 / (32 * sd * d**2), 25 / (32 * sd * d**4))


class ScalarPrinter:
    """Print expressions whose symbols are all in ``names`` (symbol -> Python identifier)."""

    #: inline the hot piecewise helpers (a Python call costs more than their arithmetic)
    inline = True

    def __init__(self, names: dict[sp.Symbol, str]):
        self.names = names
        self._walrus = 0

    def _bind(self, e) -> tuple[str, str]:
        """``(first, again)``: code that evaluates ``e`` once and names its value."""
        s = self.doprint(e)
        if s.isidentifier():
            return s, s
        w = f"_w{self._walrus}"
        self._walrus += 1
        return f"({w} := {s})", w

    def _inlined(self, e) -> str | None:
        f = type(e)
        if f is sp.sign:
            a, w = self._bind(e.args[0])
            return f"(1.0 if {a} > 0.0 else (-1.0 if {w} < 0.0 else 0.0))"
        if f is lf.signed_sqrt:
            a, w = self._bind(e.args[0])
            return f"(sqrt({w}) if {a} >= 0.0 else -sqrt(-{w}))"
        if f is lf.signed_square:
            a, w = self._bind(e.args[0])
            return f"({a}*abs({w}))"
        if f in (lf.reg_signed_sqrt, lf.reg_signed_sqrt_slope) and e.args[1].is_Number:
            d, (c1, c3, c5) = _band(e)
            a, w = self._bind(e.args[0])
            dd = repr(d)
            if f is lf.reg_signed_sqrt:
                poly = f"{w}*({c1!r} + {w}*{w}*({c3!r} + {c5!r}*{w}*{w}))"
                return f"(sqrt({w}) if {a} >= {dd} else (-sqrt(-{w}) if {w} <= -{dd} else {poly}))"
            poly = f"{c1!r} + {w}*{w}*({c3!r} + {c5!r}*{w}*{w})"
            return (
                f"(0.5/sqrt({w}) if {a} >= {dd} else (0.5/sqrt(-{w}) if {w} <= -{dd} "
                f"else {poly}))"
            )
        return None

    # -------------------------------------------------------------- helpers
    def atom(self, e) -> str:
        """Print ``e`` so that it can be an operand of any operator."""
        s = self.doprint(e)
        if s.isidentifier() or (s[0].isdigit() and s.replace(".", "").replace("e-", "").isdigit()):
            return s
        return f"({s})"

    @staticmethod
    def number(value) -> str:
        v = complex(value)
        if v.imag != 0:
            raise CompileError(f"complex constant {value} in a real model")
        return repr(float(v.real))

    # -------------------------------------------------------------- printing
    def doprint(self, e) -> str:
        """Python source of ``e`` (every symbol in it must have a name).

        Examples
        --------
        >>> import sympy as sp
        >>> x = sp.Symbol("x")
        >>> ScalarPrinter({x: "x_0"}).doprint(sp.exp(-x/2) + sp.Abs(x)**sp.Rational(3, 2))
        '_pow(abs(x_0), 1.5) + exp(-0.5*x_0)'
        """
        for part in (self._leaf, self._operation, self._logic, self._call):
            got = part(e)
            if got is not None:
                return got
        raise CompileError(f"cannot generate numeric code for {e!r} ({type(e).__name__})")

    def _leaf(self, e) -> str | None:
        """Booleans, symbols and numbers (None: something else, or a number expression that
        does not evaluate to a real float and is printed as an expression)."""
        if isinstance(e, bool | sp.logic.boolalg.BooleanAtom):
            return "True" if bool(e) else "False"
        if isinstance(e, sp.Symbol):
            try:
                return self.names[e]
            except KeyError:
                raise CompileError(f"symbol {e} has no value in the generated code") from None
        if e.is_Number or (e.is_number and not e.free_symbols and not e.is_Relational):
            if e is sp.nan:
                return "_nan"
            if e in (sp.oo, -sp.oo):
                return "_inf" if e is sp.oo else "(-_inf)"
            if e.is_Number:
                return self.number(e)
            try:
                return self.number(sp.N(e, 17))
            except (TypeError, CompileError):
                pass
        return None

    def _operation(self, e) -> str | None:
        """Sums, products, powers, piecewise expressions and relations."""
        if e.is_Add:
            return self._add(e)
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            return self._pow(e.base, e.exp)
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e)
        if e.is_Relational:
            op = _RELATIONS.get(e.rel_op)
            if op is None:
                raise CompileError(f"unsupported relation {e}")
            return f"({self.atom(e.lhs)} {op} {self.atom(e.rhs)})"
        return None

    def _logic(self, e) -> str | None:
        if isinstance(e, sp.And):
            return "(" + " and ".join(self.doprint(a) for a in e.args) + ")"
        if isinstance(e, sp.Or):
            return "(" + " or ".join(self.doprint(a) for a in e.args) + ")"
        if isinstance(e, sp.Not):
            return f"(not {self.doprint(e.args[0])})"
        return None

    def _call(self, e) -> str | None:
        """Function applications: inlined helpers, math functions, lgraph's functions."""
        if isinstance(e, sp.DiracDelta):
            return "0.0"  # derivative of sign/Heaviside away from their jump
        if isinstance(e, sp.Min | sp.Max):
            fn = "min" if isinstance(e, sp.Min) else "max"
            return f"{fn}({', '.join(self.doprint(a) for a in e.args)})"
        if isinstance(e, sp.log):
            return f"_log({', '.join(self.doprint(a) for a in e.args)})"
        if not isinstance(e, sp.Function):
            return None
        if self.inline:
            got = self._inlined(e)
            if got is not None:
                return got
        name = _FUNCTIONS.get(type(e))
        if name is None:
            name = next((n for cls, n in _FUNCTIONS.items() if isinstance(e, cls)), None)
        if name is None:
            raise CompileError(
                f"function {type(e).__name__} in {e} has no numeric implementation; use "
                "math functions or those of lgraph.expressions.functions"
            )
        return f"{name}({', '.join(self.doprint(a) for a in e.args)})"

    def _add(self, e) -> str:
        terms = list(e.args)
        # numbers last reads better and keeps a constant offset in one place
        terms.sort(key=lambda a: a.is_Number)
        out = ""
        for i, a in enumerate(terms):
            neg = a.could_extract_minus_sign()
            body = self.doprint(-a) if neg else self.doprint(a)
            if i == 0:
                out = f"-{body}" if neg else body
            else:
                out += f" - {body}" if neg else f" + {body}"
        return out

    def _mul(self, e) -> str:
        coeff, rest = e.as_coeff_Mul()
        num: list[str] = []
        den: list[str] = []
        for f in sp.Mul.make_args(rest):
            if f.is_Pow and f.exp.is_Number and f.exp < 0:
                den.append(self._pow(f.base, -f.exp))
            else:
                num.append(self.atom(f))
        sign = ""
        if coeff == -1:
            sign = "-"
        elif coeff != 1:
            if coeff < 0:
                sign = "-"
                coeff = -coeff
            num.insert(0, self.number(coeff))
        body = "*".join(num) if num else "1.0"
        if den:
            body = self._divide(body, den[0] if len(den) == 1 else "(" + "*".join(den) + ")")
        return f"{sign}{body}"

    def _divide(self, num: str, den: str) -> str:
        """``num / den`` in this flavour (the C flavour checks the division)."""
        return f"{num}/{den}"

    def _pow(self, base, exp) -> str:
        """``base**exp``: small integer powers of a name multiplied out, square roots, and
        the flavour's hooks (:meth:`_multiplied`, :meth:`_int_pow`, :meth:`_reciprocal`,
        :meth:`_sqrt`, :meth:`_real_pow`) for the rest."""
        if exp.is_Integer:
            n = int(exp)
            if n == 1:
                return self.atom(base)
            if n < 0:
                return self._reciprocal(self._pow(base, -exp))
            b = self.atom(base)
            if self._multiplied(base, b, n):
                return "(" + "*".join([b] * n) + ")"
            return self._int_pow(base, b, n)
        if exp == sp.S.Half:
            return self._sqrt(self.doprint(base))
        if exp == -sp.S.Half:
            return self._reciprocal(self._sqrt(self.doprint(base)))
        return self._real_pow(self.doprint(base), self.doprint(exp))

    def _multiplied(self, base, b: str, n: int) -> bool:
        """Whether ``b**n`` (``b`` printed from ``base``, ``n >= 2``) is written ``b*b...``."""
        return n <= 3 and (isinstance(base, sp.Symbol) or b.isidentifier())

    def _int_pow(self, base, b: str, n: int) -> str:
        return f"({b}**{n})"

    def _reciprocal(self, x: str) -> str:
        return f"(1.0/{x})"

    def _sqrt(self, x: str) -> str:
        return f"sqrt({x})"

    def _real_pow(self, b: str, e: str) -> str:
        return f"_pow({b}, {e})"

    def _piecewise(self, e) -> str:
        out = "_nan"
        for expr, cond in reversed(e.args):
            if cond is sp.true:
                out = self.doprint(expr)
            else:
                out = f"({self.doprint(expr)} if {self.doprint(cond)} else {out})"
        return out


def _sign_i(a):
    return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)


def _ssqrt_i(a):
    return math.sqrt(a) if a >= 0.0 else -math.sqrt(-a)


def _ssq_i(a):
    return a * abs(a)


def _rss_i(a, d, c1, c3, c5):
    if a >= d:
        return math.sqrt(a)
    if a <= -d:
        return -math.sqrt(-a)
    return a * (c1 + a * a * (c3 + c5 * a * a))


def _rss_slope_i(a, d, c0, c2, c4):
    if a >= d:
        return 0.5 / math.sqrt(a)
    if a <= -d:
        return 0.5 / math.sqrt(-a)
    return c0 + a * a * (c2 + c4 * a * a)


def _ranged(r, x):
    """``r`` (a function's value at finite or infinite ``x``), or OverflowError as Python's
    math module raises for a finite ``x`` whose value overflows."""
    if (r == math.inf or r == -math.inf) and x - x == 0.0:
        raise OverflowError("math range error")
    return r


def _c_sqrt(x):
    if not x >= 0.0:
        raise ValueError("math domain error")
    return math.sqrt(x)


def _c_log(x, base=0.0):
    if not x > 0.0 or base < 0.0 or base == 1.0:
        raise ValueError("math domain error")
    return math.log(x) if base == 0.0 else math.log(x) / math.log(base)


def _c_exp(x):
    return _ranged(math.exp(x), x)


def _c_sinh(x):
    return _ranged(math.sinh(x), x)


def _c_cosh(x):
    return _ranged(math.cosh(x), x)


def _c_asin(x):
    if not -1.0 <= x <= 1.0:
        raise ValueError("math domain error")
    return math.asin(x)


def _c_acos(x):
    if not -1.0 <= x <= 1.0:
        raise ValueError("math domain error")
    return math.acos(x)


def _c_acosh(x):
    if not x >= 1.0:
        raise ValueError("math domain error")
    return math.acosh(x)


def _c_atanh(x):
    if not -1.0 < x < 1.0:
        raise ValueError("math domain error")
    return math.atanh(x)


def _c_floor(x):
    if not x - x == 0.0:
        raise ValueError("cannot floor a non-finite value")
    return float(math.floor(x)) if abs(x) < 4.5e15 else x


def _c_ceil(x):
    if not x - x == 0.0:
        raise ValueError("cannot ceil a non-finite value")
    return float(math.ceil(x)) if abs(x) < 4.5e15 else x


def _c_pow(b, e):
    if b == 0.0 and e < 0.0:
        raise ZeroDivisionError("0.0 cannot be raised to a negative power")
    if b < 0.0 and e != math.floor(e):
        raise ValueError("math domain error")  # Python gives a complex number
    r = b**e
    if (r == math.inf or r == -math.inf) and b - b == 0.0 and e - e == 0.0:
        raise OverflowError("math range error")
    return r


#: What the numba flavour calls for the math functions that raise in Python on a domain or
#: range error (numba would return NaN or infinity, which later arithmetic can hide): the
#: compiled code raises too, and the call is handed to the Python code.
CHECKED = {"sqrt": _c_sqrt, "_log": _c_log, "exp": _c_exp, "sinh": _c_sinh, "cosh": _c_cosh,
           "asin": _c_asin, "acos": _c_acos, "acosh": _c_acosh, "atanh": _c_atanh,
           "floor": _c_floor, "ceil": _c_ceil, "_pow": _c_pow}

#: Functions with the arithmetic of :meth:`ScalarPrinter._inlined`, for the numba flavour.
INLINE_AS_CALLS = {"_sign_i": _sign_i, "_ssqrt_i": _ssqrt_i, "_ssq_i": _ssq_i, "_rss_i": _rss_i,
                   "_rss_slope_i": _rss_slope_i}


class JitPrinter(ScalarPrinter):
    """Like :class:`ScalarPrinter`, for the numba flavour: what the Python flavour inlines is
    a call to a function with the very same arithmetic (numba compiles and inlines it; the
    inlined text needs ``:=``, which numba rejects), so both flavours round alike."""

    def _bind(self, e) -> tuple[str, str]:
        s = self.doprint(e)
        return s, s

    def _multiplied(self, base, b: str, n: int) -> bool:
        return n <= 3 and b.isidentifier()

    def _int_pow(self, base, b: str, n: int) -> str:
        # integer powers above 3 through pow() with a float exponent, as CPython computes
        # ``x**5`` (numba multiplies out integer literals: other rounding)
        return self._real_pow(self.doprint(base), repr(float(n)))

    def _inlined(self, e) -> str | None:
        f = type(e)
        if f is sp.sign:
            return f"_sign_i({self.doprint(e.args[0])})"
        if f is lf.signed_sqrt:
            return f"_ssqrt_i({self.doprint(e.args[0])})"
        if f is lf.signed_square:
            return f"_ssq_i({self.doprint(e.args[0])})"
        if f in (lf.reg_signed_sqrt, lf.reg_signed_sqrt_slope) and e.args[1].is_Number:
            d, c = _band(e)
            helper = "_rss_i" if f is lf.reg_signed_sqrt else "_rss_slope_i"
            return f"{helper}({self.doprint(e.args[0])}, {d!r}, {c[0]!r}, {c[1]!r}, {c[2]!r})"
        return None


class VectorPrinter(ScalarPrinter):
    """Like :class:`ScalarPrinter`, for numpy arrays (evaluated over a whole time grid)."""

    inline = False

    def _piecewise(self, e) -> str:
        out = "_nan"
        for expr, cond in reversed(e.args):
            if cond is sp.true:
                out = self.doprint(expr)
            else:
                out = f"_where({self.doprint(cond)}, {self.doprint(expr)}, {out})"
        return out

    def doprint(self, e) -> str:
        if isinstance(e, sp.And | sp.Or):
            fn = "_and" if isinstance(e, sp.And) else "_or"
            return f"{fn}({', '.join(self.doprint(a) for a in e.args)})"
        if isinstance(e, sp.Not):
            return f"_not({self.doprint(e.args[0])})"
        return super().doprint(e)


def _vmin(*a):
    import numpy as np

    return np.minimum.reduce(np.broadcast_arrays(*a))


def _vmax(*a):
    import numpy as np

    return np.maximum.reduce(np.broadcast_arrays(*a))


def vector_helpers() -> dict[str, object]:
    """numpy versions of every name :func:`runtime_helpers` provides."""
    import numpy as np
    from scipy import special

    def log(x, base=None):
        return np.log(x) if base is None else np.log(x) / np.log(base)

    names = {
        n: getattr(np, n)
        for n in (
            "sin cos tan sinh cosh tanh exp sqrt floor ceil".split()
        )
    }
    names.update(
        asin=np.arcsin,
        acos=np.arccos,
        atan=np.arctan,
        atan2=np.arctan2,
        asinh=np.arcsinh,
        acosh=np.arccosh,
        atanh=np.arctanh,
        erf=special.erf,
        erfc=special.erfc,
        abs=np.abs,
        min=_vmin,
        max=_vmax,
        _sign=np.sign,
        _heaviside=lambda x, h0=0.5: np.heaviside(x, h0),
        _ssqrt=lf.signed_sqrt._imp_,
        _ssq=lf.signed_square._imp_,
        _rss=lf.reg_signed_sqrt._imp_,
        _rss_slope=lf.reg_signed_sqrt_slope._imp_,
        _log=log,
        _pow=np.power,
        _nan=math.nan,
        _inf=math.inf,
        _where=np.where,
        _and=lambda *a: np.logical_and.reduce(np.broadcast_arrays(*a)),
        _or=lambda *a: np.logical_or.reduce(np.broadcast_arrays(*a)),
        _not=np.logical_not,
    )
    return names
