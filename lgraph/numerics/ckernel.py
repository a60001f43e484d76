"""The compiled engines' C kernel: the model's C99 flavour with the run's inputs and ranges,
compiled into one shared library (:mod:`lgraph.numerics.ckernel_source`,
:mod:`lgraph.numerics.cbuild`), and the run of segments over it.

:class:`CKernelRun` builds the library and holds what both solvers need (the data vector,
the constants from the parameters, the algebraic unknowns on the output grid);
:class:`CLsodaRun` gives its right-hand side to numbalsoda's LSODA (``engine="compiled"``,
chosen over the numba kernel where a C compiler is found: per call the C kernel costs the
same as the numba cfunc on the servo and less than half of it on the Fig. 6b loops,
``benchmarks/compiled.py``), and
:class:`lgraph.numerics.cvode.CvodeRun` integrates with CVODE inside the library
(``engine="cvode"``).

Examples
--------
>>> import lgraph
>>> from lgraph.numerics import compile, simulate
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> m = compile(g.formulate(), {"R": 1e3, "C": 1e-6})
>>> res = simulate(m, 5e-3, inputs={"V_s": 1.0}, engine="compiled",  # doctest: +SKIP
...                rtol=1e-9, atol=1e-12)
>>> res.solver.method  # doctest: +SKIP
'numbalsoda LSODA (compiled C)'
"""

from __future__ import annotations

import ctypes as ct

import numpy as np

from lgraph.numerics.compiled import SegmentRun
from lgraph.numerics.errors import ParameterError, SimulationError

__all__ = ["METHOD_C", "CKernelRun", "CLsodaRun"]

#: The solver's name in reports of numbalsoda's LSODA over the C kernel.
METHOD_C = "numbalsoda LSODA (compiled C)"

_DP = ct.POINTER(ct.c_double)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


class CKernelRun(SegmentRun):
    """One model and input layout compiled into a C library (``cvode``: with the CVODE
    driver, linked against SUNDIALS).

    The data vector ``D`` has the layout of :class:`lgraph.numerics.compiled.CompiledRun`
    (with the C flavour's constants and warm starts), then the counts and options of
    :data:`lgraph.numerics.ckernel_source.TAIL`.
    """

    def __init__(self, model, template, integrated: int | None = None,
                 held: tuple[int, ...] = (), *, scaled: bool = False, cvode: bool = False,
                 libraries: tuple[str, ...] = ()):
        from lgraph.numerics.cbuild import shared_library
        from lgraph.numerics.ckernel_source import TAIL, input_code, kernel_text, range_code

        src = model.compiled_cache.get("c_source")
        if src is None:
            src = model.c_source()
            model.compiled_cache["c_source"] = src
        if tuple(src.parameters) != tuple(model.parameter_names):  # pragma: no cover
            raise SimulationError("internal: the C flavour's parameter order differs")
        n = model.n_states
        m = n if integrated is None else int(integrated)
        nu = len(src.inputs)
        oa = 5
        ox = oa + m
        of = ox + n
        ou = of + n
        op = ou + nu
        ok = op + len(src.parameters)
        oc = ok + src.n_constants
        ow = oc + len(template.values)
        nd = ow + src.n_warm
        self.layout = dict(n=n, m=m, nu=nu, oa=oa, ox=ox, of=of, ou=ou, op=op, ok=ok, oc=oc,
                           ow=ow, nd=nd)
        self.template, self.template_held = template, tuple(held)
        self.tail = nd
        self.nd = nd + len(TAIL)
        self.nz = len(model.algebraic)
        self.scaled = scaled
        text = kernel_text(src.text, input_code(template), range_code(model), self.layout,
                           nz=self.nz, n_tail_at=nd, cvode=cvode)
        lib = shared_library(text, what="the generated C", libraries=libraries)
        self._grid = lib.lgr_grid
        self._grid.argtypes = [ct.c_int, _DP, _DP, _DP, _DP, _DP]
        self._grid.restype = None
        self._prepare = lib.lgr_prepare
        self._prepare.argtypes = [_DP, _DP]
        self._prepare.restype = ct.c_int
        self.n_constants = src.n_constants
        self.warm_size = src.n_warm
        self.library = lib  # kept alive with the run

    def data(self, model, run, atol, *, inputs, max_step: float | None = None,
             first_step: float | None = None, jacobian: bool = True) -> np.ndarray:
        """A fresh data vector for one run of ``model`` (its parameter values, the C
        flavour's constants from them), ``inputs`` (this run's constant inputs and the
        numbers of its sources), ``run``'s warm starts, the scale slots (``atol`` where the
        states are scaled, else 1) and CVODE's options."""
        L = self.layout
        D = np.zeros(self.nd)
        D[L["oa"]: L["ox"]] = atol if self.scaled else 1.0
        self.fill_inputs(D, inputs)
        P = np.ascontiguousarray(model.parameter_vector, dtype=float)
        D[L["op"]: L["ok"]] = P
        K = np.zeros(max(self.n_constants, 1))
        if self._prepare(_ptr(P), _ptr(K)) != 0:
            raise ParameterError(f"{model.name!r}: a constant of the parameters is not "
                                 "defined (a math domain error in the C flavour)")
        D[L["ok"]: L["oc"]] = K[: self.n_constants]
        W = np.asarray(run.W, dtype=float)
        if len(W) != self.warm_size:  # pragma: no cover - one warm layout for all flavours
            raise SimulationError("internal: the C flavour's warm starts differ")
        D[L["ow"]: self.tail] = W
        D[self.tail + 4] = float(max_step or 0.0)
        D[self.tail + 5] = float(first_step or 0.0)
        D[self.tail + 6] = 0.0 if jacobian else 1.0
        return D

    def on_grid(self, D: np.ndarray, te: np.ndarray, Y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`lgraph.numerics.compiled.CompiledRun.on_grid`, by the C code."""
        te = np.ascontiguousarray(te, dtype=float)
        Y = np.ascontiguousarray(Y, dtype=float)
        G = np.empty((len(te), self.nz))
        UG = np.empty((len(te), self.layout["nu"]))
        self._grid(len(te), _ptr(te), _ptr(Y), _ptr(D), _ptr(G), _ptr(UG))
        return G, UG


class CLsodaRun(CKernelRun):
    """The C kernel under numbalsoda's LSODA (``engine="compiled"`` where a C compiler is
    found): the same segments, tolerances (a vector ``atol`` by scaling the states), range
    location and reports as :class:`lgraph.numerics.compiled.CompiledRun`, the model's C
    code in place of the numba cfunc."""

    method = METHOD_C

    def __init__(self, model, template, scaled: bool, integrated: int | None = None,
                 held: tuple[int, ...] = ()):
        super().__init__(model, template, integrated, held, scaled=scaled)
        self.address = ct.cast(self.library.lgr_lsoda_f, ct.c_void_p).value

    def _drive(self, z, times, D, rtol, atol, mxstep):
        from lgraph.numerics.compiled import _driver

        usol, ok = _driver()(self.address, z, times, D, rtol,
                             1.0 if self.scaled else float(atol), mxstep)
        return usol, ok, None
