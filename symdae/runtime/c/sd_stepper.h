/*
 * symdae C stepper: half-explicit (exponential) Runge-Kutta methods for
 *     x' = S x + fbar(t, x, y),   y = g(t, x, y)      (index 1)
 * The same scheme as symdae/runtime/reference.py (see its docstring and
 * symdae/methods/tableau.py):
 *     X_i = E_i x_n + h sum_{j<i} A_ij N_j,  Y_i solved at (t_n + c_i h, X_i),
 *     N_i = f(t_i, X_i, Y_i) - S X_i,        x_{n+1} = E_end x_n + h sum_i B_i N_i.
 * S is block diagonal: states whose S rows/columns are zero share scalar coefficients
 * (a_ij(0) I, sd_method); the other states form small dense blocks with their own
 * matrices, or (large symmetric blocks, sd_modal) are advanced in the eigenbasis of their
 * block, where every coefficient is diagonal; or S follows the solution (sd_split.kind).
 *
 * The integrator object, in the manner of CVODE's memory (CVodeCreate, CVodeSetUserData,
 * CVode(mem, tout, ...)): the library reports the memory a model, method and split need,
 * the caller owns it (a static array, an FMU's allocateMemory, a NumPy buffer), and every
 * array of the run is laid out inside it. Nothing is allocated, and nothing of the model's
 * size lives on the C stack:
 *
 *     long bytes = sd_integrator_size(&model, &method, &split, nslot);
 *     sd_integrator* it = memory;                        (bytes of it, aligned for double)
 *     if (sd_integrator_init(it, bytes, &model, &method, &split, nslot)) ...   (SD_FAIL_MEMORY, SD_FAIL_SPLIT)
 *     sd_set_options(it, &options);
 *     sd_set_data(it, p, inputs);                        (parameter values, input table)
 *     if (sd_reset(it, t0, x0, y_guess)) ...             (consistent outputs at t0)
 *     sd_steps(it, t0, h, n, every, &out);               (n fixed steps of h)
 *     sd_evolve(it, &adapt, &out);                       (or steps chosen by the error control)
 *     sd_report_of(it)->counts, ->stats, ->fail;  sd_state_x(it), sd_state_y(it)
 *
 * The integrator points to the model, method and split (and the parameters and inputs of
 * sd_set_data); they must outlive it. After changing the values a split points to (S of
 * other parameters), call sd_split_changed: the coefficient sets cached for each step
 * size are computed again.
 */
#ifndef SD_STEPPER_H
#define SD_STEPPER_H

#include "sd_phi.h"

/* Largest rank of a dominant split (the closed-form 2 x 2 inverses of update_dominant). */
#define SD_RANK_MAX 16
/* Most coefficient sets an integrator caches (one per step size, least recently used replaced). */
#define SD_NSLOT_MAX 16
/* Steps of the step lattice per factor of two (sd_controller.lattice). */
#define SD_LATTICE 8

#define SD_OK 0
#define SD_FAIL_DIVERGED 1
#define SD_FAIL_NEWTON 2
#define SD_FAIL_SINGULAR 3
#define SD_FAIL_SPLIT 4      /* the coefficients of S could not be formed, or a state-following split updated */
#define SD_FAIL_STEPSIZE 5   /* adaptive run: the step size fell below h_min_rel max(|t|, |t_end - t0|) */
#define SD_FAIL_MAXSTEPS 6   /* adaptive run: more attempted steps than sd_adapt.max_steps */
#define SD_FAIL_NONFINITE 7  /* a non-finite value first in an output, its dg/dy row, or the f of a state */
#define SD_FAIL_MEMORY 8     /* sd_integrator_init: less memory than sd_integrator_size */
#define SD_MORE 100          /* sd_evolve: an output buffer is full; call again to continue */

/* Split kinds (symdae.splits.SplitKind). */
#define SD_SPLIT_CONSTANT 0
#define SD_SPLIT_RELINEARISED 1
#define SD_SPLIT_DOMINANT 2

/* A generated model function; its arguments are (t, x, y, p, u), see set_args in sd_stepper.c. */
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

/* A model (generated, <model>_table.c, with designated initialisers). */
typedef struct {
    int nx, ny, nu, nphase;
    sd_fn f;                 /* full right-hand side f(t, x, y, p, u) */
    sd_fn f_rows;            /* the rows `rows` of f (or 0): all others are linear in x with constant coefficients */
    int nrows;
    const int* rows;         /* [nrows] ascending */
    sd_fn jacobians;         /* (f_x, f_y, g_x, g_y) dense column-major, or 0: splits that follow the solution need it */
    const sd_phase* phases;
    const char* const* x_names;
    const char* const* y_names;
    const char* const* u_names;
    int sz_arg, sz_res, sz_iw, sz_w;  /* work sizes of the generated functions */
} sd_model;

/* u(t) from the caller (an adaptive run of signals that are not tables: symdae/runtime/inputs.py);
 * piece: the time whose row interval its table signals use (sd_integrator.piece_t), or NAN. */
typedef void (*sd_input_fn)(double t, double piece, double* u);

/* The external inputs u(t) of a run: n >= 1 rows (t_k, u_k) with non-decreasing t_k,
 * interpolated linearly and held constant outside [t_0, t_{n-1}]; where two rows share a
 * time the later one holds from then on. One row: constant inputs (an FMU's communication
 * step). Or, where fn is set, u(t) = fn(t) and the rows are not read. Every model function
 * is called with u at its time (symdae/runtime/inputs.py). */
typedef struct {
    long n;
    const double* t;         /* [n] */
    const double* v;         /* [n * nu] row-major */
    sd_input_fn fn;          /* NULL: the rows */
} sd_inputs;

/* A method: its coefficient terms (phi-functions of h S, sd_tableau) and its scalar
 * coefficients at S = 0, which the states outside the blocks of S share. */
typedef struct {
    const sd_tableau* tab;   /* with the error weights D_i (tab->nerr) when it has an embedded solution */
    const double* c;         /* [ns] stage nodes */
    const double* az;        /* [ns*ns] row-major scalar a_ij */
    const double* bz;        /* [ns] scalar b_i */
    const double* dz;        /* [ns+1] scalar error weights d_i = b_i - bhat_i (i = ns: FSAL stage), or NULL */
    int nsol;                /* the stages the solution needs (b_i = 0 after them: run only for the estimate) */
} sd_method;

/* Modal blocks: a block with a real basis P of its invariant subspaces, S_b P = P B, B block
 * diagonal with npair 2 x 2 blocks (pair j on modes 2j, 2j+1: B = pair[4j..4j+3] row-major,
 * B[0] = 0) followed by 1 x 1 ones (mode k: lam[k]), is advanced in z = P^-1 x_b, where every
 * tableau entry is alpha I + gamma B on a pair (coef[e*m + 2j] = alpha, coef[e*m + 2j + 1] =
 * gamma) and diagonal on a single mode (coef[e*m + k] at h lam_k). P = D Q (Q[r*m + k]: state
 * r, mode k); for a block symmetric up to a diagonal scaling D = diag(d) > 0 and Q orthogonal,
 * so P^-1 = Q^T D^-1 (general = 0; d = 1 for a symmetric block); otherwise d = 1 and the block's
 * P^-1 is given, transposed, in W (general = 1: W[r*m + k] = (P^-1)[k, r]).
 * A stage needs x only where the model reads it (positions `read` of the block) and N only
 * where it can be nonzero (positions `row`), so a step costs O(m) per read or row instead
 * of the O(m^2) of dense matrices; the whole block is formed (x_b = P z) only when the
 * step is stored.
 * With `sparse`, f is evaluated by sd_model.f_rows: N is exactly zero outside sd_model.rows
 * (the plan checked that S equals the constant Jacobian of every other row), and
 * state_blk/state_pos locate each row's block for S X (-1: zero group; 0..nblk-1: dense
 * block; nblk + b: modal block b). Without it, read and row list every position. */
typedef struct {
    int nmod;
    const int* size;         /* [nmod] */
    const int* idx;          /* [sum sizes] state indices, block after block */
    const double* Q;         /* per block m*m */
    const double* lam;       /* [sum sizes] the single modes' eigenvalues (0 on pairs) */
    const double* d;         /* [sum sizes] the diagonal scaling D (1 for a symmetric or general block) */
    const int* npair;        /* [nmod] pairs at the start of each block */
    const double* pair;      /* [4 * sum npair] their 2 x 2 blocks of B */
    const int* general;      /* [nmod] 1: P^-1 is in W */
    const double* W;         /* per general block m*m, (P^-1)^T */
    const int* nread;        /* [nmod] */
    const int* read;         /* per block nread[b] positions */
    const int* nrow;         /* [nmod] */
    const int* row;          /* per block nrow[b] positions */
    int sparse;
    const int* state_blk;    /* [nx] (sparse only) */
    const int* state_pos;    /* [nx] (sparse only) */
    int nother;
    const int* other;        /* [nother] ascending: the states outside the modal blocks */
} sd_modal;

/* The split x' = S x + (f - S x) of a run.
 * SD_SPLIT_CONSTANT: S is block diagonal, its dense blocks (blk_*) and modal blocks (modal);
 * every other state has S = 0. The coefficients of h S_b are computed by the integrator
 * (sd_phi_coeffs_dense; diagonal for modal blocks) for each step size, or given
 * (sd_set_coefficients).
 * A split that follows the solution (Hochbruck, Ostermann & Schweitzer, SIAM J. Numer.
 * Anal. 47 (2009)): each step is an exponential RK step with a constant S, S_n computed
 * from the reduced Jacobian J = f_x + f_y dG/dx at (t_n, x_n, y_n) at the start of every
 * update_every-th step (the first step of every sd_steps call, and of an adaptive run,
 * included):
 *   SD_SPLIT_RELINEARISED: S_n = J; the coefficients of the one dense block of all states
 *                 are recomputed by sd_phi_coeffs_dense;
 *   SD_SPLIT_DOMINANT: S_n = V L Wt^T, the rank-r part of J on its dominant invariant subspace
 *                 (Wt^T V = I), tracked by `iterations` steps of subspace iteration on the
 *                 balanced B = D^-1 J D and B^T from the previous orthonormal bases Vb, Wb
 *                 (D = diag(scale): a fixed diagonal of powers of two from the balancing of
 *                 J(t0, x0); without it the rotor's stiff pair makes J V lose 8 digits); then
 *                 V = D Vb, Wt = D^-1 Wb (Wb^T Vb)^-T; the r x r coefficient cores by
 *                 sd_phi_coeffs_lowrank, applied in O(n r). V0, W0: the initial bases
 *                 (row-major nx x rank), read by sd_reset.
 * Both need sd_model.jacobians; the blocks are unused (nblk = 0, modal = NULL). */
typedef struct {
    int kind;                /* SD_SPLIT_* */
    int nblk;                /* dense blocks of S */
    const int* blk_size;     /* [nblk] */
    const int* blk_idx;      /* [sum sizes] state indices, block after block */
    const double* blk_S;     /* per block m*m, row-major */
    const sd_modal* modal;   /* modal blocks (NULL: none) */
    int update_every;
    int rank;
    int iterations;
    const double* scale;     /* [nx] */
    const double* V0;        /* [nx * rank] */
    const double* W0;        /* [nx * rank] */
} sd_split;

/* Solver settings (sd_set_options). */
typedef struct {
    double newton_tol;       /* stage Newton: stop when every |dy_k| <= newton_tol (1 + |y_k|) */
    int newton_max;
    double init_tol;         /* the same for the consistent outputs (full Newton: sd_reset, sd_update_outputs) */
    int init_max;
    double blowup_factor;    /* diverged: a state beyond factor (1 + max|x0|), an output beyond factor (1 + max|y0|), or not finite */
} sd_options;

/* Error control of an adaptive run (sd_evolve): the weighted RMS norm of the local error estimate,
 *     err = sqrt(mean_i (est_i / (atol_i + rtol max(|x_n,i|, |x_n+1,i|)))^2),
 * a step accepted when err <= 1; the PI controller of Gustafsson, Lundh & Soederlind (BIT 28,
 * 1988) as in Hairer & Wanner, Solving ODEs II, Sec. IV.2 / Hairer, Norsett & Wanner I,
 * Sec. II.4 (eq. 4.13):
 *     h_new = h min(fac_max, max(fac_min, safety e^(alpha/q) err_prev^(beta/q))),  e = max(err, err_min),
 * no growth right after a rejection, err_prev = max(err, err_floor) (err_floor before the first
 * step); a rejected step retries with max(fac_min, safety err^(reject_alpha/q)) h, a stage Newton
 * failure, divergence or a non-finite value with fail_factor h. Steps are rounded down to the
 * lattice h0 lattice[j] 2^k (lattice[j] = 2^(j/SD_LATTICE)), so that coefficients of exponential methods
 * repeat and are cached; a step below h_min_rel max(|t|, |t_end - t0|) fails. Steps end exactly
 * on the output times (a target less than two steps away is reached in two even steps, never
 * with a sliver). The values: symdae.runtime.controller.Controller. */
typedef struct {
    double safety;
    double alpha;
    double beta;
    double fac_max;
    double fac_min;
    double reject_alpha;
    double fail_factor;
    double err_floor;
    double err_min;
    double h_min_rel;
    double lattice[SD_LATTICE];
} sd_controller;

typedef struct {
    double rtol;
    const double* atol;      /* [nx] */
    double h0;               /* first step, the origin of the step lattice */
    double h_max;
    double t_end;
    long max_steps;          /* attempted steps (accepted and rejected) */
    const double* grid;      /* output times, ascending, last == t_end; NULL: every accepted step */
    long ngrid;
    const double* stops;     /* times a step must end at (the rows of the input table), ascending; NULL: none.
                              * Within a step the inputs follow the row interval that holds its middle, so a
                              * step ending at a jump sees the values before it; after it y is solved again. */
    long nstops;
    int dense;               /* 1: the rows at grid times inside a step by cubic Hermite interpolation of x between
                              * its ends (x and f = x' there), y solved there; the steps end only at stops and
                              * t_end. A step with a grid time inside must also meet the tolerance with the
                              * interpolation's error (estimated from the change of the cubic's third derivative
                              * since the last step); where it does not, or is not predicted to, the step ends
                              * at the next grid time instead. 0: every grid time ends a step */
    int order;               /* q, the power of h in the estimate */
    sd_controller control;
} sd_adapt;

typedef void (*sd_progress)(long done, long total);

/* Where sd_steps and sd_evolve store what they compute (any pointer may be NULL where unused). */
typedef struct {
    long cap;                /* rows t, x, y (and z) can hold */
    double* t;               /* [cap] */
    double* x;               /* [cap * nx] */
    double* y;               /* [cap * ny] */
    double* z;               /* fixed steps with modal blocks: [cap * modal states], their modal coordinates,
                              * in place of the blocks' states, which are then not formed (NULL: the states) */
    long rows;               /* rows written by the last call */
    long cap_steps;          /* sd_evolve: every accepted step's end time and size */
    double* step_t;
    double* step_h;
    long steps;              /* written by the last call */
    double* est_sum;         /* [nx]: the sum over the steps of |local error estimate| (an embedded method; NULL: none) */
    double* est_max;         /* [nx]: its largest value */
    double* x_absmax;        /* [nx]: the largest |x| per state over the stored rows, raised by each call (NULL:
                              * not kept; with z, the blocks' states are not formed and their entries not raised) */
    sd_progress progress;    /* called as progress(done, total) during the call, or NULL */
} sd_output;

typedef struct {
    long newton, jac, f, g;
} sd_counts;

typedef struct {
    long accepted;           /* steps taken since sd_reset */
    long rejected;           /* adaptive: rejected attempts */
    long coeff_sets;         /* coefficient sets computed */
    double h_min, h_max;     /* adaptive: smallest and largest accepted step */
} sd_stats;

typedef struct {
    int kind;                /* SD_FAIL_* */
    long step;
    double time;
    int is_output;           /* 1: index refers to y, 0: to x */
    int index;
    double value;
} sd_fail;

typedef struct {
    sd_counts counts;        /* work since sd_reset (its consistent outputs not included) */
    sd_stats stats;
    sd_fail fail;            /* where and why the last call failed */
} sd_report;

/* The sizes an integrator's arrays are laid out for (sd_integrator_size). */
typedef struct {
    long nx, ny, nu, nrows;
    long nloop, nlu, nloopn;       /* largest algebraic loop, sum of the loops' n^2 and n */
    long sz_arg, sz_res, sz_iw, sz_w;
    long ns, nentry, nc, pmax;     /* stages, coefficient entries (error weights included), tableau scalings, phi index */
    long blk_nn, blk_m;            /* sum of the dense blocks' m^2, largest m (at least 1) */
    long nmod;                     /* states in modal blocks */
    long track;                    /* 1: S follows the solution */
    long nslot;                    /* coefficient sets cached */
} sd_dims;

/* The arrays of an integrator, in memory order: ENTRY(type, name, count), the count in terms
 * of the dimensions D(name) of sd_dims. The one list of them: sd_integrator's fields, its size
 * (SD_INTEGRATOR_BYTES) and its layout (sd_integrator_init) are all expanded from it. */
#define SD_SET_DOUBLES(D) (D(nentry) * (D(blk_nn) + D(nmod)))
#define SD_MAX_(a, b) ((a) > (b) ? (a) : (b))
#define SD_SCRATCH_DOUBLES(D) SD_MAX_(D(blk_m) * D(blk_m) + SD_PHI_COEFFS_WORK(D(blk_m), D(nc), D(pmax)), \
                                      4 * D(nentry) + 4 + SD_PHI_COEFFS_WORK(2, D(nc), D(pmax)))
#define SD_TRACK_WORK_DOUBLES(D) SD_MAX_(SD_MAX_(SD_PHI_COEFFS_WORK(D(nx), D(nc), D(pmax)), SD_PHI_LOWRANK_WORK(SD_RANK_MAX, D(nc), D(pmax))), \
                                         2 * (D(ny) * SD_RANK_MAX + 1) + D(ny) + 1)
#define SD_INTEGRATOR_ARRAYS(ENTRY, D)                                                                          \
    /* the state and the trial state of an adaptive step */                                                    \
    ENTRY(double, x, D(nx)) ENTRY(double, y, D(ny) + 1) ENTRY(double, xt, D(nx)) ENTRY(double, yt, D(ny) + 1)   \
    /* one step: x_n, the stage value, f there, the stages N_j (and the FSAL stage), the estimate */            \
    ENTRY(double, xn, D(nx)) ENTRY(double, Xi, D(nx)) ENTRY(double, fx, D(nx)) ENTRY(double, N, (D(ns) + 1) * D(nx)) \
    ENTRY(double, est, D(nx)) ENTRY(double, fr, D(nrows) + 1) ENTRY(double, fsal, D(nx)) ENTRY(double, fnext, D(nx)) \
    /* dense output: the third derivative of the trial step's cubic and of the last accepted one's */        \
    ENTRY(double, p3, D(nx)) ENTRY(double, p3_prev, D(nx))                                                     \
    ENTRY(double, proj, (D(ns) + 2) * SD_RANK_MAX)                                                             \
    /* modal coordinates of x_n, x_{n+1} and the stage; B z; P^-1 N_j */                                     \
    ENTRY(double, z, D(nmod)) ENTRY(double, znew, D(nmod)) ENTRY(double, zs, D(nmod)) ENTRY(double, lz, D(nmod)) \
    ENTRY(double, zeta, (D(ns) + 1) * D(nmod))                                                                 \
    /* the outputs of a stage and the loop Newton iteration (equilibrated LU of the largest loop) */           \
    ENTRY(double, Y, D(ny) + 1) ENTRY(double, gbuf, D(ny) + 1) ENTRY(double, r, D(ny) + 1)                     \
    ENTRY(double, J, D(nloop) * D(nloop) + 1) ENTRY(double, rs, D(nloop) + 1) ENTRY(double, cs, D(nloop) + 1)  \
    ENTRY(int, piv, D(nloop) + 1)                                                                              \
    /* arguments and work of the generated functions */                                                       \
    ENTRY(double, u, D(nu) + 1) ENTRY(const double*, arg, D(sz_arg)) ENTRY(double*, res, D(sz_res))            \
    ENTRY(int, iw, D(sz_iw) + 1) ENTRY(double, w, D(sz_w) + 1)                                                 \
    /* coefficient sets (one per cached step size) and the scratch that computes them */                      \
    ENTRY(double, sets, D(nslot) * SD_SET_DOUBLES(D)) ENTRY(double, slot_h, D(nslot)) ENTRY(long, slot_used, D(nslot)) \
    ENTRY(double, scratch, SD_SCRATCH_DOUBLES(D))                                                              \
    /* a split that follows the solution */                                                                   \
    ENTRY(double, tr_d, D(track) * D(nx)) ENTRY(double, tr_Vb, D(track) * D(nx) * SD_RANK_MAX)                 \
    ENTRY(double, tr_Wb, D(track) * D(nx) * SD_RANK_MAX) ENTRY(double, tr_V, D(track) * D(nx) * SD_RANK_MAX)    \
    ENTRY(double, tr_Wt, D(track) * D(nx) * SD_RANK_MAX) ENTRY(double, tr_PV, D(track) * D(nx) * SD_RANK_MAX)   \
    ENTRY(double, tr_PW, D(track) * D(nx) * SD_RANK_MAX) ENTRY(double, tr_U, D(track) * D(nx) * SD_RANK_MAX)    \
    ENTRY(double, tr_L, SD_RANK_MAX * SD_RANK_MAX) ENTRY(double, tr_hL, SD_RANK_MAX * SD_RANK_MAX)             \
    ENTRY(double, tr_sigma, D(track) * D(nentry)) ENTRY(double, tr_D, D(track) * D(nentry) * SD_RANK_MAX * SD_RANK_MAX) \
    ENTRY(double, tr_J, D(track) * D(nx) * D(nx)) ENTRY(double, tr_S, D(track) * D(nx) * D(nx))                \
    ENTRY(double, tr_hS, D(track) * D(nx) * D(nx)) ENTRY(double, tr_coef, D(track) * D(nentry) * D(nx) * D(nx)) \
    ENTRY(int, tr_ident, D(track) * D(nx)) ENTRY(double, tr_fx, D(track) * D(nx) * D(nx))                     \
    ENTRY(double, tr_fy, D(track) * (D(nx) * D(ny) + 1)) ENTRY(double, tr_gx, D(track) * (D(ny) * D(nx) + 1))   \
    ENTRY(double, tr_gy, D(track) * (D(ny) * D(ny) + 1)) ENTRY(double, tr_dG, D(track) * (D(ny) * D(nx) + 1))   \
    ENTRY(double, tr_lu, D(track) * (D(nlu) + 1)) ENTRY(double, tr_rs, D(track) * (D(nloopn) + 1))             \
    ENTRY(double, tr_cs, D(track) * (D(nloopn) + 1)) ENTRY(int, tr_piv, D(track) * (D(nloopn) + 1))             \
    ENTRY(double, tr_work, D(track) * SD_TRACK_WORK_DOUBLES(D))

#define SD_ARRAY_FIELD(type, name, count) type* name;

/* The integrator (the head of the caller's memory; its arrays follow it). Read it through the
 * functions below; its fields are the stepper's. */
typedef struct sd_integrator {
    const sd_model* model;
    const sd_method* method;
    const sd_split* split;
    sd_options opt;
    const double* p;             /* parameter values: argument p of every generated call */
    const sd_inputs* inputs;     /* NULL: every input is 0 */
    sd_dims dims;
    long bytes;
    sd_report report;
    double t;                    /* time of the state x, y */
    double t0;                   /* of sd_reset */
    double blowup, blowup_y;     /* divergence limits of the run */
    long cursor;                 /* row of the last input lookup (any value is safe) */
    double piece_t;              /* adaptive step: the time that picks the input rows' interval (NAN: the lookup's time) */
    int u_valid;                 /* sd_inputs.fn: u holds its values at (u_t, u_piece) */
    double u_t, u_piece;
    int fsal_valid;              /* fsal holds f at (fsal_t, x, y): the next step's stage 0 */
    double fsal_t;
    double h;                    /* the step size of the current coefficient set */
    const double* set;           /* the current set: the dense blocks' entries, then the modal ones (set_modal) */
    const double* set_modal;
    long clock;                  /* use counter of the sets (least recently used replaced) */
    long since, updates;         /* a split that follows the solution: steps since and number of updates */
    double steps_h;              /* the step of the last sd_steps call (0 after sd_reset, sd_set_state) */
    double h_coef;               /* the step size its coefficients are for */
    int started, reject_prev, worst;  /* adaptive run: the controller's state between sd_evolve calls */
    double h_next, err_prev;
    long next_grid, next_stop, attempts;
    int p3_valid;                /* dense output: p3_prev holds the last accepted step's (of size h_prev) */
    double h_prev;
    int eint_valid, land;        /* eint: the interpolation error of the last step that could estimate it (of size
                                  * h_eint); land: the next step ends at the next grid time */
    double eint, h_eint;
    SD_INTEGRATOR_ARRAYS(SD_ARRAY_FIELD, SD_DIM_NONE)
} sd_integrator;

#define SD_ALIGNED(bytes) (((bytes) + 15L) / 16L * 16L)
#define SD_ARRAY_BYTES(type, name, count) + SD_ALIGNED((long)sizeof(type) * (long)(count))
/* The bytes of an integrator whose dimensions D(name) are constant expressions (a bundle's static
 * memory: D(name) expands to SD_DIM_<name>); sd_integrator_size computes the same at run time. */
#define SD_DIM_CONST(name) SD_DIM_##name
#define SD_INTEGRATOR_BYTES(D) (SD_ALIGNED((long)sizeof(sd_integrator)) SD_INTEGRATOR_ARRAYS(SD_ARRAY_BYTES, D))

/* Bytes of memory an integrator of this model, method, split and number of coefficient sets
 * (1..SD_NSLOT_MAX) needs. */
long sd_integrator_size(const sd_model* m, const sd_method* method, const sd_split* split, int nslot);
/* Lay an integrator out in the caller's memory `it` (`bytes` of it, aligned for double).
 * Returns SD_OK, SD_FAIL_MEMORY (fewer bytes than sd_integrator_size, or nslot outside
 * 1..SD_NSLOT_MAX), or SD_FAIL_SPLIT (a split that follows the solution without
 * sd_model.jacobians, or with invalid settings). Options and data must be set before sd_reset. */
int sd_integrator_init(sd_integrator* it, long bytes, const sd_model* m, const sd_method* method, const sd_split* split,
                       int nslot);
void sd_set_options(sd_integrator* it, const sd_options* opt);
/* Parameter values p (sd_model's order) and the input table (NULL: every input 0) of the runs. */
void sd_set_data(sd_integrator* it, const double* p, const sd_inputs* inputs);
/* The values the split points to changed: forget the cached coefficient sets. */
void sd_split_changed(sd_integrator* it);

/* Start a run at (t0, x0): the outputs solved by full Newton (the Jacobian refreshed every
 * iteration, options init_tol and init_max) from y_guess (NULL: zeros), the counters and
 * statistics zeroed, the divergence limits set for x0 and these outputs, a state-following
 * split started from its initial bases. Returns SD_OK or SD_FAIL_* (report->fail, step 0). */
int sd_reset(sd_integrator* it, double t0, const double* x0, const double* y_guess);
/* Replace the outputs of the state by consistent values solved elsewhere (the output
 * divergence limit follows them). */
void sd_set_outputs(sd_integrator* it, const double* y);
/* Continue from (t, x, y) (consistent values given by the caller). */
void sd_set_state(sd_integrator* it, double t, const double* x, const double* y);
/* Solve the outputs again at (t, x) by full Newton from the current ones (after the inputs
 * changed); the state's time becomes t. Returns SD_OK or SD_FAIL_*. */
int sd_update_outputs(sd_integrator* it, double t);

/* The matrix I - dg_L/dy_L (column-major) of every algebraic loop at the current state, one
 * after another into out (the sum of the loops' n^2 doubles): what index 1 is judged on. */
void sd_loop_matrices(sd_integrator* it, double* out);

/* Make the coefficient set of the step size h current: a cached one, or one computed from S
 * (sd_phi_coeffs_dense; diagonal entries for modal blocks), replacing the least recently used.
 * Returns SD_OK, or SD_FAIL_SPLIT (report->fail) if h S is not finite. */
int sd_coefficients(sd_integrator* it, double h);
/* Cache a coefficient set computed elsewhere for the step size h (a bundle's baked one):
 * per dense block, in order, the block's nentry m x m matrices (row-major) in the entry
 * order of sd_phi.h (E_0..E_{s-1}, E_end, A_ij, B_i, D_i); no modal blocks. */
void sd_set_coefficients(sd_integrator* it, double h, const double* set);

/* A dominant split (no-op for another kind): `iterations` steps of its subspace iteration on
 * the reduced Jacobian at the current state (after sd_reset), kept as the bases the next
 * update starts from. For initial bases computed for other parameter values (a deployed
 * artefact started with new ones): they converge to the dominant subspace at these values.
 * Returns SD_OK or SD_FAIL_SPLIT (the partial Jacobians are not finite, or the bases break down). */
int sd_refine_split(sd_integrator* it, int iterations);

/* nsteps fixed steps of size h from the current state, at t0 + k h (k = 0..nsteps-1); the
 * first step evaluates its stage 0 (no FSAL value from before the call). A state-following
 * split is updated every update_every steps counted from sd_reset or sd_set_state, and at the
 * first step of a call whose h differs from the previous call's: calls of one step each
 * (sd_sim_step) update it where one call of all the steps does. With out (may be NULL: nothing stored), stores the steps
 * every, 2 every, ..., and the last into rows 0, 1, ... of out->t, x, y (out->rows of them);
 * with out->est_sum and out->est_max (and an embedded method) every step also computes the
 * local error estimate h sum_i D_i N_i (FSAL stage: the next step's stage 0, so no extra f
 * evaluation but one at the end) and accumulates |estimate| per state into est_sum and its
 * maximum into est_max; the solution is bit-identical to a run without them.
 * With out->z (modal blocks only) the states of the modal blocks are not formed at all:
 * each stored row gets their modal coordinates z instead (the blocks' states in sd_modal
 * order) and the caller forms x_b = D Q z for all stored rows at once (one matrix product
 * per block); the error estimate of a modal block is accumulated per mode (est_sum/est_max
 * at the block's k-th state hold mode k's) and the caller bounds the states' values by
 * |D Q| times them. Returns SD_OK or SD_FAIL_* (report->fail; step numbers count from sd_reset). */
int sd_steps(sd_integrator* it, double t0, double h, long nsteps, long every, sd_output* out);

/* Steps chosen by the error control (sd_adapt) from the state of sd_reset to a->t_end.
 * Stores the output times (or every accepted step) into out->t, x, y (out->cap rows;
 * out->rows written by this call), every accepted step's end time and size into
 * out->step_t, step_h (out->cap_steps; out->steps written) and accumulates the estimate
 * per state into out->est_sum, est_max (required). Returns SD_OK at t_end, SD_MORE when a
 * buffer is full (call again with the same settings and emptied buffers), or SD_FAIL_*. */
int sd_evolve(sd_integrator* it, const sd_adapt* a, sd_output* out);

const sd_report* sd_report_of(const sd_integrator* it);
/* The current coefficient set (sd_coefficients): the dense blocks' entries as in
 * sd_set_coefficients, then per modal block its nentry m diagonal entries (coef[e*m + k]). */
const double* sd_current_set(const sd_integrator* it);
/* The current state (nx states, ny outputs). */
double* sd_state_x(sd_integrator* it);
double* sd_state_y(sd_integrator* it);
double sd_state_t(const sd_integrator* it);

/* What the binding checks at load (symdae/runtime/binding.py): the constants above by name,
 * and every field of the structs it builds or reads by name, offset and size (with a
 * field "" for each struct's size). Return the number of entries. */
long sd_constants(const sd_constant** table);
long sd_fields(const sd_field** table);

#endif
