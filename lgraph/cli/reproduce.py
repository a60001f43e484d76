"""``lgraph reproduce FIGURE|all --out DIR``: regenerate a paper's figures.

Figures come from libraries through the entry-point group ``lgraph.reproductions``: each entry
point is a mapping ``figure name -> f(out, *, progress) -> dict`` that writes
``<name>.png`` and ``<name>.json`` into ``out``; a function that also takes ``fmt`` (one of
:data:`FORMATS`) writes ``<name>.<fmt>`` instead of the PNG (``lgraph reproduce --format``).
The core never imports those libraries.
"""

from __future__ import annotations

import inspect
import sys
import time
from collections.abc import Callable, Mapping
from importlib import metadata

from lgraph.errors import LGraphError

__all__ = ["FORMATS", "GROUP", "figures", "run"]

#: The entry-point group listing reproducible figures.
GROUP = "lgraph.reproductions"
#: Image formats of ``--format`` (the first is the default).
FORMATS = ("png", "svg", "pdf")


class ReproduceError(LGraphError):
    """An unknown figure or a registry that does not load."""


def figures() -> dict[str, Callable]:
    """Every registered figure by name (all registries merged; a name twice is an error)."""
    out: dict[str, Callable] = {}
    problems = []
    for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: e.name):
        try:
            table = ep.load()
        except Exception as exc:  # a broken plug-in must not hide the others
            problems.append(f"reproductions {ep.name!r} ({ep.value}) do not load: "
                            f"{type(exc).__name__}: {exc}")
            continue
        if not isinstance(table, Mapping):
            problems.append(f"reproductions {ep.name!r} ({ep.value}) is a "
                            f"{type(table).__name__}, not a mapping name -> function")
            continue
        for name, fn in table.items():
            if name in out:
                problems.append(f"figure {name!r} is registered twice (again by {ep.name!r})")
            out[name] = fn
    if problems:
        raise ReproduceError(problems)
    return out


def run(which: str, out: str, *, fmt: str = "png") -> int:
    """Run one figure or ``"all"``, writing ``<name>.<fmt>`` and ``<name>.json`` into ``out``;
    progress and timings on stderr."""
    if fmt not in FORMATS:
        raise ReproduceError(f"--format {fmt!r}: use one of {', '.join(FORMATS)}")
    table = figures()
    if which != "all" and which not in table:
        have = ", ".join(sorted(table)) or "none installed"
        raise ReproduceError(f"no figure {which!r} to reproduce (figures: {have}, or all)")
    names = sorted(table) if which == "all" else [which]
    if fmt != "png":
        png_only = [n for n in names if "fmt" not in inspect.signature(table[n]).parameters]
        if png_only:
            raise ReproduceError(f"--format {fmt}: the figure(s) {', '.join(png_only)} write "
                                 "PNG only (their function takes no fmt); drop --format or "
                                 "give --format png")
    start = time.perf_counter()

    def progress(line: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {line}", file=sys.stderr, flush=True)

    for name in names:
        progress(f"{name}: start")
        if fmt == "png":
            table[name](out, progress=progress)
        else:
            table[name](out, progress=progress, fmt=fmt)
        progress(f"{name}: wrote {out}/{name}.{fmt} and {out}/{name}.json")
    progress("done")
    return 0
