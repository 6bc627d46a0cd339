/*
 * symdae phi-function kernel: phi_k(c Z), k = 0..p, of small real matrices and the
 * coefficient matrices of an exponential Runge-Kutta tableau built from them, in C99
 * with libm only and no heap allocation (the caller passes all workspace).
 *
 *     phi_0(Z) = e^Z,   phi_k(Z) = int_0^1 e^{(1-t) Z} t^{k-1} / (k-1)! dt,
 *     phi_k(Z) = Z phi_{k+1}(Z) + I / k!                     (thesis (2.3.9a))
 *
 * Layout conventions
 *   - Matrices are dense, row-major, n x n (the layout of the blocks in sd_stepper.h).
 *   - A phi table for one argument holds p + 1 matrices: phi + k*n*n = phi_k.
 *   - A table for several scalings c[0..nc-1] holds nc such tables:
 *     phi + (ic*(p+1) + k)*n*n = phi_k(c[ic] Z).
 *   - Tableau coefficients are numbered as "entries" (SD_TAB_* below): E_0..E_{s-1},
 *     E_end, then A_ij for all i, j < s (row-major, zero on and above the diagonal), then
 *     B_i: per block, the three groups are that block's parts of blk_E, blk_A, blk_B of
 *     sd_coeffs in sd_stepper.h (sd_phi_coeffs_dense takes the three pointers).
 *
 * Algorithms (details and sources in sd_phi.c)
 *   - sd_phi_dense: Taylor approximants at Z / 2^s and the modified squaring of
 *     Skaflestad & Wright, Appl. Numer. Math. 59 (2009); degree and s from a truncation
 *     bound in the manner of Higham, SIAM J. Matrix Anal. Appl. 26 (2005).
 *   - sd_phi_2x2, sd_phi_scalar: closed forms f(Z) = a I + b (Z - mu I), mu the mean
 *     eigenvalue, a the mean and b the divided difference of phi_k over the eigenvalues.
 */
#ifndef SD_PHI_H
#define SD_PHI_H

#include <stddef.h>

/* Largest phi index p accepted by every function. */
#define SD_PHI_PMAX 6
/* Largest number of scalings c in one table (sd_phi_table, sd_tableau.nc). */
#define SD_PHI_NCMAX 16
/* Taylor degrees the dense kernel chooses from (see sd_phi_theta). */
#define SD_PHI_NDEG 4

#define SD_PHI_OK 0
#define SD_PHI_EINVAL 1     /* n < 1, p outside 0..SD_PHI_PMAX, nc > SD_PHI_NCMAX, r not 1 or 2 */
#define SD_PHI_ENONFINITE 2 /* the argument has a non-finite entry */

/* Workspace (doubles) of sd_phi_dense and sd_phi_table for an n x n argument. */
#define SD_PHI_WORK_MATRICES 7
/* Largest rank of sd_phi_coeffs_lowrank (closed forms up to 2, the dense kernel above). */
#define SD_PHI_RANK_MAX 16
#define SD_PHI_WORK(n) ((long)SD_PHI_WORK_MATRICES * (n) * (n))

/* Number of tableau entries of an s-stage method, and the index of each entry. */
#define SD_TAB_NENTRY(s) ((s) + 1 + (s) * (s) + (s))
#define SD_TAB_E(s, i) (i)                            /* E_i, i = 0..s (i = s: E_end) */
#define SD_TAB_A(s, i, j) ((s) + 1 + (i) * (s) + (j)) /* A_ij */
#define SD_TAB_B(s, i) ((s) + 1 + (s) * (s) + (i))    /* B_i */
/* Error weights D_i = b_i - bhat_i, i = 0..s (the last for the FSAL stage), after the B_i:
 * a tableau with an embedded solution has SD_TAB_NENTRY(s) + s + 1 entries. */
#define SD_TAB_D(s, i) (SD_TAB_NENTRY(s) + (i))
#define SD_TAB_NENTRY_EST(s) (SD_TAB_NENTRY(s) + (s) + 1)

/* Workspace (doubles) of sd_phi_coeffs_dense (n x n blocks) and sd_phi_coeffs_lowrank
 * (r x r cores) for a tableau with nc scalings and largest phi index pmax. */
#define SD_PHI_COEFFS_WORK(n, nc, pmax) ((long)(nc) * ((pmax) + 1) * (n) * (n) + SD_PHI_WORK(n))
#define SD_PHI_LOWRANK_WORK(r, nc, pmax) ((long)(nc) * ((pmax) + 2) * (r) * (r) + SD_PHI_WORK(r))

/* A method's coefficients as flat data: entry e is
 *     sum_{t = start[e]}^{start[e+1]-1}  w[t] * phi_{k[t]}(c[ic[t]] hS).
 * E_i is the single term (1, 0, c_i). Built by symdae/runtime/coeff_table.py. */
typedef struct {
    int ns;             /* stages s */
    int nc;             /* number of scalings */
    int pmax;           /* largest k[t], <= SD_PHI_PMAX (lowrank: < SD_PHI_PMAX) */
    int nerr;           /* error-weight entries after the B_i: 0, or ns + 1 (SD_TAB_D) */
    const double* c;    /* [nc] */
    const int* start;   /* [SD_TAB_NENTRY(ns) + 1] */
    const double* w;    /* [nterm] */
    const int* k;       /* [nterm] */
    const int* ic;      /* [nterm] */
} sd_tableau;

/* theta[p][i]: largest alpha(X) <= ||X||_1 (see sd_phi.c) at which the Taylor approximant of degree
 * sd_phi_degree[i] (of phi_p; phi_0 then has degree + p) meets the truncation bound. */
extern const int sd_phi_degree[SD_PHI_NDEG];
extern const double sd_phi_theta[SD_PHI_PMAX + 1][SD_PHI_NDEG];

/* phi_0(Z)..phi_p(Z) of an n x n matrix by scaling and modified squaring (any n >= 1).
 * phi: (p+1) n*n doubles; work: SD_PHI_WORK(n) doubles. Returns SD_PHI_*. */
int sd_phi_dense(int n, int p, const double* Z, double* phi, double* work);

/* phi_k(c[ic] Z) for nc scalings (layout above). Scalings that differ from a larger one
 * by a power of two are read off its squaring phase; c = 0 gives I/k!. n = 1 and n = 2
 * use the closed forms (work unused, may be NULL), n >= 3 the dense kernel.
 * work: SD_PHI_WORK(n). */
int sd_phi_table(int n, int p, const double* Z, int nc, const double* c, double* phi, double* work);

/* Closed forms: phi_0(z)..phi_p(z) of a real scalar, and of a real 2 x 2 matrix
 * (row-major; phi: (p+1)*4 doubles). Return SD_PHI_*. */
int sd_phi_scalar(int p, double z, double* phi);
int sd_phi_2x2(int p, const double* Z, double* phi);

/* All tableau entries for one dense n x n block hS, written as in sd_coeffs: E holds the
 * ns + 1 matrices E_0..E_{ns-1}, E_end, A the ns*ns matrices A_ij (row-major in (i, j), zero
 * for j >= i), B the ns matrices B_i followed by the nerr error weights D_i; i.e. for block b at offset off2 = sum of the earlier
 * blocks' m*m: E = blk_E + (ns+1) off2, A = blk_A + ns*ns off2, B = blk_B + ns off2.
 * Passing E, A = E + (ns+1) n*n, B = A + ns*ns n*n gives the entry order above.
 * work: SD_PHI_COEFFS_WORK(n, nc, pmax). */
int sd_phi_coeffs_dense(const sd_tableau* tab, int n, const double* hS, double* E, double* A, double* B, double* work);

/* Low-rank form, hS = V (hL) W^T with W^T V = I_r, 1 <= r <= SD_PHI_RANK_MAX: since
 *     phi_k(c hS) = I/k! + V (phi_k(c hL) - I/k!) W^T = I/k! + V (c hL) phi_{k+1}(c hL) W^T,
 * every entry is  sigma[e] I + V D_e W^T  with sigma[e] = sum_t w_t / k_t! and
 * D_e = sum_t w_t (c_t hL) phi_{k_t + 1}(c_t hL)  (no cancellation for small hL).
 * hL: r x r row-major; sigma: SD_TAB_NENTRY(ns) + nerr; D: as many r x r matrices.
 * work: SD_PHI_LOWRANK_WORK(r, nc, pmax). */
int sd_phi_coeffs_lowrank(const sd_tableau* tab, int r, const double* hL, double* sigma, double* D, double* work);

/* What a binding checks at load (symdae/runtime/binding.py): constants by name, and the fields
 * of the structs it builds by name, offset and size (field "": the struct's size). */
typedef struct {
    const char* name;
    long value;
} sd_constant;

typedef struct {
    const char* type;
    const char* field;
    long offset;
    long size;
} sd_field;

/* Entries of the tables: a constant by its name; a field of a struct, or (SD_SIZE_OF) its size. */
#define SD_CONSTANT(name) {#name, (long)(name)}
#define SD_FIELD_OF(type, field) {#type, #field, (long)offsetof(type, field), (long)sizeof(((type*)0)->field)}
#define SD_SIZE_OF(type) {#type, "", 0L, (long)sizeof(type)}

/* The kernel's constants (SD_PHI_*) and the fields of sd_tableau; return the number of entries. */
long sd_phi_constants(const sd_constant** table);
long sd_phi_fields(const sd_field** table);

#endif
