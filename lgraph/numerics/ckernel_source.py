"""The C text of the compiled engines' C kernel: the model's C99 flavour, its inputs and range
checks in C, the right-hand side numbalsoda's LSODA calls and, for the CVODE engine, a driver
that integrates one segment with SUNDIALS CVODE.

:func:`kernel_text` joins, in one translation unit (every model function ``static``):

- the model's functions (:func:`lgraph.numerics.ccode.c_source`: right-hand side, analytic
  Jacobian, hoisted constants, the same algebraic blocks, warm starts and statuses as the
  numba flavour, and the C fallback solvers);
- ``lgr_u(t, U)``: the run's time-varying inputs and input derivatives, printed from their
  symbolic forms (:func:`lgraph.numerics.signals.symbolic_form`) by the C printer;
- ``lgr_inside(t, x, U, P)``: 0 once a declared range constraint of the states, inputs,
  parameters or time fails (the numba engine's ``_inside``);
- the entry points, over the data vector ``D`` of :class:`lgraph.numerics.compiled.CompiledRun`
  (status, calls, failure time, time of the last call, range check switch, scale slots, state
  scratch, derivative scratch, inputs, parameters, constants, warm starts) followed by the
  counts and options of :data:`TAIL`:

``void lgr_lsoda_f(double t, double *z, double *dz, double *D)``
    the right-hand side for numbalsoda's LSODA (the states scaled by the scale slots; after
    a status, zero derivatives, as the numba cfunc);
``void lgr_grid(int nt, const double *te, const double *Y, double *D, double *G, double *UG)``
    the algebraic unknowns and inputs at output points (the numba engine's ``_grid``);
``int lgr_prepare(const double *P, double *K)``
    the hoisted constants;
``int lgr_segment(const double *z0, int nt, const double *times, double *D, double rtol,
const double *atol, long mxstep, double *usol)``
    with ``cvode=True`` only: CVODE (BDF, Newton iteration, dense LU, the analytic Jacobian
    unless ``D`` says not) from ``times[0]`` through ``times[1:]`` (the last one is CVODE's
    stop time: a segment ends at an input's breakpoint), rows into ``usol``; returns CVODE's
    flag (0 done).

Every identifier of the model comes from :class:`lgraph.numerics.ccode.CNamer`; the names
of the entry points are fixed text.
"""

from __future__ import annotations

import re

import sympy as sp

from lgraph.numerics.ccode import CNamer
from lgraph.numerics.flavours.c99 import CPrinter

__all__ = ["TAIL", "input_code", "kernel_text", "range_code"]

#: The slots after the warm starts: CVODE's counts (added per segment), then the options
#: (0: none / on).
TAIL = ("n_steps", "n_rhs_cvode", "n_jac", "n_lu", "max_step", "first_step", "no_jacobian")

_TIME = sp.Symbol("s_t")


def input_code(template) -> str:
    """``lgr_u`` filling ``U`` with the time-varying inputs of ``template``
    (:class:`lgraph.numerics.compiled_source.InputTemplate`) from the time and the lifted
    numbers ``C`` (the constant and held slots are data the caller writes)."""
    from lgraph.equations.state_equations import t as T
    from lgraph.numerics.compiled_source import constant_symbol

    names = {_TIME: "s_t"}
    loads = []
    for j in range(len(template.values)):
        names[constant_symbol(j)] = f"ic_{j}"
        loads.append(f"    const double ic_{j} = C[{j}];")
    pr = CPrinter(names)
    body = []
    for k, e in enumerate(template.exprs):
        if e is not None:
            body.append(f"    U[{k}] = {pr.doprint(e.xreplace({T: _TIME}))};")
    used = set(re.findall(r"\bic_\d+\b", "\n".join(body)))
    lines = ["static int lgr_u(double s_t, double *U, const double *C) {", "    int _e = 0;",
             *(ln for ln in loads if ln.split()[2] in used), *body,
             "    (void)s_t; (void)U; (void)C;", "    return _e ? LG_MATH : 0;", "}", ""]
    return "\n".join(lines)


#: A declared range in generated C: the test of its value ``v``.
_TESTS = {"positive": "v > 0.0", "nonnegative": "v >= 0.0", "nonzero": "v != 0.0",
          "fraction": "0.0 < v && v <= 1.0"}


def range_code(model) -> str:
    """``lgr_inside``: 0 once a declared range constraint of the run fails (a NaN value
    fails too; the Python check of the rows then decides)."""
    from lgraph.equations.state_equations import t as T

    slots = {T.name: ("", None)}
    slots.update({s: ("x", i) for i, s in enumerate(model.states)})
    slots.update({u: ("U", j) for j, u in enumerate(model.inputs)})
    slots.update({p: ("P", k) for k, p in enumerate(model.parameter_names)})
    namer = CNamer({"s_t", "v"})
    loads: dict[str, str] = {}
    tests = []
    for c, used, _fn in model.run_constraints:
        if c.kind not in _TESTS or not set(used) <= set(slots):
            continue
        table = {}
        for s in sorted(c.expr.free_symbols, key=lambda s: s.name):
            vec, i = slots[s.name]
            if vec == "":
                table[s] = _TIME
                continue
            ident = namer.add(sp.Symbol(s.name), f"r{vec}_")
            loads[ident] = f"    const double {ident} = {vec}[{i}];"
            table[s] = sp.Symbol(ident)
        names = {v: v.name for v in table.values()}
        code = CPrinter(names).doprint(c.expr.xreplace(table))
        tests += [f"    v = {code};", f"    if (!({_TESTS[c.kind]})) return 0;"]
    return "\n".join([
        "static int lgr_inside(double s_t, const double *x, const double *U, "
        "const double *P) {", "    int _e = 0;", "    double v = 0.0;", *loads.values(),
        *tests, "    (void)s_t; (void)x; (void)U; (void)P; (void)_e; (void)v;",
        "    return 1;", "}", ""])


_CORE = r"""
#include <stdlib.h>
#include <string.h>

#define LGR_N @N@
#define LGR_M @M@
#define LGR_OA @OA@
#define LGR_OX @OX@
#define LGR_OF @OF@
#define LGR_OU @OU@
#define LGR_OP @OP@
#define LGR_OK @OK@
#define LGR_OC @OC@
#define LGR_OW @OW@
#define LGR_OT @OT@

/* a kernel status as the numba engine's: a math error is -1, as a non-finite value (-2
   is a range left, set by the caller) */
static int lgr_status(int st) { return st == LG_MATH ? LG_NONFINITE : st; }

/* the right-hand side at the states z (scaled by D[LGR_OA + i]: the scale slots hold 1, or
   each state's atol for numbalsoda's LSODA, which takes one atol) into dz: 0, or the
   status (also in D[0], its time in D[2]) */
static int lgr_eval(double t, const double *z, double *dz, double *D) {
    double *x = D + LGR_OX, *F = D + LGR_OF, *U = D + LGR_OU;
    int i, st;
    for (i = 0; i < LGR_M; i++) x[i] = z[i] * D[LGR_OA + i];
    D[1] += 1.0;
    D[3] = t;
    st = lgr_u(t, U, D + LGR_OC);
    if (st == 0) st = lgm_rhs(t, x, U, D + LGR_OP, D + LGR_OK, D + LGR_OW, F);
    if (st == 0) for (i = 0; i < LGR_M; i++) if (!lg_finite(F[i])) st = LG_NONFINITE;
    st = lgr_status(st);
    if (st == 0 && D[4] == 0.0 && !lgr_inside(t, x, U, D + LGR_OP)) st = -2;
    if (st != 0) {
        D[0] = (double)st;
        D[2] = t;
        return st;
    }
    for (i = 0; i < LGR_M; i++) dz[i] = F[i] / D[LGR_OA + i];
    return 0;
}

/* numbalsoda's right-hand side (void(t, u, du, data)): after a status, zero derivatives,
   so LSODA finishes at once */
void lgr_lsoda_f(double t, double *z, double *dz, double *D) {
    int i;
    if (D[0] == 0.0 && lgr_eval(t, z, dz, D) == 0) return;
    for (i = 0; i < LGR_M; i++) dz[i] = 0.0;
}

int lgr_prepare(const double *P, double *K) { return lgm_prepare(P, K); }

void lgr_grid(int nt, const double *te, const double *Y, double *D, double *G, double *UG) {
    double *x = D + LGR_OX, *F = D + LGR_OF, *U = D + LGR_OU;
    int i, j, k, st;
    for (k = 0; k < nt; k++) {
        for (i = 0; i < LGR_M; i++) x[i] = Y[k * LGR_M + i];
        st = lgr_u(te[k], U, D + LGR_OC);
        if (st == 0) st = lgm_rhs(te[k], x, U, D + LGR_OP, D + LGR_OK, D + LGR_OW, F);
        for (j = 0; j < @NZ@; j++) G[k * @NZ@ + j] = st == 0 ? D[LGR_OW + j] : NAN;
        for (j = 0; j < @NU@; j++) UG[k * @NU@ + j] = U[j];
    }
}
"""

_CVODE = r"""
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunlinsol/sunlinsol_dense.h>

typedef struct { double *D; double *J; } lgr_data;

#if SUNDIALS_VERSION_MAJOR < 7
static void lgr_quiet(int code, const char *module, const char *function, char *msg,
                      void *data) {
    (void)code; (void)module; (void)function; (void)msg; (void)data;
}
#endif

/* CVODE's right-hand side: a status stops it (an unrecoverable failure) */
static int lgr_f(sunrealtype t, N_Vector y, N_Vector yd, void *ud) {
    double *D = ((lgr_data *)ud)->D;
    if (D[0] != 0.0) return -1;
    return lgr_eval(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yd), D) == 0 ? 0 : -1;
}

static int lgr_jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix Jm, void *ud,
                   N_Vector t1, N_Vector t2, N_Vector t3) {
    lgr_data *d = (lgr_data *)ud;
    double *D = d->D, *x = D + LGR_OX, *U = D + LGR_OU, *J = d->J;
    const double *z = N_VGetArrayPointer(y);
    int i, j, st;
    (void)fy; (void)t1; (void)t2; (void)t3;
    if (D[0] != 0.0) return -1;
    for (i = 0; i < LGR_M; i++) x[i] = z[i];
    st = lgr_u(t, U, D + LGR_OC);
    if (st == 0) st = lgm_jac(t, x, U, D + LGR_OP, D + LGR_OK, D + LGR_OW, J);
    if (st == 0) for (i = 0; i < LGR_N * LGR_N; i++) if (!lg_finite(J[i])) st = LG_NONFINITE;
    if (st != 0) {
        D[0] = (double)lgr_status(st);
        D[2] = t;
        return -1;
    }
    for (i = 0; i < LGR_M; i++)
        for (j = 0; j < LGR_M; j++) SM_ELEMENT_D(Jm, i, j) = J[i * LGR_N + j];
    return 0;
}

int lgr_segment(const double *z0, int nt, const double *times, double *D, double rtol,
                const double *atol, long mxstep, double *usol) {
    SUNContext ctx = NULL;
    N_Vector y = NULL, av = NULL;
    SUNMatrix A = NULL;
    SUNLinearSolver LS = NULL;
    void *mem = NULL;
    lgr_data d;
    double *J = (double *)malloc(sizeof(double) * (LGR_N * LGR_N > 0 ? LGR_N * LGR_N : 1));
    sunrealtype tr = times[0];
    long cnt;
    int i, k, flag = 0;
    d.D = D;
    d.J = J;
#if SUNDIALS_VERSION_MAJOR >= 7
    flag = SUNContext_Create(SUN_COMM_NULL, &ctx);
#else
    flag = SUNContext_Create(NULL, &ctx);
#endif
    if (flag != 0 || J == NULL) {
        free(J);
        if (ctx != NULL) SUNContext_Free(&ctx);
        return -100;
    }
#if SUNDIALS_VERSION_MAJOR >= 7
    SUNContext_ClearErrHandlers(ctx);
#endif
    y = N_VNew_Serial(LGR_M, ctx);
    av = N_VNew_Serial(LGR_M, ctx);
    mem = CVodeCreate(CV_BDF, ctx);
    if (y == NULL || av == NULL || mem == NULL) { flag = -100; goto done; }
    for (i = 0; i < LGR_M; i++) {
        NV_Ith_S(y, i) = z0[i];
        NV_Ith_S(av, i) = atol[i];
        usol[i] = z0[i];
    }
#if SUNDIALS_VERSION_MAJOR < 7
    CVodeSetErrHandlerFn(mem, lgr_quiet, NULL);
#endif
    flag = CVodeInit(mem, lgr_f, times[0], y);
    if (flag == 0) flag = CVodeSVtolerances(mem, rtol, av);
    if (flag == 0) flag = CVodeSetUserData(mem, &d);
    if (flag == 0) {
        A = SUNDenseMatrix(LGR_M, LGR_M, ctx);
        LS = SUNLinSol_Dense(y, A, ctx);
        flag = (A == NULL || LS == NULL) ? -100 : CVodeSetLinearSolver(mem, LS, A);
    }
    if (flag == 0 && D[LGR_OT + 6] == 0.0) flag = CVodeSetJacFn(mem, lgr_jac);
    if (flag == 0) flag = CVodeSetMaxNumSteps(mem, mxstep);
    if (flag == 0 && D[LGR_OT + 4] > 0.0) flag = CVodeSetMaxStep(mem, D[LGR_OT + 4]);
    if (flag == 0 && D[LGR_OT + 5] > 0.0) flag = CVodeSetInitStep(mem, D[LGR_OT + 5]);
    if (flag == 0) flag = CVodeSetStopTime(mem, times[nt - 1]);
    if (flag != 0) { flag = flag < 0 ? flag : -100; goto done; }
    for (k = 1; k < nt; k++) {
        flag = CVode(mem, times[k], y, &tr, CV_NORMAL);
        if (flag < 0) break;
        flag = 0;
        for (i = 0; i < LGR_M; i++) usol[k * LGR_M + i] = NV_Ith_S(y, i);
    }
    if (CVodeGetNumSteps(mem, &cnt) == 0) D[LGR_OT] += (double)cnt;
    if (CVodeGetNumRhsEvals(mem, &cnt) == 0) D[LGR_OT + 1] += (double)cnt;
    if (CVodeGetNumJacEvals(mem, &cnt) == 0) D[LGR_OT + 2] += (double)cnt;
    if (CVodeGetNumLinSolvSetups(mem, &cnt) == 0) D[LGR_OT + 3] += (double)cnt;
done:
    if (mem != NULL) CVodeFree(&mem);
    if (LS != NULL) SUNLinSolFree(LS);
    if (A != NULL) SUNMatDestroy(A);
    if (y != NULL) N_VDestroy(y);
    if (av != NULL) N_VDestroy(av);
    if (ctx != NULL) SUNContext_Free(&ctx);
    free(J);
    return flag;
}
"""


def kernel_text(model_c: str, inputs_c: str, ranges_c: str, layout: dict, *, nz: int,
                n_tail_at: int, cvode: bool) -> str:
    """The whole translation unit (see the module) for the offsets of ``layout``
    (:class:`lgraph.numerics.compiled.CompiledRun`'s) and the tail at ``n_tail_at``; with
    ``cvode``, the CVODE driver too (it includes SUNDIALS' headers)."""
    L = layout
    values = dict(N=L["n"], M=L["m"], OA=L["oa"], OX=L["ox"], OF=L["of"], OU=L["ou"],
                  OP=L["op"], OK=L["ok"], OC=L["oc"], OW=L["ow"], OT=n_tail_at, NZ=nz,
                  NU=L["nu"])
    text = _CORE + (_CVODE if cvode else "")
    for k, v in values.items():
        text = text.replace(f"@{k}@", str(int(v)))
    return "\n".join(["#define LG_API static", model_c, inputs_c, ranges_c, text])
