"""The FMI 2.0 C interface of an exported FMU, around the generated equations.

Both kinds of FMU share the functions every FMU has (instantiation, modes,
logging, the getters and setters of the other types, which it has none of);
:func:`common_source` prints them around two functions each kind provides,
``get_one`` and ``set_one`` (one value reference). The Model Exchange
functions (:func:`model_exchange_source`) evaluate the loop's equations,
printed by :func:`hysteresis_ftc.codegen.loop_source_c`, and schedule the
time events; the Co-Simulation functions (:func:`co_simulation_source`)
take the exported controller's step (:func:`hysteresis_ftc.codegen.export_c`)
at every sampling instant a communication step crosses.

The code is C99 with ``<math.h>``, ``<string.h>`` and the FMI headers; an
instance is one struct allocated through the host's callbacks; nothing is
global but constant tables.
"""

from __future__ import annotations

import math
import re

__all__ = ["common_source", "model_exchange_source", "co_simulation_source", "c_double",
           "c_array"]


def c_double(value: float) -> str:
    """``value`` as a C99 double (``INFINITY`` and ``NAN`` from ``<math.h>``)."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    text = repr(float(value))
    return text if any(c in text for c in ".en") else f"{text}.0"


def c_array(ctype: str, name: str, values, fmt=c_double) -> str:
    """A ``static const`` table (of one dummy entry when ``values`` is empty)."""
    items = [fmt(v) for v in values] or [fmt(0)]
    body = ",\n    ".join(", ".join(items[k:k + 6]) for k in range(0, len(items), 6))
    return f"static const {ctype} {name}[{max(1, len(values))}] = {{\n    {body}\n}};"


_COMMON = r"""
#define UNUSED(x) (void)(x)

enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_EVENT, MODE_CONTINUOUS,
       MODE_STEP, MODE_TERMINATED, MODE_ERROR };

static const char *const MODE_NAMES[] = {"instantiated", "initialization", "event",
    "continuous-time", "step", "terminated", "error"};

typedef struct {
    const fmi2CallbackFunctions *cb;
    char *name;
    int logging;
    int mode;
    double time;
@FIELDS@
} instance;

static void report(const instance *s, fmi2Status status, const char *message)
{
    const char *category = status == fmi2Warning ? "logStatusWarning" : "logStatusError";
    if (s->cb->logger != NULL) {
        s->cb->logger(s->cb->componentEnvironment, s->name, status, category, "%s", message);
    }
}

/* Whether the call may be made in the instance's mode (a bit per mode). */
static int allowed(instance *s, unsigned modes, const char *function)
{
    char message[160];
    if (s == NULL) {
        return 0;
    }
    if (modes & (1u << s->mode)) {
        return 1;
    }
    strcpy(message, function);
    strcat(message, " may not be called in the mode ");
    strcat(message, MODE_NAMES[s->mode]);
    report(s, fmi2Error, message);
    return 0;
}

#define ANY_MODE 0x7Fu
#define IN(m) (1u << (m))

static void reset(instance *s);
static fmi2Status get_one(instance *s, fmi2ValueReference vr, fmi2Real *value);
static fmi2Status set_one(instance *s, fmi2ValueReference vr, fmi2Real value);

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[])
{
    instance *s = (instance *)c;
    UNUSED(nCategories);
    UNUSED(categories);
    if (!allowed(s, ANY_MODE, "fmi2SetDebugLogging")) {
        return fmi2Error;
    }
    s->logging = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                              fmi2String fmuGUID, fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    instance *s;
    size_t n;
    UNUSED(fmuResourceLocation);
    UNUSED(visible);
    if (functions == NULL || functions->allocateMemory == NULL
            || functions->freeMemory == NULL) {
        return NULL;
    }
    if (instanceName == NULL) {
        instanceName = "";
    }
    if (fmuType != @TYPE@ || fmuGUID == NULL || strcmp(fmuGUID, GUID) != 0) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s",
                              fmuType != @TYPE@ ? "this FMU is for @KIND@ only"
                                                : "the GUID is not this FMU's");
        }
        return NULL;
    }
    s = (instance *)functions->allocateMemory(1, sizeof(instance));
    if (s == NULL) {
        return NULL;
    }
    n = strlen(instanceName) + 1;
    s->name = (char *)functions->allocateMemory(n, 1);
    if (s->name == NULL) {
        functions->freeMemory(s);
        return NULL;
    }
    memcpy(s->name, instanceName, n);
    s->cb = functions;
    s->logging = loggingOn != fmi2False;
    reset(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    instance *s = (instance *)c;
    if (s == NULL) {
        return;
    }
    s->cb->freeMemory(s->name);
    s->cb->freeMemory(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    instance *s = (instance *)c;
    UNUSED(toleranceDefined);
    UNUSED(tolerance);
    UNUSED(stopTimeDefined);
    UNUSED(stopTime);
    if (!allowed(s, IN(MODE_INSTANTIATED), "fmi2SetupExperiment")) {
        return fmi2Error;
    }
    s->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, IN(MODE_INSTANTIATED), "fmi2EnterInitializationMode")) {
        return fmi2Error;
    }
    s->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, IN(MODE_INITIALIZATION), "fmi2ExitInitializationMode")) {
        return fmi2Error;
    }
    return initialized(s);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, ANY_MODE & ~IN(MODE_INSTANTIATED), "fmi2Terminate")) {
        return fmi2Error;
    }
    s->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, ANY_MODE, "fmi2Reset")) {
        return fmi2Error;
    }
    reset(s);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    if (!allowed(s, ANY_MODE & ~IN(MODE_INSTANTIATED), "fmi2GetReal")) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        if (get_one(s, vr[i], &value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    instance *s = (instance *)c;
    size_t i;
    if (!allowed(s, ANY_MODE & ~IN(MODE_TERMINATED) & ~IN(MODE_ERROR), "fmi2SetReal")) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        if (set_one(s, vr[i], value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* The FMU has Real variables only. */
static fmi2Status none(instance *s, size_t nvr, const char *function)
{
    char message[160];
    if (s == NULL) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    strcpy(message, function);
    strcat(message, ": this FMU has no variable of this type");
    report(s, fmi2Error, message);
    return fmi2Error;
}

@TYPED@
/* What the model description says this FMU cannot do. */
static fmi2Status unsupported(fmi2Component c, const char *function)
{
    char message[160];
    if (c == NULL) {
        return fmi2Error;
    }
    strcpy(message, function);
    strcat(message, " is not supported by this FMU");
    report((instance *)c, fmi2Error, message);
    return fmi2Error;
}

@UNSUPPORTED@
"""


def _stubs(functions, call, *, counts=False):
    """``fmi2Status <name>(fmi2Component c, <parameters>)`` for each ``(name,
    parameters)``, each returning ``call(c, "<name>")`` (``call(c, nvr,
    "<name>")`` with ``counts``)."""
    out = []
    for name, params in functions:
        names = [re.sub(r"\W", "", p.split()[-1].split("[")[0].lstrip("*")) for p in params]
        unused = [n for n in names if not (counts and n == "nvr")]
        args = "nvr, " if counts else ""
        out += [f"fmi2Status {name}({', '.join(['fmi2Component c', *params])})", "{",
                *[f"    UNUSED({n});" for n in unused],
                f'    return {call}(c, {args}"{name}");', "}", ""]
    return "\n".join(out)


#: The getters and setters of the types this FMU has no variable of.
_TYPED = [(f"fmi2{verb}{kind}", ["const fmi2ValueReference vr[]", "size_t nvr",
                                 f"{'const ' if verb == 'Set' else ''}fmi2{kind} value[]"])
          for verb in ("Get", "Set") for kind in ("Integer", "Boolean", "String")]

#: What the model description says every FMU of this package cannot do.
_UNSUPPORTED = [
    ("fmi2GetFMUstate", ["fmi2FMUstate *FMUstate"]),
    ("fmi2SetFMUstate", ["fmi2FMUstate FMUstate"]),
    ("fmi2FreeFMUstate", ["fmi2FMUstate *FMUstate"]),
    ("fmi2SerializedFMUstateSize", ["fmi2FMUstate FMUstate", "size_t *size"]),
    ("fmi2SerializeFMUstate", ["fmi2FMUstate FMUstate", "fmi2Byte serializedState[]",
                               "size_t size"]),
    ("fmi2DeSerializeFMUstate", ["const fmi2Byte serializedState[]", "size_t size",
                                 "fmi2FMUstate *FMUstate"]),
    ("fmi2GetDirectionalDerivative", [
        "const fmi2ValueReference vUnknown_ref[]", "size_t nUnknown",
        "const fmi2ValueReference vKnown_ref[]", "size_t nKnown", "const fmi2Real dvKnown[]",
        "fmi2Real dvUnknown[]"]),
]

#: What a Co-Simulation FMU of this package cannot do.
_CO_SIMULATION_UNSUPPORTED = [
    ("fmi2SetRealInputDerivatives", ["const fmi2ValueReference vr[]", "size_t nvr",
                                     "const fmi2Integer order[]", "const fmi2Real value[]"]),
    ("fmi2GetRealOutputDerivatives", ["const fmi2ValueReference vr[]", "size_t nvr",
                                      "const fmi2Integer order[]", "fmi2Real value[]"]),
    ("fmi2GetStatus", ["const fmi2StatusKind kind", "fmi2Status *value"]),
]
_CO_SIMULATION_MORE = [
    (f"fmi2Get{kind}Status", ["const fmi2StatusKind kind", f"fmi2{kind} *value"])
    for kind in ("Integer", "Boolean", "String")]


def common_source(*, kind: str, fields: list[str]) -> str:
    """The functions every FMU has, for ``kind``; ``fields`` are the members
    of the instance struct that the kind adds (C declarations)."""
    me = kind == "model-exchange"
    text = _COMMON.replace("@FIELDS@", "\n".join(f"    {f}" for f in fields))
    text = text.replace("@TYPED@", _stubs(_TYPED, "none", counts=True))
    text = text.replace("@UNSUPPORTED@", _stubs(_UNSUPPORTED, "unsupported"))
    text = text.replace("@TYPE@", "fmi2ModelExchange" if me else "fmi2CoSimulation")
    text = text.replace("@KIND@", "Model Exchange" if me else "Co-Simulation")
    # the kind's own work at the end of initialisation, declared before use
    return text.replace("static void reset(instance *s);",
                        "static void reset(instance *s);\n"
                        "static fmi2Status initialized(instance *s);")


_MODEL_EXCHANGE = r"""
static void reset(instance *s)
{
    int i;
    s->mode = MODE_INSTANTIATED;
    s->time = 0.0;
    for (i = 0; i < N_X; i++) {
        s->x[i] = X_START[i];
    }
    for (i = 0; i < N_P; i++) {
        s->p[i] = P_START[i];
    }
    s->valid = 0;
}

/* The derivative and the outputs at the instance's time, state and parameters. */
static void evaluate(instance *s)
{
    if (!s->valid) {
        model_eval(s->time, s->x, s->p, s->dx, s->y);
        s->valid = 1;
    }
}

static fmi2Status get_one(instance *s, fmi2ValueReference vr, fmi2Real *value)
{
    if (vr < VR_DX) {
        *value = s->x[vr];
    } else if (vr < VR_Y) {
        evaluate(s);
        *value = s->dx[vr - VR_DX];
    } else if (vr < VR_P) {
        evaluate(s);
        *value = s->y[vr - VR_Y];
    } else if (vr < VR_END) {
        *value = s->p[vr - VR_P];
    } else {
        report(s, fmi2Error, "fmi2GetReal: no variable has this value reference");
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status set_one(instance *s, fmi2ValueReference vr, fmi2Real value)
{
    const int before_start = s->mode == MODE_INSTANTIATED || s->mode == MODE_INITIALIZATION;
    int k;
    if (vr < VR_DX && before_start) {
        s->x[vr] = value;
        s->valid = 0;
        return fmi2OK;
    }
    if (vr < VR_P || vr >= VR_END) {
        report(s, fmi2Error, "fmi2SetReal: the variable cannot be set (a derivative, an "
               "output, or a state after initialisation: fmi2SetContinuousStates)");
        return fmi2Error;
    }
    k = (int)(vr - VR_P);
    if (P_KIND[k] == 'c' || (P_KIND[k] == 'f' && !before_start)
            || (P_KIND[k] == 't' && !before_start && s->mode != MODE_EVENT)) {
        report(s, fmi2Error, P_KIND[k] == 'c' ? "fmi2SetReal: not a variable of this FMU"
               : "fmi2SetReal: a fixed parameter is set before initialisation, a tunable "
                 "one before it or in event mode");
        return fmi2Error;
    }
    s->p[k] = value;
    if (P_LINK[k] >= 0) {
        s->p[P_LINK[k]] = value;
    }
    s->valid = 0;
    return fmi2OK;
}

static fmi2Status initialized(instance *s)
{
    s->mode = MODE_EVENT;
    return fmi2OK;
}

/* The first time event after the instance's time: 1 and *next, or 0. */
static int next_event(const instance *s, double *next)
{
    int i, found = 0;
    for (i = 0; i < N_EP + N_EF; i++) {
        const double e = i < N_EP ? s->p[EVENT_P[i]] : EVENT_FIXED[i - N_EP];
        if (isfinite(e) && e > s->time && (!found || e < *next)) {
            *next = e;
            found = 1;
        }
    }
    return found;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    instance *s = (instance *)c;
    if (!allowed(s, IN(MODE_EVENT) | IN(MODE_CONTINUOUS) | IN(MODE_INITIALIZATION)
                 | IN(MODE_INSTANTIATED), "fmi2SetTime")) {
        return fmi2Error;
    }
    s->time = time;
    s->valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    instance *s = (instance *)c;
    size_t i;
    if (!allowed(s, IN(MODE_CONTINUOUS) | IN(MODE_EVENT), "fmi2SetContinuousStates")) {
        return fmi2Error;
    }
    if (nx != (size_t)N_X) {
        report(s, fmi2Error, "fmi2SetContinuousStates: wrong number of states");
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) {
        s->x[i] = x[i];
    }
    s->valid = 0;
    return fmi2OK;
}

/* The states or their derivatives into the caller's array of nx entries. */
static fmi2Status copy_out(instance *s, const double *from, fmi2Real to[], size_t nx,
                           const char *function)
{
    size_t i;
    if (!allowed(s, ANY_MODE & ~IN(MODE_INSTANTIATED), function)) {
        return fmi2Error;
    }
    if (nx != (size_t)N_X) {
        report(s, fmi2Error, "wrong number of states");
        return fmi2Error;
    }
    if (from == s->dx) {
        evaluate(s);
    }
    for (i = 0; i < nx; i++) {
        to[i] = from[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    instance *s = (instance *)c;
    return s == NULL ? fmi2Error : copy_out(s, s->x, x, nx, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                             size_t nx)
{
    instance *s = (instance *)c;
    size_t i;
    if (!allowed(s, ANY_MODE, "fmi2GetNominalsOfContinuousStates")) {
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) {
        x_nominal[i] = 1.0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    instance *s = (instance *)c;
    return s == NULL ? fmi2Error : copy_out(s, s->dx, derivatives, nx, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    instance *s = (instance *)c;
    UNUSED(eventIndicators);
    if (!allowed(s, ANY_MODE & ~IN(MODE_INSTANTIATED), "fmi2GetEventIndicators")) {
        return fmi2Error;
    }
    return ni == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, IN(MODE_CONTINUOUS) | IN(MODE_EVENT), "fmi2EnterEventMode")) {
        return fmi2Error;
    }
    s->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    instance *s = (instance *)c;
    double next = 0.0;
    if (!allowed(s, IN(MODE_EVENT), "fmi2NewDiscreteStates")) {
        return fmi2Error;
    }
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = next_event(s, &next) ? fmi2True : fmi2False;
    info->nextEventTime = next;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    instance *s = (instance *)c;
    if (!allowed(s, IN(MODE_EVENT), "fmi2EnterContinuousTimeMode")) {
        return fmi2Error;
    }
    s->mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    instance *s = (instance *)c;
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    if (!allowed(s, IN(MODE_CONTINUOUS), "fmi2CompletedIntegratorStep")) {
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}
"""


def model_exchange_source() -> str:
    """The Model Exchange functions (``get_one``, ``set_one``, the modes, the
    state and derivative access, the time events)."""
    return _MODEL_EXCHANGE


_CO_SIMULATION = r"""
static void reset(instance *s)
{
    int i;
    s->mode = MODE_INSTANTIATED;
    s->time = 0.0;
    s->k_next = 0;
    @NAME@_init(&s->ctrl);
    for (i = 0; i < N_IN; i++) {
        s->in[i] = IN_START[i];
    }
    for (i = 0; i < N_OUT; i++) {
        s->out[i] = OUT_START[i];
    }
}

static fmi2Status get_one(instance *s, fmi2ValueReference vr, fmi2Real *value)
{
    if (vr < VR_OUT) {
        *value = s->in[vr];
    } else if (vr < VR_TS) {
        *value = s->out[vr - VR_OUT];
    } else if (vr == VR_TS) {
        *value = @N@_TS;
    } else {
        report(s, fmi2Error, "fmi2GetReal: no variable has this value reference");
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status set_one(instance *s, fmi2ValueReference vr, fmi2Real value)
{
    if (vr >= VR_OUT) {
        report(s, fmi2Error, "fmi2SetReal: only the inputs (the measured signals) can be "
               "set");
        return fmi2Error;
    }
    s->in[vr] = value;
    return fmi2OK;
}

static fmi2Status initialized(instance *s)
{
    /* the first sampling instant at or after the start */
    const double first = ceil(s->time / @N@_TS - INSTANT_TOLERANCE);
    s->k_next = first > 0.0 ? (long)first : 0;
    s->mode = MODE_STEP;
    return fmi2OK;
}

/* The controller's step at the sampling instant t, from the inputs as set. */
static fmi2Status sample(instance *s, double t)
{
    @NAME@_real x[@N@_N_X > 0 ? @N@_N_X : 1], u[@N@_N_U];
    int i, status;
@ESTIMATES@
    for (i = 0; i < @N@_N_X; i++) {
        x[i] = (@NAME@_real)s->in[i];
    }
    status = @NAME@_step(&s->ctrl, t, x, u);
    for (i = 0; i < @N@_N_U; i++) {
        s->out[i] = u[i];
    }
@COPY@
    if (status != @N@_OK) {
        report(s, fmi2Warning, status == @N@_INPUT_NOT_FINITE
               ? "an input of the controller's step is not finite: the last finite "
                 "command is held, the estimates unchanged"
               : "a result of the controller's step is not finite: the last finite "
                 "command is held, the estimates unchanged");
        return fmi2Warning;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    instance *s = (instance *)c;
    const double end = currentCommunicationPoint + communicationStepSize;
    fmi2Status status = fmi2OK;
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    if (!allowed(s, IN(MODE_STEP), "fmi2DoStep")) {
        return fmi2Error;
    }
    if (communicationStepSize < 0.0) {
        report(s, fmi2Error, "fmi2DoStep: a negative communication step");
        return fmi2Error;
    }
    /* every sampling instant in [t, t + h): its step, from the inputs as set */
    while ((double)s->k_next * @N@_TS < end - INSTANT_TOLERANCE * @N@_TS) {
        if (sample(s, (double)s->k_next * @N@_TS) != fmi2OK) {
            status = fmi2Warning;
        }
        s->k_next++;
    }
    s->time = end;
    return status;
}

@UNSUPPORTED@

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    instance *s = (instance *)c;
    if (s != NULL && kind == fmi2LastSuccessfulTime) {
        *value = s->time;
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus");
}

@MORE_UNSUPPORTED@
"""


def co_simulation_source(name: str, n_a: int, n_k: int, n_z: int) -> str:
    """The Co-Simulation functions around the exported step ``<name>_step``,
    whose outputs after a step are the commands, then the ``n_a`` and ``n_k``
    estimates and the ``n_z`` error coordinates."""
    N = name.upper()
    copies, declared = [], []
    if n_a or n_k:
        declared.append(f"    {name}_real a_hat[{max(1, n_a)}], k_hat[{max(1, n_k)}];")
        copies.append(f"    {name}_estimates(&s->ctrl, a_hat, k_hat);")
        copies += [f"    s->out[{N}_N_U + {i}] = a_hat[{i}];" for i in range(n_a)]
        copies += [f"    s->out[{N}_N_U + {n_a + i}] = k_hat[{i}];" for i in range(n_k)]
    if n_z:
        declared.append(f"    {name}_real z[{n_z}];")
        copies.append(f"    {name}_errors(&s->ctrl, z);")
        copies += [f"    s->out[{N}_N_U + {n_a + n_k + i}] = z[{i}];" for i in range(n_z)]
    stubs = _stubs([("fmi2CancelStep", []), *_CO_SIMULATION_UNSUPPORTED], "unsupported")
    return (_CO_SIMULATION.replace("@ESTIMATES@", "\n".join(declared))
            .replace("@UNSUPPORTED@", stubs)
            .replace("@MORE_UNSUPPORTED@", _stubs(_CO_SIMULATION_MORE, "unsupported"))
            .replace("@COPY@", "\n".join(copies)).replace("@NAME@", name)
            .replace("@N@", N))
