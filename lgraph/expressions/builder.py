"""The whitelist builder behind :mod:`lgraph.expressions.parser`: expression text to a sympy
expression.

The text is parsed into a Python syntax tree (:mod:`ast`), its size checked against
:data:`LIMITS`, and the sympy expression is built node by node by :class:`_Builder`, which
accepts only the constructs listed in :mod:`lgraph.expressions.parser` and bounds the numeric work.
A number followed by a unit (``"70 bar"``) is recognised here and handed to
:mod:`lgraph.expressions.quantities`; nothing in this module knows units.

Use :func:`lgraph.expressions.parser.parse_value`; the names here are internal.
"""

from __future__ import annotations

import ast
import math
import re
import warnings

import sympy as sp

__all__ = ["ACROSS", "FUNCTIONS", "LIMITS", "THROUGH", "TIME", "ValueProblem", "parse_text"]

#: Placeholder for an element's own across variable in values and laws.
ACROSS = sp.Symbol("across")
#: Placeholder for an element's own through variable in values and laws.
THROUGH = sp.Symbol("through")
#: Time, written ``t`` in expressions.
TIME = sp.Symbol("t")

FUNCTIONS: dict[str, object] = {
    "Abs": sp.Abs, "abs": sp.Abs, "sign": sp.sign, "sqrt": sp.sqrt, "exp": sp.exp,
    "log": sp.log, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "tanh": sp.tanh,
    "sinh": sp.sinh, "cosh": sp.cosh, "atan": sp.atan, "atan2": sp.atan2, "asin": sp.asin,
    "acos": sp.acos, "Min": sp.Min, "Max": sp.Max, "min": sp.Min, "max": sp.Max,
    "Heaviside": sp.Heaviside, "Piecewise": sp.Piecewise,
}

#: Number of positional arguments each function accepts: (least, most); ``None`` = no limit.
_ARITY: dict[str, tuple[int, int | None]] = {
    "log": (1, 2), "atan2": (2, 2), "Min": (1, None), "Max": (1, None), "min": (1, None),
    "max": (1, None), "Heaviside": (1, 2), "Piecewise": (1, None), "reg_signed_sqrt": (2, 2),
}

#: Bounds on the work one expression may cause (raise them here if a real model needs more).
LIMITS = {
    "characters": 10_000,  # text length
    "nodes": 5_000,  # syntax-tree nodes
    "depth": 100,  # nesting depth
    "exponent": 1_000.0,  # magnitude of a numeric exponent
    "arguments": 20,  # arguments of one Min/Max (nested ones merged, as sympy does)
    "hyperbolic": 2,  # sinh/cosh/tanh nested in one another (sympy's work doubles per level)
    "size": 20_000,  # tree nodes (each sinh/cosh/tanh counts HYPERBOLIC_NODES), also after
}                    # subsystem arguments are substituted

#: What one sinh/cosh/tanh counts in LIMITS["size"] and in the netlist's budget, alone and
#: holding another: sympy's evaluation of one costs about as much as deriving this many plain
#: nodes (measured: ~1 ms alone, ~25-60 ms over another).
HYPERBOLIC_NODES = (50, 2_000)

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_REFUSED_BINOPS = {ast.Mod: "'%'", ast.FloorDiv: "'//'", ast.MatMult: "'@'",
                   ast.LShift: "'<<'", ast.RShift: "'>>'", ast.BitOr: "'|'",
                   ast.BitAnd: "'&'"}
_COMPARE = {ast.Lt: sp.Lt, ast.LtE: sp.Le, ast.Gt: sp.Gt, ast.GtE: sp.Ge, ast.Eq: sp.Eq,
            ast.NotEq: sp.Ne}
_REFUSED = {
    ast.Attribute: "attribute access ('.') is not allowed",
    ast.Subscript: "subscripts ('[...]') are not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.IfExp: "conditional expressions ('a if c else b') are not allowed; use Piecewise",
    ast.BoolOp: "'and'/'or' are not allowed; use Piecewise with one comparison per pair",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.List: "lists are not allowed",
    ast.Set: "sets are not allowed",
    ast.Dict: "dicts are not allowed",
    ast.Starred: "starred arguments are not allowed",
    ast.NamedExpr: "':=' is not allowed",
    ast.JoinedStr: "a string literal is not allowed",
    ast.Await: "'await' is not allowed",
    ast.Yield: "'yield' is not allowed",
    ast.YieldFrom: "'yield' is not allowed",
    ast.Slice: "subscripts ('[...]') are not allowed",
}
_FLOAT = {"exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos,
          "tan": math.tan, "tanh": math.tanh, "sinh": math.sinh, "cosh": math.cosh,
          "atan": math.atan, "asin": math.asin, "acos": math.acos, "atan2": math.atan2,
          "sqrt": math.sqrt, "Abs": abs, "abs": abs,
          "Min": min, "Max": max, "min": min, "max": max}


class ValueProblem(ValueError):
    """A value or law could not be read; the message says why."""


ValueProblem.__module__ = "lgraph.expressions"  # its public home

def known_functions() -> dict[str, object]:
    """Every function an expression may call, by name: :data:`FUNCTIONS` and the public
    functions of :mod:`lgraph.expressions.functions`."""
    names = dict(FUNCTIONS)
    from lgraph.expressions import functions as lf

    for n in getattr(lf, "__all__", ()):
        names[n] = getattr(lf, n)
    return names


class _Refused(Exception):
    """Raised inside the builder; turned into a ValueProblem naming the text."""


#: Operators of a sum or product applied one by one; the rest are flattened at once (one by one,
#: sympy re-flattens the whole chain at each operator: quadratic work in the chain's length).
_PAIRWISE = 16


class _Builder:
    """Build a sympy expression from a whitelisted syntax tree.

    Every visit returns ``(expr, number)`` where ``number`` is the float value of a constant
    subexpression (``None`` otherwise); it bounds the work before sympy computes anything.
    """

    def __init__(self, text: str):
        self.text = text
        self.funcs = known_functions()
        self.depth = 0
        self.memo: dict = {}  # measure() of the subexpressions built so far
        self.hyperbolic = 0  # what the sinh/cosh/tanh built so far count (HYPERBOLIC_NODES)

    def build(self, node: ast.AST, *, condition: bool = False):
        self.depth += 1
        if self.depth > LIMITS["depth"]:
            raise _Refused(f"nested deeper than {LIMITS['depth']} levels")
        try:
            return self._visit(node, condition)
        finally:
            self.depth -= 1

    def _visit(self, node, condition):
        if type(node) in _REFUSED:
            raise _Refused(_REFUSED[type(node)])
        if isinstance(node, ast.Constant):
            return self._constant(node, condition)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                raise _Refused(_REFUSED[ast.BoolOp])
            if isinstance(node.op, ast.Invert):
                raise _Refused("'~' is not allowed")
            e, v = self.build(node.operand)
            return (-e, None if v is None else -v) if isinstance(node.op, ast.USub) else (e, v)
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.Compare):
            return self._compare(node, condition)
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Tuple):
            raise _Refused("a tuple '(a, b)' is only allowed as a (value, condition) pair "
                           "of Piecewise")
        raise _Refused(f"{type(node).__name__} syntax is not allowed")

    def _constant(self, node, condition):
        v = node.value
        if v is True and condition:
            return sp.true, None
        if isinstance(v, bool) or v is None or v is Ellipsis:
            raise _Refused(f"{v!r} is only allowed as the last condition of Piecewise"
                           if v is True else f"{v!r} is not a number")
        if isinstance(v, str | bytes):
            raise _Refused("a string literal is not allowed")
        if isinstance(v, complex):
            raise _Refused(f"{ast.get_source_segment(self.text, node)} is not a real number")
        if isinstance(v, int):
            try:
                f = float(v)
            except OverflowError:
                raise _Refused(f"the integer {_short(str(v))} is beyond floating-point "
                               "range") from None
            return sp.Integer(v), f
        if isinstance(v, float):
            src = ast.get_source_segment(self.text, node) or repr(v)
            if not math.isfinite(v):
                raise _Refused(f"{src} is beyond floating-point range (overflow)")
            if v == 0.0 and re.search(r"[1-9]", src.lower().split("e")[0]):
                raise _Refused(f"{src} is below floating-point range (it would be read as 0)")
            return sp.Float(v), v
        raise _Refused(f"{v!r} is not a number")  # pragma: no cover

    def _name(self, node):
        n = node.id
        if not _NAME.match(n):
            raise _Refused(f"the name {n!r} is not allowed; names start with a letter and use "
                           "only ASCII letters, digits and '_'")
        if n == "pi":
            return sp.pi, math.pi
        if n in self.funcs:
            raise _Refused(f"{n!r} is a function; call it as {n}(...)")
        if n in ("True", "False", "None"):  # pragma: no cover - parsed as constants
            raise _Refused(f"{n} is not a number")
        return sp.Symbol(n), None

    def _binop(self, node):
        op = type(node.op)
        if op in _REFUSED_BINOPS:
            raise _Refused(f"the operator {_REFUSED_BINOPS[op]} is not allowed")
        if op not in _BINOPS:  # pragma: no cover
            raise _Refused(f"the operator {op.__name__} is not allowed")
        if op is not ast.Pow:
            return self._chain(node)
        a, va = self.build(node.left)
        b, vb = self.build(node.right)
        return self._apply(op, a, va, b, vb)

    def _chain(self, node):
        """``a + b - c ...`` or ``a * b / c ...`` left to right without recursing along the
        chain (a long sum is not deep nesting)."""
        family = (ast.Add, ast.Sub) if type(node.op) in (ast.Add, ast.Sub) else (ast.Mult,
                                                                                 ast.Div)
        ops, rights = [], []
        while isinstance(node, ast.BinOp) and type(node.op) in family:
            ops.append(type(node.op))
            rights.append(node.right)
            node = node.left
        a, va = self.build(node)
        rest = []  # after the first operators, the terms are flattened once at the end
        for k, (op, r) in enumerate(zip(reversed(ops), reversed(rights), strict=True)):
            b, vb = self.build(r)
            if k < _PAIRWISE:  # as sympy reads ``a + b + c`` (the forms users know)
                a, va = self._apply(op, a, va, b, vb)
                continue
            _, va = self._apply(op, sp.Integer(family[0] is not ast.Add), va, b, vb)
            rest.append(-b if op is ast.Sub else 1 / b if op is ast.Div else b)
        if rest:  # sympy flattens a long sum or product once, not once per operator
            a = (sp.Add if family[0] is ast.Add else sp.Mul)(a, *rest)
        return a, va

    def _apply(self, op, a, va, b, vb):
        power = op is ast.Pow
        if power and vb is not None and abs(vb) > LIMITS["exponent"]:
            raise _Refused(f"the exponent {_short(str(b))} is too large (the limit is "
                           f"{LIMITS['exponent']:g} in magnitude)")
        v = None
        if va is not None and vb is not None:
            try:
                if op is ast.Add:
                    v = va + vb
                elif op is ast.Sub:
                    v = va - vb
                elif op is ast.Mult:
                    v = va * vb
                elif op is ast.Div:
                    v = va / vb
                else:
                    v = math.pow(va, vb)
            except ZeroDivisionError:
                raise _Refused("division by zero") from None
            except OverflowError:
                raise _Refused("a numeric value is beyond floating-point range "
                               "(overflow)") from None
            except ValueError:  # a negative number to a fractional power: complex
                raise _Refused("a numeric value is not a real number") from None
            self._check_range(v, (va, vb), op is not ast.Add and op is not ast.Sub)
        if op is ast.Add:
            return a + b, v
        if op is ast.Sub:
            return a - b, v
        if op is ast.Mult:
            return a * b, v
        if op is ast.Div:
            if b.is_zero:
                raise _Refused("division by zero")
            return a / b, v
        return a**b, v

    def _check_range(self, v, args, multiplicative):
        if not math.isfinite(v):
            raise _Refused("a numeric value is beyond floating-point range (overflow)")
        if v == 0.0 and multiplicative and all(a != 0.0 for a in args):
            raise _Refused("a numeric value is below floating-point range (underflow to 0)")

    def _compare(self, node, condition):
        if not condition:
            raise _Refused("a comparison is only allowed as the condition of a Piecewise pair")
        if len(node.ops) != 1:
            raise _Refused("chained comparisons are not allowed; use one comparison per "
                           "Piecewise pair")
        a, _ = self.build(node.left)
        b, _ = self.build(node.comparators[0])
        return _COMPARE[type(node.ops[0])](a, b), None

    def _call(self, node):
        f = node.func
        if not isinstance(f, ast.Name):
            raise _Refused("only functions called by their bare name are allowed, "
                           "e.g. sqrt(x)")
        name = f.id
        if not _NAME.match(name):
            raise _Refused(f"the name {name!r} is not allowed; names start with a letter and "
                           "use only ASCII letters, digits and '_'")
        if name not in self.funcs:
            raise _Refused(f"unknown function {name!r}; known functions: "
                           f"{', '.join(sorted(self.funcs))}")
        if node.keywords:
            raise _Refused(f"{name}(): keyword arguments are not allowed")
        lo, hi = _ARITY.get(name, (1, 1))
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if lo == hi else f"{lo} or more" if hi is None else f"{lo} to {hi}"
            raise _Refused(f"{name}() takes {want} argument{'s' if want != '1' else ''}, "
                           f"got {n}")
        if name == "Piecewise":
            return self._piecewise(node), None
        built = [self.build(a) for a in node.args]
        args = [e for e, _ in built]
        vals = [v for _, v in built]
        v = None
        if all(x is not None for x in vals) and name in _FLOAT:
            try:
                v = _FLOAT[name](*vals)
            except OverflowError:
                raise _Refused(f"{name}() of {_short(str(args[0]))} is beyond floating-point "
                               "range (overflow)") from None
            except (ValueError, ZeroDivisionError):
                raise _Refused(f"{name}() of {_short(', '.join(map(str, args)))} is not a "
                               "finite real number") from None
            self._check_range(v, (1.0,), False)
        if name in _BOUNDED:
            problem = bound_call(self.funcs[name], args, self.memo)
            if problem:
                raise _Refused(problem)
        if self.funcs[name] in _HYPERBOLIC:  # each one built is sympy's work, wherever it is
            self.hyperbolic += HYPERBOLIC_NODES[max(_measure(a, {}, self.memo, self.memo)[1]
                                                    for a in args) > 0]
            if self.hyperbolic > LIMITS["size"]:
                raise _Refused(f"too many sinh, cosh or tanh: each counts "
                               f"{HYPERBOLIC_NODES[0]} nodes, or {HYPERBOLIC_NODES[1]} if it "
                               f"holds another (sympy's work for them), and the expression "
                               f"counts more than {LIMITS['size']} "
                               "(lgraph.expressions.LIMITS['size']); use fewer of them")
        try:
            return self.funcs[name](*args), v
        except (TypeError, ValueError) as exc:
            raise _Refused(f"{name}(): {exc}") from None

    def _piecewise(self, node):
        pairs = []
        last = len(node.args) - 1
        for i, a in enumerate(node.args):
            if not isinstance(a, ast.Tuple) or len(a.elts) != 2:
                raise _Refused("Piecewise takes (value, condition) pairs, e.g. "
                               "Piecewise((x, x > 0), (0, True))")
            e, _ = self.build(a.elts[0])
            c, _ = self.build(a.elts[1], condition=True)
            if not isinstance(c, sp.logic.boolalg.Boolean):
                raise _Refused("a Piecewise condition must be a comparison or True")
            pairs.append((e, c))
            if c is sp.true and i != last:
                raise _Refused("only the last Piecewise pair may have the condition True")
        if pairs[-1][1] is not sp.true:
            raise _Refused("the last Piecewise pair must be (value, True), so that every "
                           "case has a value")
        return sp.Piecewise(*pairs)


def _short(s: str, n: int = 40) -> str:
    return s if len(s) <= n else f"{s[:n]}... ({len(s)} characters)"


#: sympy evaluates these through assumption queries whose work doubles per nesting level
_HYPERBOLIC = (sp.sinh, sp.cosh, sp.tanh)
#: n-ary functions whose evaluation compares every pair of (merged) arguments
_NARY = (sp.Min, sp.Max)
_BOUNDED = {"sinh", "cosh", "tanh", "Min", "Max", "min", "max"}


def measure(expr: sp.Basic, replace: dict | None = None, memo: dict | None = None,
            _plain: dict | None = None) -> tuple[int, int, int]:
    """``(size, hyperbolic, arguments)`` of ``expr.xreplace(replace)``, without building it.

    ``size`` counts the nodes of the tree (a shared subexpression at each occurrence, as
    printing, substituting and differentiating visit it), ``hyperbolic`` is the depth of
    sinh/cosh/tanh nested in one another and ``arguments`` the most arguments of one Min or
    Max once sympy merges nested ones. Shared subexpressions are measured once (``memo``), so
    the work is linear in the expression's distinct nodes even when its tree is exponential.
    """
    memo = {} if memo is None else memo
    plain = {} if _plain is None else _plain
    return _measure(expr, replace or {}, memo, plain)[:3]


def measure_parts(expr: sp.Basic, replace: dict | None = None, memo: dict | None = None,
                  plain: dict | None = None) -> tuple:
    """The full measure of ``expr.xreplace(replace)`` as :func:`weight` takes it (see
    :func:`measure`; index 1 is the hyperbolic depth, 2 the Min/Max argument count). Pass
    the same ``memo`` (and ``plain``) dicts to measure many expressions with shared parts."""
    return _measure(expr, replace or {}, {} if memo is None else memo,
                    {} if plain is None else plain)


def _measure(e, replace, memo, plain):
    """(size, hyperbolic, arguments, func, merged count, extra) of one node (see
    :func:`measure`); ``extra`` is what its sinh/cosh/tanh count beyond one node each
    (:data:`HYPERBOLIC_NODES`, at each occurrence, like the size)."""
    if e in replace:
        r = replace[e]
        if r not in plain:
            plain[r] = _measure(r, {}, plain, plain) if isinstance(r, sp.Basic) else (
                1, 0, 0, None, 1, 0)
        return plain[r]
    if e in memo:
        return memo[e]
    parts = [_measure(a, replace, memo, plain) for a in e.args]
    size = 1 + sum(p[0] for p in parts)
    hyp = max((p[1] for p in parts), default=0) + (e.func in _HYPERBOLIC)
    nary = max((p[2] for p in parts), default=0)
    count = 1
    if e.func in _NARY:
        count = sum(p[4] if p[3] is e.func else 1 for p in parts)
        nary = max(nary, count)
    extra = sum(p[5] for p in parts)  # what sinh/cosh/tanh count beyond one node
    if e.func in _HYPERBOLIC:
        extra += HYPERBOLIC_NODES[hyp > 1] - 1
    memo[e] = out = (size, hyp, nary, e.func, count, extra)
    return out


def weight(parts) -> int:
    """The size of the measured nodes ``parts`` (of :func:`_measure`) together, each
    sinh/cosh/tanh counted as :data:`HYPERBOLIC_NODES` says."""
    return sum(p[0] + p[5] for p in parts)


def bound_call(func, args, memo: dict) -> str | None:
    """Why ``func(*args)`` would exceed :data:`LIMITS` (``None`` if it does not)."""
    parts = [_measure(a, {}, memo, memo) for a in args]
    name = func.__name__
    if func in _HYPERBOLIC and max(p[1] for p in parts) >= LIMITS["hyperbolic"]:
        return (f"{name}() of an expression that holds sinh, cosh or tanh nested "
                f"{max(p[1] for p in parts)} deep: these may be nested at most "
                f"{LIMITS['hyperbolic']} deep (lgraph.expressions.LIMITS['hyperbolic']; "
                "sympy's work doubles with each level); "
                "write the inner one with exp, e.g. tanh(x) = (exp(2*x) - 1)/(exp(2*x) + 1)")
    if func in _HYPERBOLIC:
        n = weight(parts) + HYPERBOLIC_NODES[max(p[1] for p in parts) > 0]
        if n > LIMITS["size"]:
            return (f"{name}(): the expression counts {n} nodes, more than "
                    f"{LIMITS['size']} (lgraph.expressions.LIMITS['size']), as each sinh, "
                    f"cosh or tanh counts {HYPERBOLIC_NODES[0]}, or {HYPERBOLIC_NODES[1]} if "
                    "it holds another (sympy's work for them); use fewer of them")
    if func in _NARY:
        n = sum(p[4] if p[3] is func else 1 for p in parts)
        if n > LIMITS["arguments"]:
            return (f"{name}() of {n} arguments (nested {name}() merged, as sympy does); the "
                    f"limit is {LIMITS['arguments']} (sympy compares every pair of them): use "
                    "fewer, or raise lgraph.expressions.LIMITS['arguments'] if the model needs "
                    "them")
    return None


def _count_nodes(tree: ast.AST) -> int:
    return sum(1 for _ in ast.walk(tree))


def _parse_once(text: str, *, units: bool = True) -> sp.Expr:
    """The sympy expression of ``text`` (whitelisted constructs only).

    With ``units``, a text that is ``<number expression> <unit>`` raises
    :class:`lgraph.expressions.quantities.Quantity` (caught by the caller, which knows the
    expected unit)."""
    shown = _short(text, 80)
    if len(text) > LIMITS["characters"]:
        raise ValueProblem(f"cannot read {shown!r}: the expression is too long ({len(text)} "
                           f"characters; the limit is {LIMITS['characters']})")
    bad = sorted({c for c in text if not (c.isascii() and (c.isprintable() or c in " \t\n\r"))})
    if bad:
        raise ValueProblem(f"cannot read {shown!r}: character {bad[0]!r} is not allowed "
                           "(expressions use ASCII letters, digits, operators and spaces)")
    # ``^`` is power with the precedence of ``**`` (as in sympy), so it is replaced before
    # parsing; a string that could contain it is refused anyway
    original = text
    text = re.sub(r"\s", " ", text).replace("^", "**")
    try:
        with warnings.catch_warnings():  # "invalid decimal literal" and the like: refused below
            warnings.simplefilter("ignore")
            tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        if units:
            from lgraph.expressions.quantities import split_unit

            split_unit(re.sub(r"\s", " ", original), shown)
        raise ValueProblem(f"cannot read {shown!r}: not a valid expression "
                           f"({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise ValueProblem(f"cannot read {shown!r}: nested too deeply or too long a chain "
                           "of operators") from None
    except ValueError as exc:
        raise ValueProblem(f"cannot read {shown!r}: {exc}") from None
    if _count_nodes(tree) > LIMITS["nodes"]:
        raise ValueProblem(f"cannot read {shown!r}: the expression is too large (more than "
                           f"{LIMITS['nodes']} terms and operators)")
    try:
        expr, _ = _Builder(text).build(tree.body)
    except _Refused as exc:
        raise ValueProblem(f"cannot read {shown!r}: {exc}") from None
    except RecursionError:  # pragma: no cover - bounded by LIMITS["depth"]
        raise ValueProblem(f"cannot read {shown!r}: nested too deeply") from None
    return expr


#: Texts read recently -> their expression or the problem found (a netlist repeats the same
#: argument in every instance: each text is read once, not once per use).
_READ: dict[tuple, tuple[str, object]] = {}
_READ_MOST = 4096


def parse_text(text: str, *, units: bool = True) -> sp.Expr:
    """The sympy expression of ``text`` (whitelisted constructs only); see :func:`_parse_once`.

    The result (or the problem) of a text is remembered, so reading it again costs no work:
    sympy expressions are immutable, and a problem is raised afresh."""
    from lgraph.expressions.quantities import Quantity

    key = (text, units, tuple(LIMITS.items()))
    hit = _READ.get(key)
    if hit is None:
        try:
            hit = ("expr", _parse_once(text, units=units))
        except ValueProblem as exc:
            hit = ("problem", str(exc))
        except Quantity as q:
            hit = ("quantity", (q.number, q.unit))
        if len(_READ) >= _READ_MOST:
            _READ.clear()
        _READ[key] = hit
    kind, value = hit
    if kind == "expr":
        return value
    if kind == "problem":
        raise ValueProblem(value)
    raise Quantity(*value)
