/* FMI 3.0 co-simulation API of the native wheelset-rail FMU: a thin layer over the
 * version-independent instance (wheelset_instance.h), the same variables and value references
 * as the FMI 2.0 layer plus the independent variable time.  No event mode, no early return
 * (the step is not interrupted), no intermediate update; the rest: fmi3_unsupported.c. */
#include "fmi3Functions.h"
#include "wheelset_instance.h"

#include <stdlib.h>

#define SELF ((Instance *)instance)
#define CHUNK 64 /* Booleans converted per pass */

static void relay_log(const Instance *c, wsn_status st, const char *category, const char *message)
{
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)c->api_logger;
    if (logger)
        logger(c->env, (fmi3Status)st, category, message);
}

/* nValues must equal nValueReferences: every variable is a scalar. */
static int scalars(fmi3Instance instance, size_t nvr, size_t nv, const char *function)
{
    if (nvr == nv)
        return 1;
    wsn_log(SELF, WSN_ERROR, "%s: %zu values for %zu scalar variables", function, nv, nvr);
    return 0;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)nCategories;
    (void)categories;
    SELF->logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* allowed or not, a step is never returned from early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    wsn_host host = {"fmi3InstantiateCoSimulation", "instantiationToken", relay_log,
                     instanceEnvironment, (void (*)(void))logMessage, NULL, NULL};
    const char *refusal = eventModeUsed ? "event mode is not supported (hasEventMode = false)"
                          : nRequiredIntermediateVariables
                              ? "intermediate variables are not provided (no intermediate update)"
                              : NULL;
    return wsn_instantiate(&host, instanceName, instantiationToken, refusal, loggingOn);
}

static fmi3Instance refuse_interface(fmi3String name, fmi3InstanceEnvironment env,
                                     fmi3LogMessageCallback logMessage, const char *api)
{
    wsn_host host = {api, "instantiationToken", relay_log, env, (void (*)(void))logMessage, NULL, NULL};
    return wsn_instantiate(&host, name, NULL, "this FMU supports co-simulation only", 1);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    return refuse_interface(instanceName, instanceEnvironment, logMessage,
                            "fmi3InstantiateModelExchange");
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return refuse_interface(instanceName, instanceEnvironment, logMessage,
                            "fmi3InstantiateScheduledExecution");
}

void fmi3FreeInstance(fmi3Instance instance) { wsn_free_instance(SELF); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    wsn_status st = wsn_setup(SELF, startTime);
    return (fmi3Status)(st != WSN_OK ? st : wsn_enter_initialisation(SELF));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return (fmi3Status)wsn_exit_initialisation(SELF);
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)wsn_terminate(SELF); }
fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)wsn_reset(SELF); }

/* ---- variables ------------------------------------------------------------------------------ */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3GetFloat64"))
        return fmi3Error;
    return (fmi3Status)wsn_get_real(SELF, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3SetFloat64"))
        return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++)
        if (valueReferences[i] == VR_TIME) {
            wsn_log(SELF, WSN_ERROR, "refused: time is the independent variable, not settable");
            return fmi3Error;
        }
    return (fmi3Status)wsn_set_real(SELF, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3GetInt32"))
        return fmi3Error;
    return (fmi3Status)wsn_get_integer(SELF, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    (void)values;
    (void)nValues;
    return (fmi3Status)wsn_set_integer(SELF, valueReferences, nValueReferences);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3GetBoolean"))
        return fmi3Error;
    int buf[CHUNK];
    for (size_t i = 0; i < nValueReferences; i += CHUNK) { /* fmi3Boolean is bool, ours int */
        size_t n = nValueReferences - i < CHUNK ? nValueReferences - i : CHUNK;
        wsn_status st = wsn_get_boolean(SELF, valueReferences + i, n, buf);
        if (st != WSN_OK)
            return (fmi3Status)st;
        for (size_t k = 0; k < n; k++)
            values[i + k] = buf[k] != 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    (void)values;
    (void)nValues;
    return (fmi3Status)wsn_set_boolean(SELF, valueReferences, nValueReferences);
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3String values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3GetString"))
        return fmi3Error;
    return (fmi3Status)wsn_get_string(SELF, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3String values[], size_t nValues)
{
    if (!scalars(instance, nValueReferences, nValues, "fmi3SetString"))
        return fmi3Error;
    return (fmi3Status)wsn_set_string(SELF, valueReferences, nValueReferences, values);
}

/* ---- the communication step ------------------------------------------------------------------ */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    wsn_status st = wsn_do_step(SELF, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = SELF->in.time;
    return (fmi3Status)st;
}

/* ---- FMU state -------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)wsn_get_state(SELF, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return (fmi3Status)wsn_set_state(SELF, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)wsn_free_state(SELF, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState;
    *size = wsn_state_size(SELF);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    return (fmi3Status)wsn_serialize(SELF, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    return (fmi3Status)wsn_deserialize(SELF, serializedState, size, FMUState);
}
