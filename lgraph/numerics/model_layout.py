"""``ModelLayout``: a compiled model's names, vector order and equations, read from its spec.

Item 1 of :class:`~lgraph.numerics.model.NumericModel`'s contract (the vector layout) and the
metadata around it: the names of the states, inputs, input derivatives, algebraic unknowns,
outputs and parameters in vector order, the state and input vectors built from names, and the
equations the model was compiled from. :class:`~lgraph.numerics.model.NumericModel` inherits
them; they read only the compiled spec (``self._spec``), never the parameter values or a run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from lgraph.numerics import vectors

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.numerics.spec import Spec

__all__ = ["ModelLayout"]


class ModelLayout:
    """The names, vector order and equations of a compiled model (a base of
    :class:`~lgraph.numerics.model.NumericModel`, which documents every name below).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.numerics import compile
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
    >>> m.states, m.state_units, m.inputs, m.parameter_names
    (('V_C',), ('V',), ('V_s',), ('C', 'R'))
    >>> m.state_vector({"V_C": 2.0}), m.input_vector({"V_s": 1.0})
    ([2.0], [1.0])
    """

    _spec: Spec  # set by NumericModel.__init__

    @property
    def name(self) -> str:
        return self._spec.name

    @property
    def states(self) -> tuple[str, ...]:
        return self._spec.states

    @property
    def state_units(self) -> tuple[str, ...]:
        return self._spec.units

    @property
    def inputs(self) -> tuple[str, ...]:
        return self._spec.inputs

    @property
    def input_derivatives(self) -> tuple[str, ...]:
        return self._spec.input_derivatives

    @property
    def input_derivative_of(self) -> tuple[int, ...]:
        """For each of :attr:`input_derivatives`, the index of its input in :attr:`inputs`."""
        return self._spec.derivative_of

    @property
    def algebraic(self) -> tuple[str, ...]:
        return self._spec.algebraic

    @property
    def outputs(self) -> tuple[str, ...]:
        return tuple(o.symbol.name for o in self._spec.outputs)

    @property
    def output_info(self) -> tuple[Any, ...]:
        """The :class:`lgraph.Output` records (element, variable, port, unit) in order."""
        return self._spec.outputs

    @property
    def equations(self):
        return self._spec.equations

    @property
    def numeric_equations(self):
        return self._spec.numeric

    @property
    def regularized(self) -> bool:
        return self._spec.regularized

    @property
    def transition(self) -> float | None:
        return self._spec.transition

    @property
    def n_states(self) -> int:
        return len(self._spec.states)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self._spec.parameters

    def state_index(self, name: str) -> int:
        try:
            return self._spec.states.index(name)
        except ValueError:
            raise KeyError(f"no state {name!r}; states are {list(self.states)}") from None

    def state_vector(self, x) -> list[float]:
        """A state vector (list of floats) from a sequence or a mapping by name (others 0)."""
        return vectors.state_vector(self, x)

    def input_vector(self, u=None, t: float = 0.0) -> list[float]:
        """Input values then input derivatives, from a mapping (name -> number or signal) or a
        sequence (values, optionally followed by the derivatives; missing derivatives are 0)."""
        return vectors.input_vector(self, u, t)
