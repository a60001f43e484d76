"""``simulate(model, t_span, ...)``: time integration.

:func:`integrate` is the one integration driver (segments between sample instants, breakpoints,
a callback at each instant and at each output time); :func:`simulate` and the closed-loop
runtime of :mod:`lgraph.blocks` both run on it.

Default integrator: LSODA through ``scipy.integrate.odeint`` with the model's analytic Jacobian.
LSODA switches by itself between Adams (non-stiff) and BDF (stiff) formulas, so hydraulic
systems with eigenvalues from -10 to -5e5 1/s are safe without choosing a method, and odeint's
Fortran loop costs about 1.5 us per right-hand-side call against 7 us (LSODA) to 65-125 us
(Radau, BDF) for ``solve_ivp``'s Python loop. Any ``solve_ivp`` method can be chosen by name
(``"Radau"``, ``"BDF"``, ``"LSODA"``, ``"RK45"``, ``"DOP853"``, ``"RK23"``) or as an ``OdeSolver``
class; implicit ones get the analytic Jacobian.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from lgraph.numerics.errors import InputError, NonFiniteError, SimulationError
from lgraph.numerics.integrator import MXSTEP, _reached, integrate  # noqa: F401  (re-exported)
from lgraph.numerics.model import NumericModel
from lgraph.numerics.ranges import check_constraints, check_rows
from lgraph.numerics.result import SimulationResult, SolverRecord, VariableInfo
from lgraph.numerics.run import Run
from lgraph.numerics.signals import InputSet
from lgraph.numerics.sim_progress import check_option, tracked
from lgraph.numerics.warmstart import GridRecorder
from lgraph.progress import slow

__all__ = ["DEFAULT_POINTS", "check_finite_grid", "integrate", "simulate", "time_grid"]

#: Output points when ``t_eval`` is not given.
DEFAULT_POINTS = 1001


def time_grid(t_span, t_eval=None) -> tuple[float, float, np.ndarray]:
    """``(t0, tf, output times)`` from ``t_span`` (``tf`` or ``(t0, tf)``) and ``t_eval``
    (times inside the span, strictly increasing; a number of evenly spaced points; or
    ``None``: :data:`DEFAULT_POINTS`).

    Examples
    --------
    >>> time_grid(2.0, 3)[2].tolist()
    [0.0, 1.0, 2.0]
    """
    if np.ndim(t_span) == 0 and not isinstance(t_span, bool | str):
        try:
            t0, tf = 0.0, float(t_span)
        except (TypeError, ValueError):
            raise SimulationError(f"t_span must be (t0, tf) or tf, got {t_span!r}") from None
    else:
        try:
            t0, tf = (float(v) for v in t_span)
        except (TypeError, ValueError):
            raise SimulationError(f"t_span must be (t0, tf) or tf, got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(tf)) or tf <= t0:
        raise SimulationError(f"t_span must satisfy t0 < tf (finite), got {t_span!r}")
    if t_eval is None:
        return t0, tf, np.linspace(t0, tf, DEFAULT_POINTS)
    if isinstance(t_eval, int) and not isinstance(t_eval, bool):
        if t_eval < 2:
            raise SimulationError("t_eval as a number of points must be at least 2")
        return t0, tf, np.linspace(t0, tf, t_eval)
    te = np.asarray(t_eval, dtype=float).ravel()
    if not np.all(np.isfinite(te)):  # NaN passes every comparison below as False
        bad = te[~np.isfinite(te)][0]
        raise SimulationError(f"t_eval holds {bad} at position "
                              f"{int(np.flatnonzero(~np.isfinite(te))[0])}; give finite times, "
                              "strictly increasing and inside t_span")
    if te.size == 0 or np.any(np.diff(te) <= 0) or te[0] < t0 or te[-1] > tf:
        raise SimulationError("t_eval must be strictly increasing and inside t_span")
    return t0, tf, te


def _atol(model: NumericModel, atol) -> Any:
    if isinstance(atol, Mapping):
        default = float(atol.get("default", 1e-9))
        vec = np.full(model.n_states, default)
        for k, v in atol.items():
            if k == "default":
                continue
            vec[model.state_index(str(k))] = float(v)
        return vec
    if np.ndim(atol) == 0:
        return float(atol)
    vec = np.asarray(atol, dtype=float).ravel()
    if vec.size != model.n_states:
        raise SimulationError(f"atol has {vec.size} entries; the model has {model.n_states} states")
    return vec


def _initial_state(model: NumericModel, x0, inputs: InputSet, t0: float) -> list[float]:
    if x0 is None:
        return [0.0] * model.n_states
    if isinstance(x0, str):
        if x0 != "steady":
            raise InputError(f"x0 = {x0!r}: give values, a mapping by state name, or 'steady'")
        from lgraph.numerics.steady import steady_state

        op = steady_state(model, inputs.values(t0), t=t0)
        return [op.x[s] for s in model.states]
    if hasattr(x0, "x") and isinstance(x0.x, Mapping):  # an OperatingPoint
        return model.state_vector(x0.x)
    return model.state_vector(x0)


@slow(lambda model, t_span, **_: f"simulating {getattr(model, 'name', '?')!r} over {t_span}")
def simulate(
    model: NumericModel,
    t_span,
    *,
    x0=None,
    inputs: Mapping[str, Any] | None = None,
    t_eval=None,
    method=None,
    rtol: float = 1e-6,
    atol=1e-9,
    max_step: float | None = None,
    first_step: float | None = None,
    parameters: Mapping[str, float] | None = None,
    jacobian: bool = True,
    progress: bool | None = None,
    engine: str = "scipy",
) -> SimulationResult:
    """Integrate a compiled model over ``t_span``.

    Parameters
    ----------
    model : NumericModel
        From :func:`lgraph.numerics.compile`.
    t_span : (float, float) or float
        ``(t0, tf)``, or ``tf`` with ``t0 = 0``.
    x0 : sequence, mapping, "steady" or OperatingPoint, optional
        Initial state by value (state order), by name (unnamed states start at 0), or
        ``"steady"``: the operating point for the inputs at ``t0``. Default: all zero.
    inputs : mapping, optional
        A value per model input: a number, a callable of ``t``, a ``(value, derivative)`` pair
        of callables, or a :class:`Signal`. Required for every input (no silent zeros).
    t_eval : array or int, optional
        Output times, or a number of evenly spaced points. Default 1001 points.
    method : str or OdeSolver class, optional
        ``None``: LSODA via odeint with the analytic Jacobian (stiff-safe, fastest). Or any
        ``solve_ivp`` method.
    rtol : float
        Relative tolerance.
    atol : float, sequence or mapping
        Absolute tolerance: one value, one per state, or by state name (key ``"default"`` for
        the rest). Default 1e-9 (states are in SI units).
    max_step, first_step : float, optional
        Step limits (use ``max_step`` for inputs with features shorter than the output
        spacing that have no declared breakpoints).
    parameters : mapping, optional
        Parameter values for this run (no recompilation).
    jacobian : bool
        Give implicit methods the analytic Jacobian (default); ``False`` lets them difference.
    progress : bool or None
        Show how far the simulated time has come (output times reached, on standard error;
        :mod:`lgraph.numerics.sim_progress`): ``None`` for runs longer than about 2 s,
        ``True`` always, ``False`` never.
    engine : {"scipy", "compiled", "cvode"}
        ``"scipy"`` (default): the integrators above, called from Python at every step.
        ``"compiled"``: numbalsoda's C++ LSODA calling the model's compiled kernel with no
        Python between steps (:mod:`lgraph.numerics.compiled`; the C kernel where a C
        compiler is found, else the numba kernel of a model compiled with
        ``backend="numba"``; inputs that are constants or symbolic sources).
        ``"cvode"``: SUNDIALS CVODE (BDF, analytic Jacobian) compiled with the model's C
        flavour into one library, no Python between steps (:mod:`lgraph.numerics.cvode`;
        any backend; needs a C compiler and SUNDIALS). Runs an engine cannot take (Python
        callable inputs, options it lacks...) go to ``"scipy"`` with a one-line warning; a
        run it cannot finish (a kernel status, a solver failure) is done again by
        ``"scipy"``, which reports failures as usual.

    Returns
    -------
    SimulationResult
        A model without states (no energy storage: every variable follows the inputs
        algebraically) is not integrated; its algebraic unknowns and outputs are solved at
        every time of ``t_eval`` (the solver record says method ``"none"``).

    Raises
    ------
    InputError
        For missing or unknown inputs.
    NonFiniteError
        If NaN or inf appears (with the time and the variables involved).
    SolverError
        If the integrator fails (with the time, the fastest-moving states, what to try).
    """
    if not isinstance(model, NumericModel):
        raise SimulationError(
            f"simulate() needs a NumericModel, got {type(model).__name__}; use "
            "lgraph.numerics.compile(equations, parameters) first"
        )
    check_option(progress)
    from lgraph.numerics.compiled import ENGINES, engine_module

    if engine not in ENGINES:
        raise SimulationError(f"engine={engine!r}: use 'scipy' (the default), 'compiled' or "
                              "'cvode'")
    model.compiled_rhs()  # backend "auto": a model numba cannot compile switches to Python
    # a run owns its state (the blocks' warm starts): runs of one model from several threads
    # give the numbers of serial runs
    run = model.new_run(parameters or None)
    model = run.model
    t0, tf, te = time_grid(t_span, t_eval)
    inp = InputSet(model, inputs)
    y0 = _initial_state(model, x0, inp, t0)
    bad = [s for s, v in zip(model.states, y0, strict=True) if not math.isfinite(v)]
    if bad:
        raise InputError(f"initial state is not finite: {', '.join(bad)}")
    at = _atol(model, atol)
    handed = ""
    if engine != "scipy":
        compiled = engine_module(engine)
        why = compiled.unsupported(model, inp, method=method, max_step=max_step,
                                   first_step=first_step, jacobian=jacobian)
        if why:
            compiled.note(why, engine=engine)
        else:
            from lgraph.numerics.compiled import KernelError

            try:
                done = _compiled_run(compiled, run, te, y0, inp, (t0, tf), rtol, at,
                                     dict(max_step=max_step, first_step=first_step,
                                          jacobian=jacobian))
            except KernelError as exc:  # no kernel for these inputs: today's path, noted
                compiled.note([str(exc)], engine=engine)
                done = None
            if isinstance(done, str):
                handed = f"; the {engine} engine handed the run to odeint: {done}"
            elif done is not None:
                return done
    recorder = GridRecorder(run.warm_values, te)
    fun, dfun = run.ode_functions(inp, recorder, reuse=method in (None, "odeint"))

    import scipy.integrate  # noqa: F401  (imported here, once, outside the timed integration)

    start = _time.perf_counter()
    with tracked(fun, te, progress=progress, recorder=recorder, description=f"simulating "
                 f"{getattr(model, 'name', '?')!r} to t = {tf:g} s") as fun:
        Y, rec = integrate(fun, dfun if jacobian else None, y0, te, t_span=(t0, tf),
                           method=method, rtol=rtol, atol=at, max_step=max_step,
                           first_step=first_step, breakpoints=inp.breakpoints,
                           names=model.states, sparse_jac=model.linear_split is not None,
                           band=model.jacobian_band, refuse=_refuse(model, inp))
    rec.pop("segments")
    wall = _time.perf_counter() - start

    start = _time.perf_counter()
    result = _assemble(run, te, Y, inp, recorder.guesses(len(model.algebraic)))
    out_time = _time.perf_counter() - start
    if handed:
        rec["message"] = f"{rec['message']}{handed}"
    result = replace(result, solver=SolverRecord(**rec, wall_time=wall, output_time=out_time,
                                                 rtol=rtol, atol=at))
    check_constraints(model, result)
    return result


def _compiled_run(compiled, run: Run, te, y0, inp: InputSet, span, rtol, at, options):
    """A run by the compiled engine: the result, or why it handed the run back (a string).

    A run that leaves a declared range is located and refused in compiled code
    (:func:`lgraph.numerics.compiled.integrate_refusing`): today's :class:`RangeError` (the
    constraint, its first failing output time and value) without a Python integration and
    without going on past the crossing, where a piston beyond its end can stall LSODA for a
    million steps."""
    model = run.model
    cr = compiled.prepare(model, inp, at)
    stalled = compiled.stall_report(
        lambda t, y: run.ode_functions(inp, None, reuse=True)[0](t, y), y0, at, model.states)
    D = cr.data(model, run, at, inputs=inp, **options)
    start = _time.perf_counter()
    Y, why, _, D, calls = compiled.integrate_refusing(
        cr, D, y0, te, span, inp.breakpoints, rtol=rtol, atol=at, stalled=stalled,
        refuse=_refuse(model, inp))
    wall = _time.perf_counter() - start
    if Y is None:
        return why
    start = _time.perf_counter()
    Z, U = cr.on_grid(D, te, Y)
    run.W[:] = D[cr.layout["ow"]: cr.layout["nd"]]  # the warm starts where the run ended
    result = _assemble(run, te, Y, inp, Z, U=U, solved=bool(np.all(np.isfinite(Z))))
    out_time = _time.perf_counter() - start
    result = replace(result, solver=SolverRecord(**cr.record(D, calls), wall_time=wall,
                                                 output_time=out_time, rtol=rtol, atol=at))
    check_constraints(model, result)
    return result


def _refuse(model: NumericModel, inp: InputSet):
    """``refuse(t, Y)``: the :class:`RangeError` of a run's states ``Y`` at the output times
    ``t`` reached (and the inputs there), for a run that has not finished (both engines:
    a run stopped where it left a range, a solver that stalled past it)."""
    names = [*model.states, *model.inputs, *model.input_derivatives]

    def refuse(t, Y) -> None:
        U = np.array([inp.vector(float(ti)) for ti in t], dtype=float).reshape(len(t), -1)
        check_rows(model, t, np.hstack([np.asarray(Y, dtype=float), U]), names)

    return refuse


# ---------------------------------------------------------------------------- integrators
def _assemble(run: Run, te: np.ndarray, Y: np.ndarray, inp: InputSet,
              guess: np.ndarray | None = None, *, U: np.ndarray | None = None,
              solved: bool = False) -> SimulationResult:
    """The result from the states on the grid; ``guess``: the algebraic unknowns to start
    from (``solved``: they are the solutions, as the compiled engine's are); ``U``: the
    inputs on the grid where they are known."""
    model = run.model
    n = len(te)
    if U is None:
        U = (np.tile(np.asarray(inp.constant, dtype=float), (n, 1)) if inp.constant is not None
             else np.array([inp.vector(float(ti)) for ti in te], dtype=float).reshape(n, -1))
    Z = guess if solved else run.algebraic_on_grid(te, Y, U, guess)
    Yout = model.outputs_on_grid(te, Y, U, Z)
    data: dict[str, np.ndarray] = {}
    info: dict[str, VariableInfo] = {}
    eq_states = model.numeric_equations.states
    for i, s in enumerate(eq_states):
        data[s.name] = Y[:, i].copy()
        info[s.name] = VariableInfo(s.name, "state", s.unit, s.element, s.variable, None)
    units = {o.symbol.name: o.unit for o in model.output_info}
    for i, name in enumerate(model.algebraic):
        data[name] = Z[:, i].copy()
        info[name] = VariableInfo(name, "algebraic", units.get(name, ""))
    names_u = [*model.inputs, *model.input_derivatives]
    in_units = getattr(model.equations, "input_units", {})
    for i, name in enumerate(names_u):
        data.setdefault(name, U[:, i].copy())
        info.setdefault(name, VariableInfo(name, "input", in_units.get(name, "")))
    for o in model.output_info:
        name = o.symbol.name
        kind = "state" if name in model.states else "output"
        if kind == "output":
            data[name] = Yout[name]
        info[name] = VariableInfo(name, kind, o.unit, o.element, o.variable, o.port)
    check_finite_grid(model, te, data)
    return SimulationResult(
        t=np.asarray(te, dtype=float),
        data=data,
        info=info,
        solver=None,  # type: ignore[arg-type]  (filled by simulate)
        model_name=model.name,
        states=model.states,
        inputs=tuple(names_u),
        algebraic=model.algebraic,
        outputs=model.outputs,
        parameters=model.parameters,
    )



def check_finite_grid(model: NumericModel, t, data: Mapping[str, np.ndarray]) -> None:
    """Raise :class:`NonFiniteError` if any array in ``data`` has NaN or inf."""
    bad = {k: v for k, v in data.items() if not np.all(np.isfinite(v))}
    if not bad:
        return
    first = min(int(np.argmax(~np.isfinite(v))) for v in bad.values())
    raise NonFiniteError(
        [
            f"non-finite values in the result of {model.name!r} from t = {t[first]:.9g}: "
            + ", ".join(sorted(bad)),
        ],
        time=float(t[first]),
        variables={k: float(v[first]) for k, v in bad.items()},
    )
