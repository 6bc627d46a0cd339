/* symdae C stepper; see sd_stepper.h for the scheme and the data layout. */
#include "sd_stepper.h"

#include <math.h>
#include <string.h>

static inline double absmax(double a, double b) { double x = fabs(b); return x > a ? x : a; }

/* 2^-e with m 2^-e in [0.5, 1) (1 for m == 0 or not finite): exact scaling factors. */
static double pow2_scale(double m) {
    if (!(m > 0.0) || !isfinite(m)) return 1.0;
    int e;
    frexp(m, &e);
    return ldexp(1.0, -e);
}

/* Equilibrate the n x n column-major matrix a in place (rows, then columns, by powers of
 * two, as symdae.analysis.structure.equilibrate), then LU-factorise it with partial
 * pivoting. Index 1 is judged on the scaled matrix, so the units of the outputs do not
 * matter. Returns 0, or 1 if an entry is not finite or a pivot is below 1e-14 (the
 * scaled entries are below 1): a singular iteration matrix. */
static int lu_factor(int n, double* a, int* piv, double* rs, double* cs) {
    for (int i = 0; i < n; ++i) {
        double m = 0.0;
        for (int j = 0; j < n; ++j) {
            if (!isfinite(a[i + j * n])) return 1;
            m = absmax(m, a[i + j * n]);
        }
        rs[i] = pow2_scale(m);
    }
    for (int j = 0; j < n; ++j) {
        double m = 0.0;
        for (int i = 0; i < n; ++i) { a[i + j * n] *= rs[i]; m = absmax(m, a[i + j * n]); }
        cs[j] = pow2_scale(m);
        for (int i = 0; i < n; ++i) a[i + j * n] *= cs[j];
    }
    const double tiny = 1e-14;
    for (int k = 0; k < n; ++k) {
        int p = k;
        double best = fabs(a[k + k * n]);
        for (int i = k + 1; i < n; ++i) {
            double v = fabs(a[i + k * n]);
            if (v > best) { best = v; p = i; }
        }
        piv[k] = p;
        if (!(best > tiny)) return 1;
        if (p != k)
            for (int j = 0; j < n; ++j) { double tmp = a[k + j * n]; a[k + j * n] = a[p + j * n]; a[p + j * n] = tmp; }
        double inv = 1.0 / a[k + k * n];
        for (int i = k + 1; i < n; ++i) a[i + k * n] *= inv;
        for (int j = k + 1; j < n; ++j) {
            double akj = a[k + j * n];
            for (int i = k + 1; i < n; ++i) a[i + j * n] -= a[i + k * n] * akj;
        }
    }
    return 0;
}

/* Solve A x = b with the factors of lu_factor: (R A C) (C^-1 x) = R b. */
static void lu_solve(int n, const double* a, const int* piv, const double* rs, const double* cs, double* b) {
    for (int k = 0; k < n; ++k) b[k] *= rs[k];
    for (int k = 0; k < n; ++k) {
        int p = piv[k];
        if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; }
        for (int i = k + 1; i < n; ++i) b[i] -= a[i + k * n] * b[k];
    }
    for (int k = n - 1; k >= 0; --k) {
        b[k] /= a[k + k * n];
        for (int i = 0; i < k; ++i) b[i] -= a[i + k * n] * b[k];
    }
    for (int k = 0; k < n; ++k) b[k] *= cs[k];
}

static int call(sd_fn fn, sd_work* w, double t, const double* x, const double* y, double* r0, double* r1) {
    w->arg[0] = &t;
    w->arg[1] = x;
    w->arg[2] = y;
    w->res[0] = r0;
    if (r1) w->res[1] = r1;
    return fn(w->arg, w->res, w->iw, w->w, 0);
}

static int fail_at(sd_fail* fail, int kind, long step, double t, int is_output, int index, double value) {
    fail->kind = kind;
    fail->step = step;
    fail->time = t;
    fail->is_output = is_output;
    fail->index = index;
    fail->value = value;
    return kind;
}

/* An affine loop: one generated Newton step, exact for it. Returns 0 if it is not usable
 * (no such function, or a non-finite result: the LU path then reports the failure). */
static int affine_step(const sd_phase* ph, sd_work* w, double t, const double* x, double* y, sd_counts* cnt) {
    if (!ph->solve) return 0;
    call(ph->solve, w, t, x, y, w->gbuf, 0);
    for (int k = 0; k < ph->n; ++k)
        if (!isfinite(w->gbuf[k])) return 0;
    for (int k = 0; k < ph->n; ++k) y[ph->idx[k]] = w->gbuf[k];
    /* The same work counters as one simplified Newton iteration. */
    cnt->jac++;
    cnt->g++;
    cnt->newton++;
    return 1;
}

static int newton(const sd_phase* ph, const sd_coeffs* c, sd_work* w, double t, const double* x, double* y,
                  int refresh, long step, sd_counts* cnt, sd_fail* fail) {
    const int n = ph->n;
    if (ph->affine && affine_step(ph, w, t, x, y, cnt)) return SD_OK;
    const int* idx = ph->idx;
    double* g = w->gbuf;
    double* A = w->J;
    double* r = w->r;
    int worst = 0;
    for (int it = 0; it < c->newton_max; ++it) {
        if (it == 0 || refresh) {
            call(ph->jac, w, t, x, y, g, A);
            cnt->jac++;
            for (int k = 0; k < n * n; ++k) A[k] = -A[k];
            for (int k = 0; k < n; ++k) A[k + k * n] += 1.0;
            if (lu_factor(n, A, w->piv, w->rs, w->cs)) return fail_at(fail, SD_FAIL_SINGULAR, step, t, 1, idx[0], y[idx[0]]);
        } else {
            call(ph->eval, w, t, x, y, g, 0);
        }
        cnt->g++;
        cnt->newton++;
        for (int k = 0; k < n; ++k) r[k] = y[idx[k]] - g[k];
        lu_solve(n, A, w->piv, w->rs, w->cs, r);
        /* Converged when every component meets |dy_k| <= tol (1 + |y_k|). */
        double dmax = 0.0;
        for (int k = 0; k < n; ++k) {
            const double v = y[idx[k]] - r[k];
            y[idx[k]] = v;
            const double d = isfinite(v) ? fabs(r[k]) / (1.0 + fabs(v)) : INFINITY;  /* NaN counts as infinite */
            if (d > dmax) { dmax = d; worst = k; }
        }
        if (!isfinite(dmax)) break;
        if (ph->affine || dmax <= c->newton_tol) return SD_OK;
    }
    return fail_at(fail, SD_FAIL_NEWTON, step, t, 1, idx[worst], y[idx[worst]]);
}

int sd_solve_outputs(const sd_model* m, const sd_coeffs* c, sd_work* w, double t, const double* x,
                     double* y, int refresh, long step, sd_counts* cnt, sd_fail* fail) {
    for (int p = 0; p < m->nphase; ++p) {
        const sd_phase* ph = &m->phases[p];
        if (ph->loop) {
            int rc = newton(ph, c, w, t, x, y, refresh, step, cnt, fail);
            if (rc) return rc;
        } else {
            call(ph->eval, w, t, x, y, w->gbuf, 0);
            cnt->g++;
            for (int k = 0; k < ph->n; ++k) y[ph->idx[k]] = w->gbuf[k];
        }
    }
    return SD_OK;
}

/* out = E x + h sum_{j<i} A_ij N_j (stage i), or E_end x + h sum_j B_j N_j (i == ns).
 * All states are first combined with the scalar coefficients of the zero-S group
 * (contiguous, vectorisable); the dense blocks then overwrite their own states. */
static void combine(const sd_coeffs* c, const sd_work* w, int i, double* restrict out) {
    const int ns = c->ns;
    const double h = c->h;
    const int last = (i == ns);
    const int nj = last ? ns : i;
    for (int q = 0; q < SD_NX; ++q) out[q] = w->xn[q];
    for (int j = 0; j < nj; ++j) {
        const double a = h * (last ? c->bz[j] : c->az[i * ns + j]);
        if (a == 0.0) continue;
        const double* restrict Nj = w->N[j];
        for (int q = 0; q < SD_NX; ++q) out[q] += a * Nj[q];
    }
    const int* idx = c->blk_idx;
    long off2 = 0;
    for (int b = 0; b < c->nblk; ++b) {
        const int mb = c->blk_size[b];
        const long mm = (long)mb * mb;
        const double* E = c->blk_E + (ns + 1) * off2 + i * mm;
        for (int r = 0; r < mb; ++r) {
            double acc = 0.0;
            for (int s = 0; s < mb; ++s) acc += E[r * mb + s] * w->xn[idx[s]];
            double sum = 0.0;
            for (int j = 0; j < nj; ++j) {
                const double* M = last ? c->blk_B + ns * off2 + j * mm : c->blk_A + (long)ns * ns * off2 + (i * ns + j) * mm;
                for (int s = 0; s < mb; ++s) sum += M[r * mb + s] * w->N[j][idx[s]];
            }
            out[idx[r]] = acc + h * sum;
        }
        idx += mb;
        off2 += mm;
    }
}

/* N_i = f(t, X, Y) - S X (S is zero outside the dense blocks). */
static void stage_derivative(const sd_coeffs* c, sd_work* w, int i) {
    for (int k = 0; k < SD_NX; ++k) w->N[i][k] = w->fx[k];
    const int* idx = c->blk_idx;
    const double* S = c->blk_S;
    for (int b = 0; b < c->nblk; ++b) {
        const int mb = c->blk_size[b];
        for (int r = 0; r < mb; ++r) {
            double acc = 0.0;
            for (int s = 0; s < mb; ++s) acc += S[r * mb + s] * w->X[idx[s]];
            w->N[i][idx[r]] -= acc;
        }
        idx += mb;
        S += (long)mb * mb;
    }
}

int sd_step(const sd_model* m, const sd_coeffs* c, sd_work* w, double t, double* x, double* y,
            long step, sd_counts* cnt, sd_fail* fail) {
    const int ns = c->ns;
    const double h = c->h;
    memcpy(w->xn, x, sizeof(double) * SD_NX);
    memcpy(w->Y, y, sizeof(double) * (SD_NY ? SD_NY : 1));
    for (int i = 0; i < ns; ++i) {
        const double ti = t + c->c[i] * h;
        if (i == 0 && c->c[0] == 0.0) {
            memcpy(w->X, w->xn, sizeof(double) * SD_NX);
        } else {
            combine(c, w, i, w->X);
            int rc = sd_solve_outputs(m, c, w, ti, w->X, w->Y, 0, step, cnt, fail);
            if (rc) return rc;
        }
        call(m->f, w, ti, w->X, w->Y, w->fx, 0);
        cnt->f++;
        stage_derivative(c, w, i);
    }
    combine(c, w, ns, x);
    int worst = 0;
    double xmax = 0.0;
    for (int k = 0; k < SD_NX; ++k) {
        const double a = isfinite(x[k]) ? fabs(x[k]) : INFINITY;  /* NaN counts as infinite */
        if (a > xmax) { xmax = a; worst = k; }                      /* first of equals, like argmax */
    }
    if (!(xmax <= c->blowup)) return fail_at(fail, SD_FAIL_DIVERGED, step, t + h, 0, worst, x[worst]);
    memcpy(y, w->Y, sizeof(double) * (SD_NY ? SD_NY : 1));
    int rc = sd_solve_outputs(m, c, w, t + h, x, y, 0, step, cnt, fail);
    if (rc) return rc;
    int yworst = 0;
    double ymax = 0.0;
    for (int k = 0; k < SD_NY; ++k) {
        const double a = isfinite(y[k]) ? fabs(y[k]) : INFINITY;
        if (a > ymax) { ymax = a; yworst = k; }
    }
    if (!(ymax <= c->blowup_y)) return fail_at(fail, SD_FAIL_DIVERGED, step, t + h, 1, yworst, y[yworst]);
    return SD_OK;
}

int sd_run(const sd_model* m, const sd_coeffs* c, double t0, const double* x0, const double* y0,
           long nsteps, long every, double* t_out, double* x_out, double* y_out,
           sd_counts* cnt, sd_fail* fail, sd_progress progress) {
    sd_work w;
    double x[SD_NX], y[SD_NY + 1];
    memcpy(x, x0, sizeof(double) * SD_NX);
    if (SD_NY) memcpy(y, y0, sizeof(double) * SD_NY);
    long slot = 0;
    t_out[0] = t0;
    memcpy(x_out, x, sizeof(double) * SD_NX);
    if (SD_NY) memcpy(y_out, y, sizeof(double) * SD_NY);
    slot = 1;
    const long report = nsteps / 200 > 1 ? nsteps / 200 : 1;
    for (long n = 0; n < nsteps; ++n) {
        const double t = t0 + (double)n * c->h;
        int rc = sd_step(m, c, &w, t, x, y, n + 1, cnt, fail);
        if (rc) return rc;
        if ((n + 1) % every == 0 || n + 1 == nsteps) {
            t_out[slot] = t0 + (double)(n + 1) * c->h;
            memcpy(x_out + slot * SD_NX, x, sizeof(double) * SD_NX);
            if (SD_NY) memcpy(y_out + slot * SD_NY, y, sizeof(double) * SD_NY);
            ++slot;
        }
        if (progress && (n + 1) % report == 0) progress(n + 1, nsteps);
    }
    return SD_OK;
}
