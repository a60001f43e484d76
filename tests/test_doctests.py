"""Every docstring example of the core runs (python-control's docstrings_test idea)."""

import doctest
import importlib
import pkgutil

import pytest

import lgraph

CORE = sorted(
    m.name for m in pkgutil.walk_packages(lgraph.__path__, "lgraph.")
    if m.name not in ("lgraph.__main__",)
)


@pytest.mark.parametrize("name", CORE)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} failing example(s) in {name}"
