"""Benchmark: how long a picture of a linear graph takes, by layout and size.

RC ladders (a source and ``n`` R-C sections: ``2n + 1`` elements, ``n + 2`` layout nodes with
the one ground) and the servo are drawn with Graphviz ``dot`` (when installed) and networkx's
Kamada-Kawai: the layout alone (``dot``: the Graphviz run and reading its answer;
``kamada_kawai``: lgraph's per-domain networkx layout) and the whole picture
(``lgraph.display.draw.draw``: layout, label placement, matplotlib artists) written as PNG.
Each time is the best of ``--repeat`` runs; the ratio column divides the ``dot`` picture's time
by the Kamada-Kawai picture's, measured in the same run.

Run: ``python benchmarks/draw_layouts.py [--repeat N] [--quick]``. Prints one table.
"""

from __future__ import annotations

import argparse
import io
import time

import matplotlib

matplotlib.use("Agg")

import lgraph
from lgraph.display import dot, draw, layouts
from lgraph.display.scene import scene


def ladder(n: int) -> lgraph.LinearGraph:
    g = lgraph.LinearGraph(f"RC ladder {n}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), "V_s")
    for k in range(1, n + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"n{k}"), "R")
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), "C")
    return g


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def picture(g, layout: str) -> None:
    draw.draw(g, layout=layout).savefig(io.BytesIO(), format="png", dpi=100)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="ladders up to 50 sections, 1 run")
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    sizes = (10, 25, 50) if args.quick else (10, 25, 50, 100, 198)
    from lgraph.cli.target import Target

    graphs = [("servo", Target.open("servo", {}).graph())]
    graphs += [(f"RC ladder {n}", ladder(n)) for n in sizes]
    has_dot = dot.available()
    print(f"Graphviz dot installed: {has_dot}; best of {repeat}")
    print("| graph | layout nodes | dot layout [s] | kamada_kawai layout [s] | "
          "dot picture [s] | kamada_kawai picture [s] | dot / kamada_kawai (picture) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, g in graphs:
        s = scene(g)
        kk_layout = best(lambda s=s: layouts.positions(s, "kamada_kawai"), repeat)
        kk_pic = best(lambda g=g: picture(g, "kamada_kawai"), repeat)
        if has_dot:
            dot_layout = best(lambda s=s: dot.layout(s), repeat)
            dot_pic = best(lambda g=g: picture(g, "dot"), repeat)
            cells = f"{dot_layout:.3f} | {kk_layout:.3f} | {dot_pic:.3f} | {kk_pic:.3f} | " \
                    f"{dot_pic / kk_pic:.2f}"
        else:
            cells = f"- | {kk_layout:.3f} | - | {kk_pic:.3f} | -"
        print(f"| {name} | {len(s.nodes)} | {cells} |")


if __name__ == "__main__":
    main()
