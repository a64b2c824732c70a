/* The native FMU's instance, independent of the FMI version (as the FMI Reference FMUs keep one
 * model under a thin API layer per version): life cycle, variable access, the communication
 * step and the FMU state.  Every function returns a wsn_status, whose values are those of both
 * fmi2Status and fmi3Status; fmi2_wheelset.c and fmi3_wheelset.c adapt the signatures. */
#ifndef WHEELSET_INSTANCE_H
#define WHEELSET_INSTANCE_H

#include <stddef.h>

#include "wheelset_core.h"
#include "wheelset_data.h"

typedef enum { WSN_OK = 0, WSN_WARNING = 1, WSN_DISCARD = 2, WSN_ERROR = 3 } wsn_status;

enum { VR_S0 = 0, VR_V = 1, VR_A = 2, VR_U0 = 3, VR_Y0 = 6, VR_MAX_POLE = 15, VR_STABLE = 16,
       VR_RHO = 21, VR_CONTACT = 37, VR_SCALE = 39,
       VR_TIME = WSN_VARIABLE_COUNT /* FMI 3.0's independent */ };
#define WSN_MAX_ADHESION_SCALE 1.5 /* adhesion_scale in (0, 1.5] */
enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED };

#define STATE_MAGIC 0x334e5357u /* "WSN3": with adhesion_scale */

typedef struct {
    double time, s0, v, A, u[WSN_INPUTS], rho, scale;
    int nonlinear;
} Inputs;

/* cache_h, cache_cols: the held-input step map the run had formed (step h [s], columns; h = 0:
 * none), so that the steps after a restore take the same path as the run's (bit-identical). */
typedef struct {
    unsigned magic, m;
    Inputs in;
    double cache_h;
    unsigned cache_cols, reserved;
    double x[]; /* 2m */
} State;

struct Instance;
/* The API layer's logger: one finished message, its status and category. */
typedef void (*wsn_logger)(const struct Instance *c, wsn_status st, const char *category,
                           const char *message);

typedef struct Instance {
    const wsn_model *md;
    wsn_logger logger;      /* NULL: no logging */
    void *env;              /* the importer's environment, for the API layer's logger */
    void (*api_logger)(void); /* the importer's callback, cast back by the API layer */
    void *(*alloc)(size_t n, size_t size); /* zeroed memory (calloc when the importer has none) */
    void (*release)(void *p);
    char name[128];
    int logging, mode;
    Inputs in;
    char refused[WSN_VARIABLE_COUNT][200]; /* pending refusal of each variable (by reference) */
    double *x;
    wsn_work w;
    void *memory;
} Instance;

void wsn_log(const Instance *c, wsn_status st, const char *fmt, ...);

/* The importer as the API layer passes it on: its function's and token's names (messages),
 * logger, environment and memory functions (NULL: calloc and free). */
typedef struct {
    const char *api, *token_name;
    wsn_logger logger;
    void *env;
    void (*api_logger)(void);
    void *(*alloc)(size_t n, size_t size);
    void (*release)(void *p);
} wsn_host;

/* life cycle (wheelset_instance.c) */
Instance *wsn_instantiate(const wsn_host *host, const char *name, const char *token,
                          const char *refusal, int logging);
void wsn_free_instance(Instance *c);
wsn_status wsn_setup(Instance *c, double start);
wsn_status wsn_enter_initialisation(Instance *c);
wsn_status wsn_exit_initialisation(Instance *c);
wsn_status wsn_terminate(Instance *c);
wsn_status wsn_reset(Instance *c);
const char *wsn_real_problem(const wsn_model *md, unsigned vr, double x, char *buf, size_t len);
int wsn_ensure_model(Instance *c, const char *what);
int wsn_pending(const Instance *c); /* the first variable with a pending refusal, or -1 */

/* variables and the step (wheelset_access.c); Booleans as int */
wsn_status wsn_get_real(Instance *c, const unsigned vr[], size_t n, double value[]);
wsn_status wsn_set_real(Instance *c, const unsigned vr[], size_t n, const double value[]);
wsn_status wsn_get_integer(Instance *c, const unsigned vr[], size_t n, int value[]);
wsn_status wsn_set_integer(Instance *c, const unsigned vr[], size_t n);
wsn_status wsn_get_boolean(Instance *c, const unsigned vr[], size_t n, int value[]);
wsn_status wsn_set_boolean(Instance *c, const unsigned vr[], size_t n);
wsn_status wsn_get_string(Instance *c, const unsigned vr[], size_t n, const char *value[]);
wsn_status wsn_set_string(Instance *c, const unsigned vr[], size_t n, const char *const value[]);
wsn_status wsn_do_step(Instance *c, double t, double h);
wsn_status wsn_unsupported(Instance *c, const char *function);

/* FMU state (wheelset_state.c) */
wsn_status wsn_get_state(Instance *c, void **state);
wsn_status wsn_set_state(Instance *c, const void *state);
wsn_status wsn_free_state(Instance *c, void **state);
size_t wsn_state_size(const Instance *c);
wsn_status wsn_serialize(Instance *c, const void *state, unsigned char data[], size_t size);
wsn_status wsn_deserialize(Instance *c, const unsigned char data[], size_t size, void **state);

#endif
