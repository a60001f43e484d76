"""``ClosedLoop`` (symbolic, from :meth:`Diagram.build`) and ``ClosedLoopModel`` (compiled).

The closed-loop :class:`~lgraph.StateEquations` are the plant's with every graph input replaced
by the expression of the block output driving it, every block input by the expression of its
signal, and the states of the symbolic blocks appended (provenance: element = block name,
variable ``"block"``, domain ``"signal"``). Algebraic unknowns stay unknowns (their residuals now
see the controller). Its outputs are the plant's element variables, every symbolic block output
``<block>.<port>``, expressions declared on the plant ``<plant>.<name>``, and the inputs of
discrete and Python blocks. Its inputs are what the compiled code cannot compute itself: numeric
sources ``<source>.y``, held discrete outputs, Python block outputs and exposed inputs.

:attr:`ClosedLoop.named_equations` keeps every symbolic block output under its name (a named
intermediate ``pd.u = ...`` that the plant's equations use as a symbol); that form is compiled,
each output once (:mod:`lgraph.blocks.lowering`), and the generated code is cached on disk
across processes (:mod:`lgraph.numerics.loopcache`). :attr:`ClosedLoop.equations` is its expansion.

:meth:`ClosedLoop.compile` gives one :class:`~lgraph.numerics.NumericModel`; a loop of symbolic
blocks simulates through :func:`lgraph.numerics.simulate`, a loop with discrete or Python
blocks through :mod:`lgraph.blocks.runtime`. Either way the result has every block output,
state and input by name.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from lgraph.blocks.assemble import Assembly
from lgraph.blocks.lowering import blame, expand_definitions, lower_definitions
from lgraph.blocks.runtime import add_signals, run_shell
from lgraph.equations.state_equations import StateEquations
from lgraph.expressions.parser import ValueProblem, parse_number
from lgraph.numerics import compile as _compile
from lgraph.numerics import simulate as _simulate
from lgraph.numerics.errors import CompileError, InputError, ParameterError
from lgraph.numerics.loopcache import load_spec, store_spec
from lgraph.numerics.regularize import DEFAULT_TRANSITION
from lgraph.numerics.resolve import parameter_values
from lgraph.numerics.result import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

__all__ = ["ClosedLoop", "ClosedLoopModel"]


def _name(k: object) -> str:
    return k.name if isinstance(k, sp.Symbol) else str(k)


class ClosedLoop:
    """A checked diagram: the closed-loop equations and what feeds the compiled model.

    Attributes
    ----------
    name : str
    diagram : Diagram
    equations : StateEquations
        The continuous closed loop (symbolic; ``.to_matrices()`` for a linear loop).
    assembly : Assembly
        Internals (signal graph, shell blocks).

    A closed loop is built once (by ``Diagram.build``) and not changed afterwards: setting an
    attribute raises ``AttributeError``; what it derives (:attr:`equations`,
    :attr:`numeric_equations`) is computed on first access and kept, and whether a compile
    reused cached code is told by the compiled model (``ClosedLoopModel.cached``).

    Examples
    --------
    >>> from lgraph.blocks import Diagram, LowPass, Step
    >>> d = Diagram("filter")
    >>> d.connect(Step("s", 1.0), LowPass("f", "tau"))
    >>> cl = d.build()
    >>> cl.equations.rhs, cl.parameters
    (((-f.x + Piecewise((0.0, t < 0), (1.0, True)))/tau,), ('tau',))
    >>> res = cl.compile({"tau": 0.1}).simulate(0.1, rtol=1e-10, atol=1e-12)
    >>> round(float(res["f.y"][-1]), 6)  # 1 - exp(-1)
    0.632121
    """

    def __init__(self, diagram, assembly: Assembly):
        import networkx as nx  # here, not at the top: importing lgraph.blocks needs none

        self.name = diagram.name
        self.diagram = diagram
        self.assembly = assembly
        g = nx.DiGraph()
        outs = {s: sb.block.name for sb in assembly.shell for s in sb.outputs}
        for sb in assembly.shell:
            g.add_node(sb.block.name)
            for p in sb.inputs:
                for a in nx.ancestors(assembly.graph, p) if p in assembly.graph else ():
                    if a in outs and outs[a] != sb.block.name:
                        g.add_edge(outs[a], sb.block.name)
        #: Shell block -> shell blocks that read its outputs at the same instant.
        self.shell_graph = g
        self._built = True

    def __setattr__(self, name: str, value: Any) -> None:
        if getattr(self, "_built", False):
            raise AttributeError(f"closed loop {self.name!r} is not changed after it is built "
                                 f"(setting {name!r}); build another from the diagram")
        object.__setattr__(self, name, value)

    @property
    def named_equations(self) -> StateEquations:
        """The closed loop with every symbolic block output a named intermediate
        (``pd.u = ...`` in ``.definitions``; the plant's equations use the symbol ``pd.u``).
        This is the form that is compiled: each output is computed once."""
        return self.assembly.equations

    @functools.cached_property
    def equations(self) -> StateEquations:
        """The continuous closed loop with the block outputs substituted (no named
        intermediates: ``named_equations.expand()``, computed on first access)."""
        return expand_definitions(self.assembly.equations)

    # ---------------------------------------------------------------- inspection
    @property
    def inputs(self) -> dict[str, str]:
        """Inputs of the compiled model and their kind (``"signal"``, ``"external"``,
        ``"held"``, ``"python"``)."""
        return {s.name: e.kind for s, e in self.assembly.exo.items()}

    @property
    def external_inputs(self) -> list[str]:
        """Exposed inputs, to be given at simulation."""
        return [n for n, k in self.inputs.items() if k == "external"]

    @property
    def symbolic(self) -> bool:
        """True if every block is symbolic (the compiled model needs no runtime shell)."""
        return not self.assembly.shell

    @property
    def sample_times(self) -> dict[str, float]:
        """Discrete block -> sample time."""
        return {sb.block.name: sb.block.sample_time for sb in self.assembly.shell
                if sb.block.kind == "discrete"}

    @property
    def parameters(self) -> tuple[str, ...]:
        """Every parameter that needs a value at compilation (plant and blocks)."""
        names = {p.name for p in self.assembly.numeric.parameters}
        for sb in self.assembly.shell:
            names |= {p.name for p in getattr(sb.block, "parameters", ())}
        for e in self.assembly.initial.values():
            names |= {s.name for s in e.free_symbols}
        return tuple(sorted(names))

    @property
    def signal_graph(self) -> nx.DiGraph:
        """Which signal needs which (edges from a dependency to its user)."""
        return self.assembly.graph

    def __repr__(self) -> str:
        eqs = self.equations
        return (f"<ClosedLoop {self.name!r}: {eqs.order} states, {len(self.inputs)} inputs of "
                f"the compiled model, {len(self.assembly.shell)} discrete/Python blocks>")

    def __str__(self) -> str:
        lines = [str(self.named_equations)]
        for sb in self.assembly.shell:
            b = sb.block
            when = (f"every {b.sample_time:g} s" if b.kind == "discrete" else "Python")
            lines.append(f"  [{when}] {b!r}: reads {[s.name for s in sb.inputs]}")
        return "\n".join(lines)

    # ---------------------------------------------------------------- numerics
    def compile(self, parameters: Mapping[str | sp.Symbol, float] | None = None, *,
                regularize: bool = True, transition: float = DEFAULT_TRANSITION,
                algebraic_guess: Mapping[str, float] | None = None,
                ignore_unknown: bool = False, backend: str = "auto",
                cache: bool = True) -> ClosedLoopModel:
        """Compile the closed loop into one :class:`~lgraph.numerics.NumericModel`.

        Parameters
        ----------
        parameters : mapping
            A value for every parameter of the plant and the blocks (by name or symbol).
        regularize, transition, algebraic_guess, backend
            As :func:`lgraph.numerics.compile`.
        ignore_unknown : bool
            Accept names that are not parameters of the closed loop.
        cache : bool
            Reuse the code generated for the same closed loop by an earlier process (the
            private disk cache of :mod:`lgraph.numerics.loopcache`); ``False`` generates it afresh.

        Raises
        ------
        ParameterError
            Naming every parameter without a value and every unknown name.
        CompileError
            Naming the block (and the expression it was given) whose law cannot be compiled.
        """
        values = _values(self, parameters, ignore_unknown)
        numeric = self.numeric_equations
        cont = {p.name: values[p.name] for p in numeric.parameters}
        if regularize:
            transition = _transition(transition)
        cached = bool(cache) and load_spec(numeric, regularize=regularize,
                                           transition=transition)
        try:
            model = _compile(numeric, cont, regularize=regularize, transition=transition,
                             algebraic_guess=algebraic_guess, backend=backend)
        except CompileError as exc:
            raise blame(self, exc) from None
        if cache:
            store_spec(numeric, regularize=regularize, transition=transition)
        return ClosedLoopModel(self, model, values, cached=cached)

    @functools.cached_property
    def numeric_equations(self) -> StateEquations:
        """What :meth:`compile` compiles: the named block outputs as explicit one-unknown
        algebraic blocks ``pd.u - <expression> = 0`` ahead of the plant's (solved in one
        Newton step; the Jacobian's chain rule runs through them), those that depend on the
        plant's algebraic unknowns substituted."""
        return lower_definitions(self.assembly.numeric)

    def simulate(self, t_span, *, parameters: Mapping[str | sp.Symbol, float] | None = None,
                 regularize: bool = True, transition: float = DEFAULT_TRANSITION,
                 algebraic_guess: Mapping[str, float] | None = None,
                 ignore_unknown: bool = False, backend: str = "auto", cache: bool = True,
                 x0: Any = None, inputs: Mapping[str, Any] | None = None, t_eval: Any = None,
                 method: Any = None, rtol: float = 1e-6, atol: Any = 1e-9,
                 max_step: float | None = None, first_step: float | None = None,
                 jacobian: bool = True, progress: bool | None = None,
                 engine: str = "scipy") -> SimulationResult:
        """``compile(parameters, ...).simulate(t_span, ...)``: the options of :meth:`compile`
        and of :meth:`ClosedLoopModel.simulate` (``parameters`` are compiled in)."""
        model = self.compile(parameters, regularize=regularize, transition=transition,
                             algebraic_guess=algebraic_guess, ignore_unknown=ignore_unknown,
                             backend=backend, cache=cache)
        return model.simulate(t_span, x0=x0, inputs=inputs, t_eval=t_eval, method=method,
                              rtol=rtol, atol=atol, max_step=max_step,
                              first_step=first_step, jacobian=jacobian, progress=progress,
                              engine=engine)


def _transition(value: object) -> float:
    try:
        out = parse_number(value)
    except ValueProblem as exc:
        raise ParameterError(f"transition: {exc}") from None
    if not out > 0:
        raise ParameterError(f"transition must be > 0 (the half-width of the laminar band), "
                             f"got {value!r}")
    return out


def _values(cl: ClosedLoop, parameters, ignore_unknown: bool = False) -> dict[str, float]:
    given: dict[str, Any] = {_name(k): v for k, v in (parameters or {}).items()}
    needed = set(cl.parameters)
    problems = []
    missing = sorted(needed - set(given))
    if missing:
        problems.append(f"parameters without a value in {cl.name!r}: {missing}; give them with "
                        "compile(parameters={...})")
    allowed = needed | set(cl.equations.graph_symbols)
    unknown = sorted(set(given) - allowed)
    if unknown and not ignore_unknown:
        problems.append(f"not parameters of {cl.name!r}: {unknown}; parameters are "
                        f"{sorted(needed)}; pass ignore_unknown=True to allow extra names")
    values, bad = parameter_values(given)  # the one check, as numerics.compile's
    problems += bad
    if problems:
        raise ParameterError(problems)
    return values


class ClosedLoopModel:
    """A compiled closed loop: the :class:`~lgraph.numerics.NumericModel` plus its shell.

    Attributes
    ----------
    closed_loop : ClosedLoop
    model : NumericModel
        The continuous closed loop (with pseudo-states ``probe:<block>.<input>`` when discrete
        or Python blocks read signals).
    values : dict
        Parameter values.
    cached : bool
        True if the compile reused the code generated by an earlier process (the disk cache
        of :mod:`lgraph.numerics.loopcache`).
    """

    def __init__(self, closed_loop: ClosedLoop, model, values: Mapping[str, float], *,
                 cached: bool = False):
        self.closed_loop, self.model, self.values = closed_loop, model, dict(values)
        self.name = closed_loop.name
        self.cached = cached

    @property
    def input_signals(self) -> dict[str, Any]:
        """Signals of the numeric sources, by model input name (to drive :attr:`model`
        directly with :func:`lgraph.numerics.simulate`)."""
        return {s.name: e.signal for s, e in self.closed_loop.assembly.exo.items()
                if e.kind == "signal"}

    def with_parameters(self, values: Mapping[str | sp.Symbol, float]) -> ClosedLoopModel:
        """A copy with some parameter values changed (no recompilation)."""
        new = dict(self.values)
        new.update({_name(k): v for k, v in values.items()})
        vals = _values(self.closed_loop, new, ignore_unknown=True)
        cont = {p.name: vals[p.name] for p in self.closed_loop.assembly.numeric.parameters}
        return ClosedLoopModel(self.closed_loop, self.model.with_parameters(cont), vals,
                               cached=self.cached)

    def __repr__(self) -> str:
        return f"<ClosedLoopModel {self.name!r}: {self.model!r}>"

    # ------------------------------------------------------------------ states
    def state_names(self, shell=None) -> list[str]:
        """Continuous states, then Python block states (``<block>.<state>``)."""
        names = [s.name for s in self.closed_loop.equations.states]
        if shell is not None:
            names += [f"{b.name}.{s}" for b in shell.python for s in b.state_names]
        return names

    def _defaults(self, shell) -> dict[str, float]:
        sub = {sp.Symbol(k): v for k, v in self.values.items()}
        out = {n: 0.0 for n in self.state_names(shell)}
        for k, e in self.closed_loop.assembly.initial.items():
            out[k] = float(e.xreplace(sub))
        if shell is not None:
            for b in shell.python:
                for s, v in zip(b.state_names, b.initial, strict=True):
                    out[f"{b.name}.{s}"] = v
        return out

    def initial_vector(self, x0, shell=None) -> list[float]:
        """The initial state: block defaults, overridden by ``x0`` (mapping or sequence)."""
        vals = self._defaults(shell)
        names = list(vals)
        if x0 is None:
            return list(vals.values())
        if isinstance(x0, Mapping):
            disc = {}
            if shell is not None:
                disc = {f"{b.name}.{s}": (b.name, i) for b in shell.discrete
                        for i, s in enumerate(b.state_names)}
            unknown = sorted(str(k) for k in x0 if str(k) not in vals and str(k) not in disc)
            if unknown:
                raise InputError(f"not states of {self.name!r}: {unknown}; states are "
                                 f"{names + list(disc)}")
            for k, v in x0.items():
                k = str(k)
                if k in disc:
                    shell.dstate[disc[k][0]][disc[k][1]] = float(v)
                else:
                    vals[k] = float(v)
            return list(vals.values())
        vec = [float(v) for v in np.asarray(x0, dtype=float).ravel()]
        if len(vec) != len(names):
            raise InputError(f"x0 has {len(vec)} values; {self.name!r} has {len(names)} states "
                             f"({names})")
        return vec

    def tolerance_vector(self, atol, shell) -> Any:
        names = self.state_names(shell)
        if isinstance(atol, Mapping):
            vec = np.full(len(names), float(atol.get("default", 1e-9)))
            for k, v in atol.items():
                if k != "default":
                    if k not in names:
                        raise InputError(f"atol names {k!r}, not a state; states are {names}")
                    vec[names.index(k)] = float(v)
            return vec
        if np.ndim(atol) == 0:
            return float(atol)
        vec = np.asarray(atol, dtype=float).ravel()
        if vec.size != len(names):
            raise InputError(f"atol has {vec.size} entries for {len(names)} states")
        return vec

    # -------------------------------------------------------------- simulation
    def simulate(self, t_span, *, x0: Any = None, inputs: Mapping[str, Any] | None = None,
                 t_eval: Any = None, method: Any = None, rtol: float = 1e-6,
                 atol: Any = 1e-9, max_step: float | None = None,
                 first_step: float | None = None,
                 parameters: Mapping[str | sp.Symbol, float] | None = None,
                 jacobian: bool = True, progress: bool | None = None,
                 engine: str = "scipy") -> SimulationResult:
        """Simulate the closed loop (the options of :func:`lgraph.numerics.simulate`).

        Parameters
        ----------
        t_span : float or (float, float)
        x0 : mapping, sequence or "steady", optional
            Initial states by name (plant states, ``<block>.<state>`` of every block, discrete
            ones included); unnamed states start at the block's initial value or 0. A sequence
            gives every continuous and Python-block state. ``"steady"`` (symbolic loops only):
            the equilibrium for the inputs at ``t0``.
        inputs : mapping, optional
            Values (numbers, callables of t, signals) of the exposed inputs.
        t_eval : array or int, optional
            Output times (default 1001 points).
        method : str or OdeSolver class, optional
            ``None``: LSODA (odeint); or a :func:`scipy.integrate.solve_ivp` method.
        rtol, atol, max_step, first_step
            Integrator settings (``atol`` may be a mapping by state name).
        parameters : mapping, optional
            Parameter values for this run (no recompilation; see :meth:`with_parameters`).
        jacobian : bool
            Give implicit methods the analytic Jacobian (default; never with Python blocks,
            whose derivatives are unknown); ``False`` lets them difference.
        progress : bool or None
            Show how far the simulated time has come (standard error): ``None`` for runs
            longer than about 2 s, ``True`` always, ``False`` never.
        engine : {"scipy", "compiled"}
            As :func:`lgraph.numerics.simulate`: ``"compiled"`` integrates a loop of
            continuous (symbolic) blocks in compiled code, the controller inside the same
            kernel as the plant. Loops with discrete blocks run segment-wise, each segment
            in compiled code; loops with Python blocks by ``"scipy"`` (a one-line warning
            says so).

        Returns
        -------
        SimulationResult
            Every state, block output, input and plant variable by name.

        Examples
        --------
        >>> from lgraph.blocks import Diagram, LowPass, Step
        >>> d = Diagram("lag")
        >>> d.connect(Step("s", 1.0), LowPass("f", "tau"))
        >>> m = d.build().compile({"tau": 0.1})
        >>> res = m.simulate(0.1, parameters={"tau": 0.05}, first_step=1e-6, t_eval=3,
        ...                  rtol=1e-10, atol=1e-12)
        >>> round(float(res["f.y"][-1]), 6)  # 1 - exp(-2)
        0.864665
        """
        if parameters:
            names = set(self.closed_loop.parameters)
            unknown = sorted({_name(k) for k in parameters} - names)
            if unknown:
                raise ParameterError(f"not parameters of {self.name!r}: {unknown}; parameters "
                                     f"are {sorted(names)}")
            return self.with_parameters(parameters).simulate(
                t_span, x0=x0, inputs=inputs, t_eval=t_eval, method=method, rtol=rtol,
                atol=atol, max_step=max_step, first_step=first_step, jacobian=jacobian,
                progress=progress, engine=engine)
        if not self.closed_loop.symbolic or not self.model.n_states:
            if isinstance(x0, str):
                raise InputError("x0='steady' needs a loop of symbolic blocks only; give values")
            return run_shell(self, t_span, x0=x0, inputs=inputs, t_eval=t_eval, method=method,
                             rtol=rtol, atol=atol, max_step=max_step, first_step=first_step,
                             jacobian=jacobian, progress=progress, engine=engine)
        mapping = dict(self.input_signals)
        given = {str(k): v for k, v in (inputs or {}).items()}
        ext = set(self.closed_loop.external_inputs)
        bad = sorted(set(given) - ext)
        if bad:
            raise InputError(f"not inputs of the closed loop {self.name!r}: {bad}; external "
                             f"inputs are {sorted(ext)}")
        mapping.update(given)
        start = x0 if isinstance(x0, str) else self.initial_vector(x0)
        res = _simulate(self.model, t_span, x0=start, inputs=mapping, t_eval=t_eval,
                        method=method, rtol=rtol, atol=atol, max_step=max_step,
                        first_step=first_step, jacobian=jacobian, progress=progress,
                        engine=engine)
        asm = self.closed_loop.assembly
        return add_signals(res, asm.extra_signals, asm.units)
