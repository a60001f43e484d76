"""Placing text labels so that no two overlap (plain geometry in inches, no matplotlib).

Each label has candidate places, best first; :class:`Placer` takes the first candidate whose
box meets no box placed before it, or, when every candidate meets one, the first candidate
(and counts it in :attr:`Placer.collisions`, so the caller can spread the picture and try
again; searching for the least covered place instead took 45 s for a 1,000-element graph
against 9 s, on a loaded machine). Boxes are found through a grid of cells, so placing ``n``
labels costs about ``n`` times the number of candidates times the boxes near each.

Examples
--------
>>> p = Placer()
>>> p.place([(0.0, 0.0)], (1.0, 0.2))
(0.0, 0.0)
>>> p.place([(0.2, 0.0), (0.2, 0.5)], (1.0, 0.2))  # the first place meets the first box
(0.2, 0.5)
>>> p.collisions
0
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence

__all__ = ["Box", "Placer", "box_at", "overlap"]

#: A box ``(x0, y0, x1, y1)`` in inches.
Box = tuple[float, float, float, float]


def box_at(centre: tuple[float, float], size: tuple[float, float]) -> Box:
    """The box of width and height ``size`` centred at ``centre``."""
    (x, y), (w, h) = centre, size
    return (x - w / 2, y - h / 2, x + w / 2, y + h / 2)


def overlap(a: Box, b: Box) -> float:
    """The area two boxes share (0 when they only touch or are apart)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


class Placer:
    """Boxes placed so far, and the next label's place (see the module docstring).

    Parameters
    ----------
    cell : float
        Side of the grid's cells in inches.
    """

    def __init__(self, cell: float = 0.5) -> None:
        self.cell = cell
        self.boxes: list[Box] = []
        self.collisions = 0
        self._grid: dict[tuple[int, int], list[int]] = defaultdict(list)

    def _cells(self, b: Box):
        c = self.cell
        for i in range(math.floor(b[0] / c), math.floor(b[2] / c) + 1):
            for j in range(math.floor(b[1] / c), math.floor(b[3] / c) + 1):
                yield i, j

    def free(self, b: Box) -> bool:
        """True if ``b`` meets no box placed so far (stops at the first it meets)."""
        for cell in self._cells(b):
            for k in self._grid.get(cell, ()):
                if overlap(b, self.boxes[k]) > 0.0:
                    return False
        return True

    def add(self, b: Box) -> None:
        """Hold ``b`` as taken (a label placed, or something labels must not cover)."""
        k = len(self.boxes)
        self.boxes.append(b)
        for cell in self._cells(b):
            self._grid[cell].append(k)

    def place(self, candidates: Sequence[tuple[float, float]], size: tuple[float, float]
              ) -> tuple[float, float]:
        """The first free place among ``candidates`` (box centres) for a box of ``size``,
        taken; else the first one (counted in :attr:`collisions`)."""
        for c in candidates:
            if self.free(box_at(c, size)):
                self.add(box_at(c, size))
                return c
        self.collisions += 1
        self.add(box_at(candidates[0], size))
        return candidates[0]
