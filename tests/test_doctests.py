"""Every docstring example of the core and the prebuilt systems runs (python-control's
docstrings_test idea)."""

import importlib
import pkgutil

import lgraph.systems
import pytest
from doctest_util import run_doctests

import lgraph

CORE = sorted(
    m.name for m in pkgutil.walk_packages(lgraph.__path__, "lgraph.")
    if m.name not in ("lgraph.__main__",)
) + sorted(m.name for m in pkgutil.walk_packages(lgraph.systems.__path__, "systems."))


@pytest.mark.parametrize("name", CORE)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = run_doctests(mod)
    assert result.failed == 0, f"{result.failed} failing example(s) in {name}"
