/* Example: simulate from t0 to T_END and print CSV (t, states, outputs).
 * Usage: ./rotor_sim [-p NAME=VALUE]... [T_END=10.0] [EVERY=1]
 *   -p NAME=VALUE  set a parameter (global name; repeatable; default values in sd_data.c)
 *   EVERY          print every k-th step */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sd_sim.h"

static sd_sim sim;                                     /* static: no heap, no large stack frame */
static double memory[SD_SIM_MEMORY / sizeof(double)];  /* the integrator's memory (sd_stepper.h) */

static void row(void) {
    printf("%.17g", sim.t);
    for (int i = 0; i < sd_sim_nx(); ++i) printf(",%.17g", sd_sim_x(&sim, i));
    for (int i = 0; i < sd_sim_ny(); ++i) printf(",%.17g", sd_sim_y(&sim, i));
    printf("\n");
}

/* "NAME=VALUE" into p; 0, or 1 with a message naming the option. */
static int set_param(double* p, const char* item) {
    const char* eq = strchr(item, '=');
    char name[128];
    if (!eq || eq == item || (size_t)(eq - item) >= sizeof name) {
        fprintf(stderr, "-p %s: expected NAME=VALUE\n", item);
        return 1;
    }
    memcpy(name, item, (size_t)(eq - item));
    name[eq - item] = '\0';
    const int k = sd_sim_p_index(name);
    if (k < 0) {
        fprintf(stderr, "-p %s: unknown parameter '%s' (parameters:", item, name);
        for (int i = 0; i < sd_sim_np(); ++i) fprintf(stderr, " %s", sd_sim_p_name(i));
        fprintf(stderr, ")\n");
        return 1;
    }
    char* end = 0;
    const double v = strtod(eq + 1, &end);
    if (end == eq + 1 || *end != '\0' || !isfinite(v)) {
        fprintf(stderr, "-p %s: the value of '%s' must be a finite number\n", item, name);
        return 1;
    }
    p[k] = v;
    return 0;
}

int main(int argc, char** argv) {
    double p[SD_NP + 1];
    sd_sim_p_defaults(p);
    int a = 1;
    for (; a < argc && strcmp(argv[a], "-p") == 0; a += 2) {
        if (a + 1 >= argc) {
            fprintf(stderr, "-p needs NAME=VALUE\n");
            return 1;
        }
        if (set_param(p, argv[a + 1])) return 1;
    }
    const double t_end = argc > a ? atof(argv[a]) : 10.0;
    const long every = argc > a + 1 ? atol(argv[a + 1]) : 1;
    const int rc0 = sd_sim_init_p(&sim, memory, sizeof memory, NULL, p);
    if (rc0 == SD_SIM_FIXED_PARAMETER) {
        fprintf(stderr, "-p %s=%.17g: the split baked into this bundle holds S for %s = %.17g (S depends on it); export "
                "again with that value, or with the declared split or one that follows the solution\n",
                sd_sim_p_name(sim.bad_p), p[sim.bad_p], sd_sim_p_name(sim.bad_p), sd_default_p[sim.bad_p]);
        return 2;
    }
    if (rc0) {
        fprintf(stderr, "initialisation failed (code %d): output %d\n", sd_sim_fail(&sim)->kind, sd_sim_fail(&sim)->index);
        return 2;
    }
    printf("t");
    for (int i = 0; i < sd_sim_nx(); ++i) printf(",%s", sd_sim_x_name(i));
    for (int i = 0; i < sd_sim_ny(); ++i) printf(",%s", sd_sim_y_name(i));
    printf("\n");
    row();
    const long n_steps = (long)((t_end - sd_t0) / sd_sim_h() + 0.5);
    for (long n = 1; n <= n_steps; ++n) {
        int rc = sd_sim_step(&sim);
        if (rc) {
            const sd_fail* e = sd_sim_fail(&sim);
            fprintf(stderr, "step %ld (t = %g) failed with code %d at %s %s = %g\n", e->step, e->time, rc,
                    e->is_output ? "output" : "state", e->is_output ? sd_sim_y_name(e->index) : sd_sim_x_name(e->index),
                    e->value);
            return 3;
        }
        if (n % every == 0 || n == n_steps) row();
    }
    return 0;
}
