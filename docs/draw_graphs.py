"""Regenerate the pictures of docs/images/: the servo and every netlist of the gallery, drawn
by ``lgraph draw`` (the default layout: Graphviz ``dot`` when installed).

    python docs/draw_graphs.py            # writes docs/images/graph_<name>.png

Each picture is written by the command a user runs, ``lgraph draw TARGET --out FILE``, so the
pages show what the command gives.
"""

from __future__ import annotations

import sys
from pathlib import Path

from lgraph import gallery
from lgraph.cli.main import main
from lgraph.display import dot

HERE = Path(__file__).resolve().parent


def targets() -> dict[str, str]:
    """Picture name -> ``lgraph draw`` target: the servo and the gallery's netlists."""
    root = HERE.parent / "examples"
    out = {"servo": "servo"}
    for name in gallery.names():
        if gallery.filename(name).endswith(".toml"):
            out[name] = str(root / gallery.filename(name))
    return out


def run() -> int:
    if not dot.available():
        print("Graphviz's dot is not installed: the pictures would use the fallback layout; "
              "install it (apt-get install graphviz) to regenerate the documented ones",
              file=sys.stderr)
        return 1
    folder = HERE / "images"
    folder.mkdir(exist_ok=True)
    for name, target in targets().items():
        if main(["draw", target, "--out", str(folder / f"graph_{name}.png")]) != 0:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(run())
