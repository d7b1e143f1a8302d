/* One plant instance: see delta_plant_instance.h. */
#define DP_DEFINE_VARIABLES /* the tables of the generated delta_plant_variables.h live here */
#include "delta_plant_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MSG 1024

static const char *const phase_names[] = {"instantiated", "initialization mode", "running", "terminated",
                                          "failed"};

void dp_log(const dp_instance *inst, dp_status status, const char *format, ...) {
    if (!inst->log) return;
    if (status == DP_OK && !inst->logging_on) return;
    char message[MSG];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    static const char *const categories[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal"};
    inst->log(inst->log_context, status, categories[status], message);
}

static void set_defaults(dp_state *s) {
    memset(s, 0, sizeof *s);
    s->phase = DP_INSTANTIATED;
    for (unsigned vr = 0; vr < DP_N_VR; vr++) s->r[vr] = dp_var_starts[vr];
    s->substeps = DP_SUBSTEPS_START;
    strcpy(s->passive_link_split, DP_PASSIVE_LINK_SPLIT_START);
}

dp_instance *dp_new(const char *model_name, const char *instance_name, int logging_on, dp_log_fn log,
                    void *log_context) {
    dp_instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    const char *name = instance_name ? instance_name : "";
    inst->instance_name = malloc(strlen(name) + 1);
    if (!inst->instance_name) {
        free(inst);
        return NULL;
    }
    strcpy(inst->instance_name, name);
    inst->model_name = model_name;
    inst->logging_on = logging_on;
    inst->log = log;
    inst->log_context = log_context;
    set_defaults(&inst->s);
    return inst;
}

void dp_free(dp_instance *inst) {
    if (!inst) return;
    free(inst->instance_name);
    free(inst);
}

void dp_reset(dp_instance *inst) { set_defaults(&inst->s); }

dp_status dp_require(const dp_instance *inst, int allowed, const char *function) {
    if (allowed & DP_IN(inst->s.phase)) return DP_OK;
    dp_log(inst, DP_ERROR, "%s '%s': %s must not be called when the instance is %s", inst->model_name,
           inst->instance_name, function, phase_names[inst->s.phase]);
    return DP_ERROR;
}

dp_status dp_no_such_variable(const dp_instance *inst, const char *type, unsigned vr) {
    dp_log(inst, DP_ERROR, "%s '%s': there is no %s variable with value reference %u", inst->model_name,
           inst->instance_name, type, vr);
    return DP_ERROR;
}

/* r[x, y, z] = p (m), which agrees with r[theta] from now on. */
static void store_position(dp_state *s, const double p[3]) {
    s->r[DP_VR_x] = p[0];
    s->r[DP_VR_y] = p[1];
    s->r[DP_VR_z] = p[2];
    s->position_valid = 1;
}

static void format_vector(const double v[3], char *buf, size_t n) {
    char a[40], b[40], c[40];
    snprintf(a, sizeof a, "%.6g", v[0]);
    snprintf(b, sizeof b, "%.6g", v[1]);
    snprintf(c, sizeof c, "%.6g", v[2]);
    snprintf(buf, n, "(%s, %s, %s)", a, b, c);
}

/* The checks of DeltaPlant.exit_initialization_mode, in its order; fills s from the start values. */
static int initialise_state(dp_state *s, char *msg, size_t n) {
    if (s->substeps < 1) {
        snprintf(msg, n, "substeps=%d must be an integer >= 1", s->substeps);
        return 1;
    }
    const double *r = s->r;
    const dp_params p = {r[DP_VR_la], r[DP_VR_lb], r[DP_VR_R], r[DP_VR_r], r[DP_VR_m_p], r[DP_VR_m_b],
                         r[DP_VR_m_l], r[DP_VR_I_m], r[DP_VR_m_c], r[DP_VR_payload], r[DP_VR_g],
                         s->passive_link_split};
    if (dp_check_params(&p, msg, n)) return 1;
    dp_model_init(&s->model, &p);
    if (dp_model_friction(&s->model, &r[DP_VR_friction_viscous_1], &r[DP_VR_friction_coulomb_1],
                          r[DP_VR_friction_smoothing], msg, n))
        return 1;
    char bad[MSG] = "";
    for (unsigned vr = DP_VR_theta0_1; vr < DP_VR_theta0_1 + 6; vr++) { /* theta0[1..3], omega0[1..3] */
        if (!isfinite(r[vr])) {
            char v[40];
            dp_repr(r[vr], v, sizeof v);
            size_t used = strlen(bad);
            snprintf(bad + used, sizeof bad - used, "%s%s = %s", used ? ", " : "", dp_var_names[vr], v);
        }
    }
    if (bad[0]) {
        snprintf(msg, n, "initial state must be finite: %s", bad);
        return 1;
    }
    double theta[3], p_out[3];
    for (int i = 0; i < 3; i++) {
        theta[i] = r[DP_VR_theta0_1 + i];
        s->r[DP_VR_theta_1 + i] = theta[i];
        s->r[DP_VR_omega_1 + i] = r[DP_VR_omega0_1 + i];
    }
    if (dp_position(&s->model, theta, p_out) != DP_MODEL_OK) {
        char v[160];
        format_vector(theta, v, sizeof v);
        snprintf(msg, n, "joint angles theta = %s rad do not close the kinematic chains (no assembly)", v);
        return 1;
    }
    store_position(s, p_out);
    s->derivatives_valid = 0;
    return 0;
}

static const char *failure_text(int status, const double theta[3], char *buf, size_t n) {
    if (status == DP_NO_ASSEMBLY) {
        if (theta) {
            char v[160];
            format_vector(theta, v, sizeof v);
            snprintf(buf, n, "joint angles theta = %s rad do not close the kinematic chains (no assembly)", v);
        } else {
            snprintf(buf, n, "joint angles do not close the kinematic chains (no assembly)");
        }
    } else {
        snprintf(buf, n, "singular pose: a division by zero or a non-finite state");
    }
    return buf;
}

static dp_status update_position(dp_instance *inst) {
    dp_state *s = &inst->s;
    if (s->position_valid) return DP_OK;
    double p[3];
    const double *theta = &s->r[DP_VR_theta_1];
    const int st = dp_position(&s->model, theta, p);
    if (st != DP_MODEL_OK) {
        char why[MSG];
        dp_log(inst, DP_DISCARD, "%s '%s': no platform position at t = %.6g s: %s (the robot left its workspace)",
               inst->model_name, inst->instance_name, s->time, failure_text(st, theta, why, sizeof why));
        return DP_DISCARD;
    }
    store_position(s, p);
    return DP_OK;
}

static dp_status update_derivatives(dp_instance *inst) {
    dp_state *s = &inst->s;
    if (s->derivatives_valid) return DP_OK;
    double acc[3];
    const double *theta = &s->r[DP_VR_theta_1], *omega = &s->r[DP_VR_omega_1], *tau = &s->r[DP_VR_tau_1];
    const int st = dp_acceleration(&s->model, theta, omega, tau, acc);
    if (st != DP_MODEL_OK) {
        char why[MSG];
        dp_log(inst, DP_DISCARD, "%s '%s': no derivatives at t = %.6g s: %s (the robot left its workspace)",
               inst->model_name, inst->instance_name, s->time, failure_text(st, theta, why, sizeof why));
        return DP_DISCARD;
    }
    for (int i = 0; i < 3; i++) {
        s->r[DP_VR_der_theta_1 + i] = omega[i];
        s->r[DP_VR_der_omega_1 + i] = acc[i];
    }
    s->derivatives_valid = 1;
    return DP_OK;
}

/* DP_OK before the end of initialization, else an error: the parameter `name` is fixed. */
static dp_status require_before_running(const dp_instance *inst, const char *name) {
    if (inst->s.phase == DP_INSTANTIATED || inst->s.phase == DP_INITIALIZATION) return DP_OK;
    dp_log(inst, DP_ERROR, "%s '%s': %s is a fixed parameter: it can only be set before the end of initialization",
           inst->model_name, inst->instance_name, name);
    return DP_ERROR;
}

static int is_calculated(unsigned vr) {
    return dp_var_kinds[vr] == DP_KIND_OUTPUT || dp_var_kinds[vr] == DP_KIND_LOCAL;
}

dp_status dp_get_real(dp_instance *inst, unsigned vr, double *value) {
    if (vr >= DP_N_VR || dp_var_types[vr] != DP_TYPE_REAL || dp_var_kinds[vr] == DP_KIND_NONE)
        return dp_no_such_variable(inst, "Real", vr);
    dp_state *s = &inst->s;
    if (dp_var_kinds[vr] == DP_KIND_INDEPENDENT) {
        *value = s->time;
        return DP_OK;
    }
    if (!is_calculated(vr)) {
        *value = s->r[vr];
        return DP_OK;
    }
    if (s->phase == DP_INSTANTIATED || s->phase == DP_INITIALIZATION) {
        /* initial unknowns: computed from the current start values, without leaving the phase */
        dp_instance trial = *inst;
        char msg[MSG];
        if (initialise_state(&trial.s, msg, sizeof msg)) {
            dp_log(inst, DP_ERROR, "%s '%s': cannot compute %s from the start values: %s", inst->model_name,
                   inst->instance_name, dp_var_names[vr], msg);
            return DP_ERROR;
        }
        const dp_status st = update_derivatives(&trial);
        if (st != DP_OK) return st;
        *value = trial.s.r[vr];
        return DP_OK;
    }
    if (s->phase == DP_FAILED) {
        *value = s->r[vr];
        return DP_OK;
    }
    dp_status st = DP_OK;
    if (vr == DP_VR_x || vr == DP_VR_y || vr == DP_VR_z) st = update_position(inst);
    else if (dp_var_kinds[vr] == DP_KIND_LOCAL) st = update_derivatives(inst);
    if (st != DP_OK) return st;
    *value = s->r[vr];
    return DP_OK;
}

dp_status dp_set_real(dp_instance *inst, unsigned vr, double value) {
    if (vr >= DP_N_VR || dp_var_types[vr] != DP_TYPE_REAL || dp_var_kinds[vr] == DP_KIND_NONE)
        return dp_no_such_variable(inst, "Real", vr);
    dp_state *s = &inst->s;
    switch (dp_var_kinds[vr]) {
    case DP_KIND_PARAMETER:
        if (require_before_running(inst, dp_var_names[vr]) != DP_OK) return DP_ERROR;
        s->r[vr] = value;
        return DP_OK;
    case DP_KIND_INPUT:
        if (s->phase == DP_TERMINATED || s->phase == DP_FAILED) {
            dp_log(inst, DP_ERROR, "%s '%s': %s cannot be set when the instance is %s", inst->model_name,
                   inst->instance_name, dp_var_names[vr], phase_names[s->phase]);
            return DP_ERROR;
        }
        /* a non-finite torque is reported by the step that would use it (as the Python plant does) */
        if (s->r[vr] != value) s->derivatives_valid = 0;
        s->r[vr] = value;
        return DP_OK;
    default:
        dp_log(inst, DP_ERROR, "%s '%s': %s is not an input or a parameter and cannot be set", inst->model_name,
               inst->instance_name, dp_var_names[vr]);
        return DP_ERROR;
    }
}

dp_status dp_get_integer(dp_instance *inst, unsigned vr, int *value) {
    if (vr != DP_VR_substeps) return dp_no_such_variable(inst, "Integer", vr);
    *value = inst->s.substeps;
    return DP_OK;
}

dp_status dp_set_integer(dp_instance *inst, unsigned vr, int value) {
    if (vr != DP_VR_substeps) return dp_no_such_variable(inst, "Integer", vr);
    if (require_before_running(inst, dp_var_names[vr]) != DP_OK) return DP_ERROR;
    inst->s.substeps = value;
    return DP_OK;
}

static int is_string(unsigned vr) {
    return vr < DP_N_VR && dp_var_types[vr] == DP_TYPE_STRING && dp_var_kinds[vr] != DP_KIND_NONE;
}

dp_status dp_get_string(dp_instance *inst, unsigned vr, const char **value) {
    if (!is_string(vr)) return dp_no_such_variable(inst, "String", vr);
    *value = inst->s.passive_link_split; /* the only String variable */
    return DP_OK;
}

dp_status dp_set_string(dp_instance *inst, unsigned vr, const char *value) {
    if (!is_string(vr)) return dp_no_such_variable(inst, "String", vr);
    if (require_before_running(inst, dp_var_names[vr]) != DP_OK) return DP_ERROR;
    if (!value) {
        dp_log(inst, DP_ERROR, "%s '%s': %s cannot be set to NULL", inst->model_name, inst->instance_name,
               dp_var_names[vr]);
        return DP_ERROR;
    }
    const size_t n = strlen(value);
    if (n > DP_STRING_MAX) {
        /* no valid value is this long; shorter ones are checked (and named) at the end of initialization */
        dp_log(inst, DP_ERROR, "%s '%s': a value of %zu bytes for %s is too long (at most %d bytes)",
               inst->model_name, inst->instance_name, n, dp_var_names[vr], DP_STRING_MAX);
        return DP_ERROR;
    }
    memcpy(inst->s.passive_link_split, value, n + 1);
    return DP_OK;
}

dp_status dp_enter_initialization(dp_instance *inst, double start_time) {
    if (dp_require(inst, DP_IN(DP_INSTANTIATED), "EnterInitializationMode") != DP_OK) return DP_ERROR;
    inst->s.time = start_time;
    inst->s.phase = DP_INITIALIZATION;
    return DP_OK;
}

dp_status dp_exit_initialization(dp_instance *inst) {
    if (dp_require(inst, DP_IN(DP_INITIALIZATION), "ExitInitializationMode") != DP_OK) return DP_ERROR;
    char msg[MSG];
    if (initialise_state(&inst->s, msg, sizeof msg)) {
        dp_log(inst, DP_ERROR, "%s '%s' could not initialise at t = %.6g s: %s", inst->model_name,
               inst->instance_name, inst->s.time, msg);
        inst->s.phase = DP_FAILED;
        return DP_ERROR;
    }
    inst->s.phase = DP_RUNNING;
    inst->s.continuous_time_mode = 0; /* ME: event mode after initialization */
    return DP_OK;
}

dp_status dp_terminate(dp_instance *inst) {
    if (dp_require(inst, DP_IN(DP_RUNNING) | DP_IN(DP_FAILED), "Terminate") != DP_OK) return DP_ERROR;
    inst->s.phase = DP_TERMINATED;
    return DP_OK;
}

dp_status dp_do_step(dp_instance *inst, double t, double h) {
    dp_state *s = &inst->s;
    if (dp_require(inst, DP_IN(DP_RUNNING), "DoStep") != DP_OK) return DP_ERROR;
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t)) {
        dp_log(inst, DP_ERROR, "%s '%s': communication step from t = %.6g s of h = %.6g s: h must be finite and "
               "> 0", inst->model_name, inst->instance_name, t, h);
        return DP_ERROR;
    }
    for (int i = 0; i < 3; i++) {
        const double v = s->r[DP_VR_tau_1 + i];
        if (!isfinite(v)) {
            char text[40];
            dp_repr(v, text, sizeof text);
            dp_log(inst, DP_DISCARD, "%s '%s': input %s = %s at t = %.6g s is not finite", inst->model_name,
                   inst->instance_name, dp_var_names[DP_VR_tau_1 + i], text, t);
            return DP_DISCARD;
        }
    }
    double theta[3], omega[3], p[3];
    memcpy(theta, &s->r[DP_VR_theta_1], sizeof theta);
    memcpy(omega, &s->r[DP_VR_omega_1], sizeof omega);
    char stiff[MSG];
    const int substeps = dp_stable_substeps(&s->model, h, s->substeps, stiff, sizeof stiff);
    if (substeps < 0) {
        dp_log(inst, DP_DISCARD, "%s '%s': step from t = %.6g s refused: %s", inst->model_name, inst->instance_name,
               t, stiff);
        return DP_DISCARD;
    }
    int st = dp_rk4_step(&s->model, theta, omega, &s->r[DP_VR_tau_1], h, substeps);
    const double *named = NULL;
    if (st == DP_MODEL_OK) {
        st = dp_position(&s->model, theta, p);
        named = theta;
    }
    if (st != DP_MODEL_OK) {
        char why[MSG];
        dp_log(inst, DP_DISCARD, "%s '%s': integration failed on [%.6g, %.6g] s: %s (the robot left its workspace)",
               inst->model_name, inst->instance_name, t, t + h, failure_text(st, named, why, sizeof why));
        return DP_DISCARD;
    }
    memcpy(&s->r[DP_VR_theta_1], theta, sizeof theta);
    memcpy(&s->r[DP_VR_omega_1], omega, sizeof omega);
    store_position(s, p);
    s->derivatives_valid = 0;
    s->time = t + h;
    return DP_OK;
}

static dp_status check_nx(const dp_instance *inst, size_t nx, const char *function) {
    if (nx == DP_NX) return DP_OK;
    dp_log(inst, DP_ERROR, "%s '%s': %s with %zu states; the model has %d", inst->model_name, inst->instance_name,
           function, nx, DP_NX);
    return DP_ERROR;
}

dp_status dp_set_time(dp_instance *inst, double t) {
    inst->s.time = t;
    return DP_OK;
}

dp_status dp_set_states(dp_instance *inst, const double x[], size_t nx) {
    if (check_nx(inst, nx, "SetContinuousStates") != DP_OK) return DP_ERROR;
    dp_state *s = &inst->s;
    for (int i = 0; i < 3; i++) {
        s->r[DP_VR_theta_1 + i] = x[i];
        s->r[DP_VR_omega_1 + i] = x[3 + i];
    }
    s->position_valid = s->derivatives_valid = 0;
    return DP_OK;
}

dp_status dp_get_states(dp_instance *inst, double x[], size_t nx) {
    const int allowed = DP_IN(DP_INITIALIZATION) | DP_IN(DP_RUNNING) | DP_IN(DP_TERMINATED) | DP_IN(DP_FAILED);
    if (dp_require(inst, allowed, "GetContinuousStates") != DP_OK) return DP_ERROR;
    if (check_nx(inst, nx, "GetContinuousStates") != DP_OK) return DP_ERROR;
    /* in initialization mode the states are their start values theta0, omega0 */
    const int init = inst->s.phase == DP_INITIALIZATION;
    for (int i = 0; i < 3; i++) {
        x[i] = inst->s.r[(init ? DP_VR_theta0_1 : DP_VR_theta_1) + i];
        x[3 + i] = inst->s.r[(init ? DP_VR_omega0_1 : DP_VR_omega_1) + i];
    }
    return DP_OK;
}

dp_status dp_get_derivatives(dp_instance *inst, double dx[], size_t nx) {
    const int allowed = DP_IN(DP_RUNNING) | DP_IN(DP_TERMINATED);
    if (dp_require(inst, allowed, "GetDerivatives") != DP_OK) return DP_ERROR;
    if (check_nx(inst, nx, "GetDerivatives") != DP_OK) return DP_ERROR;
    const dp_status st = update_derivatives(inst);
    if (st != DP_OK) return st;
    for (int i = 0; i < 3; i++) {
        dx[i] = inst->s.r[DP_VR_der_theta_1 + i];
        dx[3 + i] = inst->s.r[DP_VR_der_omega_1 + i];
    }
    return DP_OK;
}

dp_status dp_get_nominals(dp_instance *inst, double x[], size_t nx) {
    if (check_nx(inst, nx, "GetNominalsOfContinuousStates") != DP_OK) return DP_ERROR;
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return DP_OK;
}

/* ---- FMU state ---- */

static const char magic[8] = {'D', 'P', 'N', 'A', 'T', 'I', 'V', '2'}; /* 2: with passive_link_split */

dp_status dp_state_get(const dp_instance *inst, void **state) {
    if (!state) return DP_ERROR;
    if (*state) { /* re-use a state the environment passes back */
        *(dp_state *)*state = inst->s;
        return DP_OK;
    }
    dp_state *copy = malloc(sizeof *copy);
    if (!copy) {
        dp_log(inst, DP_ERROR, "%s '%s': out of memory for an FMU state", inst->model_name, inst->instance_name);
        return DP_ERROR;
    }
    *copy = inst->s;
    *state = copy;
    return DP_OK;
}

void dp_state_free(void **state) {
    if (!state) return;
    free(*state);
    *state = NULL;
}

dp_status dp_state_restore(dp_instance *inst, const dp_state *state) {
    if (!state) {
        dp_log(inst, DP_ERROR, "%s '%s': no FMU state to restore (NULL)", inst->model_name, inst->instance_name);
        return DP_ERROR;
    }
    inst->s = *state;
    return DP_OK;
}

size_t dp_serialized_size(void) { return sizeof magic + sizeof(unsigned) + sizeof(dp_state); }

dp_status dp_serialize(const dp_instance *inst, const dp_state *state, unsigned char *buffer, size_t size) {
    if (!state || size < dp_serialized_size()) {
        dp_log(inst, DP_ERROR, "%s '%s': cannot serialize the FMU state into %zu bytes (%zu needed)",
               inst->model_name, inst->instance_name, size, dp_serialized_size());
        return DP_ERROR;
    }
    const unsigned n = (unsigned)sizeof(dp_state);
    memcpy(buffer, magic, sizeof magic);
    memcpy(buffer + sizeof magic, &n, sizeof n);
    memcpy(buffer + sizeof magic + sizeof n, state, sizeof *state);
    return DP_OK;
}

dp_status dp_state_deserialize(const dp_instance *inst, const unsigned char *buffer, size_t size, void **state) {
    unsigned n = 0;
    if (size == dp_serialized_size()) memcpy(&n, buffer + sizeof magic, sizeof n);
    if (size != dp_serialized_size() || memcmp(buffer, magic, sizeof magic) != 0 || n != sizeof(dp_state)) {
        dp_log(inst, DP_ERROR, "%s '%s': the serialized FMU state (%zu bytes) was not written by this FMU",
               inst->model_name, inst->instance_name, size);
        return DP_ERROR;
    }
    dp_state *copy = malloc(sizeof *copy);
    if (!copy) {
        dp_log(inst, DP_ERROR, "%s '%s': out of memory for an FMU state", inst->model_name, inst->instance_name);
        return DP_ERROR;
    }
    memcpy(copy, buffer + sizeof magic + sizeof n, sizeof *copy);
    free(*state);
    *state = copy;
    return DP_OK;
}
