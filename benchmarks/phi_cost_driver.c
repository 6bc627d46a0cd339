/* Timing loops for benchmarks/phi_cost.py: each function calls one sd_phi.h entry point
 * `reps` times on the same argument and returns the mean wall time per call in seconds
 * (CLOCK_MONOTONIC), so no Python call overhead enters the measurement. */
#define _POSIX_C_SOURCE 199309L
#include <time.h>

#include "sd_phi.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double bench_dense(int n, int p, const double* Z, long reps, double* phi, double* work) {
    const double t0 = now();
    for (long i = 0; i < reps; ++i) sd_phi_dense(n, p, Z, phi, work);
    return (now() - t0) / (double)reps;
}

double bench_pair(int p, const double* Z, long reps, double* phi) {
    const double t0 = now();
    for (long i = 0; i < reps; ++i) sd_phi_2x2(p, Z, phi);
    return (now() - t0) / (double)reps;
}

double bench_coeffs_dense(const sd_tableau* tab, int n, const double* hS, long reps, double* coef, double* work) {
    const long nn = (long)n * n, ns = tab->ns;
    double* A = coef + (ns + 1) * nn;
    double* B = A + ns * ns * nn;
    const double t0 = now();
    for (long i = 0; i < reps; ++i) sd_phi_coeffs_dense(tab, n, hS, coef, A, B, work);
    return (now() - t0) / (double)reps;
}

double bench_coeffs_lowrank(const sd_tableau* tab, int r, const double* hL, long reps, double* sigma, double* D, double* work) {
    const double t0 = now();
    for (long i = 0; i < reps; ++i) sd_phi_coeffs_lowrank(tab, r, hL, sigma, D, work);
    return (now() - t0) / (double)reps;
}
