"""``trim(model, ...)``: an operating point with chosen states prescribed, solving for inputs.

A trim is an equilibrium ``f(x, u) = 0`` in which some states are *fixed* (a piston at rest,
``v_p = 0``, at mid-stroke, ``x_p = L/2``) and as many inputs are *solved for* (the valve
current that holds it). The unknowns are the other states and the solved inputs; the equations
are every state derivative, the fixed states' included (a fixed state must stand still).

Derivatives that the fixed values alone determine are not equations but conditions: a fixed
position ``x_p`` has ``x_p' = v_p``, which vanishes once ``v_p = 0`` is fixed too; one that
does not vanish (``v_p = 0.5`` with ``x_p' = v_p``) means that no equilibrium exists and is
refused at once. The remaining equations must be as many as the unknowns.

Solving: Newton on the whole system (unknown states and solved inputs together, analytic
Jacobian including ``df/du``), then the same with free positions held at their guess (a
position the equilibrium leaves free is reported in ``undetermined``); if it stalls, a nested
solve: for given inputs the free states
settle with the fixed ones clamped (:func:`steady_state`'s Newton and pseudo-transient
continuation), and the inputs are solved on the fixed states' equations by SciPy (Brent's method
on a bracket found from the implicit-function slope for one input, ``scipy.optimize.root``
with that Jacobian for several); Newton on the whole system polishes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp

from lgraph.numerics.errors import ConvergenceError, InputError
from lgraph.numerics.model import NumericModel
from lgraph.numerics.steady import (
    NEGLIGIBLE,
    OperatingPoint,
    _derivatives,
    _input_values,
    _newton,
    _pseudo_transient,
    _System,
    _undetermined,
)
from lgraph.progress import slow

__all__ = ["trim"]


def _jxu(model: NumericModel):
    """``(t, x, u) -> df/d[x, u]`` (n x (n + n_u)), from the linearisation's generated code.

    Sharing :func:`linearize`'s code (:meth:`NumericModel.derivative_matrix`, generated once
    per equations) makes the usual trim-then-linearise sequence generate derivative code once.
    """
    n, nu = model.n_states, len(model.inputs)

    def jxu(t: float, x, u) -> np.ndarray:
        return model.derivative_matrix(t, x, u)[:n, : n + nu]

    return jxu


def _dependencies(model: NumericModel) -> list[set[str]]:
    """Names of the states and inputs each derivative depends on (through the blocks)."""
    eqs = model.numeric_equations
    known = {s.name for s in eqs.state_symbols} | {u.name for u in eqs.inputs}
    deps: dict[str, set[str]] = {}
    for blk in eqs.algebraic:
        names = {s.name for r in blk.residuals for s in r.free_symbols}
        own = {z.name for z in blk.unknowns}
        d = {n for n in names if n in known}
        for n in names - own:
            d |= deps.get(n, set())
        for z in own:
            deps[z] = d
    out = []
    for e in eqs.rhs:
        names = {s.name for s in e.free_symbols}
        d = {n for n in names if n in known}
        for n in names:
            d |= deps.get(n, set())
        out.append(d)
    return out


def _values(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in values.items())


def _plural(n: int, what: str) -> str:
    return what if n == 1 else f"{what}s"


def _count(n: int, what: str) -> str:
    return f"{n} {_plural(n, what)}"


def _key(k) -> str:
    return k.name if isinstance(k, sp.Symbol) else str(k)


def _names(values, kind: str, allowed: Sequence[str], problems: list[str]) -> list[str]:
    """``kind`` is ``"state"`` or ``"input"``."""
    out = []
    for k in values:
        key = _key(k)
        if key not in allowed:
            problems.append(f"{key!r} is not {'a state' if kind == 'state' else 'an input'} "
                            f"(the {kind}s are {', '.join(allowed) or 'none'})")
        else:
            out.append(key)
    return out


@slow(lambda model, *_, solve_for=(), **__: f"trimming {getattr(model, 'name', '?')!r} "
       f"(solving for {', '.join(solve_for)})")
def trim(
    model: NumericModel,
    inputs: Mapping | None = None,
    *,
    fix: Mapping[str, float],
    solve_for: Sequence[str],
    guess: Mapping[str, float] | None = None,
    t: float = 0.0,
    rtol: float = 1e-10,
    atol: float | np.ndarray = 1e-12,
    max_iter: int = 100,
) -> OperatingPoint:
    """An equilibrium with the states ``fix`` prescribed, solving for the inputs ``solve_for``.

    Parameters
    ----------
    model : NumericModel
    inputs : mapping, optional
        Values of every input not solved for (numbers, or signals evaluated at ``t``).
    fix : mapping
        State name -> prescribed value. Each fixed state's derivative must vanish too.
    solve_for : sequence of str
        Inputs to solve for; as many as the equations the fixed states add (one per fixed
        state, less those whose derivative the fixed values already make zero, such as a
        position whose velocity is fixed at 0).
    guess : mapping, optional
        Starting values of the other states and of the solved inputs (default 0); a position
        the equilibrium leaves free keeps it. Fixed states may appear with their fixed value
        (an earlier point as a start).
    t : float
        Time at which time-dependent terms are evaluated.
    rtol, atol : float
        Convergence: every Newton correction below ``rtol*|y| + atol`` (``atol`` per state or
        one value; the solved inputs use the smallest).
    max_iter : int
        Newton iterations per solve.

    Returns
    -------
    OperatingPoint
        ``u`` holds the known and the solved inputs; ``solved`` and ``fixed`` name them.

    Raises
    ------
    InputError
        Unknown names, a solved input also given a value, a system that is not square (says how
        many states to fix or free), or a fixed value that forbids any equilibrium.
    ConvergenceError
        No trim found: names the fixed states, the solved inputs and the derivatives left.

    Examples
    --------
    A mass on a damper ``B`` driven by a force ``F``: the force that holds 0.5 m/s is ``B v``.

    >>> import lgraph
    >>> g = lgraph.LinearGraph("md")
    >>> _ = g.add_through_source("F", "translational", ("ground", "v"), "F_in")
    >>> _ = g.add_A("M", "translational", ("v", "ground"), "M")
    >>> _ = g.add_D("B", "translational", ("v", "ground"), "1/B")
    >>> m = lgraph.compile(g.formulate(), {"M": 2.0, "B": 40.0})
    >>> op = lgraph.trim(m, fix={"v_M": 0.5}, solve_for=["F_in"])
    >>> round(op.u["F_in"], 9), op.solved
    (20.0, ('F_in',))
    """
    states, names_u = list(model.states), list(model.inputs)
    fixed, solved, given, guess, fixv = _requests(model, inputs, fix, solve_for, guess)
    for k in solved:
        given[k] = float(guess.get(k, 0.0))
    u = np.array(_input_values(model, given, t), dtype=float)
    x = np.zeros(model.n_states)
    for k, v in guess.items():
        if k in states:
            x[states.index(k)] = float(v)
    for k, v in fixv.items():
        x[states.index(k)] = v
    at = np.broadcast_to(np.asarray(atol, dtype=float), x.shape).copy()

    fi = [states.index(k) for k in fixed]
    free = [i for i in range(model.n_states) if i not in fi]
    ui = [names_u.index(k) for k in solved]
    jxu = _jxu(model)
    rows = _equations(model, t, x, u, free, ui, jxu, at, fixv, solved)

    whole = _System(model, t, x, u, free, rows=rows, ui=ui, jxu=jxu, atol=at)
    y, ok, its, last, method, note = _solve(model, whole, t, x, u, free, fi, ui, rows, jxu, at,
                                            rtol, max_iter)
    if not ok:
        xs, us = whole.point(last)
        f = whole.full(last)
        raise ConvergenceError(
            [
                f"no trim found for {model.name!r} with {_values(fixv)}, solving for "
                f"{', '.join(solved) or 'the free states only'}, after {its} iterations",
                f"last {', '.join(f'{names_u[i]} = {us[i]:.6g}' for i in ui) or 'point'}; "
                f"largest remaining derivatives: {_derivatives(model, f, xs, at, rows)}",
                *([note] if method == "nested" and note else []),
                "the inputs may not reach these fixed values (a saturated valve, a load the "
                "supply cannot hold); otherwise give guess={...} near the expected point",
            ],
            time=t,
            variables={**dict(zip(states, xs.tolist(), strict=True)),
                       **{names_u[i]: float(us[i]) for i in ui}},
        )
    xs, us = whole.point(y)
    f = whole.full(y)
    undetermined = _undetermined(whole, y, [*(states[i] for i in free), *solved])
    values = model.evaluate(t, xs, us)
    return OperatingPoint(
        x=dict(zip(states, xs.tolist(), strict=True)),
        u=dict(zip(names_u, us[: len(names_u)].tolist(), strict=True)),
        values=values,
        residual=dict(zip(states, f.tolist(), strict=True)),
        undetermined=undetermined,
        iterations=its,
        method=method,
        t=float(t),
        solved=tuple(solved),
        fixed=tuple(fixed),
    )


def _requests(model, inputs, fix, solve_for, guess):
    """The checked requests of :func:`trim`: ``(fixed, solved, given, guess, fixv)`` (fixed
    states and solved inputs by name, the given inputs, the guess without the fixed states,
    the fixed values as floats); raises one InputError listing every problem."""
    states, names_u = list(model.states), list(model.inputs)
    problems: list[str] = []
    if isinstance(solve_for, str):
        problems.append(f"solve_for={solve_for!r}: give a sequence of input names, "
                        f"e.g. solve_for=[{solve_for!r}]")
        solve_for = ()
    fix = {_key(k): v for k, v in dict(fix or {}).items()}
    fixed = _names(fix, "state", states, problems)
    solved = _names(list(solve_for), "input", names_u, problems)
    given = {_key(k): v for k, v in dict(inputs or {}).items()}
    both = [n for n in solved if n in given]
    if both:
        problems.append(f"solved for and given a value in inputs: {', '.join(both)}; remove "
                        "them from inputs (a starting value goes in guess=)")
    guess = {_key(k): v for k, v in dict(guess or {}).items()}
    for k in list(guess):
        if k in fixed:
            value = guess.pop(k)  # a whole earlier point may serve as a guess
            if value != fix[k]:
                problems.append(f"guess {k} = {value!r} contradicts fix {k} = {fix[k]!r}; "
                                "leave fixed states out of guess=")
        elif k not in states and k not in solved:
            problems.append(f"guess {k!r} is neither a state nor an input solved for")
    if len(set(solved)) != len(solved):
        problems.append("solve_for names an input twice")
    if not solved and not fixed and not problems:
        problems.append("nothing to trim: give fix={state: value} and solve_for=[input]; "
                        "for a plain equilibrium use steady_state()")
    fixv: dict[str, float] = {}
    for k in fixed:
        try:
            fixv[k] = float(fix[k])
        except (TypeError, ValueError):
            problems.append(f"fixed state {k} = {fix[k]!r} is not a number")
    if problems:
        raise InputError(problems)
    return fixed, solved, given, guess, fixv


def _equations(model, t, x, u, free, ui, jxu, at, fixv, solved) -> list[int]:
    """The rows (derivatives) that involve an unknown: the trim's equations. Raises an
    InputError if the start cannot be evaluated, if a derivative of fixed values alone is not
    zero (no equilibrium), or if the system is not square (says what to fix or free)."""
    states = list(model.states)
    deps = _dependencies(model)
    unknown = {states[i] for i in free} | set(solved)
    probe = _System(model, t, x, u, free, ui=ui, jxu=jxu, atol=at)
    f0 = probe.full(probe.y0())
    if f0 is None:
        model.rhs(t, x, u)  # raises the model's own message (what is undefined, where)
        raise InputError(f"the right-hand side of {model.name!r} cannot be evaluated at the "
                         f"fixed values and the guess ({_values(fixv)}); give guess={{...}}")
    # a derivative of fixed values alone is a condition: zero to rounding against its terms
    scale = (probe.terms() if probe.J(probe.y0(), partial=True) is not None
             else np.zeros(model.n_states))
    rows, forbidden = [], []
    for i, d in enumerate(deps):
        if d & unknown:
            rows.append(i)
        elif abs(f0[i]) > NEGLIGIBLE * scale[i]:
            forbidden.append(i)
    if forbidden:
        show = ", ".join(f"d{states[i]}/dt = {f0[i]:.6g}" for i in forbidden)
        raise InputError(
            [
                f"no trim of {model.name!r} with {_values(fixv)}: {show}, whatever the other "
                f"states and {', '.join(solved) or 'the inputs'}",
                "an equilibrium needs every derivative zero: change the fixed values (a "
                "position can be fixed only where its velocity is zero)",
            ]
        )
    n_eq, n_unk = len(rows), len(free) + len(ui)
    if n_eq != n_unk:
        unused = sorted(unknown - set().union(*(deps[i] for i in rows)) if rows else unknown)
        eq_names = ", ".join(f"d{states[i]}/dt" for i in rows)
        if n_eq > n_unk:
            k = n_eq - n_unk
            hint = f"fix {_count(k, 'state')} fewer or solve for {k} more {_plural(k, 'input')}"
        else:
            k = n_unk - n_eq
            hint = f"fix {k} more {_plural(k, 'state')} or solve for {_count(k, 'input')} fewer"
            disp = [s.name for s in model.numeric_equations.states
                    if s.variable == "displacement" and s.name in unknown]
            if disp:
                hint += f" (a position at rest is free: {', '.join(disp)})"
        raise InputError(
            [
                f"trim of {model.name!r} is not square: {n_eq} equations ({eq_names or 'none'})"
                f" for {_count(n_unk, 'unknown')} ({_count(len(free), 'free state')}, "
                f"{_count(len(ui), 'solved input')}{': ' if solved else ''}"
                f"{', '.join(solved)})",
                hint,
                *([f"appearing in no equation: {', '.join(unused)}"] if unused else []),
            ]
        )
    return rows


def _solve(model, whole, t, x, u, free, fi, ui, rows, jxu, at, rtol, max_iter):
    """Newton on the whole system, then with the free positions held, then nested (inputs
    around steady states of the free states). Returns ``(y, ok, iterations, last, method,
    note)``: ``last`` the point to report if none converged, ``note`` the nested solver's."""
    y, ok, its = _newton(whole, whole.y0(), rtol, whole.at, max_iter)
    method, note = "newton", ""
    last = y
    moving = [i for i in free if model.numeric_equations.states[i].variable == "displacement"]
    if not ok and moving:
        # free positions held at their guess (least squares on the rest), as steady_state
        # does: away from rest Newton can trade a position against chamber volumes
        rest = [i for i in free if i not in moving]
        held = _System(model, t, x, u, rest, rows=rows, ui=ui, jxu=jxu, atol=at)
        yh, okh, its2 = _newton(held, held.y0(), rtol, held.at, max_iter)
        its += its2
        if okh:
            xh, uh = held.point(yh)
            y, ok, last = np.concatenate([xh[free], uh[ui]]), True, y
    if not ok:
        method = "nested"
        yn, okn, its2, note = _nested(model, t, x, u, free, fi, ui, rows, jxu, at, rtol,
                                      max_iter)
        its += its2
        last = yn
        if okn:
            y, ok, its3 = _newton(whole, yn, rtol, whole.at, max_iter)
            its += its3
    return y, ok, its, last, method, note


def _nested(model, t, x, u, free, fi, ui, rows, jxu, at, rtol, max_iter):
    """Solve the inputs on the fixed states' equations around steady states of the others.

    Returns ``(y, ok, iterations, note)`` with ``y`` in the whole system's unknown order.
    """
    inner_rows = [i for i in rows if i in free]
    outer_rows = [i for i in rows if i in fi]
    if len(inner_rows) != len(free) or not ui:
        return np.concatenate([x[free], u[ui]]), False, 0, ""
    state = {"x": x[free].copy(), "its": 0}

    def settle(v: np.ndarray):
        """Free states at rest for inputs ``v`` (fixed states clamped), or None."""
        uu = u.copy()
        uu[ui] = v
        inner = _System(model, t, x, uu, free, rows=free, jxu=jxu, atol=at)
        y0 = state["x"].copy()
        y, ok, k = _newton(inner, y0, rtol, inner.at, max_iter)
        if not ok:
            y, ok, k2 = _pseudo_transient(inner, y0, rtol, inner.at, 10 * max_iter)
            k += k2
        state["its"] += k
        if not ok:
            return None
        state["x"] = y
        return inner, y

    def outer(v: np.ndarray):
        """Fixed states' derivatives and their implicit slope d/dv at the settled point."""
        got = settle(v)
        if got is None:
            return None
        inner, y = got
        xx, uu = inner.point(y)
        f = inner.full(y)
        M = jxu(t, xx.tolist(), uu.tolist())
        n = model.n_states
        Jx, Ju = M[:, :n], M[:, n:]
        A = Jx[np.ix_(free, free)]
        try:
            dxdv = -np.linalg.solve(A, Ju[np.ix_(free, ui)])
        except np.linalg.LinAlgError:
            dxdv = -np.linalg.lstsq(A, Ju[np.ix_(free, ui)], rcond=None)[0]
        G = Ju[np.ix_(outer_rows, ui)] + Jx[np.ix_(outer_rows, free)] @ dxdv
        return f[outer_rows], G

    v0 = u[ui].copy()
    note = ""
    if len(ui) == 1:
        v, ok, note = _bracket_and_solve(outer, float(v0[0]), [model.inputs[i] for i in ui])
        v = np.array([v])
    else:
        cache: dict = {}

        def fun(v):
            got = outer(np.asarray(v, dtype=float))
            cache["last"] = got
            if got is None:
                return np.full(len(ui), np.nan)
            return got[0]

        def jac(v):
            got = outer(np.asarray(v, dtype=float))
            return np.zeros((len(ui), len(ui))) if got is None else got[1]

        import scipy.optimize as so  # here, not at the top: importing lgraph.numerics stays light

        sol = so.root(fun, v0, jac=jac, method="hybr")
        v, ok = np.asarray(sol.x, dtype=float), bool(sol.success)
        note = "" if ok else f"scipy.optimize.root on the inputs: {sol.message}"
    got = settle(v) if ok else None
    y = np.concatenate([state["x"], v])
    return y, got is not None, state["its"], note


def _bracket_and_solve(outer, v0: float, names: list[str]) -> tuple[float, bool, str]:
    """One input: a sign change of the fixed state's derivative, then Brent's method."""
    import scipy.optimize as so

    got = outer(np.array([v0]))
    if got is None:
        return v0, False, f"the free states do not settle at {names[0]} = {v0:g}"
    g0, G = float(got[0][0]), float(got[1][0, 0])
    if g0 == 0.0:
        return v0, True, ""
    # first trial: the Newton step on the implicit slope (else a unit step), both directions
    step = -g0 / G if G != 0.0 and np.isfinite(G) else max(abs(v0), 1.0)
    cache = {v0: g0}

    def g(v: float) -> float:
        if v not in cache:
            r = outer(np.array([v]))
            cache[v] = np.nan if r is None else float(r[0][0])
        return cache[v]

    for k in range(60):
        for direction in ((1.0,) if k == 0 else (1.0, -1.0)):
            v1 = v0 + direction * step * 2.0 ** k
            g1 = g(v1)
            if np.isfinite(g1) and np.sign(g1) != np.sign(g0):
                a, b = sorted((v0, v1))
                root = so.brentq(g, a, b, xtol=1e-15 * max(abs(a), abs(b), 1e-300),
                                 rtol=4 * np.finfo(float).eps, maxiter=200)
                return float(root), True, ""
    tried = [v for v in cache if np.isfinite(cache[v])]
    return v0, False, (
        f"the fixed states' derivative keeps its sign for {names[0]} from "
        f"{min(tried):.3g} to {max(tried):.3g}: no value of {names[0]} holds them"
    )
