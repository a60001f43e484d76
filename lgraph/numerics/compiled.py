"""The compiled integration path: LSODA in C++ calling the model's compiled kernel, no Python
per step.

``simulate(model, ..., engine="compiled")`` integrates a model by the LSODA of
`numbalsoda <https://github.com/Nicholaswogan/numbalsoda>`_ (a C++ port of LSODA, optional
extra ``compiled``), which calls a compiled right-hand side made for the model and its
inputs (:func:`kernel` chooses it): where a C compiler is found, the model's C flavour with
the inputs and ranges in C (:class:`lgraph.numerics.ckernel.CLsodaRun`, any backend); else,
for a model compiled with ``backend="numba"``, a numba ``cfunc`` made here
(:class:`CompiledRun`). Either evaluates the built-in signal sources (constants and every
signal with a symbolic form, :func:`lgraph.numerics.signals.symbolic_form`: the sources of
:mod:`lgraph.blocks.sources` and hence the closed loops with continuous controllers, whose
references are symbolic), calls the model's compiled right-hand side and returns. Python
runs once per segment between breakpoints of the inputs (LSODA restarts there, as
``solve_ivp`` does), never per step.

What is kept of today's path (:func:`lgraph.numerics.simulate`, odeint):

- stiff-safe default: LSODA switches between Adams and BDF by itself, as odeint does;
- the Jacobian: numbalsoda's LSODA takes none (it differences the right-hand side inside
  the C++ loop, ``n + 1`` compiled calls per Jacobian); the analytic Jacobian is what the
  scipy engines use;
- tolerances: ``rtol`` and ``atol`` as given; a vector ``atol`` (numbalsoda takes one number)
  is applied exactly by integrating the states scaled by their own ``atol`` (``z = x / atol``
  with ``atol = 1``: LSODA's error weights ``rtol |z_i| + 1`` are ``(rtol |x_i| + atol_i) /
  atol_i``, the same test);
- outputs on the requested grid (LSODA's own interpolation, as odeint) and range
  constraints: the cfunc checks the declared ranges of states, inputs, parameters and time
  at every call and stops the run at the first call outside (status -2, often a trial
  point of a step); :func:`integrate_refusing` then integrates again with the check off,
  up to the first output time at or after that call only (with a short step limit,
  :data:`QUICK_STEPS`: past the crossing a piston beyond its end stalls LSODA), and refuses
  the rows with today's :class:`~lgraph.numerics.RangeError` (the constraint, its first
  failing output time and value, :func:`lgraph.numerics.ranges.check_rows`); no row
  outside (a trial point only): the run goes on from there, checked. The result is checked
  again as today's (:func:`lgraph.numerics.ranges.check_constraints`). Nothing of this runs
  in Python but the check of the rows;
- failures: where LSODA gives up after a million steps between two output times (odeint's
  "excess work") the run raises the :class:`~lgraph.numerics.SolverError` today's path
  raises (:func:`stall_report`: the time of LSODA's last call, the state at the last output
  time reached, the fastest-moving states, what to try) with this solver's name, after the
  rows reached are checked for a range left (today's path does the same:
  :func:`lgraph.numerics.integrator.integrate`'s ``refuse``). Only where the compiled
  kernel returns a status (an algebraic block that needs the Python fallback solver, a
  non-finite value or a math error: today's reports name the last algebraic solution,
  which only the Python path has) or LSODA gives up otherwise (error-test or corrector
  failures; numbalsoda gives no reason) is the run done again by today's path (after a
  status the cfunc returns zero derivatives, so LSODA finishes at once), which gives the
  same numbers and the same reports naming time and state
  (:mod:`lgraph.numerics.diagnose`); the solver record says so. Closed loops with discrete
  blocks (:func:`shell_segment`) hand a run that leaves a range back too: today's
  segment-wise path checks no ranges, so a compiled refusal would differ from it.

What is not compiled (and goes to today's path, with a one-line warning): Python callable
inputs, models compiled sparse (the linear split) and options numbalsoda has no equivalent
for (``max_step``, ``first_step``, a ``method``, ``jacobian=False``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import itertools
import threading
import warnings
from typing import Any

import numpy as np

from lgraph.numerics.compiled_ranges import (  # noqa: F401  (re-exported)
    METHOD,
    QUICK_STEPS,
    integrate_refusing,
    stall_report,
)
from lgraph.numerics.compiled_source import (
    TEMPLATE,
    input_source,
    input_template,
    range_source,
)
from lgraph.numerics.errors import SimulationError

__all__ = ["ENGINES", "METHOD", "CompiledRun", "HandBack", "KernelError", "SegmentRun",
           "available",
           "engine_module", "integrate_refusing", "kernel", "prepare", "shell_segment",
           "stall_report", "unsupported"]

#: Values of ``simulate(..., engine=...)``: today's path, numbalsoda's LSODA calling the
#: numba kernels (this module), CVODE compiled with the C flavour (:mod:`lgraph.numerics.cvode`).
ENGINES = ("scipy", "compiled", "cvode")

#: Maximum LSODA steps between two output times (as :data:`lgraph.numerics.integrator.MXSTEP`).
MXSTEP = 1_000_000

#: The environment variable that sets the compiled engine's kernel (:func:`kernel`).
KERNEL_ENV = "LGRAPH_COMPILED_KERNEL"

_LOCK = threading.Lock()


def available() -> bool:
    """True if numbalsoda is installed (the optional extra ``compiled``)."""
    return importlib.util.find_spec("numbalsoda") is not None


def unsupported(model, inputs, *, method, max_step, first_step, jacobian,
                held: tuple[int, ...] = ()) -> list[str]:
    """Why ``model`` with these inputs and options cannot take the compiled path (empty: it
    can). ``inputs`` is the run's :class:`~lgraph.numerics.signals.InputSet`; ``held``: the
    indices of inputs the caller sets per segment."""

    why = []
    if not available():
        why.append("numbalsoda is not installed (pip install 'lgraph-dynamics[compiled]')")
    if kernel(model) is None:
        why.append(f"model {model.name!r} is not compiled with numba "
                   "(compile(..., backend='numba')) and no C compiler (cc or gcc) is found "
                   "for its C kernel")
    if model.linear_split is not None:
        why.append(f"model {model.name!r} is compiled sparse (the linear split has no "
                   "compiled-engine kernel yet; compile(..., sparse=False))")
    for opt, val in (("method", method), ("max_step", max_step), ("first_step", first_step)):
        if val is not None and not (opt == "method" and isinstance(val, str)
                                    and val.lower() == "odeint"):
            why.append(f"option {opt}={val!r} has no equivalent in numbalsoda's LSODA")
    if not jacobian:
        why.append("option jacobian=False: numbalsoda's LSODA always differences")
    why += callable_inputs(inputs, held)
    return why


def callable_inputs(inputs, held: tuple[int, ...] = ()) -> list[str]:
    """The reason (a one-item list) that ``inputs`` has inputs given as Python callables,
    which no compiled kernel evaluates, or an empty list (``held``: inputs the caller sets)."""
    from lgraph.numerics.signals import symbolic_form

    names = [n for k, (n, s) in enumerate(zip(inputs.names, inputs.signals, strict=True))
             if k not in held and symbolic_form(s) is None]
    if not names:
        return []
    return ["inputs given as Python callables: " + ", ".join(names)
            + " (give lgraph.blocks sources such as Step or Sine to compile them)"]


class SegmentRun:
    """A model's compiled run of segments: what :class:`CompiledRun` (numbalsoda) and
    :class:`lgraph.numerics.cvode.CvodeRun` (CVODE) share. A subclass sets :attr:`layout`,
    :attr:`scaled`, :attr:`method` and gives :meth:`_drive` (one segment)."""

    #: The solver's name in reports.
    method = METHOD
    #: The index in ``D`` of the range check switch (1.0: the cfunc does not check).
    unchecked = 4
    layout: dict[str, int]
    scaled = False
    #: The form of the inputs the kernel was made for (:func:`input_template`).
    template: Any = None
    #: The inputs the caller sets before each segment (a closed loop's held outputs).
    template_held: tuple[int, ...] = ()

    def _drive(self, z, times, D, rtol, atol, mxstep) -> tuple[np.ndarray, bool, bool | None]:
        """``(rows, ok, stalled)`` of one segment through ``times`` (rows not reached are
        NaN); ``stalled``: the solver's step limit was reached (None: not known)."""
        raise NotImplementedError

    def record(self, D: np.ndarray, calls: float) -> dict[str, Any]:
        """The solver record's counts of a run whose last data vector is ``D``."""
        return {**record(calls), "method": self.method}

    def fill_inputs(self, D: np.ndarray, inputs) -> None:
        """Write this run's constant inputs and the numbers of its sources into ``D`` (the
        kernel was made for inputs of the same form: :attr:`template`'s key)."""
        tpl = input_template(inputs, self.template_held)
        if tpl.key != self.template.key:  # pragma: no cover - prepare keys on the form
            raise SimulationError("internal: the inputs' form differs from the kernel's")
        L = self.layout
        D[L["ou"]: L["ou"] + L["nu"]] = tpl.constants
        D[L["oc"]: L["ow"]] = tpl.values

    def integrate(self, D: np.ndarray, y0, te: np.ndarray, t_span, breakpoints, *, rtol,
                  atol, stalled: Any = None, refuse: Any = None, mxstep: int = MXSTEP
                  ) -> tuple[np.ndarray | None, str, np.ndarray | None]:
        """States at ``te`` (``None`` and the reason where the compiled run cannot finish:
        a kernel status or an LSODA failure), and the state at ``t_span[1]``.

        ``stalled(t, y, message)``: called (it raises the run's
        :class:`~lgraph.numerics.SolverError`) where LSODA gives up after at least
        :data:`MXSTEP` right-hand-side calls in a segment, the excess work odeint reports
        (``t`` the time of the last call, ``y`` the state at the last output time reached,
        as :func:`lgraph.numerics.integrator.integrate` reports odeint's failures); without
        it, such a run is handed back as any other LSODA failure. ``refuse(t, Y)``: given
        the output times reached and their states where LSODA gives up, before ``stalled``
        (it raises the :class:`~lgraph.numerics.RangeError` of a run that left a declared
        range before it stalled). ``mxstep``: LSODA's step limit between output times."""
        L = self.layout
        t0, tf = float(t_span[0]), float(t_span[1])
        eps = 1e-12 * max(1.0, abs(tf))
        scale = np.asarray(atol, dtype=float) if self.scaled else None
        y = np.array(y0, dtype=float)
        z = y / scale if self.scaled else y.copy()
        edges = [t0, *(b for b in breakpoints if t0 + eps < b < tf - eps), tf]
        rows = []
        for i, (a, b) in enumerate(itertools.pairwise(edges)):
            last = i == len(edges) - 2
            pts = te[(te >= a - eps) & ((te <= b + eps) if last else (te < b - eps))]
            inner = [float(p) for p in pts if a + eps < p < b - eps]
            times = np.array([a, *inner, b], dtype=float)
            calls = D[1]
            usol, ok, too_much = self._drive(np.ascontiguousarray(z, dtype=float), times, D,
                                             float(rtol), atol, int(mxstep))
            if D[0] != 0.0:
                status = int(D[0])
                what = ("a declared range left" if status == -2 else
                        "a non-finite value or a math error" if status < 0 else
                        f"algebraic block {status - 1} needs the fallback solver")
                return None, f"the compiled kernel reported {what} at t = {D[2]:.9g} s", None
            if not ok or not np.all(np.isfinite(usol[-1])):
                reached = max(int(np.sum(np.all(np.isfinite(usol), axis=1))), 1)
                calls = int(D[1] - calls)
                if refuse is not None:
                    seg = usol * scale if self.scaled else usol
                    where = np.where(pts <= a + eps, 0, np.where(pts >= b - eps,
                                                                 len(times) - 1, -1))
                    where[where < 0] = 1 + np.arange(len(inner))
                    done = [*rows, *seg[where[where < reached]]]
                    if done:
                        refuse(te[: len(done)], np.array(done, dtype=float))
                if too_much is None:
                    too_much = calls >= mxstep
                if stalled is not None and too_much and mxstep == MXSTEP:
                    last = usol[reached - 1] * scale if self.scaled else usol[reached - 1]
                    stalled(float(D[3]), last,
                            f"Excess work done: {calls} right-hand-side calls in the segment "
                            f"from t = {a:.9g} s, after output time "
                            f"{times[reached - 1]:.9g} s (at most {MXSTEP} steps between two "
                            "output times, as odeint's mxstep)")
                return None, (f"{self.method} stopped after output time "
                              f"{times[reached - 1]:.9g} s"), None
            seg = usol * scale if self.scaled else usol
            # points within rounding of an edge are the edge's state; the others are inner
            # points, in order
            where = np.where(pts <= a + eps, 0, np.where(pts >= b - eps, len(times) - 1, -1))
            where[where < 0] = 1 + np.arange(len(inner))
            rows.extend(seg[where])
            z = usol[-1].copy()
        Y = np.array(rows, dtype=float).reshape(len(te), L["m"])
        return Y, "", (z * scale if self.scaled else z)



class CompiledRun(SegmentRun):
    """One model, input layout and tolerance layout made into a cfunc for numbalsoda.

    Made by :func:`prepare` (cached per compiled model and layout). The data vector ``D``
    the cfunc reads holds, in order: status, right-hand-side calls, failure time, the time
    of the last call, the range check switch (0: on), the absolute tolerances (scaled
    runs), the state scratch, inputs, parameters, constants and warm starts.
    """

    def __init__(self, model, template, scaled: bool, integrated: int | None = None,
                 held: tuple[int, ...] = ()):
        import numba

        from lgraph.numerics import jit

        # numbalsoda's lsoda_sig: void(t, u*, du*, data*)
        lsoda_sig = numba.types.void(numba.types.double, numba.types.CPointer(numba.types.double),
                                     numba.types.CPointer(numba.types.double),
                                     numba.types.CPointer(numba.types.double))

        n = model.n_states
        m = n if integrated is None else int(integrated)
        nu = len(model.inputs) + len(model.input_derivatives)
        nP, nK = len(model.parameter_vector), len(model.derived_constants)
        nW = len(model.new_run().W)
        oa = 5
        ox = oa + m
        of = ox + n
        ou = of + n
        op = ou + nu
        ok = op + nP
        oc = ok + nK
        ow = oc + len(template.values)
        nd = ow + nW
        src_u = input_source(template)
        self.template, self.template_held = template, tuple(held)
        kernel = model.compiled_rhs()
        # the generated text names the kernel's equations (its module is cached by its text)
        mod_name = hashlib.sha256(model.source.encode()).hexdigest()[:24]
        text = TEMPLATE.format(
            kernel=mod_name, inputs=src_u, ranges=range_source(model), nd=nd, n=n, m=m,
            ox=ox, ox_end=ox + n, of=of, of_end=of + n, ou=ou,
            ou_end=ou + nu, nu=nu, nz=len(model.algebraic), op=op, op_end=op + nP, ok=ok,
            ok_end=ok + nK, oc=oc, oc_end=ow, ow=ow, ow_end=nd,
            scale_in=f" * D[{oa} + i]" if scaled else "",
            scale_out=f" / D[{oa} + i]" if scaled else "")
        module, in_file = jit._load(text, f"{model.name} (compiled engine)")
        module._kern = kernel
        # numpy's error model: a division by zero in an input gives inf, which the kernel's
        # finite check reports (status -1)
        njit_u = numba.njit(cache=in_file, error_model="numpy")(module._u)
        module._u = njit_u
        module._inside = numba.njit(cache=in_file, error_model="numpy")(module._inside)
        self.cfunc = numba.cfunc(lsoda_sig, cache=in_file, error_model="python")(module._f)
        self._grid = numba.njit(cache=in_file, error_model="python")(module._grid)
        self.nz = len(model.algebraic)
        self.address = self.cfunc.address
        self.layout = dict(n=n, m=m, nu=nu, oa=oa, ox=ox, of=of, ou=ou, op=op, ok=ok, oc=oc,
                           ow=ow, nd=nd)
        self.scaled = scaled

    def data(self, model, run, atol, *, inputs, max_step: float | None = None,
             first_step: float | None = None, jacobian: bool = True) -> np.ndarray:
        """A fresh data vector for one run of ``model`` (its parameter values), ``inputs``
        (this run's constant inputs and the numbers of its sources) and ``run``'s warm
        starts. ``max_step``, ``first_step``, ``jacobian``: numbalsoda's LSODA has none of
        these options (:func:`unsupported` sends runs that set them to today's path)."""
        del max_step, first_step, jacobian
        L = self.layout
        D = np.zeros(L["nd"])
        if self.scaled:
            D[L["oa"]: L["oa"] + L["m"]] = atol
        self.fill_inputs(D, inputs)
        D[L["op"]: L["ok"]] = model.parameter_vector
        D[L["ok"]: L["oc"]] = model.derived_constants
        D[L["ow"]:] = run.W
        return D

    def on_grid(self, D: np.ndarray, te: np.ndarray, Y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """``(Z, U)``: the algebraic unknowns (``len(te) x n_z``, NaN where the kernel
        fails) and the inputs (then the input derivatives) at the output points, by the
        compiled code. The kernel's block solutions meet the convergence test of the output
        step (:func:`lgraph.numerics.grid.solve_on_grid`, the same ``RRES``); rows with NaN
        are solved there."""
        G = np.empty((len(te), self.nz))
        UG = np.empty((len(te), self.layout["nu"]))
        self._grid(np.ascontiguousarray(te, dtype=float), np.ascontiguousarray(Y), D, G, UG)
        return G, UG

    def _drive(self, z, times, D, rtol, atol, mxstep):
        usol, ok = _driver()(self.address, z, times, D, rtol,
                             1.0 if self.scaled else float(atol), mxstep)
        return usol, ok, None


@functools.cache
def _driver():
    """The call of numbalsoda's C++ LSODA through ctypes (once per segment: nothing to
    compile), output rows preset to NaN so the rows it did not reach are recognisable."""
    import ctypes as ct
    import platform
    from pathlib import Path

    # the library numbalsoda.driver loads, loaded here: importing numbalsoda compiles its
    # own numba solvers (about 4 s of CPU), none of which this path uses
    folder = Path(importlib.util.find_spec("numbalsoda").origin).parent
    name = {"Windows": "liblsoda.dll", "Darwin": "liblsoda.dylib"}.get(platform.system(),
                                                                       "liblsoda.so")
    lsoda_wrapper = ct.CDLL(str(folder / name)).lsoda_wrapper
    lsoda_wrapper.argtypes = [ct.c_void_p, ct.c_int, ct.c_void_p, ct.c_void_p, ct.c_int,
                              ct.c_void_p, ct.c_void_p, ct.c_double, ct.c_double, ct.c_int,
                              ct.c_void_p]
    lsoda_wrapper.restype = None

    def drive(address, z0, times, D, rtol, atol, mxstep):
        usol = np.full((len(times), len(z0)), np.nan)
        ok = np.zeros(1, np.int32)
        u0 = np.array(z0, dtype=float)
        lsoda_wrapper(address, len(u0), u0.ctypes.data, D.ctypes.data, len(times),
                      times.ctypes.data, usol.ctypes.data, rtol, atol, mxstep,
                      ok.ctypes.data)
        return usol, bool(ok[0] == 1)

    return drive


def kernel(model, choice: str = "auto") -> str | None:
    """The kernel numbalsoda's LSODA calls for ``model``: ``"c"`` (the model's C flavour,
    :class:`lgraph.numerics.ckernel.CLsodaRun`) where a C compiler is found and the model is
    compiled dense, else ``"numba"`` (the numba cfunc, :class:`CompiledRun`) for a model
    compiled with numba; None: neither. ``choice`` ``"c"`` or ``"numba"`` asks for one
    (None where it cannot be had).

    The C kernel is preferred by measurement (``benchmarks/compiled.py``): per call it costs
    the same as the numba cfunc on the servo (0.09 us) and 0.42-0.47 of it on the Fig. 6b
    loops, whole runs take 0-6 % less time; it needs no numba compilation of the model, and
    its algebraic blocks have the fallback solvers in C, so fewer runs are handed back. Its
    cost: the C text is generated once per process (0.2 s wall on the servo, cached library).
    The environment variable :data:`KERNEL_ENV` (``c`` or ``numba``; empty or ``auto``: the
    choice above) sets the ``"auto"`` choice, for comparisons.
    """
    import os

    from lgraph.numerics.cbuild import find_compiler

    if choice == "auto":
        choice = os.environ.get(KERNEL_ENV, "").strip().lower() or "auto"
        if choice not in ("auto", "c", "numba"):
            raise SimulationError(f"{KERNEL_ENV}={choice!r}: use 'c', 'numba' or 'auto' "
                                  "(or leave it unset)")

    c_ok = model.linear_split is None and find_compiler() is not None
    numba_ok = model.backend == "numba" and model.compiled_rhs() is not None
    if choice == "c" or (choice == "auto" and c_ok):
        return "c" if c_ok else None
    return "numba" if numba_ok else None


def prepare(model, inputs, atol, *, integrated: int | None = None,
            held: tuple[int, ...] = (), kernel_choice: str = "auto") -> SegmentRun:
    """The run of ``model`` for these inputs and tolerances under numbalsoda's LSODA (made
    once per compiled model, kernel, input forms and scalar-or-vector ``atol``; parameter
    values and constant input values are data, so sweeps over them reuse it): a
    :class:`lgraph.numerics.ckernel.CLsodaRun` over the C kernel or a :class:`CompiledRun`
    over the numba cfunc (:func:`kernel`). ``integrated``: integrate only the first that
    many states (the others are zero: a closed loop's probes); ``held``: inputs set by the
    caller before each segment (a closed loop's held outputs). Where the C kernel cannot be
    built (the compiler fails), a numba model takes the numba kernel, with a warning."""
    which = kernel(model, kernel_choice)
    if which is None:
        raise SimulationError(f"model {model.name!r} has no {kernel_choice} kernel for the "
                              "compiled engine (see lgraph.numerics.compiled.kernel)")
    scaled = np.ndim(atol) != 0
    template = input_template(inputs, held)
    key = ("compiled_engine", which, template.key, tuple(inputs.derivative_of), scaled,
           integrated, tuple(held))
    _driver()
    return cached_run(model, key, lambda: _make(model, template, scaled, integrated,
                                                tuple(held), which, kernel_choice))


def cached_run(model, key: tuple, make: Any) -> Any:
    """``make()`` once per compiled model and ``key`` (kept in the model's compiled cache;
    threads asking at once build it once)."""
    cache = model.compiled_cache
    hit = cache.get(key)
    if hit is None:
        with _LOCK:
            hit = cache.get(key)
            if hit is None:
                hit = cache[key] = make()
    return hit


def _make(model, template, scaled, integrated, held, which, kernel_choice) -> SegmentRun:
    from lgraph.numerics.errors import CompileError

    if which == "c":
        from lgraph.numerics.ckernel import CLsodaRun

        try:
            return CLsodaRun(model, template, scaled, integrated, held)
        except CompileError as exc:
            if kernel_choice == "c" or kernel(model, "numba") is None:
                raise KernelError(f"the C kernel of {model.name!r} cannot be built: "
                                  f"{_first_line(exc)}") from exc
            warnings.warn(f"the C kernel of {model.name!r} cannot be built "
                          f"({_first_line(exc)}); the compiled engine uses its numba kernel",
                          RuntimeWarning, stacklevel=4)
    try:
        return CompiledRun(model, template, scaled, integrated, held)
    except Exception as exc:  # numba's coverage of the generated input code
        raise KernelError(f"the numba kernel of {model.name!r} cannot be compiled with "
                          f"these inputs: {_first_line(exc)}") from exc


class KernelError(SimulationError):
    """A compiled engine cannot build the kernel of a run (the compiler fails, an input has
    no compiled form): the run goes to today's path with a note."""


def _first_line(exc: BaseException) -> str:
    """The first line of an error's message (a compiler's output can be long)."""
    lines = str(exc).strip().splitlines()
    return (lines[0] if lines else type(exc).__name__)[:300]


class HandBack(Exception):
    """Raised by a compiled segment that cannot finish (its reason is ``args[0]``)."""


def shell_segment(cr: CompiledRun, D: np.ndarray, held: list[tuple[int, Any]], *,
                  model: Any = None):
    """A segment solver for :func:`lgraph.numerics.integrator.integrate` (its ``segment``)
    by ``cr``: the held inputs (``(index, slot)``; ``slot.v`` the value) are copied into
    ``D`` at the start of each segment; :class:`HandBack` where it cannot finish.

    A stall of LSODA's raises today's :class:`~lgraph.numerics.SolverError`
    (:func:`stall_report`); a declared range left is located in compiled code
    (:func:`integrate_refusing`) and refused with a
    :class:`~lgraph.numerics.RangeError` by ``model``'s constraints on the segment's
    states (:func:`lgraph.numerics.ranges.check_rows`); without ``model`` (the closed-loop
    runtime: today's shell path checks no ranges, so neither does this) it is handed
    back."""
    from lgraph.numerics.ranges import check_rows

    ou = cr.layout["ou"]

    def solve(fun, jac, y, a, b, pts, tcrit, last, *, cls, rtol, atol, max_step,
              first_step, counts, names, y0, **_):
        for k, slot in held:
            D[ou + k] = slot.v
        pts = np.asarray(pts, dtype=float)
        stalled = stall_report(fun, y0, atol, names)
        if model is None:
            Y, why, y_end = cr.integrate(D, y, pts, (a, b), tcrit, rtol=rtol, atol=atol,
                                         stalled=stalled)
            calls = D[1]
        else:
            before = D[1]
            Y, why, y_end, last_D, calls = integrate_refusing(
                cr, D, y, pts, (a, b), tcrit, rtol=rtol, atol=atol, stalled=stalled,
                refuse=lambda t, rows: check_rows(model, t, rows, names))
            if last_D is not D:  # the warm starts go on from the last pass
                D[5:] = last_D[5:]
                D[1] = before + calls
            calls = D[1]
        if Y is None:
            raise HandBack(why)
        counts["n_rhs"] = int(calls)
        return Y, y_end, ""

    return solve


def note(reasons: list[str], *, engine: str = "compiled") -> None:
    """The one-line warning of a run that goes to today's path."""
    warnings.warn(f"engine={engine!r} runs this with engine='scipy': " + "; ".join(reasons),
                  RuntimeWarning, stacklevel=3)


def engine_module(engine: str):
    """The module of a compiled engine (``"compiled"``: this one; ``"cvode"``:
    :mod:`lgraph.numerics.cvode`): ``unsupported``, ``prepare``, ``note``, ``stall_report``,
    ``integrate_refusing``, ``shell_segment`` and ``METHOD`` of each."""
    if engine == "cvode":
        from lgraph.numerics import cvode

        return cvode
    if engine == "compiled":
        import sys

        return sys.modules[__name__]
    raise SimulationError(f"engine={engine!r}: use 'scipy', 'compiled' or 'cvode'")


def record(counts: Any) -> dict[str, Any]:
    """The solver record's counts of a compiled run (numbalsoda reports no step counts)."""
    return dict(method=METHOD, success=True,
                message="ok (steps, Jacobians and LU counts are not reported by numbalsoda)",
                n_steps=-1, n_rhs=int(counts), n_jac=-1, n_lu=-1, stiff_fraction=None)
