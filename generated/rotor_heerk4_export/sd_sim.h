/*
 * symdae deployment API: a fixed-step simulator with no heap allocation.
 *
 *     static sd_sim sim;                                   (static or global: it holds p and S(p))
 *     static double memory[SD_SIM_MEMORY / sizeof(double)];  (the integrator's memory, sd_stepper.h)
 *     if (sd_sim_init(&sim, memory, sizeof memory, NULL)) ...  (NULL: the model's x0; y0 solved)
 *     while (sim.t < t_end) if (sd_sim_step(&sim)) ...      (sd_sim_fail(&sim) says why)
 *     double phi1 = sd_sim_x(&sim, 2);                     (indices: sd_sim_x_name(i))
 *
 * The memory is the caller's: static as above (SD_SIM_MEMORY bytes, a constant expression),
 * or allocated (sd_sim_size() bytes, the same number, e.g. an FMU's allocateMemory).
 * Parameters are run-time data (sd_sim_init_p): start from the defaults, change some,
 *
 *     double p[SD_NP + 1];
 *     sd_sim_p_defaults(p);
 *     p[sd_sim_p_index("Ks")] = 3e6;           (-1 for an unknown name)
 *     if (sd_sim_init_p(&sim, memory, sizeof memory, NULL, p)) ...   (x0 and y0 for these values)
 *
 * The method, the step size h and the split are baked into the bundle (sd_data.c). What
 * happens to S when parameters change (sd_sim_init_p; symdae.export.bundle.recomputed_parameters):
 * the declared split recomputes S(p) and, when it differs from the baked one, the
 * phi-function coefficients in C (sd_coefficients); a split that follows the solution
 * (relinearised, dominant) forms S from the partial Jacobians at the parameters in use, a
 * dominant one after refining its exported bases for them and for another initial state
 * (sd_sim_refine); any other
 * constant split holds J(t0, x0) at the exported values, so the parameters that J depends on
 * are fixed: other values of them are refused (SD_SIM_FIXED_PARAMETER, sim->bad_p names it),
 * and a stale S never runs.
 * External inputs are held constant over a step at the values sd_sim_set_u gave them
 * (initially their defaults); sd_sim_update_outputs solves the outputs again for new ones.
 * Return codes: SD_OK (0), SD_FAIL_DIVERGED, SD_FAIL_NEWTON, SD_FAIL_SINGULAR,
 * SD_FAIL_NONFINITE, SD_FAIL_SPLIT (the coefficients of the new S could not be formed),
 * SD_FAIL_MEMORY (less memory than sd_sim_size()), SD_SIM_FIXED_PARAMETER (a parameter
 * the baked S depends on was given another value: sd_sim_p_name(sim->bad_p)).
 * An sd_sim and its memory point into each other: do not copy one, start another with
 * sd_sim_init.
 */
#ifndef SD_SIM_H
#define SD_SIM_H

#include "sd_model.h"
#include "sd_stepper.h"
#include "sd_data.h"

/* Bytes of an sd_sim's memory: the integrator of the baked model, method and split (a
 * constant expression of the dimensions SD_DIM_* of sd_data.h; sd_sim_size() at run time). */
#define SD_SIM_MEMORY SD_INTEGRATOR_BYTES(SD_DIM_CONST)

typedef struct {
    double t;            /* current time: t_start + step h */
    double t_start;      /* start time (sd_t0 after sd_sim_init) */
    long step;           /* steps taken */
    double p[SD_NP + 1]; /* parameter values of this simulation */
    double u[SD_NU + 1]; /* external inputs, held constant over a step (sd_sim_set_u) */
    double x0[SD_NX];    /* the initial state x0(p) */
    double blk_S[SD_BLK_NN + 1];  /* S(p) of the dense blocks */
    double params_w[SD_PARAMS_SZ_W + 1];
    int params_iw[SD_PARAMS_SZ_IW + 1];
    sd_inputs inputs;    /* a one-row table over u */
    sd_split split;      /* the baked split with blk_S */
    sd_integrator* integ;  /* in the caller's memory */
    int bad_p;           /* SD_SIM_FIXED_PARAMETER: the parameter (index) refused, else -1 */
} sd_sim;

/* sd_sim_init_p: a parameter that the baked S depends on has another value than the exported one. */
#define SD_SIM_FIXED_PARAMETER 100

extern const sd_model sd_the_model;
extern const sd_method sd_the_method;
extern const sd_split sd_the_split;
extern const sd_options sd_the_options;
extern const double sd_h;
extern const double sd_the_set[];
extern const double sd_t0;
extern const double sd_default_p[];
extern const int sd_fixed_p[];     /* [SD_NFIXED_P] the parameters the baked S depends on (recomputed_parameters) */
extern const double sd_default_y0[];
extern const double sd_default_u[];
extern const char* const sd_x_names[];
extern const char* const sd_y_names[];
extern const char* const sd_p_names[];
extern const char* const sd_u_names[];

/* Bytes of memory sd_sim_init needs (SD_SIM_MEMORY). */
long sd_sim_size(void);
/* Start at t0 with x0 (NULL: the model's initial state) and the default parameters; memory:
 * `bytes` bytes (at least sd_sim_size()), aligned for double. */
int sd_sim_init(sd_sim* sim, void* memory, long bytes, const double* x0);
/* The same with parameter values p (SD_NP of them, order sd_sim_p_name; NULL: the defaults). */
int sd_sim_init_p(sd_sim* sim, void* memory, long bytes, const double* x0, const double* p);
/* A dominant split: refine its bases at the current (t, x, y) and inputs (sd_refine_split,
 * SD_REFINE_ITERATIONS subspace iterations; a no-op for other splits). sd_sim_init_p does it
 * for parameters or an initial state other than the exported ones; call it after changing
 * the inputs or the start time before the first step (the FMU does). */
int sd_sim_refine(sd_sim* sim);
/* Solve the outputs again at the current (t, x) with the current inputs (after sd_sim_set_u). */
int sd_sim_update_outputs(sd_sim* sim);
/* Advance one step of size sd_sim_h(). */
int sd_sim_step(sd_sim* sim);
/* Where and why the last call failed. */
const sd_fail* sd_sim_fail(const sd_sim* sim);
double sd_sim_h(void);
int sd_sim_nx(void);
int sd_sim_ny(void);
int sd_sim_np(void);
int sd_sim_nu(void);
double sd_sim_u(const sd_sim* sim, int i);
void sd_sim_set_u(sd_sim* sim, int i, double value);
const char* sd_sim_u_name(int i);
double sd_sim_x(const sd_sim* sim, int i);
double sd_sim_y(const sd_sim* sim, int i);
const char* sd_sim_x_name(int i);
const char* sd_sim_y_name(int i);
const char* sd_sim_p_name(int i);
/* Index of a parameter by its global name, or -1. */
int sd_sim_p_index(const char* name);
/* Copy the default parameter values into p (SD_NP doubles). */
void sd_sim_p_defaults(double* p);

#endif
