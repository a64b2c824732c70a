/* Variable access and the communication step of the native FMU, independent of the FMI
 * version (wheelset_instance.h). */
#include "wheelset_instance.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *vr_name(unsigned vr)
{
    return vr < WSN_VARIABLE_COUNT ? WSN_VARIABLE_NAMES[vr] : "(unknown)";
}

static int real_constant(unsigned vr, double *value)
{
    for (int i = 0; i < WSN_REAL_CONSTANT_COUNT; i++)
        if (WSN_REAL_CONSTANTS[i].vr == vr) {
            *value = WSN_REAL_CONSTANTS[i].value;
            return 1;
        }
    return 0;
}

static const char *string_constant(unsigned vr)
{
    for (int i = 0; i < WSN_STRING_CONSTANT_COUNT; i++)
        if (WSN_STRING_CONSTANTS[i].vr == vr)
            return WSN_STRING_CONSTANTS[i].value;
    return NULL;
}

#define CONSTANT_TEXT "a constant of this FMU, fixed when it was built (rebuild to change it)"

static void refuse_constant(Instance *c, unsigned vr)
{
    wsn_log(c, WSN_ERROR, "refused: %s is " CONSTANT_TEXT, vr_name(vr));
}

/* A fixed parameter may be set until initialisation mode ends; 1 (logged) when too late. */
static int past_initialisation(Instance *c, unsigned vr)
{
    if (c->mode == MODE_INSTANTIATED || c->mode == MODE_INIT)
        return 0;
    wsn_log(c, WSN_ERROR, "refused: %s is a fixed parameter: set it before the end of "
            "initialisation mode", vr_name(vr));
    return 1;
}

/* The poles of the current inputs (for max_pole_real and stable); 0, or -1 logged. */
static int poles_now(Instance *c, const char *what)
{
    if (wsn_ensure_model(c, what) != 0)
        return -1;
    if (wsn_poles(c->md, &c->w) == 0)
        return 0;
    wsn_log(c, WSN_ERROR, "%s: the eigenvalue iteration did not converge at s0 = %g, v = %g m/s",
            what, c->in.s0, c->in.v);
    return -1;
}

/* ---- Real ---------------------------------------------------------------------------------- */

wsn_status wsn_get_real(Instance *c, const unsigned vr[], size_t nvr, double value[])
{
    double y[WSN_OUTPUTS];
    int have_y = 0;
    for (size_t i = 0; i < nvr; i++) {
        unsigned r = vr[i];
        if (r == VR_S0 || r == VR_V || r == VR_A) {
            value[i] = r == VR_S0 ? c->in.s0 : (r == VR_V ? c->in.v : c->in.A);
        } else if (r >= VR_U0 && r < VR_U0 + WSN_INPUTS) {
            value[i] = c->in.u[r - VR_U0];
        } else if (r >= VR_Y0 && r < VR_Y0 + WSN_OUTPUTS) {
            if (!have_y) {
                if (wsn_ensure_model(c, "get Real") != 0)
                    return WSN_ERROR;
                wsn_outputs(c->md, &c->w, c->x, y);
                have_y = 1;
            }
            value[i] = y[r - VR_Y0];
        } else if (r == VR_MAX_POLE) {
            if (poles_now(c, "max_pole_real") != 0)
                return WSN_ERROR;
            value[i] = c->w.max_real;
        } else if (r == VR_RHO) {
            value[i] = c->in.rho;
        } else if (r == VR_SCALE) {
            value[i] = c->in.scale;
        } else if (r == VR_TIME) { /* FMI 3.0's independent variable */
            value[i] = c->in.time;
        } else if (!real_constant(r, &value[i])) {
            wsn_log(c, WSN_ERROR, "get Real: value reference %u is not a Real variable", r);
            return WSN_ERROR;
        }
    }
    return WSN_OK;
}

wsn_status wsn_set_real(Instance *c, const unsigned vr[], size_t nvr, const double value[])
{
    wsn_status status = WSN_OK;
    char buf[200];
    for (size_t i = 0; i < nvr; i++) {
        unsigned r = vr[i];
        double x = value[i], dummy;
        int is_input = r < VR_U0 + WSN_INPUTS || r == VR_SCALE;
        if (!is_input && r != VR_RHO) {
            if (real_constant(r, &dummy))
                refuse_constant(c, r);
            else
                wsn_log(c, WSN_ERROR, "refused: %s is not a settable Real variable", vr_name(r));
            status = WSN_ERROR;
            continue;
        }
        if (r == VR_RHO && past_initialisation(c, r)) {
            status = WSN_ERROR;
            continue;
        }
        const char *problem = wsn_real_problem(c->md, r, x, buf, sizeof buf);
        if (problem) {
            snprintf(c->refused[r], sizeof c->refused[0], "%s", problem);
            wsn_log(c, WSN_ERROR, "refused: %s", problem);
            status = WSN_ERROR;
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
        else if (r == VR_SCALE)
            c->in.scale = x;
        else
            c->in.u[r - VR_U0] = x;
    }
    return status;
}

/* ---- Integer, Boolean, String ------------------------------------------------------------------ */

wsn_status wsn_get_integer(Instance *c, const unsigned vr[], size_t nvr, int value[])
{
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != WSN_MODES_VR) {
            wsn_log(c, WSN_ERROR, "get Integer: value reference %u is not an Integer", vr[i]);
            return WSN_ERROR;
        }
        value[i] = WSN_MODES_VALUE;
    }
    return WSN_OK;
}

wsn_status wsn_set_integer(Instance *c, const unsigned vr[], size_t nvr)
{
    for (size_t i = 0; i < nvr; i++)
        refuse_constant(c, vr[i]);
    return nvr ? WSN_ERROR : WSN_OK;
}

wsn_status wsn_get_boolean(Instance *c, const unsigned vr[], size_t nvr, int value[])
{
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_STABLE) {
            wsn_log(c, WSN_ERROR, "get Boolean: value reference %u is not a Boolean", vr[i]);
            return WSN_ERROR;
        }
        if (poles_now(c, "stable") != 0)
            return WSN_ERROR;
        value[i] = c->w.stable ? 1 : 0;
    }
    return WSN_OK;
}

wsn_status wsn_set_boolean(Instance *c, const unsigned vr[], size_t nvr)
{
    for (size_t i = 0; i < nvr; i++)
        wsn_log(c, WSN_ERROR, "refused: %s is not a settable Boolean", vr_name(vr[i]));
    return nvr ? WSN_ERROR : WSN_OK;
}

wsn_status wsn_get_string(Instance *c, const unsigned vr[], size_t nvr, const char *value[])
{
    for (size_t i = 0; i < nvr; i++) {
        const char *s = vr[i] == VR_CONTACT ? (c->in.nonlinear ? "nonlinear" : "linear")
                                            : string_constant(vr[i]);
        if (!s) {
            wsn_log(c, WSN_ERROR, "get String: value reference %u is not a String", vr[i]);
            return WSN_ERROR;
        }
        value[i] = s;
    }
    return WSN_OK;
}

wsn_status wsn_set_string(Instance *c, const unsigned vr[], size_t nvr,
                          const char *const value[])
{
    wsn_status status = WSN_OK;
    for (size_t i = 0; i < nvr; i++) {
        const char *s = value[i] ? value[i] : "(null)";
        if (vr[i] != VR_CONTACT) {
            refuse_constant(c, vr[i]);
            status = WSN_ERROR;
        } else if (past_initialisation(c, vr[i])) {
            status = WSN_ERROR;
        } else if (strcmp(s, "linear") == 0 || strcmp(s, "nonlinear") == 0) {
            c->in.nonlinear = s[0] == 'n';
            c->refused[VR_CONTACT][0] = '\0';
        } else {
            snprintf(c->refused[VR_CONTACT], sizeof c->refused[0],
                     "contact_model = '%s': must be one of ('linear', 'nonlinear')", s);
            wsn_log(c, WSN_ERROR, "refused: %s", c->refused[VR_CONTACT]);
            status = WSN_ERROR;
        }
    }
    return status;
}

/* ---- the communication step --------------------------------------------------------------------- */

/* doStep with the full adhesion law (wheelset_contact.c); the messages of the Python runtime. */
static wsn_status nonlinear_step(Instance *c, double t, double h)
{
    wsn_runaway fail;
    int rc = wsn_step_nonlinear(c->md, &c->w, c->x, c->in.u, h, t, &fail);
    if (rc == 1) {
        double lo = fmin(fail.slip_left, fail.slip_right), hi = fmax(fail.slip_left, fail.slip_right);
        wsn_log(c, WSN_ERROR, "doStep at t = %g s failed: slip run-away at t = %.6g s: slip_left "
                "= %.6g, slip_right = %.6g; %s: the adhesion model is valid only for |s| < 1 (the "
                "state is left at the start of the step)", t, fail.time, fail.slip_left,
                fail.slip_right, lo <= -1.0 ? "a wheel turns backwards (s <= -1)"
                : hi >= 1.0 ? "the wheel spins up (s >= 1)" : "the state is no longer finite");
        return WSN_ERROR;
    }
    if (rc != 0) {
        wsn_log(c, WSN_ERROR, "doStep at t = %g s failed: %s", t, rc == -2
                ? "the state is no longer finite (the state is left at the start of the step)"
                : "singular iteration matrix");
        return WSN_ERROR;
    }
    memcpy(c->x, c->w.t3, 2 * (size_t)c->md->m * sizeof(double));
    c->in.time = t + h;
    return WSN_OK;
}

wsn_status wsn_do_step(Instance *c, double t, double h)
{
    int p = wsn_pending(c);
    if (p >= 0) {
        wsn_log(c, WSN_ERROR, "doStep at t = %g s refused: %s", t, c->refused[p]);
        return WSN_ERROR;
    }
    if (!(isfinite(h) && h > 0.0)) {
        wsn_log(c, WSN_ERROR, "doStep at t = %g s refused: step size = %g s: must be a finite "
                "number > 0", t, h);
        return WSN_ERROR;
    }
    if (wsn_ensure_model(c, "doStep") != 0)
        return WSN_ERROR;
    if (c->in.nonlinear)
        return nonlinear_step(c, t, h);
    int rc = wsn_step(c->md, &c->w, c->x, c->in.u, h);
    if (rc != 0) {
        wsn_log(c, WSN_ERROR, "doStep at t = %g s failed: %s", t, rc == -2
                ? "state is no longer finite after the step (growth beyond floating point range)"
                : "singular iteration matrix");
        return WSN_ERROR;
    }
    double y[WSN_OUTPUTS];
    wsn_outputs(c->md, &c->w, c->w.t3, y);
    if (!(fabs(y[1]) < 1.0 && fabs(y[2]) < 1.0)) {
        wsn_log(c, WSN_ERROR, "doStep at t = %g s failed: slip run-away at t = %g s: slip_left = "
                "%.6g, slip_right = %.6g; the linearised model is valid only for |s| < 1 (the "
                "state is left at the start of the step)", t, t + h, y[1], y[2]);
        return WSN_ERROR;
    }
    memcpy(c->x, c->w.t3, 2 * (size_t)c->md->m * sizeof(double));
    c->in.time = t + h;
    return WSN_OK;
}


wsn_status wsn_unsupported(Instance *c, const char *function)
{
    wsn_log(c, WSN_ERROR, "%s: not supported by this co-simulation FMU", function);
    return WSN_ERROR;
}
