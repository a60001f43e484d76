"""The generated component reference is up to date, and every component docstring example
runs."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

import pytest
from doctest_util import run_doctests

import lgraph.components

ROOT = Path(__file__).resolve().parent.parent
MODULES = ["lgraph.components", "lgraph.components.base", "lgraph.components.parameters",
           "lgraph.components.smooth",
           *lgraph.components.MODULES]


def _generator():
    spec = importlib.util.spec_from_file_location("gen_components",
                                                  ROOT / "docs" / "gen_components.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_reference_is_up_to_date():
    gen = _generator()
    current = (ROOT / "docs" / "components.md").read_text(encoding="utf-8")
    assert current == gen.render(), "run: python docs/gen_components.py"


def test_reference_covers_every_component():
    text = (ROOT / "docs" / "components.md").read_text(encoding="utf-8")
    for kind, cls in lgraph.components.catalog().items():
        assert f"### `{kind}`" in text
        for p in cls.parameters:
            assert f"| `{p.name}` |" in text


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = run_doctests(mod)
    assert result.failed == 0, f"{result.failed} failing example(s) in {name}"
    assert result.attempted > 0 or name == "lgraph.components.parameters"
