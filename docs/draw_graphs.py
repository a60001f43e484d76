"""Regenerate the pictures of docs/images/: the servo, every netlist of the gallery and the
water-hammer script's netlist (4 line sections), drawn by ``lgraph draw`` (the default layout:
Graphviz ``dot`` when installed).

    python docs/draw_graphs.py            # writes docs/images/graph_<name>.png

Each picture is written by the command a user runs, ``lgraph draw TARGET --out FILE``, so the
pages show what the command gives.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from lgraph import gallery
from lgraph.cli.main import main
from lgraph.display import dot

HERE = Path(__file__).resolve().parent


def targets(folder: Path) -> dict[str, str]:
    """Picture name -> ``lgraph draw`` target: the servo, the gallery's netlists, and the
    water-hammer netlist written into ``folder``."""
    from lgraph.examples import water_hammer as w

    root = HERE.parent / "examples"
    out = {"servo": "servo"}
    for name in gallery.names():
        if gallery.filename(name).endswith(".toml"):
            out[name] = str(root / gallery.filename(name))
    path = folder / "water_hammer.toml"
    path.write_text(w.NETLIST.format(length=w.LENGTH, bore=w.BORE, rho=w.RHO, mu=w.MU,
                                     beta=w.BETA, sections=4), encoding="utf-8")
    out["water_hammer"] = str(path)
    return out


def run() -> int:
    if not dot.available():
        print("Graphviz's dot is not installed: the pictures would use the fallback layout; "
              "install it (apt-get install graphviz) to regenerate the documented ones",
              file=sys.stderr)
        return 1
    folder = HERE / "images"
    folder.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, target in targets(Path(tmp)).items():
            if main(["draw", target, "--out", str(folder / f"graph_{name}.png")]) != 0:
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(run())
