/* The model data of one native FMU, generated at build time into wheelset_data.c from the
 * Python library (wheelset_model.fmu.native.export). */
#ifndef WHEELSET_DATA_H
#define WHEELSET_DATA_H

#include "wheelset_core.h"

#define WSN_VARIABLE_COUNT 40

typedef struct {
    unsigned vr;
    double value;
} wsn_real_constant;

typedef struct {
    unsigned vr;
    const char *value;
} wsn_string_constant;

extern const wsn_model WSN_MODEL;
extern const char WSN_GUID[];
extern const char *const WSN_VARIABLE_NAMES[WSN_VARIABLE_COUNT];
extern const double WSN_START_S0, WSN_START_V;
extern const wsn_real_constant WSN_REAL_CONSTANTS[];
extern const int WSN_REAL_CONSTANT_COUNT;
extern const wsn_string_constant WSN_STRING_CONSTANTS[];
extern const int WSN_STRING_CONSTANT_COUNT;
extern const unsigned WSN_MODES_VR;
extern const int WSN_MODES_VALUE;

#endif
