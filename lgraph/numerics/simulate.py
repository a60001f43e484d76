"""``simulate(model, t_span, ...)``: time integration.

Default integrator: LSODA through ``scipy.integrate.odeint`` with the model's analytic Jacobian.
LSODA switches by itself between Adams (non-stiff) and BDF (stiff) formulas, so hydraulic
systems with eigenvalues from -10 to -5e5 1/s are safe without choosing a method, and odeint's
Fortran loop costs about 1.5 us per right-hand-side call against 7 us (LSODA) to 65-125 us
(Radau, BDF) for ``solve_ivp``'s Python loop. Any ``solve_ivp`` method can be chosen by name
(``"Radau"``, ``"BDF"``, ``"LSODA"``, ``"RK45"``, ``"DOP853"``, ``"RK23"``) or as an ``OdeSolver``
class; implicit ones get the analytic Jacobian.
"""

from __future__ import annotations

import itertools
import math
import time as _time
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from .errors import InputError, NonFiniteError, SimulationError, SolverError
from .linear_split import integrator_jacobian
from .model import MATH_ERRORS, NumericModel
from .result import SimulationResult, SolverRecord, VariableInfo
from .signals import InputSet
from .warmstart import GridRecorder

__all__ = ["DEFAULT_POINTS", "simulate"]

#: Output points when ``t_eval`` is not given.
DEFAULT_POINTS = 1001
#: Maximum steps LSODA may take between two output times.
MXSTEP = 1_000_000


def _t_span(t_span) -> tuple[float, float]:
    if isinstance(t_span, int | float):
        return 0.0, float(t_span)
    try:
        t0, tf = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise SimulationError(f"t_span must be (t0, tf) or tf, got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(tf)) or tf <= t0:
        raise SimulationError(f"t_span must satisfy t0 < tf (finite), got {t_span!r}")
    return t0, tf


def _t_eval(t_eval, t0: float, tf: float) -> np.ndarray:
    if t_eval is None:
        return np.linspace(t0, tf, DEFAULT_POINTS)
    if isinstance(t_eval, int) and not isinstance(t_eval, bool):
        if t_eval < 2:
            raise SimulationError("t_eval as a number of points must be at least 2")
        return np.linspace(t0, tf, t_eval)
    te = np.asarray(t_eval, dtype=float).ravel()
    if te.size == 0 or np.any(np.diff(te) <= 0) or te[0] < t0 or te[-1] > tf:
        raise SimulationError("t_eval must be strictly increasing and inside t_span")
    return te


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
        from .steady import steady_state

        op = steady_state(model, inputs.values(t0), t=t0)
        return [op.x[s] for s in model.states]
    if hasattr(x0, "x") and isinstance(x0.x, Mapping):  # an OperatingPoint
        return model.state_vector(x0.x)
    return model.state_vector(x0)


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
    # a private copy (shared compiled code, own warm starts and namespace): a run owns its
    # state, so runs of one model from several threads give the numbers of a serial run
    model._resolve_backend()
    run = model.with_parameters(parameters or None)
    run._solver.parent = model._solver
    model = run
    t0, tf = _t_span(t_span)
    model.reset_warm_start()
    inp = InputSet(model, inputs)
    te = _t_eval(t_eval, t0, tf)
    y0 = _initial_state(model, x0, inp, t0)
    bad = [s for s, v in zip(model.states, y0, strict=True) if not math.isfinite(v)]
    if bad:
        raise InputError(f"initial state is not finite: {', '.join(bad)}")
    at = _atol(model, atol)
    recorder = GridRecorder(model._warm.flat, te)
    fun, dfun = model.ode_functions(inp, recorder)
    bps = [b for b in inp.breakpoints if t0 < b < tf]

    import scipy.integrate  # noqa: F401  (imported here, once, outside the timed integration)

    start = _time.perf_counter()
    if model.n_states == 0:  # purely algebraic: nothing to integrate
        Y = np.zeros((len(te), 0))
        rec = dict(method="none", success=True, message="no states", n_steps=0, n_rhs=0,
                   n_jac=0, n_lu=0, stiff_fraction=None)
    elif method is None or (isinstance(method, str) and method.lower() == "odeint"):
        Y, rec = _odeint(model, fun, dfun if jacobian else None, y0, te, t0, rtol, at, max_step,
                         first_step, bps, inp)
    else:
        Y, rec = _ivp(model, fun, dfun if jacobian else None, y0, te, t0, tf, method, rtol, at,
                      max_step, first_step, bps, inp)
    wall = _time.perf_counter() - start

    start = _time.perf_counter()
    result = _assemble(model, te, Y, inp, recorder.guesses(len(model.algebraic)))
    out_time = _time.perf_counter() - start
    result.solver = SolverRecord(**rec, wall_time=wall, output_time=out_time, rtol=rtol, atol=at)
    _check_constraints(model, result)
    return result


def _constraint_functions(model: NumericModel) -> list:
    """Range constraints that depend on the run (states, inputs, time), each with the names
    of its variables and a numpy function of them (built once per compiled model)."""
    spec = model._spec
    hit = spec.cache.get("constraints")
    if hit is None:
        import sympy as sp

        hit = []
        params = set(model.parameter_names)
        for c in spec.equations.constraints:
            names = sorted(s.name for s in c.expr.free_symbols)
            if not names or set(names) <= params:
                continue  # constant: checked when the parameters were given
            args = [sp.Symbol(n) for n in names]
            hit.append((c, names, sp.lambdify(args, c.expr.xreplace(
                {s: sp.Symbol(s.name) for s in c.expr.free_symbols}), "numpy")))
        spec.cache["constraints"] = hit
    return hit


def _check_constraints(model: NumericModel, result: SimulationResult) -> None:
    """Refuse a run along which a declared range constraint fails (a chamber volume that
    reaches zero), naming the element, the quantity and the first output time."""
    from ..constraints import CONSTRAINTS

    problems, owners = [], set()
    pvals = model.parameters
    for c, names, fn in _constraint_functions(model):
        if c.owner in owners:
            continue
        cols = []
        for n in names:
            if n == "t":
                cols.append(result.time)
            elif n in result:
                cols.append(result[n])
            elif n in pvals:
                cols.append(np.full(len(result.time), pvals[n]))
            else:
                break
        else:
            try:
                with np.errstate(all="ignore"):
                    vals = np.broadcast_to(np.asarray(fn(*cols), dtype=float),
                                           result.time.shape)
            except (NameError, TypeError, ValueError):  # a function numpy does not know
                continue
            test, phrase = CONSTRAINTS[c.kind]
            bad = [k for k, v in enumerate(vals) if not (np.isfinite(v) and test(float(v)))]
            if bad:
                k = bad[0]
                owners.add(c.owner)
                problems.append(f"{c.what} {phrase}, but it is {vals[k]:.6g} at "
                                f"t = {result.time[k]:.6g} s (the first output time where it "
                                "fails); the run is refused from there on"
                                + (f"; {c.hint}" if c.hint else ""))
    if problems:
        raise SimulationError(problems)


# ---------------------------------------------------------------------------- integrators
def _odeint(model, fun, dfun, y0, te, t0, rtol, atol, max_step, first_step, bps, inp):
    from scipy.integrate import ODEintWarning, odeint

    dfun, band = integrator_jacobian(model, dfun, "odeint")

    times = te if te[0] == t0 else np.concatenate([[t0], te])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)
        Y, info = odeint(
            fun,
            np.array(y0, dtype=float),
            times,
            Dfun=dfun,
            tfirst=True,
            full_output=True,
            rtol=rtol,
            atol=atol,
            mxstep=MXSTEP,
            hmax=0.0 if max_step is None else float(max_step),
            h0=0.0 if first_step is None else float(first_step),
            tcrit=np.array(bps) if bps else None,
            printmessg=False,
            **band,
        )
    msg = str(info.get("message", ""))
    ok = msg.startswith("Integration successful")
    nst = np.asarray(info.get("nst", [0]))
    if not ok:
        good, last_t = _reached(np.asarray(info.get("tcur", [])), times)
        _failure(model, "odeint (LSODA)", last_t, Y[good - 1], y0, inp, msg, atol)
    if len(times) != len(te):
        Y = Y[1:]
    steps = np.diff(np.concatenate([[0], nst]))
    mused = np.asarray(info.get("mused", []))
    stiff = float(np.sum(steps[mused == 2]) / max(1, np.sum(steps))) if mused.size else None
    rec = dict(
        method="odeint",
        success=True,
        message=msg,
        n_steps=int(nst[-1]) if nst.size else 0,
        n_rhs=int(info["nfe"][-1]) if len(info.get("nfe", [])) else 0,
        n_jac=int(info["nje"][-1]) if len(info.get("nje", [])) else 0,
        n_lu=int(info["nje"][-1]) if len(info.get("nje", [])) else -1,
        stiff_fraction=stiff,
    )
    return Y, rec


def _reached(tcur: np.ndarray, times: np.ndarray) -> tuple[int, float]:
    """After an odeint failure: the number of valid output rows and the time reached.

    ``tcur[i]`` is the time the integrator reached while heading for ``times[i + 1]``; the
    entries after the failing one were never written (they hold whatever the memory held, such
    as 1.5e308 or NaN), so only the prefix that is finite, non-decreasing, within the span and
    reaches its output time is trusted; the first entry that falls short is the failure time.
    """
    good, last = 1, float(times[0])
    for i, tc in enumerate(tcur[: len(times) - 1]):
        tc = float(tc)
        if not (math.isfinite(tc) and last <= tc <= float(times[-1])):
            break
        last = tc
        if tc < times[i + 1]:
            break
        good = i + 2
    return min(good, len(times)), last


def _solver_class(method):
    from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, OdeSolver, Radau

    table = {c.__name__.lower(): c for c in (RK45, RK23, DOP853, Radau, BDF, LSODA)}
    if isinstance(method, str):
        cls = table.get(method.lower())
        if cls is None:
            raise SimulationError(
                f"unknown method {method!r}; use None (odeint LSODA) or one of "
                f"{', '.join(c.__name__ for c in table.values())}"
            )
        return cls
    if isinstance(method, type) and issubclass(method, OdeSolver):
        return method
    raise SimulationError(f"method must be a name or an OdeSolver class, got {method!r}")


def _ivp(model, fun, dfun, y0, te, t0, tf, method, rtol, atol, max_step, first_step, bps, inp):
    from scipy.integrate import BDF, LSODA, Radau

    cls = _solver_class(method)
    kwargs: dict[str, Any] = {"rtol": rtol, "atol": atol}
    if max_step is not None:
        kwargs["max_step"] = float(max_step)
    if first_step is not None:
        kwargs["first_step"] = float(first_step)
    if dfun is not None and issubclass(cls, Radau | BDF | LSODA):
        kwargs["jac"] = integrator_jacobian(model, dfun, "dense" if issubclass(cls, LSODA)
                                            else "sparse")[0]
    rows: list[np.ndarray] = []
    k = 0
    if te[0] == t0:
        rows.append(np.array(y0, dtype=float)[None, :])
        k = 1
    y = np.array(y0, dtype=float)
    counts = {"n_steps": 0, "n_rhs": 0, "n_jac": 0, "n_lu": 0}
    edges = [t0, *bps, tf]
    msg = ""
    for a, b in itertools.pairwise(edges):
        solver = cls(fun, a, y, b, **kwargs)
        while solver.status == "running":
            msg = solver.step() or ""
            if solver.status == "failed":
                _failure(model, cls.__name__, float(solver.t), solver.y, y0, inp, msg, atol)
            counts["n_steps"] += 1
            t_new = solver.t
            j = k
            while j < len(te) and te[j] <= t_new:
                j += 1
            if j > k:
                sol = solver.dense_output()
                rows.append(np.atleast_2d(sol(te[k:j]).T))
                k = j
        y = solver.y
        counts["n_rhs"] += solver.nfev
        counts["n_jac"] += solver.njev
        counts["n_lu"] += solver.nlu
    Y = np.vstack(rows) if rows else np.zeros((0, len(y0)))
    rec = dict(method=cls.__name__, success=True, message=msg or "ok", **counts,
               stiff_fraction=None)
    return Y, rec


def _failure(model, method, t, y, y0, inp, msg, atol):
    model._warm.to_namespace()  # the diagnostics below run the Python right-hand side
    y = np.asarray(y, dtype=float)
    scale = np.abs(np.asarray(y0, dtype=float)) + np.broadcast_to(np.asarray(atol), y.shape)
    lines = [f"{method} failed at t = {t:.9g} s: {msg.strip() or 'no message'}"]
    blown = [s for s, v, s0 in zip(model.states, y, scale, strict=True)
             if not np.isfinite(v) or abs(v) > 1e6 * max(s0, 1.0)]
    if blown:
        lines.append("states that blew up: " + ", ".join(blown))
    try:
        f = np.asarray(model._rhs(t, y.tolist(), inp.vector(t)), dtype=float)
        rate = np.abs(f) / (np.abs(y) + scale)
        order = np.argsort(-rate)[:4]
        lines.append(
            "fastest-moving states: "
            + ", ".join(f"{model.states[i]} = {y[i]:.6g} (rate {f[i]:.3g}/s)" for i in order)
        )
    except (*MATH_ERRORS, NonFiniteError, SimulationError):
        lines.append("the right-hand side cannot be evaluated there")
    lines.append(
        "try: method='Radau' or 'BDF' (implicit, for stiff hydraulics); a tighter rtol/atol; "
        "max_step for inputs that jump (or give signals breakpoints); check parameter values "
        "and units; keep compile(..., regularize=True) for square-root laws"
    )
    raise SolverError(lines, time=t, variables=dict(zip(model.states, y.tolist(), strict=True)))


# ---------------------------------------------------------------------------- results
def _assemble(model: NumericModel, te: np.ndarray, Y: np.ndarray, inp: InputSet,
              guess: np.ndarray | None = None) -> SimulationResult:
    n = len(te)
    U = (np.tile(np.asarray(inp.constant, dtype=float), (n, 1)) if inp.constant is not None
         else np.array([inp.vector(float(ti)) for ti in te], dtype=float).reshape(n, -1))
    try:
        Z = model.algebraic_on_grid(te, Y, U, guess)
    except MATH_ERRORS as exc:
        raise model.math_error(exc, te[0], Y[0], U[0], "the algebraic blocks") from exc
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
    for i, name in enumerate(names_u):
        data.setdefault(name, U[:, i].copy())
        info.setdefault(name, VariableInfo(name, "input", ""))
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
