"""Text of the Newton blocks' starting values in generated code.

Both flavours of generated code (:mod:`lgraph.numerics.codegen`) start a block's Newton
iteration from its last solution, possibly extrapolated in time, or, for a two-root block, from
the closed-form root of :mod:`lgraph.numerics.roots`. The warm starts are not module state:
every generated function that solves blocks takes them as its argument ``W`` (a list of floats
for the Python flavour, a float64 array for the numba flavour), laid out by
:class:`WarmLayout`, and each run creates its own (:class:`lgraph.numerics.run.Run`).
:class:`WarmText` writes the accessors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["WarmLayout", "WarmText", "two_root_start"]


@dataclass(frozen=True)
class WarmLayout:
    """Where the warm starts are in ``W``: the unknowns (block ``b`` from ``offsets[b]``), then
    the time of the last solution per block (NaN: none yet), the slope in time per unknown, and
    the extrapolation window per block."""

    offsets: tuple[int, ...]
    n_unknowns: int

    @property
    def n_blocks(self) -> int:
        return len(self.offsets)

    @property
    def size(self) -> int:
        return 2 * self.n_unknowns + 2 * self.n_blocks

    def initial(self, z: list[float]) -> list[float]:
        """``W`` at the start of a run: the unknowns ``z``, no time, no slopes."""
        nb = self.n_blocks
        return [*map(float, z), *[math.nan] * nb, *[0.0] * self.n_unknowns, *[0.0] * nb]


@dataclass(frozen=True)
class WarmText:
    """Text of the warm-start accessors of block ``b`` (``n`` unknowns): elements of ``W``."""

    b: int
    n: int
    layout: WarmLayout

    def _w(self, k: int) -> str:
        return f"W[{k}]"

    @property
    def zt(self) -> str:
        return self._w(self.layout.n_unknowns + self.b)

    @property
    def zh(self) -> str:
        lay = self.layout
        return self._w(2 * lay.n_unknowns + lay.n_blocks + self.b)

    def z(self, i: int) -> str:
        return self._w(self.layout.offsets[self.b] + i)

    def slope(self, i: int) -> str:
        lay = self.layout
        return self._w(lay.n_unknowns + lay.n_blocks + lay.offsets[self.b] + i)

    def load(self, zs: list[str]) -> list[str]:
        return [f"{z} = {self.z(i)}" for i, z in enumerate(zs)]

    def store_slopes(self, zs: list[str]) -> list[str]:
        return [f"{self.slope(i)} = ({z} - {self.z(i)})/_zdt" for i, z in enumerate(zs)]

    def store(self, zs: list[str]) -> list[str]:
        return [f"{self.z(i)} = {z}" for i, z in enumerate(zs)]


def two_root_start(z: str, coeffs: list[str]) -> list[str]:
    """Lines that replace ``z`` (holding the warm start) by the closed-form root of a two-root
    block: the fast path for the warm start's sign pattern inline, else ``_two_root``
    (:func:`lgraph.numerics.roots.two_root`, which keeps the warm start if nothing fits)."""
    names = ["_rt_c0", "_rt_a1", "_rt_s1", "_rt_b1", "_rt_a2", "_rt_s2", "_rt_b2"]
    lines = [f"    {n} = {c}" for n, c in zip(names, coeffs, strict=True)]
    lines += [
        "    _rt_z = _nan",
        "    if _rt_a1*_rt_s1*_rt_a2*_rt_s2 > 0.0:",
        f"        _rt_g1 = 1.0 if _rt_s1*{z} + _rt_b1 >= 0.0 else -1.0",
        f"        _rt_g2 = 1.0 if _rt_s2*{z} + _rt_b2 >= 0.0 else -1.0",
        "        _rt_A1 = _rt_a1*_rt_g1",
        "        _rt_A2 = _rt_a2*_rt_g2",
        "        _rt_k = _rt_s2/_rt_s1",
        "        _rt_qa = _rt_A1*_rt_A1 - _rt_g1*_rt_g2*_rt_k*_rt_A2*_rt_A2",
        "        _rt_qb = 2.0*_rt_c0*_rt_A1",
        "        _rt_qc = _rt_c0*_rt_c0 - _rt_g2*(_rt_b2 - _rt_k*_rt_b1)*_rt_A2*_rt_A2",
        "        _rt_d = _rt_qb*_rt_qb - 4.0*_rt_qa*_rt_qc",
        "        if _rt_d >= 0.0:",
        "            _rt_q = -0.5*(_rt_qb + sqrt(_rt_d)) if _rt_qb >= 0.0 else "
        "-0.5*(_rt_qb - sqrt(_rt_d))",
        "            if _rt_q != 0.0:",
        "                _rt_w = _rt_qc/_rt_q",
        "                _rt_v = _rt_c0 + _rt_A1*_rt_w",
        "                if _rt_w >= 0.0 and (_rt_v <= 0.0 if _rt_A2 > 0.0 else _rt_v >= 0.0):",
        "                    _rt_z = (_rt_g1*_rt_w*_rt_w - _rt_b1)/_rt_s1",
        "                    if not _rt_g1*(_rt_s1*_rt_z + _rt_b1) >= 0.0 <= "
        "_rt_g2*(_rt_s2*_rt_z + _rt_b2):",
        "                        _rt_z = _nan",
        f"    {z} = _rt_z if _rt_z == _rt_z else _two_root({', '.join(names)}, {z})",
    ]
    return lines
