/* FMI 2.0 Co-Simulation wrapper of a drivetrain-workbench model (workbench/fmu.py).
 *
 * The model is CasADi's generated code (wb_model.c): wb_step(x, t, p, u) -> (x_next, y_next) over one
 * communication step WB_DT (for digital control x holds the holds' pending commands too, and the step
 * is one control period) and wb_outputs(x, t, p, u) -> y at the start. Value references: parameters 0 .. NP-1, inputs NP .. NP+NU-1,
 * outputs NP+NU .. NP+NU+NY-1. The declarations below follow the FMI 2.0 standard's C API.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "wb_defaults.h"
#include "wb_model.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define NVAR (WB_NP + WB_NU + WB_NY)

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged,
        valuesOfContinuousStatesChanged, nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

typedef struct {
    double x[WB_NX + 1], p[WB_NP + 1], pf[WB_NP + 1], u[WB_NU + 1], y[WB_NY + 1], dx[WB_NX + 1];
    double t;
    int initialised;
    int me;    /* instantiated for Model Exchange: outputs and derivatives are evaluated when asked */
    int dirty; /* x, t or u changed since the outputs and derivatives were last evaluated */
    const fmi2CallbackFunctions *cb;
    char name[128];
    casadi_real *w;
    casadi_int *iw;
    const casadi_real **arg;
    casadi_real **res;
} Model;

static void say(Model *m, fmi2Status status, const char *message) {
    if (m && m->cb && m->cb->logger) m->cb->logger(m->cb->componentEnvironment, m->name, status, "error", "%s", message);
}

static int work(Model *m) {
    casadi_int a = 0, r = 0, i = 0, w = 0, a1, r1, i1, w1;
    wb_step_work(&a1, &r1, &i1, &w1); if (a1 > a) a = a1; if (r1 > r) r = r1; if (i1 > i) i = i1; if (w1 > w) w = w1;
    wb_outputs_work(&a1, &r1, &i1, &w1); if (a1 > a) a = a1; if (r1 > r) r = r1; if (i1 > i) i = i1; if (w1 > w) w = w1;
#if WB_ME
    wb_rhs_work(&a1, &r1, &i1, &w1); if (a1 > a) a = a1; if (r1 > r) r = r1; if (i1 > i) i = i1; if (w1 > w) w = w1;
#endif
    m->arg = calloc((size_t)a + 1, sizeof(*m->arg));
    m->res = calloc((size_t)r + 1, sizeof(*m->res));
    m->iw = calloc((size_t)i + 1, sizeof(*m->iw));
    m->w = calloc((size_t)w + 1, sizeof(*m->w));
    return m->arg && m->res && m->iw && m->w;
}

static int derive(Model *m) {
    memcpy(m->pf, m->p, sizeof(double) * WB_NP); /* the parameters the run uses, fixed from here on */
    return 0;
}

static int outputs(Model *m) {
    double t = m->t;
    m->arg[0] = m->x; m->arg[1] = &t; m->arg[2] = m->pf; m->arg[3] = m->u;
    m->res[0] = m->y;
    return wb_outputs(m->arg, m->res, m->iw, m->w, 0);
}

/* Model Exchange: outputs and the physical derivatives at the current (t, x, u). */
static int evaluate(Model *m) {
    if (!m->dirty) return 0;
    if (outputs(m)) return 1;
#if WB_ME
    double t = m->t, rate[WB_NX + 1];
    m->arg[0] = m->x; m->arg[1] = &t; m->arg[2] = m->pf; m->arg[3] = m->u;
    m->res[0] = rate;
    if (wb_rhs(m->arg, m->res, m->iw, m->w, 0)) return 1;
    for (int i = 0; i < WB_NX; i++) m->dx[i] = rate[i] * wb_xs[i];
#endif
    m->dirty = 0;
    return 0;
}

static void reset(Model *m) {
    memcpy(m->x, wb_x0, sizeof(double) * WB_NX);
    memcpy(m->p, wb_p0, sizeof(double) * WB_NP);
    memcpy(m->u, wb_u0, sizeof(double) * WB_NU);
    m->t = 0.0;
    m->initialised = 0;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resourceLocation; (void)visible; (void)loggingOn;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = functions;
    strncpy(m->name, instanceName ? instanceName : "", sizeof(m->name) - 1);
    if (fmuType != fmi2CoSimulation && !(WB_ME && fmuType == fmi2ModelExchange)) {
        say(m, fmi2Error, "this FMU supports Co-Simulation only (a system with digital control)");
        free(m);
        return NULL;
    }
    m->me = fmuType == fmi2ModelExchange;
    if (!guid || strcmp(guid, WB_GUID) != 0) { say(m, fmi2Error, "GUID does not match the modelDescription.xml"); free(m); return NULL; }
    if (!work(m)) { free(m); return NULL; }
    reset(m);
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Model *m = (Model *)c;
    if (!m) return;
    free(m->arg); free(m->res); free(m->iw); free(m->w); free(m);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Model *)c)->t = startTime;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
    m->dirty = 1;
    if (derive(m) || (m->me ? evaluate(m) : outputs(m))) { say(m, fmi2Error, "evaluating the model failed"); return fmi2Error; }
    m->initialised = 1;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { reset((Model *)c); return fmi2OK; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Model *m = (Model *)c;
    if (m->me && m->initialised && evaluate(m)) { say(m, fmi2Error, "evaluating the model failed"); return fmi2Error; }
    for (size_t k = 0; k < nvr; k++) {
        unsigned int r = vr[k];
        if (r < WB_NP) value[k] = m->initialised ? m->pf[r] : m->p[r];
        else if (r < WB_NP + WB_NU) value[k] = m->u[r - WB_NP];
        else if (r < NVAR) value[k] = m->y[r - WB_NP - WB_NU];
        else if (WB_ME && r < NVAR + WB_NX) value[k] = m->dx[r - NVAR];
        else { say(m, fmi2Error, "unknown value reference"); return fmi2Error; }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < nvr; k++) {
        unsigned int r = vr[k];
        if (r < WB_NP) {
            if (m->initialised) { say(m, fmi2Error, "parameters are fixed after initialisation"); return fmi2Error; }
            m->p[r] = value[k];
        } else if (r < WB_NP + WB_NU) {
            m->u[r - WB_NP] = value[k];
            m->dirty = 1;
        } else { say(m, fmi2Error, "only parameters and inputs can be set"); return fmi2Error; }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Model *m = (Model *)c;
    double ratio = communicationStepSize / WB_DT;
    long n = lround(ratio);
    if (n < 1 || fabs(ratio - (double)n) > 1e-6 * ratio) {
        say(m, fmi2Error, "the communication step must be a whole multiple of the model's step (DefaultExperiment stepSize)");
        return fmi2Error;
    }
    double xn[WB_NX + 1];
    for (long k = 0; k < n; k++) {
        double t = currentCommunicationPoint + (double)k * WB_DT;
        m->arg[0] = m->x; m->arg[1] = &t; m->arg[2] = m->pf; m->arg[3] = m->u;
        m->res[0] = xn; m->res[1] = m->y; /* the outputs at the end of the step, as the run records them */
        if (wb_step(m->arg, m->res, m->iw, m->w, 0)) { say(m, fmi2Error, "the step failed"); return fmi2Error; }
        for (int i = 0; i < WB_NX; i++) {
            if (!isfinite(xn[i])) { say(m, fmi2Error, "the states are not finite (the model diverged)"); return fmi2Error; }
        }
        memcpy(m->x, xn, sizeof(double) * WB_NX);
    }
    m->t = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

/* Integer, Boolean and String variables: this FMU has none. */
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return nvr ? fmi2Error : fmi2OK;
}

/* Capabilities this FMU does not declare (modelDescription.xml): refused. */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Model *m = (Model *)c;
    if (s == fmi2LastSuccessfulTime) { *v = m->t; return fmi2OK; }
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}

/* Model Exchange (continuous systems): the ODE form for the importer's integrator; no events. */
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Model *m = (Model *)c; m->t = time; m->dirty = 1; return fmi2OK;
}
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != WB_NX) { say(m, fmi2Error, "wrong number of states"); return fmi2Error; }
    for (size_t i = 0; i < nx; i++) m->x[i] = x[i] / wb_xs[i];
    m->dirty = 1;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != WB_NX) { say(m, fmi2Error, "wrong number of states"); return fmi2Error; }
    for (size_t i = 0; i < nx; i++) x[i] = m->x[i] * wb_xs[i];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != WB_NX) { say(m, fmi2Error, "wrong number of states"); return fmi2Error; }
    if (!WB_ME || evaluate(m)) { say(m, fmi2Error, "evaluating the derivatives failed"); return fmi2Error; }
    memcpy(dx, m->dx, sizeof(double) * nx);
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx && i < WB_NX; i++) x_nominal[i] = fabs(wb_xs[i]) > 0 ? fabs(wb_xs[i]) : 1.0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real ind[], size_t ni) {
    (void)c; (void)ind; return ni ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    info->newDiscreteStatesNeeded = 0; info->terminateSimulation = 0;
    info->nominalsOfContinuousStatesChanged = 0; info->valuesOfContinuousStatesChanged = 0;
    info->nextEventTimeDefined = 0; info->nextEventTime = 0.0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)c; (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = 0; *terminateSimulation = 0;
    return fmi2OK;
}
