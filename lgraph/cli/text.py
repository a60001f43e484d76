"""Text rendering for the command line: labelled matrices and the component catalogue.

Examples
--------
>>> print(labelled_matrix("A", [[0.0, 1.0], [-4.0, -0.5]], ["x", "v_M"], ["x", "v_M"]))
A (rows: d/dt of states; columns: states)
          x    v_M
x         0      1
v_M      -4   -0.5
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["component_detail", "component_list", "labelled_matrix"]

_AXES = {
    "A": ("d/dt of states", "states"),
    "B": ("d/dt of states", "inputs"),
    "C": ("outputs", "states"),
    "D": ("outputs", "inputs"),
}


def labelled_matrix(name: str, matrix: Any, rows: Sequence[str], cols: Sequence[str],
                    *, digits: int = 4) -> str:
    """A matrix as a text table with row and column labels (``%.{digits}g`` numbers)."""
    import numpy as np

    m = np.asarray(matrix, dtype=float).reshape(len(rows), len(cols))
    what = _AXES.get(name)
    head = f"{name} (rows: {what[0]}; columns: {what[1]})" if what else name
    if not rows or not cols:
        return f"{head}: empty ({len(rows)} x {len(cols)})"
    cells = [[f"{v:.{digits}g}" for v in r] for r in m]
    w0 = max(len(r) for r in rows)
    widths = [max(len(c), *(len(cells[i][j]) for i in range(len(rows))))
              for j, c in enumerate(cols)]
    lines = [head, " " * w0 + "".join(f"  {c:>{w}}" for c, w in zip(cols, widths, strict=True))]
    for r, row in zip(rows, cells, strict=True):
        lines.append(f"{r:<{w0}}" + "".join(f"  {v:>{w}}" for v, w in
                                            zip(row, widths, strict=True)))
    return "\n".join(lines)


def _summary(cls) -> str:
    doc = inspect.getdoc(cls) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def component_list(classes: Mapping[str, Any]) -> str:
    """One line per component kind: the kind and the first line of its docstring."""
    if not classes:
        return "no components match"
    w = max(map(len, classes))
    return "\n".join(f"{k:<{w}}  {_summary(c)}" for k, c in sorted(classes.items()))


def _default(p) -> str:
    if getattr(p, "required", False):
        return "required"
    if p.default is None:
        return "optional"
    return repr(p.default)


def component_detail(kind: str, cls: Any) -> str:
    """Summary, ports and parameter table (name, unit, default, constraint, meaning)."""
    out = [f"{kind}: {_summary(cls)}"]
    ports = getattr(cls, "ports", ())
    if ports:
        out.append("ports:")
        for p in ports:
            extra = f" (default node {p.default!r})" if getattr(p, "default", None) else ""
            desc = f": {p.description}" if getattr(p, "description", "") else ""
            out.append(f"  {p.name} [{p.domain}]{desc}{extra}")
    params = getattr(cls, "parameters", ())
    out.append("parameters:" if params else "parameters: none")
    if params:
        rows = [(p.name, p.unit or "", _default(p), _constraint(p), p.description)
                for p in params]
        w = [max(len(r[i]) for r in rows) for i in range(4)]
        for r in rows:
            out.append("  " + "  ".join(f"{c:<{w[i]}}" for i, c in enumerate(r[:4]))
                       + f"  {r[4]}")
    alts = getattr(cls, "alternatives", ())
    for alt in alts:
        out.append("give exactly one of: " + " | ".join(", ".join(s) for s in alt))
    return "\n".join(out)


def _constraint(p) -> str:
    return {"positive": "> 0", "nonnegative": ">= 0", "nonzero": "!= 0",
            "fraction": "in (0, 1]"}.get(getattr(p, "constraint", None) or "", "")


def mode_table(modes: Sequence[Any]) -> str:
    """The modes of a linearisation: frequency [Hz], damping ratio, dominant states."""
    if not modes:
        return "modes: none"
    lines = ["modes (frequency [Hz], damping ratio, dominant states by participation):"]
    for m in modes:
        zeta = "   -  " if m.damping != m.damping else f"{m.damping:6.3f}"
        kind = "pair" if m.oscillatory else "real"
        dom = ", ".join(f"{s} {100 * p:.0f}%" for s, p in m.dominant)
        lines.append(f"  {m.frequency_hz:12.4g} Hz  zeta {zeta}  {kind}  {dom}")
    return "\n".join(lines)
