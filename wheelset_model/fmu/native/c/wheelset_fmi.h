/* The FMI instance of the native wheelset-rail FMU, shared by the API files. */
#ifndef WHEELSET_FMI_H
#define WHEELSET_FMI_H

#include "fmi2Functions.h"
#include "wheelset_core.h"
#include "wheelset_data.h"

enum { VR_S0 = 0, VR_V = 1, VR_A = 2, VR_U0 = 3, VR_Y0 = 6, VR_MAX_POLE = 15, VR_STABLE = 16,
       VR_RHO = 21, VR_CONTACT = 37 };
enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED };

#define STATE_MAGIC 0x314e5357u /* "WSN1" */

typedef struct {
    double time, s0, v, A, u[WSN_INPUTS], rho;
    int nonlinear;
} Inputs;

typedef struct {
    unsigned magic, m;
    Inputs in;
    double x[]; /* 2m */
} State;

typedef struct {
    const wsn_model *md;
    fmi2CallbackFunctions cb;
    char name[128];
    int logging, mode;
    Inputs in;
    char refused[WSN_VARIABLE_COUNT][200]; /* pending refusal of each variable (by reference) */
    double *x;
    wsn_work w;
    void *memory;
} Instance;

void wsn_log(Instance *c, fmi2Status st, const char *fmt, ...);
void wsn_start_values(Instance *c);
const char *wsn_real_problem(const wsn_model *md, fmi2ValueReference vr, double x, char *buf,
                             size_t len);
int wsn_pending(const Instance *c);
int wsn_ensure_model(Instance *c, const char *what);

#endif
