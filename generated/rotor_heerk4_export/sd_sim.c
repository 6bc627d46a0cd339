/* symdae deployment API; see sd_sim.h. */
#include "sd_sim.h"

#include <string.h>

int sd_sim_init(sd_sim* sim, const double* x0) {
    memset(sim, 0, sizeof(*sim));
    sim->t = sd_t0;
    memcpy(sim->x, x0 ? x0 : sd_default_x0, sizeof(double) * SD_NX);
    if (SD_NY) memcpy(sim->y, sd_default_y0, sizeof(double) * SD_NY);
    /* Full Newton (Jacobian refreshed every iteration) from the stored consistent y0. */
    return sd_solve_outputs(&sd_the_model, &sd_the_coeffs, &sim->work, sim->t, sim->x, sim->y, 1, 0,
                            &sim->counts, &sim->fail);
}

int sd_sim_step(sd_sim* sim) {
    int rc = sd_step(&sd_the_model, &sd_the_coeffs, 0, &sim->work, sim->t, sim->x, sim->y, sim->step + 1,
                     &sim->counts, &sim->fail);
    if (rc == SD_OK) {
        sim->step += 1;
        sim->t = sd_t0 + (double)sim->step * sd_the_coeffs.h;
    }
    return rc;
}

double sd_sim_h(void) { return sd_the_coeffs.h; }
int sd_sim_nx(void) { return SD_NX; }
int sd_sim_ny(void) { return SD_NY; }
double sd_sim_x(const sd_sim* sim, int i) { return (i >= 0 && i < SD_NX) ? sim->x[i] : 0.0; }
double sd_sim_y(const sd_sim* sim, int i) { return (i >= 0 && i < SD_NY) ? sim->y[i] : 0.0; }
const char* sd_sim_x_name(int i) { return (i >= 0 && i < SD_NX) ? sd_x_names[i] : ""; }
const char* sd_sim_y_name(int i) { return (i >= 0 && i < SD_NY) ? sd_y_names[i] : ""; }
