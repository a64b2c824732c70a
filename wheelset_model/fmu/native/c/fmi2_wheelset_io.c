/* FMI 2.0 variable access, the communication step and the FMU state of the native FMU. */
#include "fmi2Functions.h"
#include "wheelset_core.h"
#include "wheelset_data.h"
#include "wheelset_fmi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *vr_name(fmi2ValueReference vr)
{
    return vr < WSN_VARIABLE_COUNT ? WSN_VARIABLE_NAMES[vr] : "(unknown)";
}

static int real_constant(fmi2ValueReference vr, double *value)
{
    for (int i = 0; i < WSN_REAL_CONSTANT_COUNT; i++)
        if (WSN_REAL_CONSTANTS[i].vr == vr) {
            *value = WSN_REAL_CONSTANTS[i].value;
            return 1;
        }
    return 0;
}

static const char *string_constant(fmi2ValueReference vr)
{
    for (int i = 0; i < WSN_STRING_CONSTANT_COUNT; i++)
        if (WSN_STRING_CONSTANTS[i].vr == vr)
            return WSN_STRING_CONSTANTS[i].value;
    return NULL;
}

#define CONSTANT_TEXT "a constant of this FMU, fixed when it was built (rebuild to change it)"

static void refuse_constant(Instance *c, fmi2ValueReference vr)
{
    wsn_log(c, fmi2Error, "refused: %s is " CONSTANT_TEXT, vr_name(vr));
}

/* A fixed parameter may be set until fmi2ExitInitializationMode; 1 (logged) when too late. */
static int past_initialisation(Instance *c, fmi2ValueReference vr)
{
    if (c->mode == MODE_INSTANTIATED || c->mode == MODE_INIT)
        return 0;
    wsn_log(c, fmi2Error, "refused: %s is a fixed parameter: set it before "
            "fmi2ExitInitializationMode", vr_name(vr));
    return 1;
}

/* The poles of the current inputs (for max_pole_real and stable); 0, or -1 logged. */
static int poles_now(Instance *c, const char *what)
{
    if (wsn_ensure_model(c, what) != 0)
        return -1;
    if (wsn_poles(c->md, &c->w) == 0)
        return 0;
    wsn_log(c, fmi2Error, "%s: the eigenvalue iteration did not converge at s0 = %g, v = %g m/s",
            what, c->in.s0, c->in.v);
    return -1;
}

/* ---- Real ---------------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *c = comp;
    double y[WSN_OUTPUTS];
    int have_y = 0;
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r == VR_S0 || r == VR_V || r == VR_A) {
            value[i] = r == VR_S0 ? c->in.s0 : (r == VR_V ? c->in.v : c->in.A);
        } else if (r >= VR_U0 && r < VR_U0 + WSN_INPUTS) {
            value[i] = c->in.u[r - VR_U0];
        } else if (r >= VR_Y0 && r < VR_Y0 + WSN_OUTPUTS) {
            if (!have_y) {
                if (wsn_ensure_model(c, "fmi2GetReal") != 0)
                    return fmi2Error;
                wsn_outputs(c->md, &c->w, c->x, y);
                have_y = 1;
            }
            value[i] = y[r - VR_Y0];
        } else if (r == VR_MAX_POLE) {
            if (poles_now(c, "max_pole_real") != 0)
                return fmi2Error;
            value[i] = c->w.max_real;
        } else if (r == VR_RHO) {
            value[i] = c->in.rho;
        } else if (!real_constant(r, &value[i])) {
            wsn_log(c, fmi2Error, "fmi2GetReal: value reference %u is not a Real variable", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *c = comp;
    fmi2Status status = fmi2OK;
    char buf[200];
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        double x = value[i], dummy;
        int is_input = r < VR_U0 + WSN_INPUTS;
        if (!is_input && r != VR_RHO) {
            if (real_constant(r, &dummy))
                refuse_constant(c, r);
            else
                wsn_log(c, fmi2Error, "refused: %s is not a settable Real variable", vr_name(r));
            status = fmi2Error;
            continue;
        }
        if (r == VR_RHO && past_initialisation(c, r)) {
            status = fmi2Error;
            continue;
        }
        const char *problem = wsn_real_problem(c->md, r, x, buf, sizeof buf);
        if (problem) {
            snprintf(c->refused[r], sizeof c->refused[0], "%s", problem);
            wsn_log(c, fmi2Error, "refused: %s", problem);
            status = fmi2Error;
            continue;
        }
        c->refused[r][0] = '\0';
        if (r == VR_S0)
            c->in.s0 = x;
        else if (r == VR_V)
            c->in.v = x;
        else if (r == VR_A)
            c->in.A = x;
        else if (r == VR_RHO)
            c->in.rho = x;
        else
            c->in.u[r - VR_U0] = x;
    }
    return status;
}

/* ---- Integer, Boolean, String ------------------------------------------------------------------ */

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != WSN_MODES_VR) {
            wsn_log(comp, fmi2Error, "fmi2GetInteger: value reference %u is not an Integer", vr[i]);
            return fmi2Error;
        }
        value[i] = WSN_MODES_VALUE;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)value;
    for (size_t i = 0; i < nvr; i++)
        refuse_constant(comp, vr[i]);
    return nvr ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    Instance *c = comp;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_STABLE) {
            wsn_log(c, fmi2Error, "fmi2GetBoolean: value reference %u is not a Boolean", vr[i]);
            return fmi2Error;
        }
        if (poles_now(c, "stable") != 0)
            return fmi2Error;
        value[i] = c->w.stable ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)value;
    for (size_t i = 0; i < nvr; i++)
        wsn_log(comp, fmi2Error, "refused: %s is not a settable Boolean", vr_name(vr[i]));
    return nvr ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    Instance *c = comp;
    for (size_t i = 0; i < nvr; i++) {
        const char *s = vr[i] == VR_CONTACT ? (c->in.nonlinear ? "nonlinear" : "linear")
                                            : string_constant(vr[i]);
        if (!s) {
            wsn_log(c, fmi2Error, "fmi2GetString: value reference %u is not a String", vr[i]);
            return fmi2Error;
        }
        value[i] = s;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    Instance *c = comp;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        const char *s = value[i] ? value[i] : "(null)";
        if (vr[i] != VR_CONTACT) {
            refuse_constant(c, vr[i]);
            status = fmi2Error;
        } else if (past_initialisation(c, vr[i])) {
            status = fmi2Error;
        } else if (strcmp(s, "linear") == 0 || strcmp(s, "nonlinear") == 0) {
            c->in.nonlinear = s[0] == 'n';
            c->refused[VR_CONTACT][0] = '\0';
        } else {
            snprintf(c->refused[VR_CONTACT], sizeof c->refused[0],
                     "contact_model = '%s': must be one of ('linear', 'nonlinear')", s);
            wsn_log(c, fmi2Error, "refused: %s", c->refused[VR_CONTACT]);
            status = fmi2Error;
        }
    }
    return status;
}

/* ---- the communication step --------------------------------------------------------------------- */

/* doStep with the full adhesion law (wheelset_contact.c); the messages of the Python runtime. */
static fmi2Status nonlinear_step(Instance *c, double t, double h)
{
    wsn_runaway fail;
    int rc = wsn_step_nonlinear(c->md, &c->w, c->x, c->in.u, h, t, &fail);
    if (rc == 1) {
        double lo = fmin(fail.slip_left, fail.slip_right), hi = fmax(fail.slip_left, fail.slip_right);
        wsn_log(c, fmi2Error, "doStep at t = %g s failed: slip run-away at t = %.6g s: slip_left "
                "= %.6g, slip_right = %.6g; %s: the adhesion model is valid only for |s| < 1 (the "
                "state is left at the start of the step)", t, fail.time, fail.slip_left,
                fail.slip_right, lo <= -1.0 ? "a wheel turns backwards (s <= -1)"
                : hi >= 1.0 ? "the wheel spins up (s >= 1)" : "the state is no longer finite");
        return fmi2Error;
    }
    if (rc != 0) {
        wsn_log(c, fmi2Error, "doStep at t = %g s failed: %s", t, rc == -2
                ? "the state is no longer finite (the state is left at the start of the step)"
                : "singular iteration matrix");
        return fmi2Error;
    }
    memcpy(c->x, c->w.t3, 2 * (size_t)c->md->m * sizeof(double));
    c->in.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    Instance *c = comp;
    int p = wsn_pending(c);
    if (p >= 0) {
        wsn_log(c, fmi2Error, "doStep at t = %g s refused: %s", t, c->refused[p]);
        return fmi2Error;
    }
    if (!(isfinite(h) && h > 0.0)) {
        wsn_log(c, fmi2Error, "doStep at t = %g s refused: step size = %g s: must be a finite "
                "number > 0", t, h);
        return fmi2Error;
    }
    if (wsn_ensure_model(c, "doStep") != 0)
        return fmi2Error;
    if (c->in.nonlinear)
        return nonlinear_step(c, t, h);
    int rc = wsn_step(c->md, &c->w, c->x, c->in.u, h);
    if (rc != 0) {
        wsn_log(c, fmi2Error, "doStep at t = %g s failed: %s", t, rc == -2
                ? "state is no longer finite after the step (growth beyond floating point range)"
                : "singular iteration matrix");
        return fmi2Error;
    }
    double y[WSN_OUTPUTS];
    wsn_outputs(c->md, &c->w, c->w.t3, y);
    if (!(fabs(y[1]) < 1.0 && fabs(y[2]) < 1.0)) {
        wsn_log(c, fmi2Error, "doStep at t = %g s failed: slip run-away at t = %g s: slip_left = "
                "%.6g, slip_right = %.6g; the linearised model is valid only for |s| < 1 (the "
                "state is left at the start of the step)", t, t + h, y[1], y[2]);
        return fmi2Error;
    }
    memcpy(c->x, c->w.t3, 2 * (size_t)c->md->m * sizeof(double));
    c->in.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) { (void)comp; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    (void)comp;
    (void)s;
    *value = fmi2OK;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *c = comp;
    if (s != fmi2LastSuccessfulTime)
        return fmi2Discard;
    *value = c->in.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    wsn_log(c, fmi2Error, "fmi2SetRealInputDerivatives: not supported (inputs are held)");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    wsn_log(c, fmi2Error, "fmi2GetRealOutputDerivatives: not supported");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    wsn_log(c, fmi2Error, "fmi2GetDirectionalDerivative: not supported");
    return fmi2Error;
}
