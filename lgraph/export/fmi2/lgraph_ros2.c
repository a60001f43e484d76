/* fmi2DoStep of a co-simulation FMU exported by lgraph: ROS2, included by lgraph_fmu2.c.

   ROS2 (J. G. Verwer, E. J. Spee, J. G. Blom, W. Hundsdorfer, "A second-order Rosenbrock
   method applied to photochemical dispersion problems", SIAM J. Sci. Comput. 20(4) (1999)
   1456-1480, Eq. (2.1)); the same scheme is in W. Hundsdorfer, J. G. Verwer, "Numerical
   Solution of Time-Dependent Advection-Diffusion-Reaction Equations", Springer 2003, IV.5:

       (I - g h J) k1 = f(t, y)
       (I - g h J) k2 = f(t + h, y + h k1) - 2 k1
       y_new = y + 3/2 h k1 + 1/2 h k2,        g = 1 + 1/sqrt(2)

   second order for any matrix J (a W-method) and L-stable. J is the model's analytic
   Jacobian (lgm_jac). The embedded first-order solution y + h k1 gives the error estimate
   e = h/2 (k1 + k2); a step is accepted when the RMS of e_i / (atol + rtol max(|y_i|,
   |y_new_i|)) is at most 1 (rtol: fmi2SetupExperiment's tolerance, default 1e-6; atol =
   1e-3 rtol in SI units, lgraph simulate's 1e-9 at its default 1e-6), and the next step is
   h * min(5, max(0.2, 0.9 / sqrt(err))). Inputs are held constant over a communication step.
   A right-hand side that fails (Newton of an algebraic block) rejects the step and retries
   with a quarter of it. */

#define LG_ROS2_GAMMA 1.7071067811865475244

static fmi2Status lg_do_step(Inst *m, double t0, double H) {
    const int n = NX;
    double *J = m->work, *A = J + n * n, *Wk = A + n * n, *f = Wk + n * (n + 1);
    double *k1 = f + n, *k2 = k1 + n, *yt = k2 + n, *yn = yt + n, *rhs = yn + n;
    double t = t0, t_end = t0 + H, h, rtol = m->rtol, atol = 1e-3 * m->rtol;
    int st, i, j, steps = 0;
    fmi2Status s;
    if (!m->cosim) return lg_bad(m, "fmi2DoStep: the instance is not a co-simulation one");
    if ((s = lg_prepare(m)) != fmi2OK) return s;
    m->t = t0;
    lg_changed(m);
    if (H == 0.0 || n == 0) { m->t = t_end; lg_changed(m); return fmi2OK; }
    h = m->h > 0.0 ? m->h : H;
    while (t < t_end) {
        double err = 0.0;
        if (++steps > 10000000) return lg_bad(m, "fmi2DoStep: more than 1e7 internal steps");
        if (t + h >= t_end || t + 1.01 * h >= t_end) h = t_end - t;
        if (h <= 1e-14 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) {
            char text[200];
            snprintf(text, sizeof text, "fmi2DoStep: the step size fell below %.3g at t = "
                     "%.17g (the right-hand side keeps failing there)", h, t);
            lg_logmsg(m, fmi2Discard, "logStatusDiscard", text);
            m->t = t;
            return fmi2Discard;
        }
        st = lgm_jac(t, m->x, m->u, m->P, m->K, m->W, J);
        if (st == 0) st = lgm_rhs(t, m->x, m->u, m->P, m->K, m->W, f);
        if (st) { m->t = t; lg_changed(m); return lg_report(m, st, "fmi2DoStep", t); }
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j)
                A[i * n + j] = (i == j ? 1.0 : 0.0) - LG_ROS2_GAMMA * h * J[i * n + j];
        lg_lsolve(n, A, f, Wk, k1);
        for (i = 0; i < n; ++i) yt[i] = m->x[i] + h * k1[i];
        st = lgm_rhs(t + h, yt, m->u, m->P, m->K, m->W, rhs);
        if (st == 0) {
            for (i = 0; i < n; ++i) rhs[i] -= 2.0 * k1[i];
            lg_lsolve(n, A, rhs, Wk, k2);
            for (i = 0; i < n; ++i) {
                double e = 0.5 * h * (k1[i] + k2[i]), sc;
                yn[i] = m->x[i] + 1.5 * h * k1[i] + 0.5 * h * k2[i];
                sc = atol + rtol * (fabs(m->x[i]) > fabs(yn[i]) ? fabs(m->x[i]) : fabs(yn[i]));
                err += (e / sc) * (e / sc);
            }
            err = sqrt(err / n);
        }
        if (st > 0 || !(err == err) || !(err < INFINITY)) { h *= 0.25; continue; }
        if (st) { m->t = t; lg_changed(m); return lg_report(m, st, "fmi2DoStep", t + h); }
        if (err <= 1.0) {
            memcpy(m->x, yn, (size_t)n * sizeof(double));
            t = (h == t_end - t) ? t_end : t + h;
        }
        {
            double fac = 0.9 / sqrt(err > 1e-10 ? err : 1e-10);
            h *= fac < 0.2 ? 0.2 : (fac > 5.0 ? 5.0 : fac);
            if (err <= 1.0) m->h = h;
        }
    }
    m->t = t_end;
    lg_changed(m);
    return fmi2OK;
}
