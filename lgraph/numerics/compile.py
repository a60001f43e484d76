"""``compile(equations, parameters)``: StateEquations -> NumericModel.

Code is generated once per set of equations: a module of scalar Python functions (right-hand
side with the algebraic blocks solved inside, the analytic Jacobian including the implicit
derivatives ``dz/dx`` of the blocks, the block residuals for the fallbacks) plus a numpy module
for the outputs over a whole time grid. Parameters are a run-time vector: constants derived
from them are recomputed by ``_prepare`` when a value changes, never the code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import sympy as sp

from lgraph.equations.state_equations import StateEquations
from lgraph.expressions.parser import ValueProblem, parse_number
from lgraph.numerics.build import build_spec
from lgraph.numerics.errors import CompileError, ParameterError
from lgraph.numerics.regularize import DEFAULT_TRANSITION
from lgraph.numerics.resolve import resolve_parameters
from lgraph.numerics.spec import Spec, runtime_namespace
from lgraph.numerics.symbolic import implicit_derivative, realify

# Spec, runtime_namespace, implicit_derivative, realify and build_spec live in their own
# modules (spec, symbolic, build) and are importable from here as before
__all__ = ["Spec", "build_spec", "compile", "implicit_derivative", "realify",
           "runtime_namespace", "spec_key"]


def compile(
    equations: StateEquations,
    parameters: Mapping[str | sp.Symbol, Any] | None = None,
    *,
    regularize: bool = True,
    transition: float = DEFAULT_TRANSITION,
    algebraic_guess: Mapping[str, float] | None = None,
    ignore_unknown: bool = False,
    backend: str = "auto",
    sparse: bool | None = None,
):
    """Compile state equations into a fast :class:`NumericModel`.

    Parameters
    ----------
    equations : StateEquations
        From ``LinearGraph.formulate()``.
    parameters : mapping, optional
        A value for every parameter (by name or symbol). Values can be changed later without
        recompiling (:meth:`NumericModel.with_parameters`).
    regularize : bool
        Replace ``signed_sqrt`` and ``sign(a)*sqrt(Abs(a))`` by ``reg_signed_sqrt(a, transition)``
        (default) so the Jacobian stays finite when a flow reverses; ``False`` keeps the exact
        law.
    transition : float
        Half-width of the laminar band of the regularised root, in the units of the root's
        argument (Pa for orifices). Default 1e3 Pa; see :mod:`lgraph.numerics.regularize`.
    algebraic_guess : mapping, optional
        Starting values of algebraic unknowns (default 0); later solves warm-start from the last
        solution.
    ignore_unknown : bool
        Accept parameter names that the equations do not use.
    backend : {"auto", "python", "numba"}
        Right-hand side used by :func:`simulate`: the generated Python code, the same code
        compiled by numba (optional extra ``fast``: several times cheaper per call; seconds of
        compilation once per model, then cached on disk; see :mod:`lgraph.numerics.jit`), or
        (default) Python unless the environment variable ``LGRAPH_BACKEND`` says ``numba``
        (chosen by expected cost: :func:`lgraph.numerics.jit.auto_backend`). Results are the
        same to rounding.
    sparse : bool, optional
        Split each right-hand side into ``A x + B u`` (scipy.sparse, coefficients from the
        parameters) plus the nonlinear remainder, with a sparse Jacobian for the implicit
        solvers (:mod:`lgraph.numerics.linear_split`): the form for models of thousands of
        states. Default: split from ``linear_split.THRESHOLD`` (400) states on. With
        ``backend="numba"`` its right-hand side and sparse Jacobian are compiled kernels over
        the matrices as data (:mod:`lgraph.numerics.jit_split`).

    Returns
    -------
    NumericModel

    Raises
    ------
    ParameterError
        Naming every parameter without a value (and every unknown name).
    CompileError
        If an expression cannot be turned into numeric code.
    """
    from lgraph.numerics.model import NumericModel

    if not isinstance(equations, StateEquations):
        raise CompileError(f"compile() needs StateEquations, got {type(equations).__name__}")
    values = resolve_parameters(equations, parameters, ignore_unknown)
    if regularize:
        try:
            transition = parse_number(transition)
        except ValueProblem as exc:
            raise ParameterError(f"transition: {exc}") from None
        if not transition > 0:
            raise ParameterError(f"transition must be > 0 (the half-width of the laminar "
                                 f"band), got {transition!r}")
    key = spec_key(equations, regularize=regularize, transition=transition, sparse=sparse)
    split = key[-1]
    cache = _spec_cache(equations)
    spec = cache.get(key)
    if spec is None:
        spec = build_spec(equations, regularize=regularize, transition=transition, split=split)
        cache[key] = spec
    return NumericModel(spec, values, algebraic_guess=algebraic_guess, backend=backend)


class _SpecCache(dict):
    """The specs generated for one equations object, held by that object: they live as long
    as it (or a model) does, so compiling fresh equations again and again does not accumulate
    code. Not pickled or deep-copied (a copy starts empty)."""

    def __reduce__(self):
        return (_SpecCache, ())


_CACHE_ATTRIBUTE = "_lgraph_compiled_specs"


def spec_key(eqs: StateEquations, *, regularize: bool, transition: float | None,
             sparse: bool | None = None) -> tuple:
    """The key under which :func:`compile` keeps the compiled code of ``eqs`` on them: the
    regularisation and whether the model is split (``sparse``, see :func:`compile`)."""
    from lgraph.numerics.linear_split import wanted

    return ("spec", bool(regularize), float(transition) if regularize else None,
            wanted(eqs.order, sparse))


def _spec_cache(eqs: StateEquations) -> _SpecCache:
    # StateEquations is frozen and compares by its fields only, so an attribute outside the
    # fields changes neither its value nor its equality
    # (dict.setdefault: threads compiling the same equations get the same cache)
    return eqs.__dict__.setdefault(_CACHE_ATTRIBUTE, _SpecCache())
