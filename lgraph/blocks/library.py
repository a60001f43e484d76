"""Static (memoryless) blocks: gain, sum, product, saturation, dead zone, mux, demux.

All are symbolic, with direct feedthrough, and act element by element on vector signals
(``size`` keyword; parameters are one value or one per element). Saturation and dead zone are
sympy ``Min``/``Max``/``Piecewise``, so the closed loop stays symbolic.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from lgraph.blocks.base import BlockError, SymbolicBlock, broadcast, gain_factor, parse

__all__ = ["DeadZone", "Demux", "Gain", "Mux", "Product", "Saturation", "Sum"]


def _size(size: object, block: str) -> int:
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise BlockError(f"block {block!r}: size must be an int >= 1, got {size!r}")
    return size


class Gain(SymbolicBlock):
    """``y = K u``: a scalar gain element by element, or a matrix.

    Parameters
    ----------
    k : number, str, sympy expression, or 2-D array/matrix
        A matrix ``K`` (m x n) maps an input of size n to an output of size m.
    size : int
        Signal size for a scalar or per-element gain.
    unit : str, optional
        SI unit of the gain itself (``"N/m"``): the output is in this unit times the input's,
        carried and checked in a diagram (:mod:`lgraph.blocks.signal_units`). Without it, a
        gain of 1 keeps the input's unit and any other gain leaves the output's unit unknown.

    Examples
    --------
    >>> Gain("K", "K_p").outputs["y"]
    (K.u*K_p,)
    >>> Gain("L", [[1, 2], [0, 3]]).outputs["y"]
    (L.u[0] + 2*L.u[1], 3*L.u[1])
    >>> Gain("Kf", "k_f", unit="N/m").unit_relations
    (('y', 'u', 'N/m'),)
    """

    def __init__(self, name: str, k: object, *, size: int = 1, unit: str | None = None):
        matrix = None
        if isinstance(k, sp.MatrixBase) or (
            not isinstance(k, str | sp.Basic) and hasattr(k, "__len__")
            and len(k) and hasattr(k[0], "__len__") and not isinstance(k[0], str)
        ):
            rows = [list(r) for r in (k.tolist() if hasattr(k, "tolist") else k)]
            if len({len(r) for r in rows}) != 1:
                raise BlockError(f"gain {name!r}: matrix rows have different lengths")
            matrix = sp.Matrix([[parse(v, block=name, what="gain") for v in r] for r in rows])
            n_in, n_out = matrix.shape[1], matrix.shape[0]
        else:
            n_in = n_out = _size(size, name)
        super().__init__(name, inputs={"u": n_in}, outputs={"y": n_out})
        u = sp.Matrix(self.input_symbols("u"))
        if matrix is None:
            ks = broadcast(k, n_in, block=name, what="gain")
            self.set_output("y", [ki * ui for ki, ui in zip(ks, u, strict=True)])
        else:
            self.set_output("y", list(matrix * u))
        self.k = matrix if matrix is not None else k
        gains = list(matrix) if matrix is not None else broadcast(k, n_in, block=name,
                                                                   what="gain")
        factor = gain_factor(name, unit, gains)
        self.unit_relations = (("y", "u", factor),) if factor is not None else ()


class Sum(SymbolicBlock):
    """``y = sum_i s_i u_i`` with signs ``s_i`` = +1 or -1.

    Parameters
    ----------
    signs : str or mapping
        ``"+-"``: inputs ``u1``, ``u2`` with those signs; or a mapping of input names to
        ``"+"``/``"-"``/``1``/``-1``, e.g. ``{"r": "+", "y": "-"}``.
    size : int

    Examples
    --------
    >>> Sum("e", {"r": "+", "m": "-"}).outputs["y"]
    (-e.m + e.r,)
    """

    def __init__(self, name: str, signs: str | Mapping[str, object] = "++", *, size: int = 1):
        n = _size(size, name)
        if isinstance(signs, str):
            bad = sorted(set(signs) - {"+", "-"})
            if bad or not signs:
                raise BlockError(f"sum {name!r}: signs {signs!r}; use a string of '+' and '-'")
            items = [(f"u{i + 1}", 1 if c == "+" else -1) for i, c in enumerate(signs)]
        else:
            items = []
            for k, v in signs.items():
                s = {"+": 1, "-": -1, 1: 1, -1: -1}.get(v)
                if s is None:
                    raise BlockError(f"sum {name!r}: sign of {k!r} is {v!r}; use '+' or '-'")
                items.append((k, s))
        super().__init__(name, inputs={k: n for k, _ in items}, outputs={"y": n})
        self.same_unit = ((*(k for k, _ in items), "y"),)
        self.signs = dict(items)
        ins = [(self.input_symbols(k), s) for k, s in items]
        self.set_output("y", [sp.Add(*(s * u[i] for u, s in ins)) for i in range(n)])


class Product(SymbolicBlock):
    """``y = u1 * u2 * ...`` element by element; ``"/"`` divides by that input.

    Examples
    --------
    >>> Product("p", "*/").outputs["y"]
    (p.u1/p.u2,)
    """

    def __init__(self, name: str, ops: str = "**", *, size: int = 1):
        n = _size(size, name)
        if not ops or set(ops) - {"*", "/"}:
            raise BlockError(f"product {name!r}: ops {ops!r}; use a string of '*' and '/'")
        super().__init__(name, inputs={f"u{i + 1}": n for i in range(len(ops))},
                         outputs={"y": n})
        ins = [(self.input_symbols(f"u{i + 1}"), 1 if c == "*" else -1)
               for i, c in enumerate(ops)]
        self.set_output("y", [sp.Mul(*(u[i] ** s for u, s in ins)) for i in range(n)])


def _limits(name: str, lower: object, upper: object, n: int):
    lo = broadcast(lower, n, block=name, what="lower")
    hi = broadcast(upper, n, block=name, what="upper")
    for a, b in zip(lo, hi, strict=True):
        if a.is_number and b.is_number and not a < b:
            raise BlockError(f"block {name!r}: lower ({a}) must be below upper ({b})")
    return lo, hi


class Saturation(SymbolicBlock):
    """``y = min(max(u, lower), upper)``.

    Examples
    --------
    >>> Saturation("sat", -10, 10).outputs["y"]
    (Min(10, Max(-10, sat.u)),)
    """

    same_unit = (("u", "y"),)

    def __init__(self, name: str, lower: object, upper: object, *, size: int = 1):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        lo, hi = _limits(name, lower, upper, n)
        u = self.input_symbols("u")
        self.set_output("y", [sp.Min(sp.Max(ui, a), b)
                              for ui, a, b in zip(u, lo, hi, strict=True)])


class DeadZone(SymbolicBlock):
    """Zero inside ``[lower, upper]``, ``u - upper`` above, ``u - lower`` below.

    Examples
    --------
    >>> DeadZone("dz", -1, 1).outputs["y"]
    (Piecewise((dz.u - 1, dz.u > 1), (dz.u + 1, dz.u < -1), (0, True)),)
    """

    same_unit = (("u", "y"),)

    def __init__(self, name: str, lower: object, upper: object, *, size: int = 1):
        n = _size(size, name)
        super().__init__(name, inputs={"u": n}, outputs={"y": n})
        lo, hi = _limits(name, lower, upper, n)
        u = self.input_symbols("u")
        self.set_output("y", [sp.Piecewise((ui - b, ui > b), (ui - a, ui < a), (0, True))
                              for ui, a, b in zip(u, lo, hi, strict=True)])


class Mux(SymbolicBlock):
    """Concatenate inputs ``u1``, ``u2``, ... (of the given sizes) into one vector ``y``.

    Examples
    --------
    >>> Mux("m", 2).outputs["y"]
    (m.u1, m.u2)
    """

    def __init__(self, name: str, sizes: int | Sequence[int] = 2):
        ss = [1] * sizes if isinstance(sizes, int) else list(sizes)
        ss = [_size(s, name) for s in ss]
        if not ss:
            raise BlockError(f"mux {name!r}: give at least one input")
        super().__init__(name, inputs={f"u{i + 1}": s for i, s in enumerate(ss)},
                         outputs={"y": sum(ss)})
        self.set_output("y", [u for i in range(len(ss)) for u in self.input_symbols(f"u{i + 1}")])


class Demux(SymbolicBlock):
    """Split a vector ``u`` into outputs ``y1``, ``y2``, ... of the given sizes.

    Examples
    --------
    >>> Demux("d", [1, 2]).outputs["y2"]
    (d.u[1], d.u[2])
    """

    def __init__(self, name: str, sizes: int | Sequence[int] = 2):
        ss = [1] * sizes if isinstance(sizes, int) else list(sizes)
        ss = [_size(s, name) for s in ss]
        if not ss:
            raise BlockError(f"demux {name!r}: give at least one output")
        super().__init__(name, inputs={"u": sum(ss)},
                         outputs={f"y{i + 1}": s for i, s in enumerate(ss)})
        u = self.input_symbols("u")
        k = 0
        for i, s in enumerate(ss):
            self.set_output(f"y{i + 1}", list(u[k:k + s]))
            k += s
