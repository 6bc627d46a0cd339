/* symdae C stepper; see sd_stepper.h for the scheme, the integrator object and its memory. */
#include "sd_stepper.h"

#include <math.h>
#include <string.h>

/* The dimensions of SD_INTEGRATOR_ARRAYS at run time: of an sd_dims* d, or of the integrator it. */
#define SD_DIM_RUN(name) (d->name)
#define SD_DIM_RUN_IT(name) (it->dims.name)

static inline double absmax(double a, double b) { double x = fabs(b); return x > a ? x : a; }

/* a . b with four partial sums (independent chains the compiler can keep in SIMD lanes; a fixed
 * summation order, so results are reproducible). */
static inline double dot(int n, const double* restrict a, const double* restrict b) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int k = 0;
    for (; k + 3 < n; k += 4) {
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
    }
    for (; k < n; ++k) s0 += a[k] * b[k];
    return (s0 + s1) + (s2 + s3);
}

/* 2^-e with m 2^-e in [0.5, 1) (1 for m == 0 or not finite): exact scaling factors. */
static double pow2_scale(double m) {
    if (!(m > 0.0) || !isfinite(m)) return 1.0;
    int e;
    frexp(m, &e);
    return ldexp(1.0, -e);
}

static double max_abs(int n, const double* v) {
    double m = 0.0;
    for (int k = 0; k < n; ++k) m = fabs(v[k]) > m ? fabs(v[k]) : m;
    return m;
}

/* Equilibrate the n x n column-major matrix a in place (rows, then columns, by powers of
 * two, as symdae.structure.equilibrate), then LU-factorise it with partial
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
        /* LINPACK's convention (dgefa), which lu_solve and lu_solve_t follow: the interchange moves
         * the columns from k on; the multipliers of the earlier columns stay where they were computed. */
        if (p != k)
            for (int j = k; j < n; ++j) { double tmp = a[k + j * n]; a[k + j * n] = a[p + j * n]; a[p + j * n] = tmp; }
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

/* Solve A^T x = b with the factors of lu_factor: with B = R A C and P B = L U,
 * A^T = C^-1 B^T R^-1, so B^T (R^-1 x) = C b: U^T s = C b, L^T u = s, R^-1 x = P^T u. */
static void lu_solve_t(int n, const double* a, const int* piv, const double* rs, const double* cs, double* b) {
    for (int k = 0; k < n; ++k) b[k] *= cs[k];
    for (int k = 0; k < n; ++k) {
        for (int i = 0; i < k; ++i) b[k] -= a[i + k * n] * b[i];
        b[k] /= a[k + k * n];
    }
    for (int k = n - 1; k >= 0; --k) {
        for (int i = k + 1; i < n; ++i) b[k] -= a[i + k * n] * b[i];
        int p = piv[k];
        if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; }
    }
    for (int k = 0; k < n; ++k) b[k] *= rs[k];
}

/* ------------------------------------------------------------------ model calls */
/* The inputs at time t (sd_inputs: linear between rows, held outside; or the caller's fn),
 * into it->u. The row interval is the one holding it->piece_t if set (an adaptive step), else
 * t. The cursor makes the lookup O(1) for the nearby times of consecutive stages. */
static const double* input_values(sd_integrator* it, double t) {
    const int nu = it->model->nu;
    const sd_inputs* in = it->inputs;
    if (in && in->fn) {  /* one call per time: the stages evaluate f and g there */
        const double pc = it->piece_t;
        if (!(it->u_valid && it->u_t == t && (isnan(pc) ? isnan(it->u_piece) : it->u_piece == pc))) {
            in->fn(t, pc, it->u);
            it->u_valid = 1;
            it->u_t = t;
            it->u_piece = pc;
        }
        return it->u;
    }
    if (!in || in->n < 1) {
        for (int q = 0; q < nu; ++q) it->u[q] = 0.0;
        return it->u;
    }
    const long n = in->n;
    const double at = isnan(it->piece_t) ? t : it->piece_t;
    long k = (it->cursor >= 0 && it->cursor < n) ? it->cursor : 0;
    while (k > 0 && in->t[k] > at) --k;
    while (k + 1 < n && in->t[k + 1] <= at) ++k;
    it->cursor = k;
    const double* a = in->v + k * nu;
    if (k + 1 >= n || t <= in->t[k]) {
        for (int q = 0; q < nu; ++q) it->u[q] = a[q];
    } else {
        const double s = (t - in->t[k]) / (in->t[k + 1] - in->t[k]);
        for (int q = 0; q < nu; ++q) it->u[q] = a[q] + s * (a[q + nu] - a[q]);
    }
    return it->u;
}

/* The arguments (t, x, y, p, u) of every generated model function: the one place that lists
 * them (symdae.codegen.functions.ARGUMENTS). *t must outlive the call. */
static void set_args(sd_integrator* it, const double* t, const double* x, const double* y) {
    it->arg[0] = t;
    it->arg[1] = x;
    it->arg[2] = y;
    it->arg[3] = it->p;
    it->arg[4] = input_values(it, *t);
}

static int call(sd_integrator* it, sd_fn fn, double t, const double* x, const double* y, double* r0, double* r1) {
    set_args(it, &t, x, y);
    it->res[0] = r0;
    if (r1) it->res[1] = r1;
    return fn(it->arg, it->res, it->iw, it->w, 0);
}

static int fail_at(sd_integrator* it, int kind, long step, double t, int is_output, int index, double value) {
    sd_fail* fail = &it->report.fail;
    fail->kind = kind;
    fail->step = step;
    fail->time = t;
    fail->is_output = is_output;
    fail->index = index;
    fail->value = value;
    return kind;
}

/* Index of the first non-finite v[k] (k < n), or -1. The sum of v_k - v_k is 0 for finite
 * values and NaN otherwise: one vectorisable pass, the search only when something is wrong. */
static int first_nonfinite(int n, const double* v) {
    double s = 0.0;
    for (int k = 0; k < n; ++k) s += v[k] - v[k];
    if (s == 0.0) return -1;
    for (int k = 0; k < n; ++k)
        if (!isfinite(v[k])) return k;
    return -1;
}

/* SD_FAIL_NONFINITE at output idx[k] for the first non-finite g[k] (k < n), else SD_OK. */
static int nonfinite_output(sd_integrator* it, int n, const double* g, const int* idx, long step, double t) {
    const int k = first_nonfinite(n, g);
    return k < 0 ? SD_OK : fail_at(it, SD_FAIL_NONFINITE, step, t, 1, idx[k], g[k]);
}

/* ------------------------------------------------------------------ outputs */
/* An affine loop: one generated Newton step, exact for it. Returns 0 if it is not usable
 * (no such function, or a non-finite result: the LU path then reports the failure). */
static int affine_step(sd_integrator* it, const sd_phase* ph, double t, const double* x, double* y) {
    if (!ph->solve) return 0;
    call(it, ph->solve, t, x, y, it->gbuf, 0);
    for (int k = 0; k < ph->n; ++k)
        if (!isfinite(it->gbuf[k])) return 0;
    for (int k = 0; k < ph->n; ++k) y[ph->idx[k]] = it->gbuf[k];
    /* The same work counters as one simplified Newton iteration. */
    sd_counts* cnt = &it->report.counts;
    cnt->jac++;
    cnt->g++;
    cnt->newton++;
    return 1;
}

/* Newton's iteration on one loop: the Jacobian once (simplified) or every iteration (`full`),
 * stopping when every |dy_k| <= tol (1 + |y_k|), at most `max_iter` iterations. */
static int newton(sd_integrator* it, const sd_phase* ph, double t, const double* x, double* y, int full, double tol,
                  int max_iter, long step) {
    const int n = ph->n;
    if (ph->affine && affine_step(it, ph, t, x, y)) return SD_OK;
    sd_counts* cnt = &it->report.counts;
    const int* idx = ph->idx;
    double* g = it->gbuf;
    double* A = it->J;
    double* r = it->r;
    int worst = 0;
    for (int iter = 0; iter < max_iter; ++iter) {
        if (iter == 0 || full) {
            call(it, ph->jac, t, x, y, g, A);
            cnt->jac++;
            /* A non-finite dg/dy entry (column-major A: row i is output idx[i]): its output's equation,
             * the first such row and its first such entry. */
            if (first_nonfinite(n * n, A) >= 0)
                for (int i = 0; i < n; ++i)
                    for (int j = 0; j < n; ++j)
                        if (!isfinite(A[i + j * n])) return fail_at(it, SD_FAIL_NONFINITE, step, t, 1, idx[i], A[i + j * n]);
            for (int k = 0; k < n * n; ++k) A[k] = -A[k];
            for (int k = 0; k < n; ++k) A[k + k * n] += 1.0;
            if (lu_factor(n, A, it->piv, it->rs, it->cs)) return fail_at(it, SD_FAIL_SINGULAR, step, t, 1, idx[0], y[idx[0]]);
        } else {
            call(it, ph->eval, t, x, y, g, 0);
        }
        cnt->g++;
        cnt->newton++;
        int rc = nonfinite_output(it, n, g, idx, step, t);
        if (rc) return rc;
        for (int k = 0; k < n; ++k) r[k] = y[idx[k]] - g[k];
        lu_solve(n, A, it->piv, it->rs, it->cs, r);
        /* Converged when every component meets |dy_k| <= tol (1 + |y_k|). */
        double dmax = 0.0;
        for (int k = 0; k < n; ++k) {
            const double v = y[idx[k]] - r[k];
            y[idx[k]] = v;
            const double d = isfinite(v) ? fabs(r[k]) / (1.0 + fabs(v)) : INFINITY;  /* NaN counts as infinite */
            if (d > dmax) { dmax = d; worst = k; }
        }
        if (!isfinite(dmax)) break;
        if (ph->affine || dmax <= tol) return SD_OK;
    }
    return fail_at(it, SD_FAIL_NEWTON, step, t, 1, idx[worst], y[idx[worst]]);
}

/* Solve y = g(t, x, y) phase by phase: direct phases evaluated, loops by Newton's iteration,
 * simplified with the stage options, or (`full`) with the Jacobian refreshed every iteration
 * and the options of the consistent outputs. Returns SD_OK or SD_FAIL_*. */
static int solve_outputs(sd_integrator* it, double t, const double* x, double* y, int full, long step) {
    const sd_model* m = it->model;
    const double tol = full ? it->opt.init_tol : it->opt.newton_tol;
    const int max_iter = full ? it->opt.init_max : it->opt.newton_max;
    for (int p = 0; p < m->nphase; ++p) {
        const sd_phase* ph = &m->phases[p];
        if (ph->loop) {
            int rc = newton(it, ph, t, x, y, full, tol, max_iter, step);
            if (rc) return rc;
        } else {
            call(it, ph->eval, t, x, y, it->gbuf, 0);
            it->report.counts.g++;
            int rc = nonfinite_output(it, ph->n, it->gbuf, ph->idx, step, t);
            if (rc) return rc;
            for (int k = 0; k < ph->n; ++k) y[ph->idx[k]] = it->gbuf[k];
        }
    }
    return SD_OK;
}

/* ------------------------------------------------------------------ state-following splits */
/* The partial Jacobians f_x, f_y, g_x, g_y (column-major) at (t, x, y), and the
 * equilibrated LU of every loop's I - g_LL (in tr_lu, one block after another). */
static int partials(sd_integrator* it, double t, const double* x, const double* y) {
    const sd_model* m = it->model;
    const int ny = m->ny;
    set_args(it, &t, x, y);
    it->res[0] = it->tr_fx;
    it->res[1] = it->tr_fy;
    it->res[2] = it->tr_gx;
    it->res[3] = it->tr_gy;
    if (m->jacobians(it->arg, it->res, it->iw, it->w, 0)) return 1;
    long off = 0;
    int poff = 0;
    for (int p = 0; p < m->nphase; ++p) {
        const sd_phase* ph = &m->phases[p];
        if (!ph->loop) continue;
        const int n = ph->n;
        double* A = it->tr_lu + off;
        for (int a = 0; a < n; ++a)
            for (int b = 0; b < n; ++b) A[a + b * n] = (a == b) - it->tr_gy[ph->idx[a] + ph->idx[b] * ny];
        if (lu_factor(n, A, it->tr_piv + poff, it->tr_rs + poff, it->tr_cs + poff)) return 1;
        off += (long)n * n;
        poff += n;
    }
    return 0;
}

/* Z = (I - g_y)^-1 Q for the r columns of Q (ny x r, column-major), block by block over
 * the output phases in order (I - g_y is block lower triangular; direct phases have
 * identity blocks): Z_B = (I - g_BB)^-1 (Q_B + sum_{C < B} g_BC Z_C). */
static void output_solve(const sd_integrator* it, int r, const double* Q, double* Z, double* tmp) {
    const sd_model* m = it->model;
    const int ny = m->ny;
    for (int k = 0; k < ny * r; ++k) Z[k] = 0.0;
    long off = 0;
    int poff = 0;
    for (int p = 0; p < m->nphase; ++p) {
        const sd_phase* ph = &m->phases[p];
        const int n = ph->n;
        for (int c = 0; c < r; ++c) {
            for (int a = 0; a < n; ++a) {
                const int i = ph->idx[a];
                double acc = Q[i + c * ny];
                for (int k = 0; k < ny; ++k) acc += it->tr_gy[i + k * ny] * Z[k + c * ny];
                tmp[a] = acc;
            }
            if (ph->loop) lu_solve(n, it->tr_lu + off, it->tr_piv + poff, it->tr_rs + poff, it->tr_cs + poff, tmp);
            for (int a = 0; a < n; ++a) Z[ph->idx[a] + c * ny] = tmp[a];
        }
        if (ph->loop) { off += (long)n * n; poff += n; }
    }
}

/* Z = (I - g_y)^-T Q: the same blocks in reverse order, transposed:
 * Z_B = (I - g_BB)^-T (Q_B + sum_{C > B} g_CB^T Z_C). */
static void output_solve_t(const sd_integrator* it, int r, const double* Q, double* Z, double* tmp) {
    const sd_model* m = it->model;
    const int ny = m->ny;
    for (int k = 0; k < ny * r; ++k) Z[k] = 0.0;
    long off = 0;
    int poff = 0;
    for (int p = 0; p < m->nphase; ++p)
        if (m->phases[p].loop) { off += (long)m->phases[p].n * m->phases[p].n; poff += m->phases[p].n; }
    for (int p = m->nphase - 1; p >= 0; --p) {
        const sd_phase* ph = &m->phases[p];
        const int n = ph->n;
        if (ph->loop) { off -= (long)n * n; poff -= n; }
        for (int c = 0; c < r; ++c) {
            for (int a = 0; a < n; ++a) {
                const int i = ph->idx[a];
                double acc = Q[i + c * ny];
                for (int k = 0; k < ny; ++k) acc += it->tr_gy[k + i * ny] * Z[k + c * ny];
                tmp[a] = acc;
            }
            if (ph->loop) lu_solve_t(n, it->tr_lu + off, it->tr_piv + poff, it->tr_rs + poff, it->tr_cs + poff, tmp);
            for (int a = 0; a < n; ++a) Z[ph->idx[a] + c * ny] = tmp[a];
        }
    }
}

/* J = f_x + f_y dG/dx (row-major) from the partials, dG/dx = (I - g_y)^-1 g_x column by
 * column (symdae.structure.output_sensitivity). */
static void dense_jacobian(sd_integrator* it) {
    const int nx = it->model->nx, ny = it->model->ny;
    double* D = it->tr_dG; /* column-major ny x nx */
    output_solve(it, nx, it->tr_gx, D, it->tr_work);
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < nx; ++j) {
            double acc = it->tr_fx[i + j * nx];
            for (int k = 0; k < ny; ++k) acc += it->tr_fy[i + k * nx] * D[k + j * ny];
            it->tr_J[i * nx + j] = acc;
        }
}

/* J U for the r columns of U (row-major nx x r), from the partials without forming J:
 * J U = f_x U + f_y (I - g_y)^-1 g_x U. */
static void jacobian_product(sd_integrator* it, int r, const double* U, double* out) {
    const int nx = it->model->nx, ny = it->model->ny;
    double* Q = it->tr_work;            /* ny x r, column-major */
    double* Z = Q + ny * r + 1;         /* ny x r */
    double* tmp = Z + ny * r + 1;       /* ny */
    for (int c = 0; c < r; ++c)
        for (int i = 0; i < ny; ++i) {
            double acc = 0.0;
            for (int j = 0; j < nx; ++j) acc += it->tr_gx[i + j * ny] * U[j * r + c];
            Q[i + c * ny] = acc;
        }
    output_solve(it, r, Q, Z, tmp);
    for (int i = 0; i < nx; ++i)
        for (int c = 0; c < r; ++c) {
            double acc = 0.0;
            for (int j = 0; j < nx; ++j) acc += it->tr_fx[i + j * nx] * U[j * r + c];
            for (int k = 0; k < ny; ++k) acc += it->tr_fy[i + k * nx] * Z[k + c * ny];
            out[i * r + c] = acc;
        }
}

/* J^T U for the r columns of U: J^T U = f_x^T U + g_x^T (I - g_y)^-T f_y^T U. */
static void jacobian_product_t(sd_integrator* it, int r, const double* U, double* out) {
    const int nx = it->model->nx, ny = it->model->ny;
    double* Q = it->tr_work;
    double* Z = Q + ny * r + 1;
    double* tmp = Z + ny * r + 1;
    for (int c = 0; c < r; ++c)
        for (int k = 0; k < ny; ++k) {
            double acc = 0.0;
            for (int i = 0; i < nx; ++i) acc += it->tr_fy[i + k * nx] * U[i * r + c];
            Q[k + c * ny] = acc;
        }
    output_solve_t(it, r, Q, Z, tmp);
    for (int j = 0; j < nx; ++j)
        for (int c = 0; c < r; ++c) {
            double acc = 0.0;
            for (int i = 0; i < nx; ++i) acc += it->tr_fx[i + j * nx] * U[i * r + c];
            for (int k = 0; k < ny; ++k) acc += it->tr_gx[k + j * ny] * Z[k + c * ny];
            out[j * r + c] = acc;
        }
}

/* Orthonormalise the r columns of the row-major n x r matrix Q (modified Gram-Schmidt),
 * Q_in = Q_out R with R (r x r, row-major, upper triangular) stored if R is not NULL.
 * Returns 1 if a column vanishes. */
static int orthonormalise(int n, int r, double* Q, double* R) {
    for (int a = 0; a < r; ++a) {
        for (int b = 0; b < a; ++b) {
            double d = 0.0;
            for (int i = 0; i < n; ++i) d += Q[i * r + a] * Q[i * r + b];
            for (int i = 0; i < n; ++i) Q[i * r + a] -= d * Q[i * r + b];
            if (R) { R[b * r + a] = d; R[a * r + b] = 0.0; }
        }
        double nrm = 0.0;
        for (int i = 0; i < n; ++i) nrm += Q[i * r + a] * Q[i * r + a];
        nrm = sqrt(nrm);
        if (!(nrm > 0.0) || !isfinite(nrm)) return 1;
        for (int i = 0; i < n; ++i) Q[i * r + a] /= nrm;
        if (R) R[a * r + a] = nrm;
    }
    return 0;
}

/* P = B Vb (transpose: B^T Wb) for the balanced B = D^-1 J D, by Jacobian products. */
static void balanced_product(sd_integrator* it, int transpose, const double* Q, double* P) {
    const int n = it->model->nx, r = it->split->rank;
    const double* d = it->tr_d;
    double* U = it->tr_U;
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < r; ++c) U[i * r + c] = (transpose ? 1.0 / d[i] : d[i]) * Q[i * r + c];
    if (transpose) jacobian_product_t(it, r, U, P);
    else jacobian_product(it, r, U, P);
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < r; ++c) P[i * r + c] *= transpose ? d[i] : 1.0 / d[i];
}

/* The dominant rank-r part S = V L Wt^T of J (see sd_split): `iterations` steps of
 * subspace iteration on the balanced B (Vb <- orth(B Vb), Wb <- orth(B^T Wb)) from the
 * previous update's bases, only products of J with r vectors (never J itself). The last
 * step also gives the Rayleigh quotient of the new basis without another product: with
 * B Vb_old = Vb_new R (the QR of the product) and span(Vb_old) invariant,
 * Vb_new^T B Vb_new = R (Vb_old^T B Vb_old) R^-1. */
static int update_dominant(sd_integrator* it, int iterations) {
    const int n = it->model->nx, r = it->split->rank;
    double* PV = it->tr_PV;
    double* PW = it->tr_PW;
    double L0[SD_RANK_MAX * SD_RANK_MAX], R[SD_RANK_MAX * SD_RANK_MAX];
    for (int iter = 0; iter < iterations; ++iter) {
        balanced_product(it, 0, it->tr_Vb, PV);
        balanced_product(it, 1, it->tr_Wb, PW);
        if (iter + 1 == iterations)
            for (int a = 0; a < r; ++a)
                for (int b = 0; b < r; ++b) {
                    double l = 0.0;
                    for (int i = 0; i < n; ++i) l += it->tr_Vb[i * r + a] * PV[i * r + b];
                    L0[a * r + b] = l;
                }
        memcpy(it->tr_Vb, PV, sizeof(double) * n * r);
        memcpy(it->tr_Wb, PW, sizeof(double) * n * r);
        if (orthonormalise(n, r, it->tr_Vb, R) || orthonormalise(n, r, it->tr_Wb, 0)) return 1;
    }
    /* L = R L0 R^-1 (R upper triangular); closed forms for r <= 2. */
    double* L = it->tr_L;
    if (r == 1) {
        L[0] = L0[0];
    } else if (r > 2) {
        /* T = R L0, then each row l of L solves l R = t (forward substitution with R^T). */
        for (int a = 0; a < r; ++a)
            for (int b = 0; b < r; ++b) {
                double acc = 0.0;
                for (int k = a; k < r; ++k) acc += R[a * r + k] * L0[k * r + b];
                L[a * r + b] = acc;
            }
        for (int a = 0; a < r; ++a)
            for (int b = 0; b < r; ++b) {
                double acc = L[a * r + b];
                for (int k = 0; k < b; ++k) acc -= L[a * r + k] * R[k * r + b];
                L[a * r + b] = acc / R[b * r + b];
            }
    } else {
        const double i00 = 1.0 / R[0], i11 = 1.0 / R[3], i01 = -R[1] * i00 * i11;
        const double Ri[4] = {i00, i01, 0.0, i11};
        double T[4];
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) T[a * 2 + b] = R[a * 2] * L0[b] + R[a * 2 + 1] * L0[2 + b];
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) L[a * 2 + b] = T[a * 2] * Ri[b] + T[a * 2 + 1] * Ri[2 + b];
    }
    /* M = Wb^T Vb; V = D Vb and Wt = D^-1 Wb M^-T, so that Wt^T V = M^-1 Wb^T Vb = I. */
    double M[SD_RANK_MAX * SD_RANK_MAX], Mi[SD_RANK_MAX * SD_RANK_MAX];
    for (int a = 0; a < r; ++a)
        for (int b = 0; b < r; ++b) {
            double mm = 0.0;
            for (int i = 0; i < n; ++i) mm += it->tr_Wb[i * r + a] * it->tr_Vb[i * r + b];
            M[a * r + b] = mm;
        }
    if (r > 2) {
        /* Each row of Wt is D^-1 (M^-1 Wb_i^T)^T: an LU of M (column-major), one solve per row. */
        double Mc[SD_RANK_MAX * SD_RANK_MAX], rs[SD_RANK_MAX], cs[SD_RANK_MAX], z[SD_RANK_MAX];
        int piv[SD_RANK_MAX];
        for (int a = 0; a < r; ++a)
            for (int b = 0; b < r; ++b) Mc[a + b * r] = M[a * r + b];
        if (lu_factor(r, Mc, piv, rs, cs)) return 1;
        for (int i = 0; i < n; ++i) {
            for (int a = 0; a < r; ++a) z[a] = it->tr_Wb[i * r + a];
            lu_solve(r, Mc, piv, rs, cs, z);
            for (int a = 0; a < r; ++a) {
                it->tr_Wt[i * r + a] = z[a] / it->tr_d[i];
                it->tr_V[i * r + a] = it->tr_d[i] * it->tr_Vb[i * r + a];
            }
        }
        return 0;
    }
    if (r == 1) {
        if (!(fabs(M[0]) > 1e-12)) return 1;
        Mi[0] = 1.0 / M[0];
    } else {
        const double det = M[0] * M[3] - M[1] * M[2];
        if (!(fabs(det) > 1e-12)) return 1;
        Mi[0] = M[3] / det; Mi[1] = -M[1] / det; Mi[2] = -M[2] / det; Mi[3] = M[0] / det;
    }
    for (int i = 0; i < n; ++i)
        for (int a = 0; a < r; ++a) {
            double acc = 0.0;
            for (int b = 0; b < r; ++b) acc += it->tr_Wb[i * r + b] * Mi[a * r + b]; /* (M^-T)_{ba} = Mi_{ab} */
            it->tr_Wt[i * r + a] = acc / it->tr_d[i];
            it->tr_V[i * r + a] = it->tr_d[i] * it->tr_Vb[i * r + a];
        }
    return 0;
}

/* The coefficients of the current S for the step h: the r x r cores of a dominant split
 * (sd_phi_coeffs_lowrank of hL) or the dense matrices of a relinearised one (with the error
 * weights D_i after the B_i when the tableau has them). */
static int split_coefficients(sd_integrator* it, double h) {
    const sd_tableau* tab = it->method->tab;
    const int nx = it->model->nx;
    it->h_coef = h;
    if (it->split->kind == SD_SPLIT_DOMINANT) {
        const int r = it->split->rank;
        for (int k = 0; k < r * r; ++k) it->tr_hL[k] = h * it->tr_L[k];
        return sd_phi_coeffs_lowrank(tab, r, it->tr_hL, it->tr_sigma, it->tr_D, it->tr_work) != SD_PHI_OK;
    }
    for (int k = 0; k < nx * nx; ++k) it->tr_hS[k] = h * it->tr_S[k];
    const int ns = tab->ns;
    const long nn = (long)nx * nx;
    double* E = it->tr_coef + SD_TAB_E(ns, 0) * nn;
    double* A = it->tr_coef + SD_TAB_A(ns, 0, 0) * nn;
    double* B = it->tr_coef + SD_TAB_B(ns, 0) * nn;
    return sd_phi_coeffs_dense(tab, nx, it->tr_hS, E, A, B, it->tr_work) != SD_PHI_OK;
}

/* S at (t, x, y) (the dominant part or the whole reduced Jacobian) and its coefficients for h. */
static int update_split(sd_integrator* it, double h, double t, const double* x, const double* y) {
    const int nx = it->model->nx;
    if (partials(it, t, x, y)) return 1;
    it->updates++;
    if (it->split->kind == SD_SPLIT_DOMINANT) {
        if (update_dominant(it, it->split->iterations)) return 1;
    } else {
        dense_jacobian(it);
        for (int k = 0; k < nx * nx; ++k)
            if (!isfinite(it->tr_J[k])) return 1;
        memcpy(it->tr_S, it->tr_J, sizeof(double) * nx * nx);
    }
    return split_coefficients(it, h);
}

/* The start of a run: the bases of a dominant split from the split's initial ones. */
static void start_tracking(sd_integrator* it) {
    const sd_split* s = it->split;
    const int nx = it->model->nx;
    it->since = 0;
    it->steps_h = 0.0;
    it->updates = 0;
    it->h_coef = 0.0;
    if (s->kind == SD_SPLIT_CONSTANT) return;
    for (int k = 0; k < nx; ++k) it->tr_ident[k] = k;
    if (s->kind == SD_SPLIT_DOMINANT) {
        memcpy(it->tr_d, s->scale, sizeof(double) * nx);
        memcpy(it->tr_Vb, s->V0, sizeof(double) * nx * s->rank);
        memcpy(it->tr_Wb, s->W0, sizeof(double) * nx * s->rank);
    }
}

/* ------------------------------------------------------------------ coefficient sets */
/* The set for the step h into `set`: per dense block its nentry matrices of h S_b (entry order
 * of sd_phi.h), then per modal block its entries coef[e*m + k] (sd_modal): on a pair the
 * (alpha, gamma) of F = alpha I + gamma B for F = phi-entry(h B) (Cayley-Hamilton: gamma from
 * the larger off-diagonal of B, alpha = F00 - gamma B00), on a single mode phi-entry(h lam_k). */
static int compute_set(sd_integrator* it, double h, double* set) {
    const sd_split* s = it->split;
    const sd_tableau* tab = it->method->tab;
    const int ns = tab->ns;
    const long nentry = it->dims.nentry;
    double* out = set;
    long off2 = 0;
    for (int b = 0; b < s->nblk; ++b) {
        const int mb = s->blk_size[b];
        const long mm = (long)mb * mb;
        double* hS = it->scratch;
        double* work = hS + mm;
        for (long k = 0; k < mm; ++k) hS[k] = h * s->blk_S[off2 + k];
        if (sd_phi_coeffs_dense(tab, mb, hS, out + SD_TAB_E(ns, 0) * mm, out + SD_TAB_A(ns, 0, 0) * mm,
                                out + SD_TAB_B(ns, 0) * mm, work) != SD_PHI_OK)
            return SD_FAIL_SPLIT;
        out += nentry * mm;
        off2 += mm;
    }
    const sd_modal* md = s->modal;
    if (!md) return SD_OK;
    double* ent = it->scratch;
    double* hB = ent + 4 * nentry;
    double* work = hB + 4;
    const double* B = md->pair;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        const int m = md->size[b], np = md->npair[b];
        for (int j = 0; j < np; ++j, B += 4) {
            for (int q = 0; q < 4; ++q) hB[q] = h * B[q];
            if (sd_phi_coeffs_dense(tab, 2, hB, ent, ent + 4 * (ns + 1), ent + 4 * (ns + 1 + ns * ns), work) != SD_PHI_OK)
                return SD_FAIL_SPLIT;
            const int upper = fabs(B[1]) >= fabs(B[2]);
            for (long e = 0; e < nentry; ++e) {
                const double* F = ent + 4 * e;
                const double gamma = upper ? F[1] / B[1] : F[2] / B[2];
                out[e * m + 2 * j] = F[0] - gamma * B[0];
                out[e * m + 2 * j + 1] = gamma;
            }
        }
        for (int k = 2 * np; k < m; ++k) {
            const double hl = h * md->lam[o + k];
            if (!isfinite(hl) || sd_phi_coeffs_dense(tab, 1, &hl, ent, ent + ns + 1, ent + ns + 1 + ns * ns, work) != SD_PHI_OK)
                return SD_FAIL_SPLIT;
            for (long e = 0; e < nentry; ++e) out[e * m + k] = ent[e];
        }
        out += nentry * m;
        o += m;
    }
    return SD_OK;
}

/* The slot to (re)use for h: the one holding h, else the least recently used. */
static int slot_for(const sd_integrator* it, double h, int* hit) {
    const int nslot = (int)it->dims.nslot;
    for (int k = 0; k < nslot; ++k)
        if (it->slot_used[k] && it->slot_h[k] == h) { *hit = 1; return k; }
    int slot = 0;
    for (int k = 1; k < nslot; ++k)
        if (it->slot_used[k] < it->slot_used[slot]) slot = k;
    *hit = 0;
    return slot;
}

static void use_slot(sd_integrator* it, int slot, double h) {
    const double* set = it->sets + slot * SD_SET_DOUBLES(SD_DIM_RUN_IT);
    it->slot_h[slot] = h;
    it->slot_used[slot] = ++it->clock;
    it->h = h;
    it->set = set;
    it->set_modal = set + it->dims.nentry * it->dims.blk_nn;
}

int sd_coefficients(sd_integrator* it, double h) {
    if (it->split->nblk == 0 && !it->split->modal) {
        it->h = h;
        return SD_OK;
    }
    int hit;
    const int slot = slot_for(it, h, &hit);
    if (!hit) {
        it->slot_used[slot] = 0;
        if (compute_set(it, h, it->sets + slot * SD_SET_DOUBLES(SD_DIM_RUN_IT)))
            return fail_at(it, SD_FAIL_SPLIT, it->report.stats.accepted + 1, it->t, 0, 0, it->x[0]);
        it->report.stats.coeff_sets++;
    }
    use_slot(it, slot, h);
    return SD_OK;
}

void sd_set_coefficients(sd_integrator* it, double h, const double* set) {
    int hit;
    const int slot = slot_for(it, h, &hit);
    memcpy(it->sets + slot * SD_SET_DOUBLES(SD_DIM_RUN_IT), set, sizeof(double) * it->dims.nentry * it->dims.blk_nn);
    use_slot(it, slot, h);
}

void sd_split_changed(sd_integrator* it) {
    for (long k = 0; k < it->dims.nslot; ++k) it->slot_used[k] = 0;
}

/* ------------------------------------------------------------------ modal blocks (sd_modal) */
/* z_k += T[r*m + k] v / d_r: one position r of P^-1 v, with T the block's P^-1 transposed (W,
 * general) or Q (P^-1 = Q^T D^-1; d = 1 for a general block). */
static inline void modal_add(int m, const double* T, const double* d, int r, double v, double* restrict z) {
    const double* restrict q = T + (long)r * m;
    const double vd = v / d[r];
    for (int k = 0; k < m; ++k) z[k] += q[k] * vd;
}

/* z = P^-1 x_b, block by block (z indexed by the blocks' offsets in md->idx). */
static void modal_project(const sd_modal* md, const double* x, double* z) {
    const int* idx = md->idx;
    const double* Q = md->Q;
    const double* W = md->W;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        const int m = md->size[b];
        const double* T = md->general[b] ? W : Q;
        double* restrict zb = z + o;
        for (int k = 0; k < m; ++k) zb[k] = 0.0;
        for (int r = 0; r < m; ++r) modal_add(m, T, md->d + o, r, x[idx[r]], zb);
        if (md->general[b]) W += (long)m * m;
        idx += m;
        Q += (long)m * m;
        o += m;
    }
}

/* x_r = d_r (Q z)_r = (P z)_r on one block: at the positions pos[0..np-1], or everywhere (pos == NULL). */
static void modal_expand(int m, const int* idx, const double* d, const double* Q, const double* z, int np, const int* pos,
                         double* x) {
    const int n = pos ? np : m;
    for (int a = 0; a < n; ++a) {
        const int r = pos ? pos[a] : a;
        x[idx[r]] = d[r] * dot(m, Q + (long)r * m, z);
    }
}

/* (S X)_r of modal state position r of a block: (P B z)_r = d_r (Q B z)_r, B z in it->lz (at the block's offset). */
static inline double modal_SX(int m, const double* d, const double* Q, const double* lz, int r) {
    return d[r] * dot(m, Q + (long)r * m, lz);
}

/* it->lz = B zcur, every modal block. */
static void modal_lambda_z(const sd_modal* md, sd_integrator* it, const double* zcur) {
    const double* B = md->pair;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        const int m = md->size[b], np = md->npair[b];
        for (int j = 0; j < np; ++j, B += 4) {
            const long k = o + 2 * j;
            const double z0 = zcur[k], z1 = zcur[k + 1];
            it->lz[k] = B[0] * z0 + B[1] * z1;
            it->lz[k + 1] = B[2] * z0 + B[3] * z1;
        }
        for (long k = o + 2 * np; k < o + m; ++k) it->lz[k] = md->lam[k] * zcur[k];
        o += m;
    }
}

/* out += s F v on one block's modes: F the entry `coef` (sd_modal), v modal coordinates. */
static void modal_apply(int m, int np, const double* B, const double* restrict coef, double s, const double* restrict v,
                        double* restrict out) {
    for (int j = 0; j < np; ++j, B += 4) {
        const int k = 2 * j;
        const double a = s * coef[k], g = s * coef[k + 1], v0 = v[k], v1 = v[k + 1];
        out[k] += a * v0 + g * (B[0] * v0 + B[1] * v1);
        out[k + 1] += a * v1 + g * (B[2] * v0 + B[3] * v1);
    }
    for (int k = 2 * np; k < m; ++k) out[k] += s * coef[k] * v[k];
}

/* N_i on the modal blocks (positions `row`: N_r = f_r - (S X)_r; N is zero elsewhere in a
 * sparse run and every position is a row otherwise), and zeta_i = P^-1 N_i from those rows. */
static void modal_derivative(const sd_modal* md, sd_integrator* it, int i) {
    const int nx = it->model->nx;
    const int* idx = md->idx;
    const double* Q = md->Q;
    const double* W = md->W;
    const int* row = md->row;
    double* Ni = it->N + (long)i * nx;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        const int m = md->size[b];
        const double* T = md->general[b] ? W : Q;
        double* restrict zeta = it->zeta + (long)i * it->dims.nmod + o;
        for (int k = 0; k < m; ++k) zeta[k] = 0.0;
        for (int a = 0; a < md->nrow[b]; ++a) {
            const int r = row[a];
            const double nr = it->fx[idx[r]] - modal_SX(m, md->d + o, Q, it->lz + o, r);
            Ni[idx[r]] = nr;
            modal_add(m, T, md->d + o, r, nr, zeta);
        }
        if (md->general[b]) W += (long)m * m;
        row += md->nrow[b];
        idx += m;
        Q += (long)m * m;
        o += m;
    }
}

/* ------------------------------------------------------------------ stage combinations */
/* One combination of the scheme: out = E x_n + h sum_{j<nj} W_j N_j, E the coefficient entry
 * `e` (-1: no x_n term) and W_j the entries w0 + j, with the scalars `scal` (W_j at S = 0) for
 * the zero-S group. Built by combine_stage, combine_end and combine_error. */
typedef struct {
    int e;                   /* entry of E, or -1 */
    int w0;                  /* entry of the first weight */
    int nj;                  /* weights */
    const double* scal;      /* [nj] scalar weights of the zero-S group */
    double* zt;              /* modal blocks: the modal coordinates combined */
    int modal_out;           /* modal blocks: which states are formed (MODAL_*) */
} combination;

enum {
    MODAL_READ,              /* at the positions the model reads (a stage) */
    MODAL_ALL,               /* every state of the block (a materialised step end; the estimate per state) */
    MODAL_MODES              /* the estimate per mode: mode k in the slot of the block's k-th state */
};

/* out[idx] = E xn + h sum_{j<nj} M_j N_j on one dense block (row-major mb x mb matrices);
 * E == NULL: no x_n term (the error estimate). */
static void combine_block(const sd_integrator* it, int mb, const int* idx, const double* E, const double* M0, int nj,
                          double h, double* restrict out) {
    const long mm = (long)mb * mb;
    const int nx = it->model->nx;
    for (int r = 0; r < mb; ++r) {
        double acc = 0.0;
        if (E)
            for (int s = 0; s < mb; ++s) acc += E[r * mb + s] * it->xn[idx[s]];
        double sum = 0.0;
        for (int j = 0; j < nj; ++j) {
            const double* M = M0 + j * mm;
            const double* Nj = it->N + (long)j * nx;
            for (int s = 0; s < mb; ++s) sum += M[r * mb + s] * Nj[idx[s]];
        }
        out[idx[r]] = acc + h * sum;
    }
}

/* The combination on the modal blocks: their modal coordinates (into cb->zt), then their
 * states where cb->modal_out says. */
static void combine_modal(const sd_integrator* it, const combination* cb, double* restrict out) {
    const sd_modal* md = it->split->modal;
    const double h = it->h;
    const long nentry = it->dims.nentry, nm = it->dims.nmod;
    const int* idx = md->idx;
    const double* Q = md->Q;
    const double* coef = it->set_modal;
    const double* B = md->pair;
    const int* read = md->read;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        const int m = md->size[b], np = md->npair[b];
        double* restrict zb = cb->zt + o;
        for (int k = 0; k < m; ++k) zb[k] = 0.0;
        if (cb->e >= 0) modal_apply(m, np, B, coef + (long)cb->e * m, 1.0, it->z + o, zb);
        for (int j = 0; j < cb->nj; ++j)
            modal_apply(m, np, B, coef + (long)(cb->w0 + j) * m, h, it->zeta + (long)j * nm + o, zb);
        if (cb->modal_out == MODAL_MODES) {
            for (int k = 0; k < m; ++k) out[idx[k]] = zb[k];
        } else if (cb->modal_out == MODAL_ALL) {
            modal_expand(m, idx, md->d + o, Q, zb, 0, 0, out);
        } else {
            modal_expand(m, idx, md->d + o, Q, zb, md->nread[b], read, out);
        }
        read += md->nread[b];
        idx += m;
        Q += (long)m * m;
        B += 4 * np;
        coef += nentry * m;
        o += m;
    }
}

/* p = Wt^T v (r values). */
static void project(const sd_integrator* it, const double* v, double* p) {
    const int r = it->split->rank, nx = it->model->nx;
    for (int a = 0; a < r; ++a) p[a] = 0.0;
    for (int i = 0; i < nx; ++i)
        for (int a = 0; a < r; ++a) p[a] += it->tr_Wt[i * r + a] * v[i];
}

/* All states outside the modal blocks are first combined with the scalar coefficients of the
 * zero-S group; the dense blocks then overwrite their own states, the modal blocks set theirs
 * (combine_modal), and a dominant split adds its rank-r correction
 * V (D_E Wt^T x + h sum_j D_j Wt^T N_j). */
static void combine(const sd_integrator* it, const combination* cb, double* restrict out) {
    const int nx = it->model->nx, kind = it->split->kind;
    const sd_modal* md = it->split->modal;
    const double h = it->h;
    /* the states outside the modal blocks (all of them without: contiguous, vectorisable) */
    const int nq = md ? md->nother : nx;
    const int* oth = md ? md->other : 0;
    for (int k = 0; k < nq; ++k) {
        const int q = oth ? oth[k] : k;
        out[q] = cb->e < 0 ? 0.0 : it->xn[q];
    }
    for (int j = 0; j < cb->nj; ++j) {
        const double a = h * cb->scal[j];
        if (a == 0.0) continue;
        const double* restrict Nj = it->N + (long)j * nx;
        for (int k = 0; k < nq; ++k) {
            const int q = oth ? oth[k] : k;
            out[q] += a * Nj[q];
        }
    }
    if (kind == SD_SPLIT_RELINEARISED) {
        const long nn = (long)nx * nx;
        const double* E = cb->e < 0 ? 0 : it->tr_coef + cb->e * nn;
        combine_block(it, nx, it->tr_ident, E, it->tr_coef + cb->w0 * nn, cb->nj, h, out);
        return;
    }
    const sd_split* s = it->split;
    const int* idx = s->blk_idx;
    const double* blk = it->set;
    for (int b = 0; b < s->nblk; ++b) {
        const int mb = s->blk_size[b];
        const long mm = (long)mb * mb;
        const double* E = cb->e < 0 ? 0 : blk + cb->e * mm;
        combine_block(it, mb, idx, E, blk + cb->w0 * mm, cb->nj, h, out);
        idx += mb;
        blk += it->dims.nentry * mm;
    }
    if (md) combine_modal(it, cb, out);
    if (kind == SD_SPLIT_DOMINANT) {
        const int r = s->rank;
        const long rr = (long)r * r;
        const double* px = it->proj + (long)(it->dims.ns + 1) * SD_RANK_MAX;
        double p[SD_RANK_MAX] = {0.0};
        if (cb->e >= 0) {
            const double* DE = it->tr_D + cb->e * rr;
            for (int a = 0; a < r; ++a)
                for (int b = 0; b < r; ++b) p[a] += DE[a * r + b] * px[b];
        }
        for (int j = 0; j < cb->nj; ++j) {
            const double* Dj = it->tr_D + (cb->w0 + j) * rr;
            const double* pj = it->proj + (long)j * SD_RANK_MAX;
            for (int a = 0; a < r; ++a)
                for (int b = 0; b < r; ++b) p[a] += h * Dj[a * r + b] * pj[b];
        }
        for (int q = 0; q < nx; ++q)
            for (int a = 0; a < r; ++a) out[q] += it->tr_V[q * r + a] * p[a];
    }
}

/* Stage i < ns: X_i = E_i x_n + h sum_{j<i} A_ij N_j (modal blocks: at the states the model reads). */
static void combine_stage(sd_integrator* it, int i, double* out) {
    const int ns = (int)it->dims.ns;
    const combination cb = {SD_TAB_E(ns, i), SD_TAB_A(ns, i, 0), i, it->method->az + i * ns, it->zs, MODAL_READ};
    combine(it, &cb, out);
}

/* The step's end: x_{n+1} = E_end x_n + h sum_j B_j N_j (modal blocks: every state with `materialise`). */
static void combine_end(sd_integrator* it, int materialise, double* out) {
    const int ns = (int)it->dims.ns;
    const combination cb = {SD_TAB_E(ns, ns), SD_TAB_B(ns, 0), it->method->nsol, it->method->bz, it->znew,
                            materialise ? MODAL_ALL : MODAL_READ};
    combine(it, &cb, out);
}

/* The local error estimate h sum_{j<=ns} D_j N_j (N_ns the FSAL stage); modal blocks per state
 * (`per_state`: D Q est_z) or per mode (est_z, O(m) instead of O(m^2): sd_steps then accumulates
 * |est_z| per mode, and the caller bounds each state's sum by |D Q| times it). */
static void combine_error(sd_integrator* it, int per_state, double* out) {
    const int ns = (int)it->dims.ns;
    const combination cb = {-1, SD_TAB_D(ns, 0), ns + 1, it->method->dz, it->zs, per_state ? MODAL_ALL : MODAL_MODES};
    combine(it, &cb, out);
}

/* (S X)_r of state r outside the modal blocks in a sparse run: zero group or dense block (its row of blk_S). */
static double row_SX(const sd_integrator* it, int r) {
    const sd_split* s = it->split;
    const int kb = s->modal->state_blk[r], pos = s->modal->state_pos[r];
    if (kb < 0) return 0.0;
    const int* idx = s->blk_idx;
    const double* S = s->blk_S;
    for (int b = 0; b < kb; ++b) {
        idx += s->blk_size[b];
        S += (long)s->blk_size[b] * s->blk_size[b];
    }
    const int mb = s->blk_size[kb];
    double acc = 0.0;
    for (int q = 0; q < mb; ++q) acc += S[pos * mb + q] * it->Xi[idx[q]];
    return acc;
}

/* N_i = f(t, X, Y) - S X (S: the constant blocks and modal blocks, the relinearised J, or
 * V L Wt^T), f in it->fx, X in it->Xi (and its modal coordinates zcur). In a sparse run N is
 * zero outside sd_model.rows. */
static void stage_derivative(sd_integrator* it, int i, const double* zcur) {
    const sd_model* m = it->model;
    const sd_split* s = it->split;
    const sd_modal* md = s->modal;
    const int nx = m->nx;
    double* Ni = it->N + (long)i * nx;
    if (md) modal_lambda_z(md, it, zcur);
    if (md && md->sparse) {
        for (int k = 0; k < nx; ++k) Ni[k] = 0.0;
        for (int q = 0; q < m->nrows; ++q) {
            const int r = m->rows[q];
            if (md->state_blk[r] < s->nblk) Ni[r] = it->fx[r] - row_SX(it, r);  /* modal rows: modal_derivative */
        }
        modal_derivative(md, it, i);
        return;
    }
    for (int k = 0; k < nx; ++k) Ni[k] = it->fx[k];
    if (s->kind == SD_SPLIT_RELINEARISED) {
        for (int r = 0; r < nx; ++r) {
            double acc = 0.0;
            for (int c = 0; c < nx; ++c) acc += it->tr_S[r * nx + c] * it->Xi[c];
            Ni[r] -= acc;
        }
    } else if (s->kind == SD_SPLIT_DOMINANT) {
        const int r = s->rank;
        double px[SD_RANK_MAX], q[SD_RANK_MAX] = {0.0};
        project(it, it->Xi, px);
        for (int a = 0; a < r; ++a)
            for (int b = 0; b < r; ++b) q[a] += it->tr_L[a * r + b] * px[b];
        for (int k = 0; k < nx; ++k)
            for (int a = 0; a < r; ++a) Ni[k] -= it->tr_V[k * r + a] * q[a];
        project(it, Ni, it->proj + (long)i * SD_RANK_MAX);
        return;
    }
    const int* idx = s->blk_idx;
    const double* S = s->blk_S;
    for (int b = 0; b < s->nblk; ++b) {
        const int mb = s->blk_size[b];
        for (int r = 0; r < mb; ++r) {
            double acc = 0.0;
            for (int c = 0; c < mb; ++c) acc += S[r * mb + c] * it->Xi[idx[c]];
            Ni[idx[r]] -= acc;
        }
        idx += mb;
        S += (long)mb * mb;
    }
    if (md) modal_derivative(md, it, i);
}

/* f at (t, x, y) into out: the whole f, or in a sparse run its rows sd_model.rows (the others
 * are not needed: N is zero there). */
static void evaluate_f(sd_integrator* it, double t, const double* x, const double* y, double* out) {
    const sd_model* m = it->model;
    const sd_modal* md = it->split->modal;
    if (md && md->sparse) {
        call(it, m->f_rows, t, x, y, it->fr, 0);
        for (int q = 0; q < m->nrows; ++q) out[m->rows[q]] = it->fr[q];
    } else {
        call(it, m->f, t, x, y, out, 0);
    }
}

/* SD_FAIL_NONFINITE at the first state whose f (fx: the rows evaluate_f writes) is not finite, else SD_OK. */
static int nonfinite_f(sd_integrator* it, const double* fx, long step, double t) {
    const sd_model* m = it->model;
    const sd_modal* md = it->split->modal;
    int k = -1;
    if (md && md->sparse) {
        for (int q = 0; q < m->nrows && k < 0; ++q)
            if (!isfinite(fx[m->rows[q]])) k = m->rows[q];
    } else {
        k = first_nonfinite(m->nx, fx);
    }
    return k < 0 ? SD_OK : fail_at(it, SD_FAIL_NONFINITE, step, t, 0, k, fx[k]);
}

/* Index of the largest |v_k| (NaN counts as infinite; the first of equals, like argmax). */
static int worst_index(int n, const double* v, double* vmax) {
    int worst = 0;
    double m = 0.0;
    for (int k = 0; k < n; ++k) {
        const double a = isfinite(v[k]) ? fabs(v[k]) : INFINITY;
        if (a > m) { m = a; worst = k; }
    }
    *vmax = m;
    return worst;
}

/* The largest |z_k| of the modal coordinates (a scale of the states of the modal blocks:
 * |x_r| <= ||P||_inf max |z_k|, ||P||_inf <= sqrt(m) d_r for an orthogonal Q, and at most m for
 * a general block, whose columns have unit norm); *state: the first state of the block it is in. */
static double modal_max(const sd_modal* md, const double* z, int* state) {
    double zmax = 0.0;
    long o = 0;
    for (int b = 0; b < md->nmod; ++b) {
        for (int k = 0; k < md->size[b]; ++k) {
            const double a = isfinite(z[o + k]) ? fabs(z[o + k]) : INFINITY;
            if (a > zmax) { zmax = a; *state = md->idx[o]; }
        }
        o += md->size[b];
    }
    return zmax;
}

/* ------------------------------------------------------------------ one step */
/* What one step does beyond advancing (x, y): explicit arguments of step_core. */
enum {
    STEP_ESTIMATE = 1,       /* also the FSAL stage f(t_next, x_{n+1}, y_{n+1}) (into fnext) and the estimate (into est) */
    STEP_Z_KNOWN = 2,        /* it->z holds the modal coordinates of the x passed in (the previous step's end) */
    STEP_MATERIALISE = 4,    /* leave every state of x up to date (else the modal states no model function reads stay) */
    STEP_EST_PER_STATE = 8   /* modal blocks: the estimate per state (else per mode, see combine_error) */
};

/* One step of size it->h (the current coefficient set) from (t, x, y) to (t + h, x, y) in
 * place; t_next is the time the next step starts at (t + h up to rounding: the FSAL stage is
 * evaluated there). Stage 0 reuses it->fsal when it is valid at exactly its time. */
static int step_core(sd_integrator* it, double t, double t_next, double* x, double* y, unsigned flags, long step) {
    const sd_model* m = it->model;
    const sd_split* s = it->split;
    const sd_modal* md = s->modal;
    const int ns = (int)it->dims.ns, nx = m->nx, ny1 = m->ny ? m->ny : 1;
    const double h = it->h;
    const double* cnode = it->method->c;
    if (s->kind != SD_SPLIT_CONSTANT) {
        int bad = it->since % s->update_every == 0 ? update_split(it, h, t, x, y)
                  : it->h_coef != h                ? split_coefficients(it, h) : 0;
        if (bad) return fail_at(it, SD_FAIL_SPLIT, step, t, 0, 0, x[0]);
        it->since++;
    }
    memcpy(it->xn, x, sizeof(double) * nx);
    memcpy(it->Y, y, sizeof(double) * ny1);
    if (md && !(flags & STEP_Z_KNOWN)) modal_project(md, x, it->z);
    if (s->kind == SD_SPLIT_DOMINANT) project(it, it->xn, it->proj + (long)(ns + 1) * SD_RANK_MAX);
    const int nrun = (flags & STEP_ESTIMATE) ? ns : it->method->nsol;  /* the estimate's own stages only with it */
    for (int i = 0; i < nrun; ++i) {
        const double ti = t + cnode[i] * h;
        const double* zcur = it->z;
        if (i == 0 && cnode[0] == 0.0) {
            memcpy(it->Xi, it->xn, sizeof(double) * nx);
            if (it->fsal_valid && it->fsal_t == ti) {
                memcpy(it->fx, it->fsal, sizeof(double) * nx);
                int rc = nonfinite_f(it, it->fx, step, ti);
                if (rc) return rc;
                stage_derivative(it, i, zcur);
                continue;
            }
        } else {
            combine_stage(it, i, it->Xi);
            zcur = it->zs;
            int rc = solve_outputs(it, ti, it->Xi, it->Y, 0, step);
            if (rc) return rc;
        }
        evaluate_f(it, ti, it->Xi, it->Y, it->fx);
        it->report.counts.f++;
        int rc = nonfinite_f(it, it->fx, step, ti);
        if (rc) return rc;
        stage_derivative(it, i, zcur);
    }
    combine_end(it, (flags & STEP_MATERIALISE) != 0, x);
    double xmax, ymax;
    int worst = worst_index(nx, x, &xmax);
    if (md) {
        int state = 0;
        const double zmax = modal_max(md, it->znew, &state);
        if (!(zmax <= it->blowup)) return fail_at(it, SD_FAIL_DIVERGED, step, t + h, 0, state, zmax);
    }
    if (!(xmax <= it->blowup)) return fail_at(it, SD_FAIL_DIVERGED, step, t + h, 0, worst, x[worst]);
    memcpy(y, it->Y, sizeof(double) * ny1);
    int rc = solve_outputs(it, t + h, x, y, 0, step);
    if (rc) return rc;
    int yworst = worst_index(m->ny, y, &ymax);
    if (!(ymax <= it->blowup_y)) return fail_at(it, SD_FAIL_DIVERGED, step, t + h, 1, yworst, y[yworst]);
    if (flags & STEP_ESTIMATE) {
        memcpy(it->Xi, x, sizeof(double) * nx);
        evaluate_f(it, t_next, x, y, it->fnext);
        it->report.counts.f++;
        memcpy(it->fx, it->fnext, sizeof(double) * nx);
        stage_derivative(it, ns, it->znew);
        combine_error(it, (flags & STEP_EST_PER_STATE) != 0, it->est);
    }
    if (md) memcpy(it->z, it->znew, sizeof(double) * it->dims.nmod);
    return SD_OK;
}

/* The FSAL value of the step just taken becomes stage 0 of the next one. */
static void keep_fsal(sd_integrator* it, double t_next) {
    memcpy(it->fsal, it->fnext, sizeof(double) * it->model->nx);
    it->fsal_t = t_next;
    it->fsal_valid = 1;
}

static void accumulate(const sd_integrator* it, sd_output* out) {
    for (int k = 0; k < it->model->nx; ++k) {
        const double a = fabs(it->est[k]);
        out->est_sum[k] += a;
        if (a > out->est_max[k]) out->est_max[k] = a;
    }
}

static void store(const sd_integrator* it, sd_output* out, double t, const double* x, const double* y) {
    const int nx = it->model->nx, ny = it->model->ny;
    const long row = out->rows++;
    out->t[row] = t;
    memcpy(out->x + row * nx, x, sizeof(double) * nx);
    if (ny) memcpy(out->y + row * ny, y, sizeof(double) * ny);
    if (out->x_absmax)
        for (int k = 0; k < nx; ++k) {
            const double a = fabs(x[k]);
            if (a > out->x_absmax[k]) out->x_absmax[k] = a;
        }
}

/* ------------------------------------------------------------------ the integrator */

static sd_dims dims_of(const sd_model* m, const sd_method* method, const sd_split* split, int nslot) {
    sd_dims d;
    memset(&d, 0, sizeof d);
    d.nx = m->nx;
    d.ny = m->ny;
    d.nu = m->nu;
    d.nrows = m->nrows;
    for (int p = 0; p < m->nphase; ++p)
        if (m->phases[p].loop) {
            const long n = m->phases[p].n;
            d.nloop = n > d.nloop ? n : d.nloop;
            d.nlu += n * n;
            d.nloopn += n;
        }
    d.sz_arg = m->sz_arg;
    d.sz_res = m->sz_res;
    d.sz_iw = m->sz_iw;
    d.sz_w = m->sz_w;
    const sd_tableau* tab = method->tab;
    d.ns = tab->ns;
    d.nentry = SD_TAB_NENTRY(tab->ns) + tab->nerr;
    d.nc = tab->nc;
    d.pmax = tab->pmax;
    d.blk_m = 1;
    for (int b = 0; b < split->nblk; ++b) {
        const long mb = split->blk_size[b];
        d.blk_nn += mb * mb;
        d.blk_m = mb > d.blk_m ? mb : d.blk_m;
    }
    if (split->modal)
        for (int b = 0; b < split->modal->nmod; ++b) d.nmod += split->modal->size[b];
    d.track = split->kind != SD_SPLIT_CONSTANT;
    d.nslot = nslot;
    return d;
}

static long bytes_of(const sd_dims* d) {
    return SD_INTEGRATOR_BYTES(SD_DIM_RUN);
}

long sd_integrator_size(const sd_model* m, const sd_method* method, const sd_split* split, int nslot) {
    const sd_dims d = dims_of(m, method, split, nslot);
    return bytes_of(&d);
}

/* The next array of `bytes` bytes at *at (16-byte steps from the integrator's start). */
static void* take(char** at, long bytes) {
    void* p = *at;
    *at += SD_ALIGNED(bytes);
    return p;
}

#define SD_ARRAY_PLACE(type, name, count) it->name = (type*)take(&at, (long)sizeof(type) * (long)(count));

static int valid_split(const sd_model* m, const sd_split* s) {
    if (s->kind == SD_SPLIT_CONSTANT) return 1;
    if (s->kind != SD_SPLIT_RELINEARISED && s->kind != SD_SPLIT_DOMINANT) return 0;
    if (!m->jacobians || s->update_every < 1 || s->nblk || s->modal) return 0;
    if (s->kind == SD_SPLIT_DOMINANT)
        return s->rank >= 1 && s->rank <= SD_RANK_MAX && s->iterations >= 1 && s->scale && s->V0 && s->W0;
    return 1;
}

int sd_integrator_init(sd_integrator* it, long bytes, const sd_model* m, const sd_method* method, const sd_split* split,
                       int nslot) {
    if (nslot < 1 || nslot > SD_NSLOT_MAX || bytes < (long)sizeof(sd_integrator)) return SD_FAIL_MEMORY;
    const sd_dims d = dims_of(m, method, split, nslot);
    const long need = bytes_of(&d);
    if (bytes < need) return SD_FAIL_MEMORY;
    if (!valid_split(m, split)) return SD_FAIL_SPLIT;
    memset(it, 0, sizeof(*it));
    it->model = m;
    it->method = method;
    it->split = split;
    it->dims = d;
    it->bytes = need;
    it->piece_t = NAN;
    char* at = (char*)it + SD_ALIGNED((long)sizeof(sd_integrator));
    SD_INTEGRATOR_ARRAYS(SD_ARRAY_PLACE, SD_DIM_RUN_IT)
    memset(it->x, 0, sizeof(double) * d.nx);
    memset(it->y, 0, sizeof(double) * (d.ny + 1));
    sd_split_changed(it);
    it->opt.newton_tol = it->opt.init_tol = 1e-10;
    it->opt.newton_max = it->opt.init_max = 20;
    it->opt.blowup_factor = INFINITY;
    return SD_OK;
}

void sd_set_options(sd_integrator* it, const sd_options* opt) { it->opt = *opt; }

void sd_set_data(sd_integrator* it, const double* p, const sd_inputs* inputs) {
    it->p = p;
    it->inputs = inputs;
    it->u_valid = 0;
}

int sd_reset(sd_integrator* it, double t0, const double* x0, const double* y_guess) {
    const int nx = it->model->nx, ny = it->model->ny;
    memset(&it->report, 0, sizeof it->report);
    it->t = it->t0 = t0;
    it->cursor = 0;
    it->piece_t = NAN;
    it->u_valid = 0;
    it->fsal_valid = 0;
    it->started = 0;
    memcpy(it->x, x0, sizeof(double) * nx);
    for (int k = 0; k < ny; ++k) it->y[k] = y_guess ? y_guess[k] : 0.0;
    start_tracking(it);
    it->blowup = it->opt.blowup_factor * (1.0 + max_abs(nx, it->x));
    const int rc = solve_outputs(it, t0, it->x, it->y, 1, 0);
    memset(&it->report.counts, 0, sizeof it->report.counts);
    it->blowup_y = it->opt.blowup_factor * (1.0 + max_abs(ny, it->y));
    return rc;
}

void sd_set_outputs(sd_integrator* it, const double* y) {
    const int ny = it->model->ny;
    memcpy(it->y, y, sizeof(double) * ny);
    it->blowup_y = it->opt.blowup_factor * (1.0 + max_abs(ny, it->y));
}

void sd_set_state(sd_integrator* it, double t, const double* x, const double* y) {
    it->t = t;
    memcpy(it->x, x, sizeof(double) * it->model->nx);
    memcpy(it->y, y, sizeof(double) * it->model->ny);
    it->fsal_valid = 0;
    it->since = 0;
    it->steps_h = 0.0;
}

int sd_refine_split(sd_integrator* it, int iterations) {
    if (it->split->kind != SD_SPLIT_DOMINANT || iterations < 1) return SD_OK;
    if (partials(it, it->t, it->x, it->y) || update_dominant(it, iterations))
        return fail_at(it, SD_FAIL_SPLIT, it->report.stats.accepted + 1, it->t, 0, 0, it->x[0]);
    return SD_OK;
}

int sd_update_outputs(sd_integrator* it, double t) {
    it->t = t;
    return solve_outputs(it, t, it->x, it->y, 1, it->report.stats.accepted);
}

void sd_loop_matrices(sd_integrator* it, double* out) {
    const sd_model* m = it->model;
    for (int p = 0; p < m->nphase; ++p) {
        const sd_phase* ph = &m->phases[p];
        if (!ph->loop) continue;
        const int n = ph->n;
        call(it, ph->jac, it->t, it->x, it->y, it->gbuf, out);
        for (int k = 0; k < n * n; ++k) out[k] = -out[k];
        for (int k = 0; k < n; ++k) out[k + k * n] += 1.0;
        out += (long)n * n;
    }
}

int sd_steps(sd_integrator* it, double t0, double h, long nsteps, long every, sd_output* out) {
    sd_stats* stats = &it->report.stats;
    int rc = sd_coefficients(it, h);
    if (rc) return rc;
    const int estimate = out && out->est_sum && out->est_max && it->method->dz;
    const sd_modal* md = it->split->modal;
    double* z_out = md && out ? out->z : 0;
    const long nz = it->dims.nmod;
    const long report = nsteps / 200 > 1 ? nsteps / 200 : 1;
    it->fsal_valid = 0;
    if (h != it->steps_h) it->since = 0;
    it->steps_h = h;
    if (out) out->rows = 0;
    unsigned known = 0;
    for (long n = 0; n < nsteps; ++n) {
        const double t = t0 + (double)n * h;
        const double t_next = t0 + (double)(n + 1) * h;
        const int stored = (n + 1) % every == 0 || n + 1 == nsteps;
        const unsigned flags = (estimate ? STEP_ESTIMATE : 0) | known | (stored && !z_out ? STEP_MATERIALISE : 0);
        rc = step_core(it, t, t_next, it->x, it->y, flags, stats->accepted + 1);
        if (rc) return rc;
        stats->accepted++;
        it->t = t_next;
        if (md) known = STEP_Z_KNOWN;
        if (estimate) {
            keep_fsal(it, t_next);
            accumulate(it, out);
        }
        if (stored && out) {
            if (z_out) memcpy(z_out + out->rows * nz, it->z, sizeof(double) * nz);
            store(it, out, t_next, it->x, it->y);
        }
        if (out && out->progress && (n + 1) % report == 0) out->progress(n + 1, nsteps);
    }
    return SD_OK;
}

/* ------------------------------------------------------------------ adaptive steps (sd_evolve) */
/* The lattice step h0 lattice[j] 2^e at or below h (h > 0). */
static double lattice_step(const sd_adapt* a, double h) {
    const long k = (long)floor((double)SD_LATTICE * log2(h / a->h0));
    const long e = k >= 0 ? k / SD_LATTICE : -((-k + SD_LATTICE - 1) / SD_LATTICE);
    return ldexp(a->h0 * a->control.lattice[k - SD_LATTICE * e], (int)e);
}

/* Weighted RMS norm of the estimate (sd_controller); *worst: the component with the largest weighted error. */
static double error_norm(const sd_integrator* it, const sd_adapt* a, int* worst) {
    const int nx = it->model->nx;
    double sum = 0.0, big = -1.0;
    for (int k = 0; k < nx; ++k) {
        const double sc = a->atol[k] + a->rtol * fmax(fabs(it->x[k]), fabs(it->xt[k]));
        const double e = it->est[k] / sc;
        const double e2 = isfinite(e) ? e * e : INFINITY;
        sum += e2;
        if (e2 > big) { big = e2; *worst = k; }
    }
    return sqrt(sum / nx);
}

/* The first call after sd_reset: the controller's state. */
static void start_adaptive(sd_integrator* it, const sd_adapt* a) {
    it->started = 1;
    it->h_next = a->h0;
    it->err_prev = a->control.err_floor;
    it->reject_prev = 0;
    it->worst = 0;
    it->next_grid = 0;
    it->next_stop = 0;
    it->p3_valid = it->eint_valid = it->land = 0;
    it->attempts = 0;
    it->fsal_valid = 0;
    it->since = 0;
    it->report.stats.h_min = INFINITY;
    it->report.stats.h_max = 0.0;
}

/* The next stop after t (the next input row's time within the run), or INFINITY. */
static double next_stop(sd_integrator* it, const sd_adapt* a) {
    while (it->next_stop < a->nstops && a->stops[it->next_stop] <= it->t) it->next_stop++;
    return it->next_stop < a->nstops ? a->stops[it->next_stop] : INFINITY;
}

/* The next step's size towards the next output time (with dense output: t_end, or the last grid
 * time whose row still fits into out) or stop, whichever comes first (*target; *hits: the step
 * ends there). */
static double choose_step(sd_integrator* it, const sd_adapt* a, const sd_output* out, double* target, int* hits) {
    const double t = it->t;
    double h = fmin(it->h_next, a->h_max);
    double end = a->t_end;
    if (a->grid && !a->dense) end = a->grid[it->next_grid];
    if (a->grid && a->dense) {
        if (it->next_grid + (out->cap - out->rows) < a->ngrid) end = a->grid[it->next_grid + (out->cap - out->rows) - 1];
        /* Past the next grid time only where the interpolation is predicted to meet the tolerance
         * (its error grows as h^4): else it is the target, as without dense output (within two
         * steps of it: two even steps, not a sliver, to it). */
        const double g = a->grid[it->next_grid];
        const double r = it->eint_valid ? h / it->h_eint : 0.0;
        if (t + 2.0 * h > g && (it->land || !it->eint_valid || it->eint * r * r * r * r > 1.0)) end = fmin(end, g);
    }
    *target = fmin(end, next_stop(it, a));
    *hits = 0;
    if (h >= *target - t) { h = *target - t; *hits = 1; }
    else if (2.0 * h > *target - t) h = 0.5 * (*target - t);  /* two even steps, not a sliver, to the target */
    return h;
}

/* SD_FAIL_STEPSIZE below the smallest step, SD_FAIL_MAXSTEPS beyond the attempts allowed, else SD_OK. */
static int check_attempt(sd_integrator* it, const sd_adapt* a, double h, double span) {
    const long step = it->report.stats.accepted + 1;
    if (h < a->control.h_min_rel * fmax(fabs(it->t), span) || !(h > 0.0))
        return fail_at(it, SD_FAIL_STEPSIZE, step, it->t, 0, it->worst, it->x[it->worst]);
    if (++it->attempts > a->max_steps) return fail_at(it, SD_FAIL_MAXSTEPS, step, it->t, 0, 0, it->x[0]);
    return SD_OK;
}

/* A trial step of h from the state into (xt, yt), with the estimate per state. Dense output
 * needs f at the step's start: evaluated here if no FSAL value holds it (stage 0 then reuses it). */
static int attempt(sd_integrator* it, const sd_adapt* a, double t_next) {
    const int nx = it->model->nx, ny1 = it->model->ny ? it->model->ny : 1;
    if (a->dense && a->grid && !(it->fsal_valid && it->fsal_t == it->t)) {
        evaluate_f(it, it->t, it->x, it->y, it->fsal);
        it->report.counts.f++;
        const int rc = nonfinite_f(it, it->fsal, it->report.stats.accepted + 1, it->t);
        if (rc) return rc;
        it->fsal_t = it->t;
        it->fsal_valid = 1;
    }
    memcpy(it->xt, it->x, sizeof(double) * nx);
    memcpy(it->yt, it->y, sizeof(double) * ny1);
    it->piece_t = it->t + 0.5 * (t_next - it->t);
    const int rc = step_core(it, it->t, t_next, it->xt, it->yt, STEP_ESTIMATE | STEP_MATERIALISE | STEP_EST_PER_STATE,
                             it->report.stats.accepted + 1);
    it->piece_t = NAN;
    return rc;
}

/* Not converged, blown up or out of the equations' domain in a trial step: retry with fail_factor h. */
static void step_failed(sd_integrator* it, const sd_adapt* a, double h) {
    const sd_fail* fail = &it->report.fail;
    it->worst = fail->is_output ? 0 : fail->index;
    it->report.stats.rejected++;
    it->h_next = lattice_step(a, a->control.fail_factor * h);
    it->reject_prev = 1;
}

/* The error test failed: retry with max(fac_min, safety err^(reject_alpha/q)) h. */
static void reject_step(sd_integrator* it, const sd_adapt* a, double h, double err) {
    const sd_controller* ctl = &a->control;
    it->report.stats.rejected++;
    it->h_next = lattice_step(a, h * fmax(ctl->fac_min, ctl->safety * pow(err, ctl->reject_alpha / a->order)));
    it->reject_prev = 1;
}

/* The PI controller after an accepted step of h with error err (no growth right after a
 * rejection; a step shortened to hit an output time does not shrink the next). */
static void adapt_pi(sd_integrator* it, const sd_adapt* a, double h, double err, int hits) {
    const sd_controller* ctl = &a->control;
    const double q = a->order;
    const double e = fmax(err, ctl->err_min);
    double fac = ctl->safety * pow(e, ctl->alpha / q) * pow(it->err_prev, ctl->beta / q);
    fac = fmin(ctl->fac_max, fmax(ctl->fac_min, fac));
    if (it->reject_prev) fac = fmin(fac, 1.0);
    double h_new = h * fac;
    if (hits && h_new < it->h_next) h_new = it->h_next;
    it->h_next = lattice_step(a, h_new);
    it->err_prev = fmax(err, ctl->err_floor);
    it->reject_prev = 0;
}

/* Dense output: the weighted RMS norm (as error_norm) of the cubic Hermite interpolation's error
 * on the trial step of h, max |x| h^4 / 384 with x estimated by the change of the cubic's
 * third derivative p3 = (12 (x_n - x_{n+1}) / h + 6 (f_n + f_{n+1})) / h^2 since the last accepted
 * step; NAN without a previous step (the first, or the first after a stop). */
static double dense_error(sd_integrator* it, const sd_adapt* a, double h) {
    const int nx = it->model->nx;
    for (int k = 0; k < nx; ++k)
        it->p3[k] = (12.0 * (it->x[k] - it->xt[k]) / h + 6.0 * (it->fsal[k] + it->fnext[k])) / (h * h);
    if (!it->p3_valid) return NAN;
    const double w = h * h * h * h / 384.0 / (0.5 * (h + it->h_prev));
    double sum = 0.0;
    for (int k = 0; k < nx; ++k) {
        const double sc = a->atol[k] + a->rtol * fmax(fabs(it->x[k]), fabs(it->xt[k]));
        const double e = w * fabs(it->p3[k] - it->p3_prev[k]) / sc;
        sum += isfinite(e) ? e * e : INFINITY;
    }
    return sqrt(sum / nx);
}

/* Dense output: the rows at the grid times strictly inside the step (it->t, t_next) of h, by
 * cubic Hermite interpolation of x between (x, f) at its start (it->x, it->fsal) and its end
 * (it->xt, it->fnext), with y solved there from the straight line between the ends' y. */
static int dense_rows(sd_integrator* it, const sd_adapt* a, sd_output* out, double h, double t_next) {
    const int nx = it->model->nx, ny = it->model->ny;
    while (it->next_grid < a->ngrid && a->grid[it->next_grid] < t_next) {
        const double tau = a->grid[it->next_grid];
        const double th = (tau - it->t) / h, u = 1.0 - th;
        const double h00 = (1.0 + 2.0 * th) * u * u, h10 = th * u * u * h, h01 = th * th * (3.0 - 2.0 * th),
                     h11 = -th * th * u * h;
        for (int k = 0; k < nx; ++k)
            it->Xi[k] = h00 * it->x[k] + h10 * it->fsal[k] + h01 * it->xt[k] + h11 * it->fnext[k];
        for (int k = 0; k < ny; ++k) it->Y[k] = it->y[k] + th * (it->yt[k] - it->y[k]);
        const int rc = solve_outputs(it, tau, it->Xi, it->Y, 0, it->report.stats.accepted + 1);
        if (rc) return rc;
        store(it, out, tau, it->Xi, it->Y);
        it->next_grid++;
    }
    return SD_OK;
}

/* The trial step becomes the state: FSAL value, estimate, statistics, stored rows. At a stop
 * (an input row) y is solved again with the inputs from there on, and stage 0 of the next
 * step is evaluated anew (the inputs may jump there). */
static int complete_step(sd_integrator* it, const sd_adapt* a, sd_output* out, double h, double t_next, int hits) {
    const int nx = it->model->nx, ny1 = it->model->ny ? it->model->ny : 1;
    sd_stats* stats = &it->report.stats;
    if (a->grid && a->dense) {
        const int rc = dense_rows(it, a, out, h, t_next);
        if (rc) return rc;
        memcpy(it->p3_prev, it->p3, sizeof(double) * nx);
        it->p3_valid = 1;
        it->h_prev = h;
        it->land = 0;
    }
    it->t = t_next;
    memcpy(it->x, it->xt, sizeof(double) * nx);
    memcpy(it->y, it->yt, sizeof(double) * ny1);
    keep_fsal(it, t_next);
    if (hits && it->next_stop < a->nstops && a->stops[it->next_stop] == t_next) {
        it->fsal_valid = 0;
        it->p3_valid = it->eint_valid = 0;  /* the derivatives may jump here */
        const int rc = solve_outputs(it, t_next, it->x, it->y, 0, stats->accepted + 1);
        if (rc) return rc;
    }
    accumulate(it, out);
    stats->accepted++;
    if (h < stats->h_min) stats->h_min = h;
    if (h > stats->h_max) stats->h_max = h;
    out->step_t[out->steps] = t_next;
    out->step_h[out->steps++] = h;
    if (!a->grid) {
        store(it, out, t_next, it->x, it->y);
    } else if (it->next_grid < a->ngrid && t_next == a->grid[it->next_grid]) {
        store(it, out, t_next, it->x, it->y);
        it->next_grid++;
    }
    return SD_OK;
}

int sd_evolve(sd_integrator* it, const sd_adapt* a, sd_output* out) {
    out->rows = 0;
    out->steps = 0;
    if (!it->started) start_adaptive(it, a);
    const double span = fabs(a->t_end - it->t0);
    long last_report = -1;
    while (it->t < a->t_end) {
        if (out->rows >= out->cap || out->steps >= out->cap_steps) return SD_MORE;
        double target;
        int hits;
        const double h = choose_step(it, a, out, &target, &hits);
        int rc = check_attempt(it, a, h, span);
        if (rc) return rc;
        if ((rc = sd_coefficients(it, h))) return rc;
        const double t_next = hits ? target : it->t + h;
        rc = attempt(it, a, t_next);
        if (rc == SD_FAIL_NEWTON || rc == SD_FAIL_DIVERGED || rc == SD_FAIL_NONFINITE) {
            step_failed(it, a, h);
            continue;
        }
        if (rc) return rc;
        const double err = error_norm(it, a, &it->worst);
        if (!(err <= 1.0)) {
            reject_step(it, a, h, err);
            continue;
        }
        if (a->dense && a->grid) {
            const double eint = dense_error(it, a, h);
            if (it->next_grid < a->ngrid && a->grid[it->next_grid] < t_next && !(eint <= 1.0)) {
                it->report.stats.rejected++;  /* the interpolation would miss the tolerance: end at the grid time */
                it->land = 1;
                continue;
            }
            if (!isnan(eint)) {
                it->eint = eint;
                it->h_eint = h;
                it->eint_valid = 1;
            }
        }
        adapt_pi(it, a, h, err, hits);
        if ((rc = complete_step(it, a, out, h, t_next, hits))) return rc;
        if (out->progress && span > 0.0) {
            const long done = (long)(1000.0 * fabs(it->t - it->t0) / span);
            if (done != last_report) { out->progress(done, 1000); last_report = done; }
        }
    }
    return SD_OK;
}

/* ------------------------------------------------------------------ reading */
const sd_report* sd_report_of(const sd_integrator* it) { return &it->report; }
const double* sd_current_set(const sd_integrator* it) { return it->set; }
double* sd_state_x(sd_integrator* it) { return it->x; }
double* sd_state_y(sd_integrator* it) { return it->y; }
double sd_state_t(const sd_integrator* it) { return it->t; }

/* ------------------------------------------------------------------ binding tables */
long sd_constants(const sd_constant** table) {
    static const sd_constant constants[] = {
        SD_CONSTANT(SD_OK), SD_CONSTANT(SD_FAIL_DIVERGED), SD_CONSTANT(SD_FAIL_NEWTON), SD_CONSTANT(SD_FAIL_SINGULAR),
        SD_CONSTANT(SD_FAIL_SPLIT), SD_CONSTANT(SD_FAIL_STEPSIZE), SD_CONSTANT(SD_FAIL_MAXSTEPS),
        SD_CONSTANT(SD_FAIL_NONFINITE), SD_CONSTANT(SD_FAIL_MEMORY), SD_CONSTANT(SD_MORE),
        SD_CONSTANT(SD_SPLIT_CONSTANT), SD_CONSTANT(SD_SPLIT_RELINEARISED), SD_CONSTANT(SD_SPLIT_DOMINANT),
        SD_CONSTANT(SD_RANK_MAX), SD_CONSTANT(SD_NSLOT_MAX), SD_CONSTANT(SD_LATTICE),
    };
    *table = constants;
    return (long)(sizeof constants / sizeof constants[0]);
}

long sd_fields(const sd_field** table) {
    static const sd_field fields[] = {
        SD_SIZE_OF(sd_inputs), SD_FIELD_OF(sd_inputs, n), SD_FIELD_OF(sd_inputs, t), SD_FIELD_OF(sd_inputs, v),
        SD_FIELD_OF(sd_inputs, fn),
        SD_SIZE_OF(sd_method), SD_FIELD_OF(sd_method, tab), SD_FIELD_OF(sd_method, c), SD_FIELD_OF(sd_method, az),
        SD_FIELD_OF(sd_method, bz), SD_FIELD_OF(sd_method, dz), SD_FIELD_OF(sd_method, nsol),
        SD_SIZE_OF(sd_modal), SD_FIELD_OF(sd_modal, nmod), SD_FIELD_OF(sd_modal, size), SD_FIELD_OF(sd_modal, idx),
        SD_FIELD_OF(sd_modal, Q), SD_FIELD_OF(sd_modal, lam), SD_FIELD_OF(sd_modal, d), SD_FIELD_OF(sd_modal, npair),
        SD_FIELD_OF(sd_modal, pair), SD_FIELD_OF(sd_modal, general), SD_FIELD_OF(sd_modal, W), SD_FIELD_OF(sd_modal, nread),
        SD_FIELD_OF(sd_modal, read), SD_FIELD_OF(sd_modal, nrow), SD_FIELD_OF(sd_modal, row), SD_FIELD_OF(sd_modal, sparse),
        SD_FIELD_OF(sd_modal, state_blk), SD_FIELD_OF(sd_modal, state_pos), SD_FIELD_OF(sd_modal, nother),
        SD_FIELD_OF(sd_modal, other),
        SD_SIZE_OF(sd_split), SD_FIELD_OF(sd_split, kind), SD_FIELD_OF(sd_split, nblk), SD_FIELD_OF(sd_split, blk_size),
        SD_FIELD_OF(sd_split, blk_idx), SD_FIELD_OF(sd_split, blk_S), SD_FIELD_OF(sd_split, modal),
        SD_FIELD_OF(sd_split, update_every), SD_FIELD_OF(sd_split, rank), SD_FIELD_OF(sd_split, iterations),
        SD_FIELD_OF(sd_split, scale), SD_FIELD_OF(sd_split, V0), SD_FIELD_OF(sd_split, W0),
        SD_SIZE_OF(sd_options), SD_FIELD_OF(sd_options, newton_tol), SD_FIELD_OF(sd_options, newton_max),
        SD_FIELD_OF(sd_options, init_tol), SD_FIELD_OF(sd_options, init_max), SD_FIELD_OF(sd_options, blowup_factor),
        SD_SIZE_OF(sd_controller), SD_FIELD_OF(sd_controller, safety), SD_FIELD_OF(sd_controller, alpha),
        SD_FIELD_OF(sd_controller, beta), SD_FIELD_OF(sd_controller, fac_max), SD_FIELD_OF(sd_controller, fac_min),
        SD_FIELD_OF(sd_controller, reject_alpha), SD_FIELD_OF(sd_controller, fail_factor),
        SD_FIELD_OF(sd_controller, err_floor), SD_FIELD_OF(sd_controller, err_min), SD_FIELD_OF(sd_controller, h_min_rel),
        SD_FIELD_OF(sd_controller, lattice),
        SD_SIZE_OF(sd_adapt), SD_FIELD_OF(sd_adapt, rtol), SD_FIELD_OF(sd_adapt, atol), SD_FIELD_OF(sd_adapt, h0),
        SD_FIELD_OF(sd_adapt, h_max), SD_FIELD_OF(sd_adapt, t_end), SD_FIELD_OF(sd_adapt, max_steps),
        SD_FIELD_OF(sd_adapt, grid), SD_FIELD_OF(sd_adapt, ngrid), SD_FIELD_OF(sd_adapt, stops),
        SD_FIELD_OF(sd_adapt, nstops), SD_FIELD_OF(sd_adapt, dense), SD_FIELD_OF(sd_adapt, order),
        SD_FIELD_OF(sd_adapt, control),
        SD_SIZE_OF(sd_output), SD_FIELD_OF(sd_output, cap), SD_FIELD_OF(sd_output, t), SD_FIELD_OF(sd_output, x),
        SD_FIELD_OF(sd_output, y), SD_FIELD_OF(sd_output, z), SD_FIELD_OF(sd_output, rows), SD_FIELD_OF(sd_output, cap_steps),
        SD_FIELD_OF(sd_output, step_t), SD_FIELD_OF(sd_output, step_h), SD_FIELD_OF(sd_output, steps),
        SD_FIELD_OF(sd_output, est_sum), SD_FIELD_OF(sd_output, est_max), SD_FIELD_OF(sd_output, x_absmax),
        SD_FIELD_OF(sd_output, progress),
        SD_SIZE_OF(sd_counts), SD_FIELD_OF(sd_counts, newton), SD_FIELD_OF(sd_counts, jac), SD_FIELD_OF(sd_counts, f),
        SD_FIELD_OF(sd_counts, g),
        SD_SIZE_OF(sd_stats), SD_FIELD_OF(sd_stats, accepted), SD_FIELD_OF(sd_stats, rejected),
        SD_FIELD_OF(sd_stats, coeff_sets), SD_FIELD_OF(sd_stats, h_min), SD_FIELD_OF(sd_stats, h_max),
        SD_SIZE_OF(sd_fail), SD_FIELD_OF(sd_fail, kind), SD_FIELD_OF(sd_fail, step), SD_FIELD_OF(sd_fail, time),
        SD_FIELD_OF(sd_fail, is_output), SD_FIELD_OF(sd_fail, index), SD_FIELD_OF(sd_fail, value),
        SD_SIZE_OF(sd_report), SD_FIELD_OF(sd_report, counts), SD_FIELD_OF(sd_report, stats), SD_FIELD_OF(sd_report, fail),
    };
    *table = fields;
    return (long)(sizeof fields / sizeof fields[0]);
}
