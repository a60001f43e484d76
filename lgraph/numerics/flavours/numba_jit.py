"""The numba flavour (:mod:`lgraph.numerics.jit`): parameters and constants in arrays (the
prologue loads them), results into the output array ``F``, a status code instead of
exceptions (``0`` done, ``b + 1`` block ``b`` did not converge, ``-1`` a non-finite value);
the Python code takes over for that call."""

from __future__ import annotations

from lgraph.numerics.flavours.base import I4, I8, Emitter, result_slots
from lgraph.numerics.printer import JitPrinter
from lgraph.numerics.steps import MAXIT

__all__ = ["NumbaEmitter"]


class NumbaEmitter(Emitter):
    """Code for ``numba.njit``: no exceptions, no ``:=``, results in ``F``.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> NumbaEmitter({x: "x_0"}).printer.doprint(sp.sign(x))
    '_sign_i(x_0)'
    """

    printer_class = JitPrinter

    def linsolve(self, call: str, targets: list[str]) -> None:
        # an array: indexed (a singular block gives NaN, status -1)
        self.body.append(f"{I4}_m = {call}")
        self.body += [f"{I4}{tg} = _m[{i}]" for i, tg in enumerate(targets)]

    def loop_open(self) -> tuple[str, str]:
        self.body.append(f"{I4}for _it in range({MAXIT}):")
        return I4, I8

    def fail(self, block: int) -> str:
        return f"return {block + 1}"

    def loop_close(self, step, zs, redo, loop) -> None:
        self.body.append(f"{loop}    return {step.index + 1}")

    def result(self, fin, shape, finite_check) -> None:
        # results into F (a vector, or rows x cols), status
        body = self.body
        slots = result_slots(fin, shape, lambda i, j: f"F[{i}, {j}]")
        if shape is not None:
            body.append(f"{I4}F[:, :] = 0.0")
        tmp = [t_ for t_, _, _ in slots]
        body += [f"{I4}{t_} = {self.pr.doprint(e)}" for t_, _, e in slots]
        if finite_check:
            body.append(f"{I4}_c = {' + '.join(tmp) if tmp else '0.0'}")
            body.append(f"{I4}if _c - _c != 0.0:")
            body.append(f"{I8}return -1")
        body += [f"{I4}{dst} = {t_}" for t_, dst, _ in slots]
        body.append(f"{I4}return 0")
