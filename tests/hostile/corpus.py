"""The pieces every hostile case uses: the RC netlist template, TOML quoting and the table
of cases (``CASES``, filled by ``case`` from the ``cases_*.py`` modules; ``make_corpus.py``
writes them)."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent

RC = """
[[element]]
name = "Vs"
kind = "across_source"
domain = "electrical"
nodes = ["a", "ground"]
value = {src}

[[element]]
name = "R"
kind = "D"
domain = "electrical"
nodes = ["a", "b"]
{rline}

[[element]]
name = "C"
kind = "A"
domain = "electrical"
nodes = ["b", "{cnode}"]
value = {cap}
"""


def rc(rline='value = "R1"', *, src='"V_s"', cap='"C1"', cnode="ground", params="", extra=""):
    head = f"[parameters]\n{params}\n" if params else ""
    return head + RC.format(src=src, rline=rline, cap=cap, cnode=cnode) + extra


def q(text: str) -> str:
    """A TOML literal string (no escapes), or a basic string when it holds a quote."""
    if "'" not in text and "\n" not in text:
        return f"'{text}'"
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


CASES: dict[str, tuple] = {}


def case(name, body, expect=2, messages=(), command="equations"):
    CASES[name] = (body, expect, tuple(messages), command)
