"""Every docstring example of the core and the prebuilt systems runs (python-control's
docstrings_test idea). A module without examples is not a test: only modules whose docstrings
hold at least one example are collected, and each must run at least one."""

import doctest
import importlib
import pkgutil

import pytest
from doctest_util import run_doctests

import lgraph
import lgraph.systems

NAMES = sorted(
    m.name for m in pkgutil.walk_packages(lgraph.__path__, "lgraph.")
    if m.name not in ("lgraph.__main__",) and not m.name.startswith("lgraph.systems")
) + sorted(m.name for m in pkgutil.walk_packages(lgraph.systems.__path__, "lgraph.systems."))


def _examples(name: str) -> int:
    mod = importlib.import_module(name)
    return sum(len(t.examples) for t in doctest.DocTestFinder().find(mod))


CORE = [n for n in NAMES if _examples(n)]


def test_most_modules_show_an_example():
    assert len(CORE) >= 0.5 * len(NAMES), sorted(set(NAMES) - set(CORE))


def test_every_collected_module_checks_an_output():
    def checked(name):
        tests = doctest.DocTestFinder().find(importlib.import_module(name))
        return any(e.want.strip() for t in tests for e in t.examples)

    assert [n for n in CORE if not checked(n)] == []


#: Modules whose examples draw (matplotlib, the ``plot`` extra) or build a DataFrame (pandas).
MODULE_NEEDS = {"lgraph.display.draw": ("matplotlib",),
                "lgraph.systems.servo.figure_style": ("matplotlib",),
                "lgraph.numerics.result": ("matplotlib", "pandas")}


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.needs_extra(*MODULE_NEEDS[n])) if n in MODULE_NEEDS
    else n for n in CORE])
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = run_doctests(mod)
    assert result.attempted > 0, f"no example ran in {name}"
    assert result.failed == 0, f"{result.failed} failing example(s) in {name}"
