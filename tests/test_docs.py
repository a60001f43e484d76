"""Every shell command and Python block of README.md and docs/*.md runs as printed.

Convention (also stated in README.md, "Documentation"): a fenced block in ``sh``/``bash``/``shell``
or ``python`` is run, page by page in order, in one empty temporary folder per page (shell
blocks with bash, ``set -euo pipefail``; Python blocks in one namespace per page, like a
notebook; blocks that start with ``>>>`` are run as doctests). A block that must not run
is marked on the line right above its fence with
``<!-- docs-test: skip (the reason) -->``; the reason is required and the skip is reported.
"""

from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = {"sh", "bash", "shell"}
RUN = SHELL | {"python"}
SKIP = re.compile(r"^<!--\s*docs-test:\s*skip\s*\((?P<reason>[^)]+)\)\s*-->$")
MARK = re.compile(r"docs-test")


@dataclass
class Block:
    page: Path
    line: int      # 1-based line of the opening fence
    lang: str
    code: str
    skip: str | None

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    out, lines, i = [], page.read_text(encoding="utf-8").splitlines(), 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1)
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        above = lines[start - 1].strip() if start else ""
        mark = SKIP.match(above)
        if MARK.search(above) and not mark:
            raise AssertionError(f"{page.name}:{start}: malformed docs-test marker {above!r}; "
                                 "write <!-- docs-test: skip (reason) -->")
        out.append(Block(page, start + 1, lang, "\n".join(lines[start + 1:j]) + "\n",
                         mark.group("reason").strip() if mark else None))
        i = j + 1
    return out


ALL = [b for p in PAGES for b in blocks(p) if b.lang in RUN]


def test_there_are_blocks_and_every_skip_says_why():
    assert len(ALL) > 40
    assert {b.page.name for b in ALL} >= {"README.md", "components.md", "blocks.md"}
    skipped = [b for b in ALL if b.skip]
    assert all(len(b.skip) > 10 for b in skipped)
    # not run: the install line (it creates a virtual environment), the test run itself (this
    # test is part of it), the trim fragment (its model is the paper's servo as the tests
    # build it) and the Dask cluster example (an optional extra; tests/test_sweep_dask.py runs
    # it where dask is installed), the optional system tools (apt-get as root: .ci/run runs
    # that line where the machine allows it); adding a skip means adding it and its reason here
    assert sorted((b.page.name, b.code.split()[0:3]) for b in skipped) == [
        ("README.md", ["apt-get", "install", "-y"]),
        ("README.md", ["python", "-m", "pytest"]),
        ("README.md", ["python3", "-m", "venv"]),
        ("numerics.md", ["op", "=", "lgraph.trim(model,"]),
        ("sweeps.md", ["import", "lgraph", "from"]),
    ], [b.id for b in skipped]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    # this environment's `python` and `lgraph` first, as after `. .venv/bin/activate`
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _run_python(block: Block, namespace: dict) -> None:
    if block.code.lstrip().startswith(">>>"):
        test = doctest.DocTestParser().get_doctest(block.code, namespace, block.id,
                                                    str(block.page), block.line)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS |
                                       doctest.NORMALIZE_WHITESPACE)
        out: list[str] = []
        runner.run(test, out=out.append, clear_globs=False)
        namespace.update(test.globs)  # a DocTest runs in a copy: keep its names for the page
        assert runner.failures == 0, f"{block.id}:\n" + "".join(out)
        return
    exec(compile(block.code, f"{block.id}", "exec"), namespace)


RUNNABLE = [p for p in PAGES if any(b.page == p for b in ALL)]


#: Pages whose examples use optional extras (plots, tables).
PAGE_NEEDS = {"README.md": ("matplotlib", "pandas"), "sweeps.md": ("matplotlib", "pandas"),
              "netlist.md": ("matplotlib",), "export.md": ("fmpy",)}


@pytest.mark.slow
@pytest.mark.parametrize("page", [
    pytest.param(p, marks=pytest.mark.needs_extra(*PAGE_NEEDS[p.name])) if p.name in PAGE_NEEDS
    else p for p in RUNNABLE], ids=[p.name for p in RUNNABLE])
def test_page_runs_as_printed(page, tmp_path, monkeypatch, capsys):
    todo = [b for b in ALL if b.page == page]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": f"docs_{page.stem}"}
    skipped = []
    for b in todo:
        if b.skip:
            skipped.append(f"{b.id} ({b.skip})")
            continue
        if b.lang in SHELL:
            r = subprocess.run(["bash", "-euo", "pipefail", "-c", b.code], cwd=tmp_path,
                               env=_env(), capture_output=True, text=True, timeout=900)
            assert r.returncode == 0, f"{b.id} exited {r.returncode}:\n{b.code}\n{r.stderr}"
        else:
            _run_python(b, namespace)
    if skipped:
        print("not run, as marked:", *skipped, sep="\n  ")


def test_ci_runs_the_readme_install_and_test_commands():
    """.ci/run runs the README's install command and, word for word, its test command."""
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    readme = {tuple(b.code.split()[:3]): b.code.strip() for b in ALL if b.skip}
    test_command = readme[("python", "-m", "pytest")]
    assert test_command in ci.splitlines(), test_command
    assert 'pip install --quiet -e ".[all,test,dev]"' in ci
    assert 'pip install -e ".[all,test,dev]"' in readme[("python3", "-m", "venv")]
