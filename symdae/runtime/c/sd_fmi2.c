/*
 * symdae FMI 2.0 Co-Simulation wrapper around the deployment API (sd_sim.h).
 *
 * Value references (modelDescription.xml lists the same): states x are 0 .. NX-1,
 * outputs y NX .. NX+NY-1, external inputs u NX+NY .. NX+NY+NU-1, parameters after them
 * (SD_NP of them, in the order of symdae's System.parameters and sd_sim_p_name).
 * Start values of the states, inputs and parameters can be set until the end of
 * initialisation (the states' start values follow x0(p) until one of them is set);
 * inputs can be set between steps.
 *
 * fmi2DoStep takes communicationStepSize / h fixed steps of the baked method (h the
 * internal step; a communication step that is not a multiple of it is an error), with the
 * inputs held constant at their values at the communication point. When an input has been
 * set since the outputs were last solved, the outputs are solved again at the current
 * time first (they may depend on the inputs directly). Failures return fmi2Error with the
 * message of symdae's SolverError through the logger, and the instance stays in the error
 * state. No heap use beyond the instance and its simulator's memory (sd_sim_size() bytes),
 * both allocated with the importer's allocateMemory callback: nothing of the model's size on
 * the stack; no dependency beyond libc and libm.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "sd_fmu.h"

#define VR_X 0
#define VR_Y (VR_X + SD_NX)
#define VR_U (VR_Y + SD_NY)
#define VR_P (VR_U + SD_NU)
#define VR_END (VR_P + SD_NP)

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } fmu_state;

typedef struct {
    sd_sim sim;
    void* memory;          /* the integrator's memory of sim: sd_sim_size() bytes */
    long memory_bytes;
    fmi2CallbackFunctions cb;
    char name[128];
    fmu_state state;
    int logging;
    int outputs_stale;     /* an input changed since the outputs were solved */
    int sim_stale;         /* initialisation mode: a start value changed since sim was set up */
    double start_time;
    double x0[SD_NX];      /* start values of the states, if set (x0_set); else x0(p) */
    int x0_set;
    double u0[SD_NU + 1];  /* start values of the inputs */
    double p[SD_NP + 1];   /* parameter values: start values, settable until the end of initialisation */
} fmu;

static void log_va(const fmi2CallbackFunctions* cb, const char* name, fmi2Status status, const char* category,
                   const char* fmt, va_list ap) {
    if (!cb->logger) return;
    char buf[1024];
    vsnprintf(buf, sizeof(buf), fmt, ap);
    /* The message goes through "%s": a '%' in it is never read as a format. */
    cb->logger(cb->componentEnvironment, name, status, category, "%s", buf);
}

static void log_msg(fmu* f, fmi2Status status, const char* category, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    log_va(&f->cb, f->name, status, category, fmt, ap);
    va_end(ap);
}

static fmi2Status fail(fmu* f, const char* fmt, const char* what) {
    log_msg(f, fmi2Error, "logStatusError", fmt, what);
    return fmi2Error;
}

/* symdae.runtime.plan.solver_error, word for word (a singular loop named by one of its outputs). */
static fmi2Status solver_failure(fmu* f) {
    const sd_fail* e = sd_sim_fail(&f->sim);
    const char* var = e->is_output ? sd_sim_y_name(e->index) : sd_sim_x_name(e->index);
    char at[96];
    snprintf(at, sizeof(at), "at step %ld (t = %.6g)", e->step, e->time);
    char msg[512];
    switch (e->kind) {
        case SD_FAIL_DIVERGED:
            snprintf(msg, sizeof(msg), "the solution diverged %s: %s '%s' = %.3g", at, e->is_output ? "output" : "state", var, e->value);
            break;
        case SD_FAIL_SINGULAR:
            /* No step suggestion: a smaller step cannot cure a singular loop. */
            f->state = ST_ERROR;
            log_msg(f, fmi2Error, "logStatusError", "I - dg/dy of the algebraic loop of output '%s' is singular %s "
                    "(output '%s' = %.3g): the system is not index 1 there, so a smaller step cannot help; the algebraic "
                    "equations of the loop do not determine its outputs there", var, at, var, e->value);
            return fmi2Error;
        case SD_FAIL_NONFINITE: {
            char where[160], value[32];
            if (e->is_output) snprintf(where, sizeof(where), "output '%s'", var);
            else snprintf(where, sizeof(where), "the right-hand side f of state '%s'", var);
            if (isnan(e->value)) snprintf(value, sizeof(value), "NaN");
            else snprintf(value, sizeof(value), "%+g", e->value);
            f->state = ST_ERROR;
            log_msg(f, fmi2Error, "logStatusError", "non-finite value (%s) first in %s %s: its expression is not defined "
                    "there (a sqrt or log of a negative number, a division by zero, an overflow); check the expression and "
                    "the values it reads there or, if the solution overshoots into that region, try a smaller step "
                    "(e.g. h = %.3g)", value, where, at, sd_sim_h() / 4);
            return fmi2Error;
        }
        case SD_FAIL_SPLIT:
            snprintf(msg, sizeof(msg), "the phi-functions of h S for these parameter values cannot be formed, or the split "
                     "that follows the solution broke down (S, the partial Jacobians or the tracked bases are not finite, "
                     "or the bases degenerated)");
            break;
        default:
            snprintf(msg, sizeof(msg), "simplified Newton did not converge in %d iterations %s, worst output '%s' = %.3g",
                     sd_the_options.newton_max, at, var, e->value);
            break;
    }
    f->state = ST_ERROR;
    if (memcmp(f->p, sd_default_p, sizeof(double) * SD_NP) == 0)
        log_msg(f, fmi2Error, "logStatusError", "%s; %s", msg, sd_fmu_suggestion);
    else  /* the export's stability prediction belongs to the exported parameter values */
        log_msg(f, fmi2Error, "logStatusError", "%s; with the exported parameter values: %s; the parameters in use differ "
                "(the stable step can be smaller: try h = %.3g or less)", msg, sd_fmu_suggestion, sd_sim_h() / 4);
    return fmi2Error;
}

static int check_state(fmu* f, const char* fn, unsigned allowed) {
    if (!f) return 0;
    if (allowed & (1u << f->state)) return 1;
    static const char* names[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};
    log_msg(f, fmi2Error, "logStatusError", "%s is not allowed in state %s", fn, names[f->state]);
    return 0;
}
#define S_(s) (1u << (s))

/* Start values: the model's start time, x0(p) and the defaults of the inputs and parameters. */
static void defaults(fmu* f) {
    f->start_time = sd_t0;
    f->x0_set = 0;
    if (SD_NU) memcpy(f->u0, sd_default_u, sizeof(double) * SD_NU);
    sd_sim_p_defaults(f->p);
    f->sim_stale = 1;
}

/* The simulation at the start values: x0 (or x0(p)), parameters p, the inputs, the start
 * time; consistent outputs there. */
static fmi2Status set_up(fmu* f) {
    if (!f->sim_stale) return fmi2OK;
    const int rc = sd_sim_init_p(&f->sim, f->memory, f->memory_bytes, f->x0_set ? f->x0 : NULL, f->p);
    if (rc == SD_SIM_FIXED_PARAMETER) {
        const int k = f->sim.bad_p;
        f->state = ST_ERROR;
        log_msg(f, fmi2Error, "logStatusError", "parameter '%s' = %.17g: the split baked into this FMU holds S for "
                "%s = %.17g (S depends on it), so it cannot change here; export again with that value, or with the "
                "declared split or one that follows the solution", sd_sim_p_name(k), f->p[k], sd_sim_p_name(k),
                sd_default_p[k]);
        return fmi2Error;
    }
    if (rc) return solver_failure(f);
    for (int k = 0; k < SD_NU; ++k) sd_sim_set_u(&f->sim, k, f->u0[k]);
    f->sim.t = f->sim.t_start = f->start_time;
    if (sd_sim_update_outputs(&f->sim)) return solver_failure(f);
    /* inputs or a start time other than the exported ones: a dominant split's bases follow them */
    if ((SD_NU && memcmp(f->u0, sd_default_u, sizeof(double) * SD_NU) != 0) || f->start_time != sd_t0)
        if (sd_sim_refine(&f->sim)) return solver_failure(f);
    f->sim_stale = 0;
    f->outputs_stale = 0;
    return fmi2OK;
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    fmu* f = (fmu*)c;
    if (!f) return fmi2Error;
    f->logging = loggingOn;
    return fmi2OK;
}

/* A message of fmi2Instantiate before the instance exists. */
static void instantiate_error(const fmi2CallbackFunctions* cb, const char* name, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    log_va(cb, name, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    const char* name = instanceName ? instanceName : "symdae";
    if (fmuType != fmi2CoSimulation) {
        instantiate_error(functions, name, "%s", "this FMU supports Co-Simulation only (fmi2CoSimulation), not Model Exchange");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, sd_fmu_guid) != 0) {
        instantiate_error(functions, name, "the GUID %s does not match this FMU's binary (modelDescription.xml and binaries "
                          "are from different exports)", fmuGUID ? fmuGUID : "(null)");
        return NULL;
    }
    /* The instance and its simulator's memory come from the importer (zeroed, as calloc). */
    fmu* f = (fmu*)functions->allocateMemory(1, sizeof(fmu));
    if (!f) return NULL;
    f->memory_bytes = sd_sim_size();
    f->memory = functions->allocateMemory(1, (size_t)f->memory_bytes);
    if (!f->memory) {
        functions->freeMemory(f);
        return NULL;
    }
    f->cb = *functions;
    snprintf(f->name, sizeof(f->name), "%s", name);
    f->logging = loggingOn;
    f->state = ST_INSTANTIATED;
    defaults(f);
    return f;
}

void fmi2FreeInstance(fmi2Component c) {
    fmu* f = (fmu*)c;
    if (!f) return;
    f->cb.freeMemory(f->memory);
    f->cb.freeMemory(f);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2SetupExperiment", S_(ST_INSTANTIATED))) return fmi2Error;
    if (!isfinite(startTime)) return fail(f, "%s", "fmi2SetupExperiment: the start time is not finite");
    f->start_time = startTime;
    f->sim_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2EnterInitializationMode", S_(ST_INSTANTIATED))) return fmi2Error;
    f->state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2ExitInitializationMode", S_(ST_INIT))) return fmi2Error;
    if (set_up(f) != fmi2OK) return fmi2Error;
    f->state = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2Terminate", S_(ST_STEP) | S_(ST_ERROR))) return fmi2Error;
    f->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fmu* f = (fmu*)c;
    if (!f) return fmi2Error;
    f->state = ST_INSTANTIATED;
    defaults(f);
    return fmi2OK;
}

/* Outputs consistent with the current inputs (after fmi2SetReal on an input). */
static fmi2Status fresh_outputs(fmu* f) {
    if (f->state == ST_INIT || f->state == ST_INSTANTIATED) return set_up(f);
    if (f->state == ST_STEP && f->outputs_stale) {
        if (sd_sim_update_outputs(&f->sim)) return solver_failure(f);
        f->outputs_stale = 0;
    }
    return fmi2OK;
}

static fmi2Status unknown_vr(fmu* f, const char* fn, unsigned r) {
    char msg[96];
    snprintf(msg, sizeof(msg), "%s: unknown value reference %u", fn, r);
    return fail(f, "%s", msg);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2GetReal", S_(ST_INIT) | S_(ST_STEP) | S_(ST_TERMINATED) | S_(ST_ERROR))) return fmi2Error;
    if (f->state != ST_ERROR && fresh_outputs(f) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        const unsigned r = vr[i];
        if (r < VR_Y) value[i] = sd_sim_x(&f->sim, (int)(r - VR_X));
        else if (r < VR_U) value[i] = sd_sim_y(&f->sim, (int)(r - VR_Y));
        else if (r < VR_P) value[i] = sd_sim_u(&f->sim, (int)(r - VR_U));
        else if (r < VR_END) value[i] = f->p[r - VR_P];
        else return unknown_vr(f, "fmi2GetReal", r);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2SetReal", S_(ST_INSTANTIATED) | S_(ST_INIT) | S_(ST_STEP))) return fmi2Error;
    const int before_run = f->state != ST_STEP;
    for (size_t i = 0; i < nvr; ++i) {
        const unsigned r = vr[i];
        if (r >= VR_END) return unknown_vr(f, "fmi2SetReal", r);
        if (!isfinite(value[i]))
            return fail(f, "fmi2SetReal: the value of %s is not finite",
                        r < VR_Y ? sd_sim_x_name(r) : r < VR_U ? sd_sim_y_name(r - VR_Y) : r < VR_P ? sd_sim_u_name(r - VR_U)
                                                                                           : sd_sim_p_name(r - VR_P));
        if (r < VR_Y) {
            if (!before_run) return fail(f, "fmi2SetReal: state '%s' can only be set before fmi2ExitInitializationMode", sd_sim_x_name(r));
            if (!f->x0_set) {
                if (set_up(f) != fmi2OK) return fmi2Error;  /* the other states keep x0(p) */
                for (int k = 0; k < SD_NX; ++k) f->x0[k] = sd_sim_x(&f->sim, k);
                f->x0_set = 1;
            }
            f->x0[r] = value[i];
            f->sim_stale = 1;
        } else if (r < VR_U) {
            return fail(f, "fmi2SetReal: '%s' is computed by the model and cannot be set", sd_sim_y_name(r - VR_Y));
        } else if (r < VR_P) {
            if (before_run) {
                f->u0[r - VR_U] = value[i];
                f->sim_stale = 1;
            } else {
                sd_sim_set_u(&f->sim, (int)(r - VR_U), value[i]);
                f->outputs_stale = 1;
            }
        } else {
            if (!before_run)
                return fail(f, "fmi2SetReal: parameter '%s' can only be set before fmi2ExitInitializationMode", sd_sim_p_name(r - VR_P));
            f->p[r - VR_P] = value[i];
            f->sim_stale = 1;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    fmu* f = (fmu*)c;
    if (!check_state(f, "fmi2DoStep", S_(ST_STEP))) return fmi2Error;
    const double h = sd_sim_h();
    char msg[256];
    if (fabs(currentCommunicationPoint - f->sim.t) > 1e-9 * (fabs(f->sim.t) + h)) {
        snprintf(msg, sizeof(msg), "fmi2DoStep at t = %.17g, but the FMU is at t = %.17g (it cannot go back or skip)",
                 currentCommunicationPoint, f->sim.t);
        return fail(f, "%s", msg);
    }
    const double ratio = communicationStepSize / h;
    const long n = (long)floor(ratio + 0.5);
    if (!(communicationStepSize > 0.0) || n < 1 || fabs(ratio - (double)n) > 1e-9 * (double)n) {
        snprintf(msg, sizeof(msg), "the communication step %.17g is not a positive multiple of the internal step h = %.17g "
                 "of this FMU; use a multiple of h (or export with another --step)", communicationStepSize, h);
        return fail(f, "%s", msg);
    }
    if (fresh_outputs(f) != fmi2OK) return fmi2Error;
    for (long k = 0; k < n; ++k)
        if (sd_sim_step(&f->sim)) return solver_failure(f);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail((fmu*)c, "%s", "fmi2CancelStep: doStep never runs asynchronously"); }

static fmi2Status no_values(fmi2Component c, const char* fn, size_t nvr) {
    if (!c) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail((fmu*)c, "%s: this FMU has only Real variables", fn);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) { return no_values(c, "fmi2GetInteger", nvr); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) { return no_values(c, "fmi2GetBoolean", nvr); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) { return no_values(c, "fmi2GetString", nvr); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) { return no_values(c, "fmi2SetInteger", nvr); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) { return no_values(c, "fmi2SetBoolean", nvr); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) { return no_values(c, "fmi2SetString", nvr); }

static fmi2Status unsupported(fmi2Component c, const char* what) {
    if (!c) return fmi2Error;
    return fail((fmu*)c, "%s is not supported by this FMU (see the capability flags in modelDescription.xml)", what);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { return unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { return unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) { return unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) { return unsupported(c, "fmi2DeSerializeFMUstate"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real dv[], fmi2Real dz[]) { return unsupported(c, "fmi2GetDirectionalDerivative"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) { return unsupported(c, "fmi2SetRealInputDerivatives"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) { return unsupported(c, "fmi2GetRealOutputDerivatives"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) { return unsupported(c, "fmi2GetStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    fmu* f = (fmu*)c;
    if (!f) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus other than fmi2LastSuccessfulTime");
    *value = f->sim.t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) { return unsupported(c, "fmi2GetIntegerStatus"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    fmu* f = (fmu*)c;
    if (!f) return fmi2Error;
    if (s != fmi2Terminated) return unsupported(c, "fmi2GetBooleanStatus other than fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) { return unsupported(c, "fmi2GetStringStatus"); }
