"""Reading the printed equations: text to sympy, with the paper's function notation.

``NAME(args)`` of a printed symbol (``C_R1(i_sv)``, ``K_sv(P_1, P_2, P_3)``, the time
derivative ``d(X)``) becomes a placeholder symbol that remembers the name and the parsed
arguments; everything else goes through the safe expression parser.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import sympy as sp

from lgraph import parse_value
from lgraph.expressions.parser import FUNCTIONS
from lgraph.systems.servo.printed import NOMENCLATURE

_KNOWN_FUNCTIONS = {*FUNCTIONS, "signed_sqrt", "reg_signed_sqrt", "signed_square"}


_APP = re.compile(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(")


TIME_DERIVATIVE = "d"


class NotComparable(Exception):
    pass


class UnknownSymbol(Exception):
    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


@dataclass
class Printed:
    """A printed side read into a sympy expression of printed symbols and applications."""

    expr: sp.Expr
    apps: dict[sp.Symbol, tuple[str, tuple[Any, ...]]]


def read_printed(text: str) -> Printed:
    """Parse printed text; ``NAME(args)`` of a printed symbol becomes a placeholder."""
    apps: dict[sp.Symbol, tuple[str, tuple[Any, ...]]] = {}
    out, i = [], 0
    for literal in sorted((k for k in NOMENCLATURE if "(" in k), key=len, reverse=True):
        if literal in text:
            ph = sp.Symbol(f"APP{len(apps)}")
            apps[ph] = (literal, ())
            text = text.replace(literal, ph.name)
    while True:
        m = _APP.search(text, i)
        if m is None:
            out.append(text[i:])
            break
        name = m.group(1)
        if name in _KNOWN_FUNCTIONS:
            out.append(text[i:m.end()])
            i = m.end()
            continue
        depth, j = 1, m.end()
        while depth and j < len(text):
            depth += {"(": 1, ")": -1}.get(text[j], 0)
            j += 1
        args = _split_args(text[m.end():j - 1])
        ph = sp.Symbol(f"APP{len(apps)}")
        apps[ph] = (name, tuple(read_printed(a) for a in args))
        out.append(text[i:m.start()] + ph.name)
        i = j
    return Printed(parse_value("".join(out)), apps)


def _split_args(text: str) -> list[str]:
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        depth += {"(": 1, ")": -1}.get(ch, 0)
        cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts if p.strip()]


def displayed(p: Printed) -> sp.Expr:
    """The printed side as a sympy expression for display (``d(X)`` as ``Derivative(X, t)``,
    ``C_R1(i_sv)`` as an undefined function)."""
    rep = {}
    for ph, (name, args) in p.apps.items():
        if not args:
            rep[ph] = sp.Symbol(name)
        elif name == TIME_DERIVATIVE and len(args) == 1:
            rep[ph] = sp.Derivative(displayed(args[0]), sp.Symbol("t"))
        else:
            rep[ph] = sp.Function(name)(*(displayed(a) for a in args))
    return p.expr.xreplace(rep)


def show(p: Printed) -> str:
    """The printed side as text."""
    text = str(displayed(p))
    return re.sub(r"Derivative\((\w+), t\)", r"d(\1)", text)


def rename_apps(text: str, p: Printed) -> str:
    for ph, (name, args) in p.apps.items():
        shown = name if not args else f"{name}({', '.join(show(a) for a in args)})"
        text = re.sub(rf"\b{ph.name}\b", shown, text)
    return text
