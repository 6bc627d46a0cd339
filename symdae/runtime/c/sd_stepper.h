/*
 * symdae C stepper: fixed-step half-explicit (exponential) Runge-Kutta methods for
 *     x' = S x + fbar(t, x, y),   y = g(t, x, y)      (index 1)
 * The same scheme as symdae/runtime/reference.py (see its docstring and
 * symdae/methods/tableau.py):
 *     X_i = E_i x_n + h sum_{j<i} A_ij N_j,  Y_i solved at (t_n + c_i h, X_i),
 *     N_i = f(t_i, X_i, Y_i) - S X_i,        x_{n+1} = E_end x_n + h sum_i B_i N_i.
 * Coefficients are data (sd_coeffs), computed once in Python. S is block diagonal:
 * states whose S rows/columns are zero share scalar coefficients (a_ij(0) I);
 * the other states form small dense blocks with their own matrices.
 *
 * Sizes come from the generated "sd_model.h" (SD_NX, SD_NY, work sizes), so nothing is
 * allocated on the heap: all scratch memory lives in sd_work.
 */
#ifndef SD_STEPPER_H
#define SD_STEPPER_H

#include "sd_model.h"

#ifndef SD_NS_MAX
#define SD_NS_MAX 8
#endif

#define SD_OK 0
#define SD_FAIL_DIVERGED 1
#define SD_FAIL_NEWTON 2
#define SD_FAIL_SINGULAR 3

typedef int (*sd_fn)(const double** arg, double** res, int* iw, double* w, int mem);

/* One phase of the output computation (topological order of the output graph). */
typedef struct {
    int loop;        /* 0: direct outputs (evaluate), 1: algebraic loop (simplified Newton) */
    int affine;      /* loop is affine in its own outputs: one Newton step is exact */
    int n;           /* number of outputs in the phase */
    const int* idx;  /* their indices in y */
    sd_fn eval;      /* direct: the outputs' values; loop: g_L(t, x, y) */
    sd_fn jac;       /* loop only: (g_L, dense column-major d g_L / d y_L) */
    sd_fn solve;     /* affine loop only: the exact Newton step y_L (generated), or 0 */
} sd_phase;

typedef struct {
    int nx, ny, nphase;
    sd_fn f;                 /* full right-hand side f(t, x, y) */
    const sd_phase* phases;
    const char* const* x_names;
    const char* const* y_names;
} sd_model;

typedef struct {
    int ns;                  /* stages */
    double h;
    const double* c;         /* [ns] */
    int nzero;               /* states with zero rows/columns of S */
    const int* zero_idx;     /* [nzero] */
    const double* az;        /* [ns*ns] row-major scalar a_ij */
    const double* bz;        /* [ns] scalar b_i */
    int nblk;                /* dense blocks of S */
    const int* blk_size;     /* [nblk] */
    const int* blk_idx;      /* [sum sizes] state indices, block after block */
    const double* blk_S;     /* per block m*m, row-major */
    const double* blk_E;     /* per block (ns+1) matrices: E_0..E_{ns-1}, E_end */
    const double* blk_A;     /* per block ns*ns matrices (i, j) */
    const double* blk_B;     /* per block ns matrices */
    double newton_tol;       /* loop Newton: stop when every |dy_k| <= newton_tol (1 + |y_k|) */
    int newton_max;
    double blowup;           /* a state beyond this (or not finite) after a step: diverged */
    double blowup_y;         /* the same for the outputs */
} sd_coeffs;

typedef struct {
    long newton, jac, f, g;
} sd_counts;

typedef struct {
    int kind;        /* SD_FAIL_* */
    long step;
    double time;
    int is_output;   /* 1: index refers to y, 0: to x */
    int index;
    double value;
} sd_fail;

typedef struct {
    double xn[SD_NX], X[SD_NX], fx[SD_NX];
    double N[SD_NS_MAX][SD_NX];
    double Y[SD_NY + 1], gbuf[SD_NY + 1], r[SD_NY + 1];
    double J[SD_NY * SD_NY + 1];
    double rs[SD_NY + 1], cs[SD_NY + 1];   /* row/column scaling of the loop matrix */
    int piv[SD_NY + 1];
    const double* arg[SD_SZ_ARG];
    double* res[SD_SZ_RES];
    int iw[SD_SZ_IW + 1];
    double w[SD_SZ_W + 1];
} sd_work;

typedef void (*sd_progress)(long done, long total);

/* Solve y = g(t, x, y) phase by phase; `refresh` re-evaluates the Jacobian each
 * iteration (full Newton, used for initialisation). Returns SD_OK or SD_FAIL_*. */
int sd_solve_outputs(const sd_model* m, const sd_coeffs* c, sd_work* w, double t, const double* x,
                     double* y, int refresh, long step, sd_counts* cnt, sd_fail* fail);

/* One step from (t, x, y) to (t + h, x, y) in place. */
int sd_step(const sd_model* m, const sd_coeffs* c, sd_work* w, double t, double* x, double* y,
            long step, sd_counts* cnt, sd_fail* fail);

/* Whole run: stores grid points 0, every, 2 every, ..., and nsteps. */
int sd_run(const sd_model* m, const sd_coeffs* c, double t0, const double* x0, const double* y0,
           long nsteps, long every, double* t_out, double* x_out, double* y_out,
           sd_counts* cnt, sd_fail* fail, sd_progress progress);

#endif
