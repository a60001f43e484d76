"""The Python flavour: plain-float scalar code (``math`` functions), run by CPython.

A block whose Newton iteration fails raises ``_NotConverged`` inside the loop and is solved by
the model's fallback (``_fallback``, bound per model); a non-finite result is reported through
the helper that ``finite_check`` names."""

from __future__ import annotations

from lgraph.numerics.flavours.base import I4, I8, I12, Emitter, nested
from lgraph.numerics.printer import ScalarPrinter

__all__ = ["PythonEmitter"]


class PythonEmitter(Emitter):
    """Scalar Python code (the ``rhs``, ``jac``, ``zsolve`` and block functions).

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> PythonEmitter({x: "x_0"}).printer.doprint(sp.sign(x))
    '(1.0 if x_0 > 0.0 else (-1.0 if x_0 < 0.0 else 0.0))'
    """

    printer_class = ScalarPrinter

    def loop_open(self) -> tuple[str, str]:
        self.body.append(f"{I4}try:")
        self.body.append(f"{I8}for _it in _ITER:")
        return I8, I12

    def fail(self, block: int) -> str:
        return "raise _NotConverged"

    def loop_close(self, step, zs, redo, loop) -> None:
        earlier = "[" + ", ".join(self.names[z] for z in step.earlier) + "]"
        self.body.append(f"{loop}    {self.fail(step.index)}")
        self.body.append(f"{I4}except _RECOVER:")
        target = zs[0] if len(zs) == 1 else ", ".join(zs) + ","
        self.body.append(f"{I8}{target} = _fallback({step.index}, t, x, u, {earlier}, W)")
        self.temps(redo, I8)

    def result(self, fin, shape, finite_check) -> None:
        if shape is None:
            self._vector(fin, finite_check)
        else:
            self._matrix(fin, shape, finite_check)

    def _vector(self, fin, finite_check) -> None:
        body = self.body
        vals = [self.pr.doprint(e) for e in fin]
        if finite_check:
            tmp = [f"_f{i}" for i in range(len(vals))]
            for tname, v in zip(tmp, vals, strict=True):
                body.append(f"{I4}{tname} = {v}")
            check = " + ".join(tmp) if tmp else "0.0"
            body.append(f"{I4}_c = {check}")
            body.append(f"{I4}if _c - _c != 0.0:")
            body.append(f"{I8}{finite_check}(t, x, u, [{', '.join(tmp)}], W)")
            vals = tmp
        body.append(f"{I4}return [{', '.join(vals)}]")

    def _matrix(self, fin, shape, finite_check) -> None:
        body, pr = self.body, self.pr
        rows, cols = shape
        mat = [fin[i * cols : (i + 1) * cols] for i in range(rows)]
        if not finite_check:
            body.append(f"{I4}return {nested(pr, mat)}")
            return
        nz = [f"_j{i}_{j}" for i in range(rows) for j in range(cols) if not mat[i][j].is_zero]
        txt = [[pr.doprint(e) if not e.is_zero else "0.0" for e in r] for r in mat]
        for i in range(rows):
            for j in range(cols):
                if not mat[i][j].is_zero:
                    body.append(f"{I4}_j{i}_{j} = {txt[i][j]}")
                    txt[i][j] = f"_j{i}_{j}"
        body.append(f"{I4}_c = {' + '.join(nz) if nz else '0.0'}")
        body.append(f"{I4}if _c - _c != 0.0:")
        body.append(f"{I8}{finite_check}(t, x, u, [{', '.join(nz)}], W)")
        body.append(f"{I4}return [" + ", ".join("[" + ", ".join(r) + "]" for r in txt) + "]")
