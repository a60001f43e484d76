"""The two forms of a compiled model's code (:func:`lgraph.numerics.build.build_spec`):

:class:`DenseForm`
    the right-hand side and its dense Jacobian as generated functions (the default);
:class:`SplitForm`
    ``A x + B u`` as scipy.sparse matrices plus the nonlinear remainder
    (:mod:`lgraph.numerics.linear_split`, models of thousands of states).

A form says what differs between the two at each point of the emission: how the equations
become numeric, which functions the scalar, numpy and numba modules get, and the last touch to
the numba source. What both forms share (the block functions, ``_prepare``) is emitted by
:mod:`lgraph.numerics.build`.

Example
-------
>>> FORMS[False].__name__, FORMS[True].__name__
('DenseForm', 'SplitForm')
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lgraph.numerics.regularize import regularize as _regularize
from lgraph.numerics.symbolic import implicit_derivative, realify, regularized_equations

if TYPE_CHECKING:
    from lgraph.numerics.build import Build

__all__ = ["FORMS", "DenseForm", "SplitForm"]

#: placeholder line in the numba prologue, replaced by loads of every hoisted constant
K_LOADS = "#K"


class DenseForm:
    """Every right-hand side and Jacobian entry is generated code."""

    @staticmethod
    def numeric(b: Build) -> None:
        """``b.shown`` (regularised, if asked) and ``b.num`` (realified) from ``b.expanded``."""
        b.shown = (regularized_equations(b.expanded, b.transition) if b.regularize
                   else b.expanded)
        b.num, _ = realify(b.shown)

    @staticmethod
    def scalar(b: Build) -> None:
        """``rhs`` and ``jac`` of the Python module (the latter through the blocks)."""
        n = len(b.xs)
        b.mod.add_function("rhs", "t, x, u, W", b.prologue, b.newton, list(b.num.rhs),
                           finite_check="_nonfinite_rhs", predict=True)
        b.dsteps, dfdx = implicit_derivative(b.blocks_sym, b.num.rhs, b.xs)
        b.jac_entries = [e for row in dfdx for e in row]
        b.mod.add_function("jac", "t, x, u, W", b.prologue, [*b.newton, *b.dsteps],
                           b.jac_entries, shape=(n, n), finite_check="_nonfinite_jac",
                           predict=True)

    @staticmethod
    def vector(b: Build, prologue: list[str]) -> None:
        """``outputs`` of the numpy module."""
        b.vmod.add_function("outputs", "t, x, u, z", prologue, [], [o.expr for o in b.num.outputs])

    @staticmethod
    def numba(b: Build) -> None:
        """``rhs`` and ``jac`` of the numba module."""
        n = len(b.xs)
        b.jmod.add_function("rhs", "t, x, u, P, K, W, F", b.jit_prologue, b.newton,
                            list(b.num.rhs), finite_check="_", predict=True)
        b.jmod.add_function("jac", "t, x, u, P, K, W, F", b.jit_prologue,
                            [*b.newton, *b.dsteps], b.jac_entries, shape=(n, n),
                            finite_check="_", predict=True)

    @staticmethod
    def scalar_tail(b: Build) -> list[str]:
        """Lines after ``_prepare`` (none)."""
        return []

    @staticmethod
    def jit_text(source: str) -> str:
        return source

    @staticmethod
    def outputs(b: Build) -> tuple:
        return tuple(b.num.outputs)


class SplitForm:
    """``A x + B u`` (sparse, from the parameters) plus the generated nonlinear remainder."""

    @staticmethod
    def numeric(b: Build) -> None:
        from lgraph.numerics import linear_split

        expanded, transition = b.expanded, b.transition
        b.split, b.shown, b.num = linear_split.prepare(
            expanded, realify=realify, regularize=(
                (lambda e: _regularize(e, transition, expanded.parameters)) if b.regularize
                else (lambda e: e)))

    @staticmethod
    def scalar(b: Build) -> None:
        """Nothing yet: the remainder's functions come with :meth:`scalar_tail`."""

    @staticmethod
    def vector(b: Build, prologue: list[str]) -> None:
        from lgraph.numerics import linear_split

        linear_split.emit_vector(b.split, b.vmod, prologue, b.ps)

    @staticmethod
    def numba(b: Build) -> None:
        """Nothing yet: :func:`lgraph.numerics.jit_split.emit`, from :meth:`scalar_tail`."""

    @staticmethod
    def scalar_tail(b: Build) -> list[str]:
        """The remainder ``_nl`` and its Jacobian entries ``_nlj`` in the Python and numba
        modules (before ``_prepare``: they hoist constants); returns ``rhs``, ``jac`` and the
        ``_prepare`` that builds ``A`` and ``B``, to follow it."""
        from lgraph.numerics import linear_split

        return linear_split.emit_scalar(b.split, b.mod, b.newton, b.blocks_sym, b.xs, b.ps,
                                        b.jmod, K_LOADS)

    @staticmethod
    def jit_text(source: str) -> str:
        # only the loads each function reads (not every parameter of a large model)
        from lgraph.numerics.jit_split import prune_loads

        return prune_loads(source)

    @staticmethod
    def outputs(b: Build) -> tuple:
        return tuple(b.shown.outputs)


#: split? -> form
FORMS = {False: DenseForm, True: SplitForm}
