"""Reading element values and laws: numbers, strings or sympy expressions.

Strings are untrusted (they come from netlists and parameter files): they are read by a
small parser of their own, never evaluated. The text is parsed into a Python syntax tree
(:mod:`ast`) and only these constructs are accepted; the sympy expression is built from the
tree node by node:

- names (ASCII letters, digits and ``_``, starting with a letter): every name is a plain
  :class:`sympy.Symbol`, except ``pi`` and ``t`` (time). So ``I``, ``E``, ``N``, ``S`` or
  ``beta`` are symbols (a current, a modulus, a ratio), never sympy's imaginary unit, Euler's
  number or functions;
- integer and decimal literals (``2``, ``1.5e-3``);
- ``+ - * / **`` and ``^`` (also power, with the precedence of ``**``), unary ``-``, ``+``;
- calls, by bare name with positional arguments, of the functions in :data:`FUNCTIONS` and
  of :mod:`lgraph.functions`;
- comparisons (``<``, ``<=``, ``>``, ``>=``, ``==``, ``!=``) and ``True``, only as the
  condition of a ``Piecewise((expr, condition), ..., (expr, True))`` pair.

Everything else (strings, attribute access, subscripts, lambdas, comprehensions, ``if``
expressions, ``and``/``or``/``not``, keyword or starred arguments, ``%``, ``//``, bit
operators) is refused with a :class:`ValueProblem` that says what is not allowed. The work is
bounded: the text length, the number of syntax nodes, the nesting depth and the magnitude of
numeric exponents are limited, and numeric subexpressions must stay within floating-point
range (``1e-400``, ``10**10**10`` and ``exp(exp(exp(100)))`` are refused, not computed).

In an element's value or law, ``across`` and ``through`` stand for the element's own
variables.

Examples
--------
>>> parse_value("C_R*through*Abs(through)")
C_R*through*Abs(through)
>>> parse_value("N^2")
N**2
>>> parse_value("Piecewise((k*x, x > 0), (0, True))")
Piecewise((k*x, x > 0), (0, True))
>>> parse_value("sqrt('x')")
Traceback (most recent call last):
...
lgraph.expressions.ValueProblem: cannot read "sqrt('x')": a string literal is not allowed
"""

from __future__ import annotations

import ast
import math
import numbers
import re
import sys
import warnings

import sympy as sp

__all__ = [
    "ACROSS", "FUNCTIONS", "LIMITS", "THROUGH", "TIME", "ValueProblem", "parse_number",
    "parse_value", "unit_of",
]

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
}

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


def _functions() -> dict[str, object]:
    names = dict(FUNCTIONS)
    from . import functions as lf

    for n in getattr(lf, "__all__", ()):
        names[n] = getattr(lf, n)
    return names


class _Refused(Exception):
    """Raised inside the builder; turned into a ValueProblem naming the text."""


class _Builder:
    """Build a sympy expression from a whitelisted syntax tree.

    Every visit returns ``(expr, number)`` where ``number`` is the float value of a constant
    subexpression (``None`` otherwise); it bounds the work before sympy computes anything.
    """

    def __init__(self, text: str):
        self.text = text
        self.funcs = _functions()
        self.depth = 0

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
        for op, r in zip(reversed(ops), reversed(rights), strict=True):
            b, vb = self.build(r)
            a, va = self._apply(op, a, va, b, vb)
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


def _count_nodes(tree: ast.AST) -> int:
    return sum(1 for _ in ast.walk(tree))


class _Quantity(Exception):
    """Raised by :func:`_parse_text` for ``<number expression> <unit>``."""

    def __init__(self, number: sp.Expr, unit: str):
        super().__init__(unit)
        self.number, self.unit = number, unit


#: Where a unit may start: a space after something that ends an expression, then a letter.
_UNIT_START = re.compile(r"(?<=[A-Za-z0-9_.)])\s+(?=[A-Za-z])")


def _split_unit(text: str, shown: str) -> None:
    """Raise :class:`_Quantity` if ``text`` is ``<number expression> <unit>``.

    The split is at the first space (followed by a letter) whose head is a valid expression,
    among those that leave at most ``MAX_CHARACTERS`` of :mod:`lgraph.units` for the unit
    (which bounds the attempts); the head must be a number (no names other than ``pi`` and
    functions)."""
    from .units import MAX_CHARACTERS

    for m in _UNIT_START.finditer(text):
        head, tail = text[:m.start()], text[m.end():]
        if len(tail) > MAX_CHARACTERS:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ast.parse(head.replace("^", "**"), mode="eval")
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            continue
        number = _parse_text(head, units=False)
        if not number.is_number:
            names = ", ".join(sorted(s.name for s in number.free_symbols))
            raise ValueProblem(f"cannot read {shown!r}: a unit ({tail!r}) may only follow a "
                               f"number, but {_short(head, 40)!r} uses {names}; write the "
                               "expression in SI units without a unit")
        raise _Quantity(number, tail.strip())


def _parse_text(text: str, *, units: bool = True) -> sp.Expr:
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
            _split_unit(re.sub(r"\s", " ", original), shown)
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


def _sympy_units(value: sp.Basic) -> bool:
    """True if ``value`` holds :mod:`sympy.physics.units` quantities (loaded only if used)."""
    if "sympy.physics.units" not in sys.modules:
        return False
    from sympy.physics.units.quantities import Quantity

    return bool(value.atoms(Quantity))


def _no_unit_here(text: str, unit_text: str) -> ValueProblem:
    return ValueProblem(f"cannot read {_short(text, 80)!r}: a unit ({unit_text!r}) is accepted "
                        "only where the expected unit is known (a component parameter, an "
                        "element's value, a netlist parameter, --set); here write the value "
                        "in SI units, without a unit")


def _quantity(q: _Quantity, text: str, unit: str | None) -> sp.Expr:
    if unit is None:
        raise _no_unit_here(text, q.unit)
    from .units import quantity_to_si

    try:
        number = complex(q.number)
    except (TypeError, ValueError, OverflowError):
        raise ValueProblem(f"cannot read {_short(text, 80)!r}: not a real number") from None
    if number.imag != 0 or not math.isfinite(number.real):
        raise ValueProblem(f"cannot read {_short(text, 80)!r}: not a finite real number")
    return sp.Float(quantity_to_si(number.real, q.unit, expected=unit, shown=_short(text, 80)))


def parse_value(value: object, *, unit: str | None = None) -> sp.Expr:
    """Turn a number, string or sympy expression into a sympy expression.

    Strings are parsed by the safe parser described in this module (nothing is evaluated).
    Where the expected unit is known (``unit``), a string may also be a quantity: a number
    expression, a space and a unit (``"70 bar"``, ``"19 L/min"``, ``"2*pi rad/s"``; see
    :mod:`lgraph.units`), checked against ``unit`` and converted to SI. A
    :mod:`sympy.physics.units` expression is converted the same way. Everything else is in SI.

    Parameters
    ----------
    value : int, float, str or sympy.Expr
        The value. Strings may use ``across``/``through`` for the element's own variables.
    unit : str, optional
        The SI unit the value is expected in (``"Pa"``, ``"m^3/s"``); without it a unit in the
        text is refused.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueProblem
        If the value is not finite, not real, of the wrong type, not a valid expression, uses
        a construct that is not allowed or exceeds a limit of :data:`LIMITS`.

    Examples
    --------
    >>> parse_value("2*x^2 + sqrt(y)")
    2*x**2 + sqrt(y)
    >>> parse_value(1.5)
    1.50000000000000
    >>> parse_value("70 bar", unit="Pa")
    7000000.00000000
    """
    if isinstance(value, bool) or value is None:
        raise ValueProblem(f"expected a number or an expression, got {value!r}")
    if isinstance(value, sp.Basic):
        if not isinstance(value, sp.Expr):
            raise ValueProblem(f"expected an expression, got {type(value).__name__} {value}")
        if value.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise ValueProblem(f"{value} is not finite")
        if _sympy_units(value):
            if unit is None:
                raise ValueProblem(f"{value}: a quantity with units is accepted only where "
                                   "the expected unit is known; here give the value in SI")
            from .units import sympy_quantity_to_si

            return sp.Float(sympy_quantity_to_si(value, expected=unit))
        return value
    if isinstance(value, numbers.Real):
        try:
            f = float(value)
        except OverflowError:
            raise ValueProblem(f"{_short(str(value))} is beyond floating-point range") from None
        if not math.isfinite(f):
            raise ValueProblem(f"{value!r} is not finite")
        return sp.Integer(value) if isinstance(value, numbers.Integral) else sp.Float(f)
    if isinstance(value, numbers.Number):
        raise ValueProblem(f"{value!r} is not a real number")
    if not isinstance(value, str):
        raise ValueProblem(f"expected a number or an expression string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise ValueProblem("empty expression")
    try:
        expr = _parse_text(text)
    except _Quantity as q:
        return _quantity(q, text, unit)
    if not isinstance(expr, sp.Expr):
        raise ValueProblem(f"{_short(text, 80)!r} is not an algebraic expression")
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ValueProblem(f"{_short(text, 80)!r} is not finite")
    if expr.is_number and not expr.is_extended_real:
        raise ValueProblem(f"{_short(text, 80)!r} is not a real number")
    return expr


def unit_of(value: object) -> str | None:
    """The unit of a quantity written as text (``"70 bar"`` -> ``"bar"``), else ``None``.

    Only the split is done (with the same rules as :func:`parse_value`); the unit is not
    checked.

    Examples
    --------
    >>> unit_of("19 L/min"), unit_of("2*L")
    ('L/min', None)
    """
    if not isinstance(value, str) or len(value) > LIMITS["characters"]:
        return None
    try:
        _parse_text(value.strip())
    except _Quantity as q:
        return q.unit
    except ValueProblem:
        return None
    return None


def parse_number(value: object, *, unit: str | None = None) -> float:
    """A finite real number from a number, a numeric string or a numeric sympy expression.

    Strings go through the same safe parser as :func:`parse_value` (``"2*pi"``, ``"1e-3"``;
    with ``unit``, also a quantity such as ``"70 bar"``, converted to SI).

    Raises
    ------
    ValueProblem
        If the value is not a finite real number (a symbol, a string that does not parse, an
        infinity, a complex number).

    Examples
    --------
    >>> parse_number("2^10")
    1024.0
    >>> parse_number("2.5 MPa", unit="Pa")
    2500000.0
    """
    e = parse_value(value, unit=unit)
    if not e.is_number:
        names = ", ".join(sorted(str(s) for s in e.free_symbols))
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a number (it uses {names})")
    try:
        c = complex(e)
    except (TypeError, ValueError, OverflowError):
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a real number") from None
    if c.imag != 0:
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a real number")
    if not math.isfinite(c.real):
        raise ValueProblem(f"{_short(str(value), 80)!r} is beyond floating-point range")
    return c.real
