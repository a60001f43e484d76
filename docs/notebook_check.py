"""Build a notebook from the README and check what Jupyter shows: each rich output once.

The notebook runs the code blocks of the README's "In Python" section up to its Jupyter
paragraph (the RLC example) as printed, in an empty folder, then shows, one per cell, the state
equations, the derivation report, the linear matrices, the picture of the graph and one plot of
the simulation. The check runs it twice, in a fresh kernel and with ``%matplotlib inline``
first, and asserts that each of those cells shows its rich output exactly once, in the expected
format (LaTeX, Markdown, Markdown, SVG, PNG) and no second rendering (a README block that
plots shows its figure once: pyplot manages it), that the equations, report
and matrices name the states and the input, that the plot's axes carry units, and that no cell
failed.

Run it (from a clone, in the project's environment)::

    pip install nbclient nbformat ipykernel
    python docs/notebook_check.py            # prints what each cell showed; exit 1 on a problem
    python docs/notebook_check.py --save check.ipynb   # also keep the executed notebook

``tests/test_notebook.py`` runs the same check when nbclient, nbformat and ipykernel are
installed and is skipped otherwise (they are not in the ``test`` extra).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

README = Path(__file__).resolve().parent.parent / "README.md"

#: (code, the rich mime type it must show once, texts that output must contain)
DISPLAYS: list[tuple[str, str, tuple[str, ...]]] = [
    ("eqs", "text/latex", (r"\dot", "V_{C}", "I_{L}")),
    ("eqs.report()", "text/markdown", ("Normal tree", "$V_{C}$", "$I_{L}$")),
    ("eqs.to_matrices()", "text/markdown", ("*A*", "| $V_{C}$ |", "| $I_{L}$ |", "$V_{s}$")),
    ("g", "image/svg+xml", ("<svg",)),
    ('res.plot("V_C", "I_L")', "image/png", ()),
]
#: A last cell prints the plot's axis labels: units must be on them.
LABELS = ('fig = res.plot("V_C", "I_L")\n'
          'print(sorted(a.get_ylabel() for a in fig.axes))')
RICH = ("text/latex", "text/markdown", "text/html", "image/svg+xml", "image/png")


def readme_blocks(path: Path = README, section: str = "## In Python",
                  until: str = "\nIn Jupyter") -> list[str]:
    """The ```python blocks of the README's ``section`` before the text ``until`` (the RLC
    example: build, derive, simulate, draw, plot), as printed."""
    text = path.read_text(encoding="utf-8")
    start = text.index(section)
    end = text.find(until, start)
    body = text[start:end if end >= 0 else None]
    return [m.group(1) for m in re.finditer(r"```python\n(.*?)```", body, re.S)]


def build_notebook(path: Path = README, *, inline: bool = False) -> Any:
    """The notebook: the README's blocks, then one cell per rich display and the labels;
    ``inline`` starts with ``%matplotlib inline`` (pyplot's inline backend active, as in
    many notebooks: a figure must still show once, not twice)."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    blocks = readme_blocks(path)
    if inline:
        blocks[0] = "%matplotlib inline\n" + blocks[0]
    nb.cells = [nbformat.v4.new_code_cell(code) for code in blocks]
    nb.cells += [nbformat.v4.new_code_cell(code) for code, _, _ in DISPLAYS]
    nb.cells.append(nbformat.v4.new_code_cell(LABELS))
    return nb


def execute(nb: Any, *, timeout: int = 600) -> Any:
    """Run ``nb`` in a fresh ``python3`` kernel, in an empty temporary folder."""
    from nbclient import NotebookClient

    with tempfile.TemporaryDirectory() as folder:
        NotebookClient(nb, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": folder}}).execute()
    return nb


def _shown(cell: Any) -> list[dict]:
    return [o["data"] for o in cell.get("outputs", ())
            if o.get("output_type") in ("execute_result", "display_data")]


def check(nb: Any) -> list[str]:
    """Problems of an executed notebook (empty: it renders as it should)."""
    problems = []
    n0 = len(nb.cells) - len(DISPLAYS) - 1
    for cell in nb.cells:
        for o in cell.get("outputs", ()):
            if o.get("output_type") == "error":
                problems.append(f"cell {cell.source!r} failed: {o.get('ename')}: "
                                f"{o.get('evalue')}")
    for cell in nb.cells[:n0]:  # the README's blocks print text, they show no rich output
        rich = [m for d in _shown(cell) for m in d if m in RICH]
        if ".plot(" in cell.source and rich == ["image/png"]:
            continue  # res.plot() is a figure pyplot manages: the inline backend
            # shows it, once, at the end of the block that made it, as any pyplot figure
        if rich:
            problems.append(f"README block shows rich output {rich}")
    for cell, (code, mime, texts) in zip(nb.cells[n0:], DISPLAYS, strict=False):
        shown = _shown(cell)
        count = sum(mime in d for d in shown)
        if count != 1:
            problems.append(f"{code}: {mime} shown {count} times, expected once "
                            f"(outputs: {[sorted(d) for d in shown]})")
            continue
        data = next(d[mime] for d in shown if mime in d)
        text = data if isinstance(data, str) else "".join(data)
        missing = [t for t in texts if t not in text]
        if missing:
            problems.append(f"{code}: {mime} output lacks {missing}")
        others = [m for d in shown for m in d if m in RICH and m != mime]
        if others:
            problems.append(f"{code}: also shows {others} (a second rendering)")
    labels = "".join(o.get("text", "") for o in nb.cells[-1].get("outputs", ())
                     if o.get("output_type") == "stream")
    if "[V]" not in labels or "[A]" not in labels:
        problems.append(f"the plot's axes lack units: labels {labels.strip()!r}")
    return problems


def summary(nb: Any) -> list[str]:
    """One line per display cell: the code and the formats it showed."""
    n0 = len(nb.cells) - len(DISPLAYS) - 1
    return [f"{cell.source.splitlines()[0]:<28} -> {[sorted(d) for d in _shown(cell)]}"
            for cell in nb.cells[n0:]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", metavar="FILE",
                    help="write the executed notebook (the %%matplotlib inline one) there")
    ap.add_argument("--timeout", type=int, default=600, help="seconds per cell")
    args = ap.parse_args(argv)
    problems = []
    for inline in (False, True):
        nb = execute(build_notebook(inline=inline), timeout=args.timeout)
        print(f"-- {'with' if inline else 'without'} %matplotlib inline")
        print("\n".join(summary(nb)))
        problems += check(nb)
    if args.save:
        import nbformat

        nbformat.write(nb, args.save)
    for p in problems:
        print("PROBLEM:", p, file=sys.stderr)
    print("notebook check: " + ("ok" if not problems else f"{len(problems)} problems"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
