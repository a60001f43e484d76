"""State and input vectors of a compiled model from what a user gives: sequences or mappings
by name (input values may be signals of time); the checks name what is wrong."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lgraph.numerics.errors import InputError
from lgraph.numerics.signals import InputSet

__all__ = ["input_vector", "state_vector"]


def state_vector(model, x) -> list[float]:
    """A state vector (list of floats) of ``model`` from a sequence or a mapping by name
    (states not named are 0).

    Examples
    --------
    >>> import lgraph
    >>> g = lgraph.LinearGraph("rc")
    >>> _ = g.add_through_source("S", "electrical", ("ground", "a"), "u")
    >>> _ = g.add_A("C", "electrical", ("a", "ground"), 1)
    >>> _ = g.add_D("R", "electrical", ("a", "ground"), 1)
    >>> state_vector(lgraph.compile(g.formulate()), {"V_C": 2})
    [2.0]
    """
    n = model.n_states
    if isinstance(x, Mapping):
        unknown = sorted(str(k) for k in x if str(k) not in model.states)
        if unknown:
            raise InputError(
                f"not states of {model.name!r}: {', '.join(unknown)}; "
                f"states are {', '.join(model.states)}"
            )
        vec = [0.0] * n
        for k, v in x.items():
            vec[model.states.index(str(k))] = float(v)
        return vec
    vec = [float(v) for v in np.asarray(x, dtype=float).ravel()]
    if len(vec) != n:
        raise InputError(
            f"state vector of length {len(vec)}; {model.name!r} has {n} states "
            f"({', '.join(model.states)})"
        )
    return vec

def input_vector(model, u=None, t: float = 0.0) -> list[float]:
    """Input values then input derivatives of ``model`` at time ``t``, from a mapping (name
    -> number or signal) or a sequence (values, optionally followed by the derivatives;
    missing derivatives are 0)."""
    nu, nd = len(model.inputs), len(model.input_derivatives)
    if u is None:
        u = {}
    if isinstance(u, Mapping):
        deriv = {k: float(v) for k, v in u.items() if str(k) in model.input_derivatives}
        rest = {k: v for k, v in u.items() if str(k) not in model.input_derivatives}
        vec = InputSet(model, rest).vector(t)
        vec = list(vec)
        for i, name in enumerate(model.input_derivatives):
            if name in deriv:
                vec[nu + i] = deriv[name]
        return vec
    vec = [float(v) for v in np.asarray(u, dtype=float).ravel()]
    if len(vec) == nu:
        vec += [0.0] * nd
    if len(vec) != nu + nd:
        raise InputError(
            f"input vector of length {len(vec)}; {model.name!r} has inputs "
            f"{list(model.inputs)} and input derivatives {list(model.input_derivatives)}"
        )
    return vec
