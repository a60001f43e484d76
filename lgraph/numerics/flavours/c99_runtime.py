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
""".replace("@RRES@", repr(RRES)).replace("@RTOL@", repr(RTOL)).replace("@MAXIT@", str(MAXIT))
