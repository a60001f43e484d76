"""The CVODE engine: the model's C99 flavour and SUNDIALS CVODE in one shared library, the
analytic Jacobian, no Python per step.

``simulate(model, ..., engine="cvode")`` generates, once per compiled model and input forms,
a C file (:mod:`lgraph.numerics.ckernel_source`): the model's C code
(:func:`lgraph.numerics.ccode.c_source`, the code FMU export compiles), the run's
time-varying inputs and declared ranges in C, and a driver that integrates one segment with
CVODE (`SUNDIALS <https://computing.llnl.gov/projects/sundials>`_: variable-order BDF,
Newton iteration, dense LU with the model's analytic Jacobian). It is compiled with the
system C compiler, linked against the system's SUNDIALS (``libsundials-dev`` on Debian,
``sundials`` on conda), and loaded through :mod:`lgraph.numerics.cbuild` (a private,
authenticated cache: nothing is loaded from a path another user could write). Python runs
once per segment between breakpoints of the inputs, never per step.

What it keeps of today's path, as the numbalsoda engine (:mod:`lgraph.numerics.compiled`,
whose segment logic, range location and failure reports it shares: :class:`CvodeRun` is a
:class:`~lgraph.numerics.compiled.SegmentRun`): stiff-safe (BDF), the analytic Jacobian
(``jacobian=False``: CVODE differences), ``rtol`` and a scalar or vector ``atol`` as given
(CVODE takes a vector), ``max_step`` and ``first_step``, outputs on the requested grid (CVODE's
interpolation), declared ranges located and refused with today's
:class:`~lgraph.numerics.RangeError`, excess work (more than a million steps between two
output times, odeint's ``mxstep``) as today's :class:`~lgraph.numerics.SolverError`, and
step, right-hand-side, Jacobian and LU counts in the solver record. The C flavour solves the
algebraic blocks as the Python code does (guarded Newton, then bracketing and Brent or
damped Newton), so fewer runs are handed back than with numba; a run it cannot finish
(a block that does not converge, a non-finite value, a CVODE failure other than excess
work) is done again by today's path, which gives the same numbers and reports.

Not compiled (today's path, with a one-line warning): Python callable inputs, models
compiled sparse, a ``method``, no C compiler or no SUNDIALS headers.

Examples
--------
>>> import lgraph
>>> from lgraph.numerics import compile, simulate
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
>>> res = simulate(m, 5e-3, inputs={"V_s": 1.0}, engine="cvode",  # doctest: +SKIP
...                rtol=1e-9, atol=1e-12)
>>> round(float(res["V_C"][-1]), 6), res.solver.method  # doctest: +SKIP
(0.993262, 'SUNDIALS CVODE BDF (compiled C)')
"""

from __future__ import annotations

import ctypes as ct
import functools
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lgraph.numerics.ckernel import _DP, CKernelRun, _ptr
from lgraph.numerics.compiled import (
    KernelError,
    _first_line,
    cached_run,
    callable_inputs,
    integrate_refusing,  # noqa: F401  (the engines' common interface)
    note,  # noqa: F401
    shell_segment,  # noqa: F401
)
from lgraph.numerics.compiled_ranges import stall_report as _stall_report
from lgraph.numerics.errors import CompileError, SimulationError

__all__ = ["METHOD", "CvodeRun", "available", "prepare", "stall_report", "unsupported"]

#: The solver's name in reports.
METHOD = "SUNDIALS CVODE BDF (compiled C)"

#: CVODE's flag for more than ``mxstep`` steps before an output time.
_TOO_MUCH_WORK = -1

#: The SUNDIALS libraries the driver links (SUNDIALS 7 adds ``sundials_core``, found by the
#: probe, :func:`libraries`).
LIBRARIES = ("sundials_cvode", "sundials_nvecserial")

_PROBE = ("#include <cvode/cvode.h>\n#include <nvector/nvector_serial.h>\n"
          "int main(void) { return CVodeCreate(CV_BDF, NULL) != NULL; }\n")


@functools.cache
def _probe() -> tuple[str, tuple[str, ...]]:
    """``(why not, libraries)``: why the CVODE engine cannot build here ("" if it can: a
    working C compiler, SUNDIALS' headers and libraries, checked once per process by
    compiling and linking probes) and the libraries to link."""
    from lgraph.numerics.cbuild import find_compiler

    cc = find_compiler()
    if cc is None:
        return "no C compiler (cc or gcc) on the PATH", ()

    def build(text: str, libs: tuple[str, ...]) -> str:
        with tempfile.TemporaryDirectory(prefix="lgraph-probe-") as tmp:
            src = Path(tmp) / "probe.c"
            src.write_text(text)
            r = subprocess.run([cc, str(src), "-o", str(Path(tmp) / "probe"),
                                *(f"-l{lib}" for lib in libs), "-lm"],
                               capture_output=True, text=True, check=False)
        if r.returncode == 0:
            return ""
        lines = (r.stderr or r.stdout).strip().splitlines()
        return next((ln for ln in lines if "error" in ln), lines[0] if lines else "").strip()

    broken = build("int main(void) { return 0; }\n", ())
    if broken:
        return f"the C compiler {cc} does not work ({broken[:200]})", ()
    for libs in ((*LIBRARIES, "sundials_core"), LIBRARIES):
        why = build(_PROBE, libs)
        if not why:
            return "", libs
    return (f"SUNDIALS' CVODE is not found by {cc} ({why[:200]}; Debian: apt install "
            "libsundials-dev; conda: conda install sundials)"), ()


def _missing() -> str:
    """Why the CVODE engine cannot build here ("" if it can)."""
    return _probe()[0]


def libraries() -> tuple[str, ...]:
    """The SUNDIALS libraries the driver links here (:data:`LIBRARIES`, with
    ``sundials_core`` where it exists)."""
    return _probe()[1] or LIBRARIES


def available() -> bool:
    """True if a C compiler and SUNDIALS' CVODE (headers and libraries) are found."""
    return not _missing()


def unsupported(model, inputs, *, method, max_step, first_step, jacobian,
                held: tuple[int, ...] = ()) -> list[str]:
    """Why ``model`` with these inputs and options cannot take the CVODE engine (empty: it
    can); as :func:`lgraph.numerics.compiled.unsupported`. ``max_step``, ``first_step`` and
    ``jacobian=False`` are CVODE options."""

    del max_step, first_step, jacobian
    why = []
    missing = _missing()
    if missing:
        why.append(missing)
    if model.linear_split is not None:
        why.append(f"model {model.name!r} is compiled sparse (the C flavour is generated "
                   "from the dense form; compile(..., sparse=False))")
    if method is not None:
        why.append(f"option method={method!r}: the CVODE engine is CVODE's BDF")
    why += callable_inputs(inputs, held)
    return why


def stall_report(fun: Any, y0: Any, atol: Any, names: Any) -> Any:
    """:func:`lgraph.numerics.compiled_ranges.stall_report` with this solver's name."""
    return _stall_report(fun, y0, atol, names, method=METHOD)


class CvodeRun(CKernelRun):
    """One model and input layout compiled with CVODE into a shared library (a
    :class:`~lgraph.numerics.ckernel.CKernelRun` with the CVODE driver).

    Made by :func:`prepare` (cached per compiled model and input forms).
    """

    method = METHOD

    def __init__(self, model, template, integrated: int | None = None,
                 held: tuple[int, ...] = ()):
        super().__init__(model, template, integrated, held, cvode=True,
                         libraries=libraries())
        self._segment = self.library.lgr_segment
        self._segment.argtypes = [_DP, ct.c_int, _DP, _DP, ct.c_double, _DP, ct.c_long, _DP]
        self._segment.restype = ct.c_int

    def _drive(self, z, times, D, rtol, atol, mxstep):
        m = self.layout["m"]
        usol = np.full((len(times), m), np.nan)
        z = np.ascontiguousarray(z, dtype=float)
        times = np.ascontiguousarray(times, dtype=float)
        av = np.ascontiguousarray(np.broadcast_to(np.asarray(atol, dtype=float), (m,)))
        flag = self._segment(_ptr(z), len(times), _ptr(times), _ptr(D), float(rtol), _ptr(av),
                             int(mxstep), _ptr(usol))
        if flag == -100:
            raise SimulationError("CVODE could not be set up (out of memory?)")
        return usol, flag == 0, flag == _TOO_MUCH_WORK

    def record(self, D: np.ndarray, calls: float) -> dict[str, Any]:
        """The solver record: CVODE's step, right-hand-side, Jacobian and LU counts."""
        t = self.tail
        return dict(method=METHOD, success=True, message="ok", n_steps=int(D[t]),
                    n_rhs=int(calls), n_jac=int(D[t + 2]), n_lu=int(D[t + 3]),
                    stiff_fraction=None)


def prepare(model, inputs, atol=None, *, integrated: int | None = None,
            held: tuple[int, ...] = ()) -> CvodeRun:
    """The :class:`CvodeRun` of ``model`` for these inputs (made once per compiled model
    and input forms; parameter values, constant input values, tolerances and step options
    are data). ``integrated`` and ``held``: as :func:`lgraph.numerics.compiled.prepare`."""
    from lgraph.numerics.compiled_source import input_template

    del atol  # CVODE takes the vector: one library for scalar and vector tolerances
    template = input_template(inputs, held)
    key = ("cvode_engine", template.key, tuple(inputs.derivative_of), integrated, tuple(held))

    def make() -> CvodeRun:
        try:
            return CvodeRun(model, template, integrated, tuple(held))
        except CompileError as exc:
            raise KernelError(f"the CVODE engine cannot build {model.name!r}: "
                              f"{_first_line(exc)}") from exc

    return cached_run(model, key, make)
