"""A notebook built from the README shows equations, report, matrices, the graph picture and
one plot, each once, with names and units (docs/notebook_check.py). Runs only where nbclient,
nbformat and ipykernel are installed (not in the ``test`` extra); skipped otherwise."""

import importlib.util
from pathlib import Path

import pytest

for mod in ("nbclient", "nbformat", "ipykernel", "matplotlib"):
    pytest.importorskip(mod)

SCRIPT = Path(__file__).resolve().parent.parent / "docs" / "notebook_check.py"


def load_check():
    spec = importlib.util.spec_from_file_location("notebook_check", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("inline", [False, True], ids=["fresh kernel", "matplotlib inline"])
def test_readme_notebook_renders_each_rich_output_once(inline):
    nbc = load_check()
    nb = nbc.execute(nbc.build_notebook(inline=inline), timeout=600)
    assert nbc.check(nb) == []


def test_the_check_catches_a_figure_shown_twice_and_a_missing_unit():
    nbc = load_check()
    import nbformat

    nb = nbc.build_notebook()
    n0 = len(nb.cells) - len(nbc.DISPLAYS) - 1
    png = {"image/png": "iVBOR", "text/plain": "<Figure>"}
    for cell in nb.cells:
        cell.outputs = []
    for cell, (_, mime, texts) in zip(nb.cells[n0:], nbc.DISPLAYS, strict=False):
        data = {mime: " ".join(texts) or "x", "text/plain": "x"}
        cell.outputs = [nbformat.v4.new_output("execute_result", data=data,
                                               execution_count=1)]
    nb.cells[-1].outputs = [nbformat.v4.new_output("stream", name="stdout",
                                                   text="['[A]', '[V]']\n")]
    assert nbc.check(nb) == []
    plot = nb.cells[n0 + len(nbc.DISPLAYS) - 1]
    plot.outputs.append(nbformat.v4.new_output("display_data", data=png))
    nb.cells[-1].outputs = [nbformat.v4.new_output("stream", name="stdout", text="['', '']")]
    problems = nbc.check(nb)
    assert any("image/png shown 2 times" in p for p in problems)
    assert any("lack units" in p for p in problems)
