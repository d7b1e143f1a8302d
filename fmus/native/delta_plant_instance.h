/* One plant instance, independent of the FMI version: variables, checks, step.
 *
 * fmi2_plant.c and fmi3_plant.c are thin wrappers around these functions. The
 * contract is that of the pythonfmu DeltaPlant (fmus/sources/delta_plant_fmu.py):
 * tau (N*m) is held over each communication step [t, t + h], which is integrated
 * with `substeps` RK4 steps; outputs (theta rad, omega rad/s, x y z m) are the
 * state at the end of the step and FK of it (no direct feedthrough).
 *
 * Value references come from delta_plant_variables.h, which fmus/native/build.py
 * generates from the same table as modelDescription.xml.
 */
#ifndef DELTA_PLANT_INSTANCE_H
#define DELTA_PLANT_INSTANCE_H

#include <stddef.h>

#include "delta_plant_model.h"
#include "delta_plant_variables.h"

/* Same numbering as fmi2Status and fmi3Status. */
typedef enum { DP_OK = 0, DP_WARNING = 1, DP_DISCARD = 2, DP_ERROR = 3, DP_FATAL = 4 } dp_status;

typedef enum {
    DP_INSTANTIATED = 0,
    DP_INITIALIZATION = 1,
    DP_RUNNING = 2,      /* CS: step mode; ME: event or continuous-time mode */
    DP_TERMINATED = 3,
    DP_FAILED = 4        /* initialisation failed: only reset, terminate, free and getters */
} dp_phase;

/* Everything an FMU state saves and restores: plain data, copied and serialised bytewise. */
typedef struct {
    int phase;                 /* dp_phase */
    int continuous_time_mode;  /* ME: 1 in continuous-time mode, 0 in event mode */
    double time;               /* s */
    double r[DP_N_VR];         /* every Real variable by value reference (parameters, inputs, outputs, locals) */
    int substeps;
    char passive_link_split[DP_STRING_MAX + 1]; /* the String parameter, NUL-terminated */
    dp_model model;            /* constants derived from the parameters at initialisation */
    int position_valid;        /* r[x, y, z] agree with r[theta] */
    int derivatives_valid;     /* r[der(...)] agree with theta, omega, tau */
} dp_state;

typedef void (*dp_log_fn)(void *context, dp_status status, const char *category, const char *message);

typedef struct {
    dp_state s;
    const char *model_name;
    char *instance_name;
    int logging_on;
    dp_log_fn log;
    void *log_context;
} dp_instance;

dp_instance *dp_new(const char *model_name, const char *instance_name, int logging_on, dp_log_fn log,
                    void *log_context);
void dp_free(dp_instance *inst);
void dp_reset(dp_instance *inst);
void dp_log(const dp_instance *inst, dp_status status, const char *format, ...);

/* Getting and setting variables (one value each). */
dp_status dp_get_real(dp_instance *inst, unsigned vr, double *value);
dp_status dp_set_real(dp_instance *inst, unsigned vr, double value);
dp_status dp_get_integer(dp_instance *inst, unsigned vr, int *value);
dp_status dp_set_integer(dp_instance *inst, unsigned vr, int value);
/* *value points into the instance: valid until the next call that sets it, restores a state or resets. */
dp_status dp_get_string(dp_instance *inst, unsigned vr, const char **value);
dp_status dp_set_string(dp_instance *inst, unsigned vr, const char *value);
/* An error naming the variable when vr is not a variable of this type. */
dp_status dp_no_such_variable(const dp_instance *inst, const char *type, unsigned vr);

/* Life cycle. */
dp_status dp_enter_initialization(dp_instance *inst, double start_time);
dp_status dp_exit_initialization(dp_instance *inst);
dp_status dp_terminate(dp_instance *inst);

/* Co-simulation: advance from t by h > 0; on fmi Discard the state is unchanged. */
dp_status dp_do_step(dp_instance *inst, double t, double h);

/* Model exchange: states x = (theta[1..3], omega[1..3]); the caller checks the mode. */
#define DP_NX 6
dp_status dp_set_time(dp_instance *inst, double t);
dp_status dp_set_states(dp_instance *inst, const double x[], size_t nx);
dp_status dp_get_states(dp_instance *inst, double x[], size_t nx);
dp_status dp_get_derivatives(dp_instance *inst, double dx[], size_t nx);
dp_status dp_get_nominals(dp_instance *inst, double x[], size_t nx);

/* FMU state: a copy of dp_state; serialised as a tagged byte string. *state is an fmi2FMUstate or
 * fmi3FMUState (void *): NULL or a state that dp_state_get or dp_state_deserialize made. */
dp_status dp_state_get(const dp_instance *inst, void **state); /* into *state, or a new copy when NULL */
dp_status dp_state_restore(dp_instance *inst, const dp_state *state);
void dp_state_free(void **state);                               /* and *state = NULL; state may be NULL */
size_t dp_serialized_size(void);
dp_status dp_serialize(const dp_instance *inst, const dp_state *state, unsigned char *buffer, size_t size);
/* a new state from buffer into *state (the one it held is freed); *state is unchanged on error */
dp_status dp_state_deserialize(const dp_instance *inst, const unsigned char *buffer, size_t size, void **state);

/* A phase check: DP_OK, or an error naming the function. */
dp_status dp_require(const dp_instance *inst, int allowed_phases_mask, const char *function);
#define DP_IN(phase) (1 << (phase))

#endif
