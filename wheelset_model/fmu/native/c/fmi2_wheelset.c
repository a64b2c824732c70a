/* FMI 2.0 co-simulation API of the native wheelset-rail FMU: a thin layer over the
 * version-independent instance (wheelset_instance.h).  Variables and value references are
 * those of the pythonfmu FMU (docs/fmu.md). */
#include "fmi2Functions.h"
#include "wheelset_instance.h"

#include <stdlib.h>

#define SELF ((Instance *)comp)

static void relay_log(const Instance *c, wsn_status st, const char *category, const char *message)
{
    fmi2CallbackLogger logger = (fmi2CallbackLogger)c->api_logger;
    if (logger)
        logger(c->env, c->name, (fmi2Status)st, category, "%s", message);
}


const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resourceLocation;
    (void)visible;
    if (!functions)
        return NULL;
    wsn_host host = {"fmi2Instantiate", "GUID", relay_log, functions->componentEnvironment,
                     (void (*)(void))functions->logger, functions->allocateMemory,
                     functions->freeMemory};
    return wsn_instantiate(&host, instanceName, guid, fmuType == fmi2CoSimulation ? NULL
                           : "this FMU supports co-simulation only", loggingOn);
}

void fmi2FreeInstance(fmi2Component comp) { wsn_free_instance(SELF); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)n;
    (void)cat;
    SELF->logging = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined;
    (void)tol;
    (void)stopDefined;
    (void)stop;
    return (fmi2Status)wsn_setup(SELF, start);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    return (fmi2Status)wsn_enter_initialisation(SELF);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    return (fmi2Status)wsn_exit_initialisation(SELF);
}

fmi2Status fmi2Terminate(fmi2Component comp) { return (fmi2Status)wsn_terminate(SELF); }
fmi2Status fmi2Reset(fmi2Component comp) { return (fmi2Status)wsn_reset(SELF); }

/* ---- variables ------------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return (fmi2Status)wsn_get_real(SELF, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return (fmi2Status)wsn_set_real(SELF, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return (fmi2Status)wsn_get_integer(SELF, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)value;
    return (fmi2Status)wsn_set_integer(SELF, vr, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return (fmi2Status)wsn_get_boolean(SELF, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)value;
    return (fmi2Status)wsn_set_boolean(SELF, vr, nvr);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return (fmi2Status)wsn_get_string(SELF, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return (fmi2Status)wsn_set_string(SELF, vr, nvr, value);
}

/* ---- the communication step ------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    return (fmi2Status)wsn_do_step(SELF, t, h);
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
    if (s != fmi2LastSuccessfulTime)
        return fmi2Discard;
    *value = SELF->in.time;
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

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    return n ? (fmi2Status)wsn_unsupported(SELF, "fmi2SetRealInputDerivatives (inputs are held)")
             : fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    return n ? (fmi2Status)wsn_unsupported(SELF, "fmi2GetRealOutputDerivatives") : fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return (fmi2Status)wsn_unsupported(SELF, "fmi2GetDirectionalDerivative");
}

/* ---- FMU state ----------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    return (fmi2Status)wsn_get_state(SELF, state);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    return (fmi2Status)wsn_set_state(SELF, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    return (fmi2Status)wsn_free_state(SELF, state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)state;
    *size = wsn_state_size(SELF);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte data[],
                                 size_t size)
{
    return (fmi2Status)wsn_serialize(SELF, state, (unsigned char *)data, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte data[], size_t size,
                                   fmi2FMUstate *state)
{
    return (fmi2Status)wsn_deserialize(SELF, (const unsigned char *)data, size, state);
}
