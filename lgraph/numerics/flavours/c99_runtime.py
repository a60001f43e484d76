"""The C99 text of the helpers that the C flavour's generated code calls (static functions,
no globals, no allocation): the checked math functions of :data:`lgraph.numerics.printer.CHECKED`
(a domain or range error sets the caller's flag ``*e`` instead of raising), the inlined
piecewise helpers of :data:`lgraph.numerics.printer.INLINE_AS_CALLS`, Python's ``min``/``max``
semantics, the closed-form start of two-root blocks (:func:`lgraph.numerics.roots.two_root`,
line by line) and the small dense solves of :func:`lgraph.numerics.jit._lsolve_jit` (the same
Gaussian elimination with partial pivoting, so both round alike).

Example
-------
>>> "static double lg_two_root(" in RUNTIME
True
"""

from __future__ import annotations

from lgraph.numerics.steps import MAXIT, RRES, RTOL

__all__ = ["RUNTIME"]

RUNTIME = r"""
#include <math.h>

#ifndef LG_API
#define LG_API
#endif

#define LG_RRES @RRES@
#define LG_RTOL @RTOL@
#define LG_MAXIT @MAXIT@

/* status of a generated function: 0 done, b + 1 block b did not converge, -1 a non-finite
   value, -2 a math domain or range error (the Python code would raise) */
#define LG_NONFINITE (-1)
#define LG_MATH (-2)

static int lg_finite(double x) { return x - x == 0.0; }

static double lg_div(int *e, double a, double b) {
    if (b == 0.0) { *e = 1; return NAN; }
    return a / b;
}

static double lg_ranged(int *e, double r, double x) {
    if ((r == INFINITY || r == -INFINITY) && lg_finite(x)) *e = 1;
    return r;
}

static double lg_sqrt(int *e, double x) {
    if (!(x >= 0.0)) { *e = 1; return NAN; }
    return sqrt(x);
}

static double lg_log(int *e, double x, double base) {
    if (!(x > 0.0) || base < 0.0 || base == 1.0) { *e = 1; return NAN; }
    if (base == 0.0) return log(x);
    return lg_div(e, log(x), log(base));
}

static double lg_exp(int *e, double x) { return lg_ranged(e, exp(x), x); }
static double lg_sinh(int *e, double x) { return lg_ranged(e, sinh(x), x); }
static double lg_cosh(int *e, double x) { return lg_ranged(e, cosh(x), x); }

static double lg_asin(int *e, double x) {
    if (!(-1.0 <= x && x <= 1.0)) { *e = 1; return NAN; }
    return asin(x);
}

static double lg_acos(int *e, double x) {
    if (!(-1.0 <= x && x <= 1.0)) { *e = 1; return NAN; }
    return acos(x);
}

static double lg_acosh(int *e, double x) {
    if (!(x >= 1.0)) { *e = 1; return NAN; }
    return acosh(x);
}

static double lg_atanh(int *e, double x) {
    if (!(-1.0 < x && x < 1.0)) { *e = 1; return NAN; }
    return atanh(x);
}

static double lg_floor(int *e, double x) {
    if (!lg_finite(x)) { *e = 1; return NAN; }
    return fabs(x) < 4.5e15 ? floor(x) : x;
}

static double lg_ceil(int *e, double x) {
    if (!lg_finite(x)) { *e = 1; return NAN; }
    return fabs(x) < 4.5e15 ? ceil(x) : x;
}

static double lg_pow(int *e, double b, double x) {
    double r;
    if (b == 0.0 && x < 0.0) { *e = 1; return NAN; }
    if (b < 0.0 && x != floor(x)) { *e = 1; return NAN; }
    r = pow(b, x);
    if ((r == INFINITY || r == -INFINITY) && lg_finite(b) && lg_finite(x)) *e = 1;
    return r;
}

/* Python's min(a, b) and max(a, b): the first unless the second is smaller (larger) */
static double lg_min2(double a, double b) { return b < a ? b : a; }
static double lg_max2(double a, double b) { return b > a ? b : a; }

static double lg_sign(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : 0.0); }
static double lg_heaviside(double x, double h0) { return x > 0.0 ? 1.0 : (x < 0.0 ? 0.0 : h0); }
static double lg_ssqrt(double a) { return a >= 0.0 ? sqrt(a) : -sqrt(-a); }
static double lg_ssq(double a) { return a * fabs(a); }

static double lg_rss_i(double a, double d, double c1, double c3, double c5) {
    if (a >= d) return sqrt(a);
    if (a <= -d) return -sqrt(-a);
    return a * (c1 + a * a * (c3 + c5 * a * a));
}

static double lg_rss_slope_i(double a, double d, double c0, double c2, double c4) {
    if (a >= d) return 0.5 / sqrt(a);
    if (a <= -d) return 0.5 / sqrt(-a);
    return c0 + a * a * (c2 + c4 * a * a);
}

/* lgraph.expressions.functions.reg_signed_sqrt(x, d) with a transition d known at run time */
static double lg_rss(int *e, double x, double d) {
    double a = fabs(x), s, s2;
    if (a >= d) return copysign(sqrt(a), x);
    s = lg_div(e, x, d);
    s2 = s * s;
    return lg_sqrt(e, d) * s * (45.0 + s2 * (-18.0 + 5.0 * s2)) * 0.03125;
}

static double lg_rss_slope(int *e, double x, double d) {
    double a = fabs(x), s2;
    if (a >= d) return 0.5 / sqrt(a);
    s2 = lg_div(e, x, d);
    s2 = s2 * s2;
    return lg_div(e, (45.0 + s2 * (-54.0 + 25.0 * s2)) * 0.03125, lg_sqrt(e, d));
}

/* lgraph.numerics.roots: the closed-form root of c0 + a1 phi(s1 z + b1) + a2 phi(s2 z + b2) */
static double lg_phi(double y) { return y >= 0.0 ? sqrt(y) : -sqrt(-y); }

static double lg_one_law(double c0, double a1, double s1, double b1, double a2, double s2,
                         double b2, double z_warm) {
    int on1 = a1 * s1 != 0.0, on2 = a2 * s2 != 0.0;
    double c, a, s, b, v, z;
    if (on1 == on2) return z_warm;
    c = c0 + (s1 == 0.0 ? a1 * lg_phi(b1) : 0.0) + (s2 == 0.0 ? a2 * lg_phi(b2) : 0.0);
    if (on1) { a = a1; s = s1; b = b1; } else { a = a2; s = s2; b = b2; }
    v = -c / a;
    z = (v * fabs(v) - b) / s;
    return lg_finite(z) ? z : z_warm;
}

/* 0: non-finite, 1: a kink is the root (*g1 = *g2 = it), 2: the signs (*g1, *g2) */
static int lg_kink_signs(double c0, double a1, double s1, double b1, double a2, double s2,
                         double b2, double m1, double *g1, double *g2) {
    double p1 = -b1 / s1, p2 = -b2 / s2;
    double r1 = c0 + a2 * lg_phi(s2 * p1 + b2);
    double r2 = c0 + a1 * lg_phi(s1 * p2 + b1);
    int up;
    if (!(isfinite(r1) && isfinite(r2))) return 0;
    if (r1 == 0.0) { *g1 = p1; *g2 = p1; return 1; }
    if (r2 == 0.0) { *g1 = p2; *g2 = p2; return 1; }
    up = m1 > 0.0;
    *g1 = copysign(1.0, s1) * (((r1 < 0.0) == up) ? 1.0 : -1.0);
    *g2 = copysign(1.0, s2) * (((r2 < 0.0) == up) ? 1.0 : -1.0);
    return 2;
}

static double lg_two_root(double c0, double a1, double s1, double b1, double a2, double s2,
                          double b2, double z_warm) {
    double m1 = a1 * s1, m2 = a2 * s2, g1, g2, k;
    int attempt, kind, j;
    if (!(m1 * m2 > 0.0)) return lg_one_law(c0, a1, s1, b1, a2, s2, b2, z_warm);
    g1 = s1 * z_warm + b1 >= 0.0 ? 1.0 : -1.0;
    g2 = s2 * z_warm + b2 >= 0.0 ? 1.0 : -1.0;
    k = s2 / s1;
    for (attempt = 0; attempt < 2; ++attempt) {
        double A1 = a1 * g1, A2 = a2 * g2;
        double qa = A1 * A1 - g1 * g2 * k * A2 * A2;
        double qb = 2.0 * c0 * A1;
        double qc = c0 * c0 - g2 * (b2 - k * b1) * A2 * A2;
        double d = qb * qb - 4.0 * qa * qc;
        if (d >= 0.0) {
            double q = qb >= 0.0 ? -0.5 * (qb + sqrt(d)) : -0.5 * (qb - sqrt(d));
            double ws[2];
            ws[0] = q != 0.0 ? qc / q : -1.0;
            ws[1] = qa != 0.0 ? q / qa : -1.0;
            for (j = 0; j < 2; ++j) {
                double w = ws[j];
                if (w >= 0.0 && -(c0 + A1 * w) / A2 >= 0.0) {
                    double z = (g1 * w * w - b1) / s1;
                    if (g1 * (s1 * z + b1) >= 0.0 && g2 * (s2 * z + b2) >= 0.0) return z;
                }
            }
        }
        if (attempt) break;
        kind = lg_kink_signs(c0, a1, s1, b1, a2, s2, b2, m1, &g1, &g2);
        if (kind == 0) return z_warm;
        if (kind == 1) return g1;
    }
    return z_warm;
}

/* a x = b for a small dense a (n x n, row-major), by Gaussian elimination with partial
   pivoting in the work array m (n x (n + 1)); a singular a gives NaN */
static void lg_lsolve(int n, const double *a, const double *b, double *m, double *x) {
    int i, j, k, p, w = n + 1;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) m[i * w + j] = a[i * n + j];
        m[i * w + n] = b[i];
    }
    for (k = 0; k < n; ++k) {
        p = k;
        for (i = k + 1; i < n; ++i)
            if (fabs(m[i * w + k]) > fabs(m[p * w + k])) p = i;
        if (m[p * w + k] == 0.0) {
            for (i = 0; i < n; ++i) x[i] = NAN;
            return;
        }
        if (p != k)
            for (j = 0; j < w; ++j) {
                double s = m[k * w + j];
                m[k * w + j] = m[p * w + j];
                m[p * w + j] = s;
            }
        for (i = k + 1; i < n; ++i) {
            double f = m[i * w + k] / m[k * w + k];
            for (j = k; j < w; ++j) m[i * w + j] -= f * m[k * w + j];
        }
    }
    for (i = n - 1; i >= 0; --i) {
        double acc = m[i * w + n];
        for (j = i + 1; j < n; ++j) acc -= m[i * w + j] * x[j];
        x[i] = acc / m[i * w + i];
    }
}

/* a X = mm (mm n x k, row-major) column by column; X row-major into x */
static void lg_lsolve_m(int n, int k, const double *a, const double *mm, double *m,
                        double *col, double *s, double *x) {
    int i, j;
    for (j = 0; j < k; ++j) {
        for (i = 0; i < n; ++i) col[i] = mm[i * k + j];
        lg_lsolve(n, a, col, m, s);
        for (i = 0; i < n; ++i) x[i * k + j] = s[i];
    }
}

/* ---- the fallback solvers of lgraph.numerics.blocks.BlockSolver, for a block whose Newton
   iteration failed: a scalar block is bracketed by doubling steps from its warm start and
   solved by Brent's method (scipy.optimize.brentq's algorithm, xtol 1e-300, rtol 4 eps, 500
   iterations); a larger block by Newton with a backtracking line search on the scaled
   residual norm (lgraph's last resort there, MINPACK hybr, is not in C: the block fails) */
typedef struct { double t; const double *x, *u, *P, *K, *zp; } lg_ctx;
/* residuals, their Jacobian (row-major) and their scales of a block at z into out */
typedef int (*lg_gfun)(const lg_ctx *c, const double *z, double *out);

static double lg_res1(lg_gfun g, const lg_ctx *c, double z, double *buf) {
    return g(c, &z, buf) ? NAN : buf[0];
}

static int lg_brent(lg_gfun g, const lg_ctx *c, double xa, double xb, double fpre, double fcur,
                    double *root, double *buf) {
    double xpre = xa, xcur = xb, xblk = 0.0, fblk = 0.0, spre = 0.0, scur = 0.0, sbis, delta;
    double stry, dpre, dblk;
    const double xtol = 1e-300, rtol = 4 * 2.220446049250313e-16;
    int i;
    if (fpre == 0.0) { *root = xpre; return 0; }
    if (fcur == 0.0) { *root = xcur; return 0; }
    for (i = 0; i < 500; ++i) {
        if (fpre != 0.0 && fcur != 0.0 && (signbit(fpre) != signbit(fcur))) {
            xblk = xpre;
            fblk = fpre;
            spre = scur = xcur - xpre;
        }
        if (fabs(fblk) < fabs(fcur)) {
            xpre = xcur; xcur = xblk; xblk = xpre;
            fpre = fcur; fcur = fblk; fblk = fpre;
        }
        delta = (xtol + rtol * fabs(xcur)) / 2;
        sbis = (xblk - xcur) / 2;
        if (fcur == 0.0 || fabs(sbis) < delta) { *root = xcur; return 0; }
        if (fabs(spre) > delta && fabs(fcur) < fabs(fpre)) {
            if (xpre == xblk) {
                stry = -fcur * (xcur - xpre) / (fcur - fpre);
            } else {
                dpre = (fpre - fcur) / (xpre - xcur);
                dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2 * fabs(stry) < lg_min2(fabs(spre), 3 * fabs(sbis) - delta)) {
                spre = scur;
                scur = stry;
            } else {
                spre = sbis;
                scur = sbis;
            }
        } else {
            spre = sbis;
            scur = sbis;
        }
        xpre = xcur;
        fpre = fcur;
        if (fabs(scur) > delta) xcur += scur;
        else xcur += (sbis > 0 ? delta : -delta);
        fcur = lg_res1(g, c, xcur, buf);
    }
    return 1;
}

/* the root of a scalar block into *z (0), or 1; z0: its warm start; buf: 3 doubles */
static int lg_fallback1(lg_gfun g, const lg_ctx *c, double z0, double *z, double *buf) {
    double r0, d0, h, dirs[2], a, fa, step, bz, fb;
    int k, it;
    if (!lg_finite(z0)) z0 = 0.0;
    r0 = lg_res1(g, c, z0, buf);
    if (r0 == 0.0) { *z = z0; return 0; }
    if (!lg_finite(r0)) {
        z0 = 0.0;
        r0 = lg_res1(g, c, z0, buf);
        if (!lg_finite(r0)) return 1;
    }
    d0 = g(c, &z0, buf) ? NAN : buf[1];
    if (lg_finite(d0) && d0 != 0.0) {
        h = fabs(r0 / d0);
        dirs[0] = -copysign(1.0, r0 / d0);
        dirs[1] = copysign(1.0, r0 / d0);
    } else {
        h = 0.0;
        dirs[0] = 1.0;
        dirs[1] = -1.0;
    }
    h = lg_max2(lg_max2(h, 1e-9 * fabs(z0)), 1e-300);
    for (k = 0; k < 2; ++k) {
        a = z0; fa = r0; step = h;
        for (it = 0; it < 2100; ++it) {
            bz = z0 + dirs[k] * step;
            fb = lg_res1(g, c, bz, buf);
            if (!lg_finite(fb)) break;
            if (fb == 0.0) { *z = bz; return 0; }
            if ((fa < 0.0) != (fb < 0.0))
                return a < bz ? lg_brent(g, c, a, bz, fa, fb, z, buf)
                              : lg_brent(g, c, bz, a, fb, fa, z, buf);
            a = bz; fa = fb;
            step *= 2.0;
            if (fabs(step) > 1e300) break;
        }
    }
    return 1;
}

static double lg_scaled_norm(int n, const double *r, const double *sc) {
    double m = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        double v = fabs(r[i]) / (fabs(sc[i]) + 1e-300);
        if (v > m || v != v) m = v;
    }
    return m;
}

/* the root of an n-unknown block into z (0), or 1; z0: its warm start; buf: at least
   3 n (n + 2) + 4 n doubles */
static int lg_fallbackn(lg_gfun g, const lg_ctx *c, int n, const double *z0, double *z,
                        double *buf) {
    int m = n + n * n + n, i, it, ok;
    double *got = buf, *tg = got + m, *step = tg + m, *trial = step + n, *work = trial + n;
    double norm, lam, rel;
    for (i = 0; i < n; ++i) z[i] = lg_finite(z0[i]) ? z0[i] : 0.0;
    ok = g(c, z, got) == 0;
    if (!ok) {
        for (i = 0; i < n; ++i) z[i] = 0.0;
        if (g(c, z, got) != 0) return 1;
    }
    for (it = 0; it < 100; ++it) {
        norm = lg_scaled_norm(n, got, got + n + n * n);
        if (norm <= 1e-13) return 0;
        lg_lsolve(n, got + n, got, work, step);
        if (!(fabs(step[0]) < INFINITY)) return 1;
        lam = 1.0;
        while (lam > 1e-10) {
            for (i = 0; i < n; ++i) trial[i] = z[i] - lam * step[i];
            if (g(c, trial, tg) == 0 && lg_scaled_norm(n, tg, tg + n + n * n) < norm) {
                for (i = 0; i < n; ++i) z[i] = trial[i];
                for (i = 0; i < m; ++i) got[i] = tg[i];
                break;
            }
            lam *= 0.5;
        }
        if (!(lam > 1e-10)) return 1;
        rel = 0.0;
        for (i = 0; i < n; ++i) rel = lg_max2(rel, fabs(step[i]) * lam / (fabs(z[i]) + 1e-300));
        if (rel < 1e-13) return 0;
    }
    return 1;
}
""".replace("@RRES@", repr(RRES)).replace("@RTOL@", repr(RTOL)).replace("@MAXIT@", str(MAXIT))
