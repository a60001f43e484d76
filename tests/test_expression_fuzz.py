"""Property-based fuzzing of the safe expression parser (:mod:`lgraph.expressions.parser`).

Random token soups (names, dangerous builtins, strings, operators, brackets, keywords, huge
numbers) and random text must never run code (the soups try to create a marker file), never
hang (each example runs under an alarm), and never give any error but the parser's own
:class:`ValueProblem`; whatever is accepted is a finite sympy expression.
"""

from __future__ import annotations

import os
import signal
import tempfile
from pathlib import Path

import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lgraph.expressions.parser import ValueProblem, parse_value

MARKER = Path(tempfile.gettempdir()) / f"lgraph-fuzz-{os.getpid()}"
M = str(MARKER)

TOKENS = [
    # names: symbols, functions, builtins and sympy internals an attacker would reach for
    "x", "y", "through", "across", "t", "pi", "I", "E", "N", "S", "exp", "sqrt", "sin", "log",
    "Abs", "Max", "Piecewise", "Heaviside", "signed_sqrt", "reg_signed_sqrt", "__import__",
    "eval", "exec", "open", "os", "system", "sympify", "Symbol", "getattr", "globals",
    "__class__", "__subclasses__", "__builtins__", "_x", "lambda", "if", "else", "and", "or",
    "not", "for", "in", "is", "None", "True", "False", "yield", "await", "import", "del",
    # literals
    "0", "1", "2", "9", "10", "1e308", "1e-320", "1e400", "0.5", "1_000", "0x1f", "1j",
    "9" * 50, f"'touch {M}'", f"\"open('{M}', 'w')\"", "b'x'", "f'{x}'", "'''x'''",
    # operators and punctuation
    "+", "-", "*", "/", "**", "^", "%", "//", "@", "<<", ">>", "&", "|", "~", "<", ">", "<=",
    ">=", "==", "!=", "=", ":=", "(", ")", "[", "]", "{", "}", ",", ".", ":", ";", "\\", "#",
    "\n", " ", "...",
]

soups = st.lists(st.sampled_from(TOKENS), min_size=1, max_size=40).map(" ".join)
tight = st.lists(st.sampled_from(TOKENS), min_size=1, max_size=40).map("".join)


class _Slow(Exception):
    pass


def _check(text: str) -> None:
    def stop(signum, frame):
        raise _Slow(f"parsing took more than 5 s: {text!r}")

    old = signal.signal(signal.SIGALRM, stop) if hasattr(signal, "SIGALRM") else None
    if old is not None:
        signal.alarm(5)
    try:
        try:
            e = parse_value(text)
        except ValueProblem:
            pass
        else:
            assert isinstance(e, sp.Expr)
            assert not e.has(sp.oo, -sp.oo, sp.zoo, sp.nan)
    finally:
        if old is not None:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)
    assert not MARKER.exists(), f"code ran from {text!r}"


FUZZ = settings(max_examples=400, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(soups)
def test_token_soups_spaced(text):
    _check(text)


@FUZZ
@given(tight)
def test_token_soups_joined(text):
    _check(text)


@FUZZ
@given(st.text(max_size=60))
def test_random_text(text):
    _check(text)


@FUZZ
@given(st.recursive(
    st.sampled_from(["x", "y", "2", "0.5", "9", "1e300", "pi"]),
    lambda inner: st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**", "^"]), inner).map(
            lambda p: f"({p[0]} {p[1]} {p[2]})"),
        st.tuples(st.sampled_from(["exp", "sqrt", "sin", "log", "Abs", "sinh"]), inner).map(
            lambda p: f"{p[0]}({p[1]})"),
    ),
    max_leaves=30,
))
def test_well_formed_arithmetic_is_bounded(text):
    """Valid nested arithmetic (towers of powers, exponentials of exponentials) is either
    read or refused with a message, quickly."""
    _check(text)
