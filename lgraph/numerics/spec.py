"""What :func:`~lgraph.numerics.compile` generates for one set of equations (:class:`Spec`)
and the run-time globals the generated Python code reads (:func:`runtime_namespace`)."""

from __future__ import annotations

import builtins
from dataclasses import dataclass, field
from typing import Any

from lgraph.equations.state_equations import StateEquations
from lgraph.numerics.blocks import RECOVER, BlockInfo, NotConverged, lsolve, lsolve_m
from lgraph.numerics.codegen import MAXIT, RRES, RTOL, Namer
from lgraph.numerics.errors import CompileError
from lgraph.numerics.printer import runtime_helpers
from lgraph.numerics.roots import two_root
from lgraph.numerics.warmcode import WarmLayout

__all__ = ["Spec", "runtime_namespace"]


def runtime_namespace(*, fallback=None, nonfinite_rhs=None, nonfinite_jac=None) -> dict[str, Any]:
    """The globals that generated Python code reads besides its own definitions: math helpers,
    the small dense solves, the Newton constants, and the model's fallback solver and
    non-finite reports (bound per model). None of them holds run state: the warm starts are
    the argument ``W`` of each function."""
    ns: dict[str, Any] = runtime_helpers()
    ns.update(
        _lsolve=lsolve,
        _lsolve_m=lsolve_m,
        _NotConverged=NotConverged,
        _RECOVER=RECOVER,
        _ITER=range(MAXIT),
        _RTOL=RTOL,
        _RRES=RRES,
        _two_root=two_root,
        _fallback=fallback,
        _nonfinite_rhs=nonfinite_rhs,
        _nonfinite_jac=nonfinite_jac,
    )
    return ns


#: names the generator must not give to symbols
_RUNTIME = set(runtime_namespace()) | {"_prepare", "rhs", "jac", "zsolve", "outputs"}


@dataclass(frozen=True)
class Spec:
    """Everything generated for one set of equations; shared by models that differ only in
    parameter values.

    Frozen: built once by :func:`lgraph.numerics.build.build_spec` (a changed copy is
    ``dataclasses.replace(spec, ...)``). Only :attr:`cache` changes afterwards, a memo of what
    is derived from the spec on demand (the numba functions, derivative code, the sparse
    pattern): filled, never overwritten with something else.

    Examples
    --------
    >>> import dataclasses
    >>> import lgraph
    >>> from lgraph.numerics import compile
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> spec = compile(g.formulate(), {"R": 1e3, "C": 1e-6})._spec
    >>> spec.states
    ('V_C',)
    >>> try:
    ...     spec.name = "other"
    ... except dataclasses.FrozenInstanceError:
    ...     print("frozen")
    frozen
    """

    name: str
    equations: StateEquations  # as given
    numeric: StateEquations  # regularised (the ones compiled)
    states: tuple[str, ...]
    units: tuple[str, ...]
    inputs: tuple[str, ...]
    input_derivatives: tuple[str, ...]  # <u>_dot names of the derivative slots, input order
    derivative_of: tuple[int, ...]  # index of the input of each derivative slot
    algebraic: tuple[str, ...]
    outputs: tuple[Any, ...]  # Output records
    parameters: tuple[str, ...]
    blocks: tuple[BlockInfo, ...]
    block_sizes: tuple[int, ...]
    scalar_source: str
    vector_source: str
    jit_source: str  # numba flavour of ``rhs`` and ``jac`` (see :mod:`lgraph.numerics.jit`)
    warm_layout: WarmLayout  # where the warm starts are in ``W`` (both flavours)
    scalar_code: Any
    vector_code: Any
    constants: tuple[str, ...]  # generated names of the hoisted constants, _prepare order
    parameter_idents: tuple[str, ...]
    regularized: bool
    transition: float | None
    compile_time: float
    namer: Namer = field(repr=False)
    split: Any = field(repr=False, default=None)  # linear_split.Split of a sparse model
    symbols: dict[str, Any] = field(repr=False, default_factory=dict)
    cache: dict[str, Any] = field(repr=False, default_factory=dict)

    # Pickling: code objects cannot be pickled, so the generated sources travel and are
    # compiled again on arrival (milliseconds); per-spec caches (the numba function, which
    # reloads from numba's disk cache) are rebuilt on first use.
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["scalar_code"] = state["vector_code"] = None
        state["cache"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        state["scalar_code"], state["vector_code"] = _code_objects(
            state["name"], state["scalar_source"], state["vector_source"]
        )
        self.__dict__.update(state)  # frozen: no attribute assignment, the state at once


def _code_objects(name: str, scalar_source: str, vector_source: str) -> tuple[Any, Any]:
    try:
        # one file name for all models: code objects keep (and the interpreter interns) their
        # file name, so a name per model would grow memory with every compile
        return (builtins.compile(scalar_source, "<lgraph generated: scalar>", "exec"),
                builtins.compile(vector_source, "<lgraph generated: vector>", "exec"))
    except (SyntaxError, RecursionError, MemoryError) as exc:  # pragma: no cover
        raise CompileError(f"generated code for {name!r} does not compile: {exc}") from exc
