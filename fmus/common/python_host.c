/* The FMU's own binary on Linux: a thin layer in front of pythonfmu's runtime.
 *
 * pythonfmu's binary leaves the Python C API unresolved (it expects to be loaded
 * into a process that already has libpython), so a C or C++ host cannot load it.
 * Adding libpython as a needed library of the binary is not enough: the host
 * would load it into the FMU's local symbol scope, where Python's own extension
 * modules (math, numpy) do not see it. This layer therefore
 *
 *   1. loads libpython with RTLD_GLOBAL, unless the process already has one
 *      (a Python host: fmpy, libcosimpy);
 *   2. starts the interpreter itself, as the Python that built the FMU (so that
 *      environment's site-packages, numpy among them, are found), without
 *      installing signal handlers or touching the host's locale, and never
 *      finalizes it: numpy and its bundled runtime libraries do not survive
 *      Py_Finalize (the host aborted at exit in libgfortran's exit handler when
 *      pythonfmu's runtime finalized the interpreter it had started);
 *   3. checks, at fmi2Instantiate, that numpy and the FMU's code import, and
 *      logs one line naming what is missing otherwise;
 *   4. loads pythonfmu's runtime (shipped beside this file) and forwards every
 *      FMI call to it.
 *
 * Both this file and the runtime stay loaded once loaded (-z nodelete,
 * RTLD_NODELETE): the interpreter lives as long as the process. Built by
 * cbv_cosim.build with the configuration macros of python_host_config.h.
 */
#define _GNU_SOURCE
#include <Python.h>
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* CBV_MODEL, CBV_LIBPYTHON, CBV_PYTHON, CBV_ENTRY_MODULE, CBV_RUNTIME (file name) and
 * CBV_RUNTIME_FINALIZE (offset of finalizePythonInterpreter in it) */
#include "python_host_config.h"

/* --- the FMI 2.0 types this file needs (fmi2TypesPlatform.h, fmi2FunctionTypes.h) --- */
typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
#define fmi2True 1
#define fmi2False 0
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void* (*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void*);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* --- the Python C API, reached through dlsym only ------------------------------------
 * This file must not name a Python symbol at link time (that is the very problem it
 * solves), so every function is a pointer looked up once the library is loaded. */
#define PY_FUNCTIONS(X)                                                                  \
    X(Py_IsInitialized) X(Py_GetVersion) X(PyPreConfig_InitPythonConfig)                \
    X(Py_PreInitialize) X(PyConfig_InitPythonConfig) X(PyConfig_SetBytesString)          \
    X(Py_InitializeFromConfig) X(PyConfig_Clear) X(PyStatus_Exception)                   \
    X(PyEval_SaveThread) X(PyGILState_Ensure) X(PyGILState_Release)                      \
    X(PyImport_ImportModule) X(PyErr_Fetch) X(PyErr_NormalizeException) X(PyObject_Str)  \
    X(PyUnicode_AsUTF8) X(PyObject_GetAttrString) X(Py_DecRef) X(PySys_GetObject)        \
    X(PyList_Insert) X(PySequence_Contains) X(PyUnicode_DecodeFSDefault) X(PyErr_Clear)

static struct {
#define DECLARE(name) __typeof__(&name) name;
    PY_FUNCTIONS(DECLARE)
#undef DECLARE
} py;

/* --- pythonfmu's runtime, whose functions this file forwards to ----------------------- */
#define FMI_FUNCTIONS(X)                                                                 \
    X(fmi2Status, fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n,        \
      const fmi2String categories[]), (c, on, n, categories), S)                            \
    X(fmi2Status, fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined,   \
      fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,               \
      fmi2Real stopTime), (c, toleranceDefined, tolerance, startTime, stopTimeDefined,   \
      stopTime), G)                                                                         \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component c), (c), G)                   \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component c), (c), G)                    \
    X(fmi2Status, fmi2Terminate, (fmi2Component c), (c), P)                                 \
    X(fmi2Status, fmi2Reset, (fmi2Component c), (c), S)                                     \
    X(fmi2Status, fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[],         \
      size_t n, fmi2Real value[]), (c, vr, n, value), P)                                    \
    X(fmi2Status, fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[],      \
      size_t n, fmi2Integer value[]), (c, vr, n, value), P)                                 \
    X(fmi2Status, fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[],      \
      size_t n, fmi2Boolean value[]), (c, vr, n, value), P)                                 \
    X(fmi2Status, fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[],       \
      size_t n, fmi2String value[]), (c, vr, n, value), P)                                  \
    X(fmi2Status, fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[],         \
      size_t n, const fmi2Real value[]), (c, vr, n, value), G)                              \
    X(fmi2Status, fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[],      \
      size_t n, const fmi2Integer value[]), (c, vr, n, value), G)                           \
    X(fmi2Status, fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[],      \
      size_t n, const fmi2Boolean value[]), (c, vr, n, value), G)                           \
    X(fmi2Status, fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[],       \
      size_t n, const fmi2String value[]), (c, vr, n, value), S)                            \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate* s), (c, s), P)          \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s), S)           \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate* s), (c, s), P)         \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s,          \
      size_t* size), (c, s, size), P)                                                       \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s,               \
      fmi2Byte bytes[], size_t size), (c, s, bytes, size), P)                               \
    X(fmi2Status, fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[],     \
      size_t size, fmi2FMUstate* s), (c, bytes, size, s), P)                                \
    X(fmi2Status, fmi2GetDirectionalDerivative, (fmi2Component c,                        \
      const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,  \
      const fmi2Real dv[], fmi2Real dz[]), (c, u, nu, z, nz, dv, dz), P)                    \
    X(fmi2Status, fmi2SetRealInputDerivatives, (fmi2Component c,                         \
      const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],                \
      const fmi2Real value[]), (c, vr, n, order, value), G)                                 \
    X(fmi2Status, fmi2GetRealOutputDerivatives, (fmi2Component c,                        \
      const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],                \
      fmi2Real value[]), (c, vr, n, order, value), P)                                       \
    X(fmi2Status, fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h,                  \
      fmi2Boolean noSetFMUStatePriorToCurrentPoint), (c, t, h,                           \
      noSetFMUStatePriorToCurrentPoint), G)                                                 \
    X(fmi2Status, fmi2CancelStep, (fmi2Component c), (c), G)                                \
    X(fmi2Status, fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s,               \
      fmi2Status* value), (c, s, value), P)                                                 \
    X(fmi2Status, fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s,           \
      fmi2Real* value), (c, s, value), P)                                                   \
    X(fmi2Status, fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s,        \
      fmi2Integer* value), (c, s, value), P)                                                \
    X(fmi2Status, fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s,        \
      fmi2Boolean* value), (c, s, value), P)                                                \
    X(fmi2Status, fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s,         \
      fmi2String* value), (c, s, value), P)

typedef void (*free_fn)(fmi2Component);
typedef fmi2Component (*instantiate_fn)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                        const fmi2CallbackFunctions*, fmi2Boolean,
                                        fmi2Boolean);
static struct {
    instantiate_fn fmi2Instantiate;
    free_fn fmi2FreeInstance;
#define DECLARE(ret, name, params, args, kind) ret(*name) params;
    FMI_FUNCTIONS(DECLARE)
#undef DECLARE
} runtime;

static pthread_mutex_t setup_lock = PTHREAD_MUTEX_INITIALIZER;
static int ready = 0;      /* Python running, runtime loaded */
static char failure[2048]; /* why not, once it failed: the same answer every time */

static void fail(const char* format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(failure, sizeof failure, format, args);
    va_end(args);
}

/* The folder this file was loaded from (binaries/linux64/ of the unpacked FMU). */
static int own_folder(char* out, size_t size)
{
    Dl_info info;
    if (!dladdr((void*)&own_folder, &info) || !info.dli_fname) return 0;
    const char* slash = strrchr(info.dli_fname, '/');
    size_t n = slash ? (size_t)(slash - info.dli_fname) : 0;
    if (n + 1 > size) return 0;
    memcpy(out, info.dli_fname, n);
    out[n] = '\0';
    return 1;
}

static int find_python_api(void* scope)
{
#define LOOKUP(name)                                                                     \
    if (!(py.name = (__typeof__(py.name))dlsym(scope, #name))) {                         \
        fail("%s: the Python C API function %s is missing from %s", CBV_MODEL, #name,    \
             scope == RTLD_DEFAULT ? "the host's Python" : CBV_LIBPYTHON);               \
        return 0;                                                                        \
    }
    PY_FUNCTIONS(LOOKUP)
#undef LOOKUP
    return 1;
}

static int start_python(void)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        /* No Python in the process: load the one the FMU was built with, globally,
         * so that its extension modules resolve against it. */
        if (!dlopen(CBV_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE)) {
            fail("%s: cannot load libpython (%s); the FMU runs its model in the Python "
                 "that built it, %s, with numpy: install that Python or rebuild the FMU "
                 "with another (cbv build)", CBV_MODEL, dlerror(), CBV_PYTHON);
            return 0;
        }
    }
    if (!find_python_api(RTLD_DEFAULT)) return 0;
    if (py.Py_IsInitialized()) return 1; /* a Python host, or another FMU started it */

    PyPreConfig preconfig;
    py.PyPreConfig_InitPythonConfig(&preconfig);
    preconfig.configure_locale = 0; /* the host's locale is the host's */
    preconfig.utf8_mode = 1;
    PyStatus status = py.Py_PreInitialize(&preconfig);
    if (py.PyStatus_Exception(status)) {
        fail("%s: Python pre-initialization failed: %s", CBV_MODEL,
             status.err_msg ? status.err_msg : "no message");
        return 0;
    }
    PyConfig config;
    py.PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0; /* Ctrl-C belongs to the host */
    config.parse_argv = 0;
    /* As that executable: its virtual environment (pyvenv.cfg) and site-packages. */
    status = py.PyConfig_SetBytesString(&config, &config.executable, CBV_PYTHON);
    if (!py.PyStatus_Exception(status)) status = py.Py_InitializeFromConfig(&config);
    py.PyConfig_Clear(&config);
    if (py.PyStatus_Exception(status)) {
        fail("%s: the embedded Python (%s) did not start: %s", CBV_MODEL, CBV_PYTHON,
             status.err_msg ? status.err_msg : "no message");
        return 0;
    }
    py.PyEval_SaveThread(); /* every FMI call takes the GIL for itself */
    return 1;
}

/* pythonfmu's runtime keeps a static shared_ptr to an object that starts and, at
 * unload, finalizes the interpreter (when the runtime started it, which here it never
 * does). Its destructor function, finalizePythonInterpreter, resets that shared_ptr;
 * at process exit glibc runs it after the static destructors, on the destroyed
 * shared_ptr, and that write into freed memory corrupted the host's heap: the host
 * aborted in a later free ("free(): corrupted unsorted chunks", in libgfortran's
 * exit handler). Calling it after each fmi2Instantiate leaves the shared_ptr empty,
 * so that neither runs on anything at exit. The function is not exported: the build
 * reads its offset in the runtime from the ELF symbol table. */
static void (*finalize_runtime_state)(void);

static int load_runtime(void)
{
    char path[4096];
    if (!own_folder(path, sizeof path - sizeof CBV_RUNTIME - 1)) {
        fail("%s: cannot tell where the FMU's binary was loaded from", CBV_MODEL);
        return 0;
    }
    strcat(path, "/" CBV_RUNTIME);
    void* handle = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!handle) {
        fail("%s: cannot load the FMU's runtime: %s", CBV_MODEL, dlerror());
        return 0;
    }
    runtime.fmi2Instantiate = (instantiate_fn)dlsym(handle, "fmi2Instantiate");
    runtime.fmi2FreeInstance = (free_fn)dlsym(handle, "fmi2FreeInstance");
#define LOOKUP(ret, name, params, args, kind) runtime.name = (__typeof__(runtime.name))dlsym(handle, #name);
    FMI_FUNCTIONS(LOOKUP)
#undef LOOKUP
    if (!runtime.fmi2Instantiate || !runtime.fmi2DoStep || !runtime.fmi2FreeInstance) {
        fail("%s: %s is not an FMI 2.0 runtime", CBV_MODEL, path);
        return 0;
    }
    Dl_info info;
    if (!dladdr((void*)runtime.fmi2Instantiate, &info) || !info.dli_fbase) {
        fail("%s: cannot tell where %s was loaded", CBV_MODEL, path);
        return 0;
    }
    finalize_runtime_state = (void (*)(void))((char*)info.dli_fbase + CBV_RUNTIME_FINALIZE);
    return 1;
}

static int setup(void)
{
    pthread_mutex_lock(&setup_lock);
    if (!ready && !failure[0] && start_python() && load_runtime()) ready = 1;
    pthread_mutex_unlock(&setup_lock);
    return ready;
}

/* The message of the pending Python exception, "Type: text" (clears it). */
static void exception_text(char* out, size_t size)
{
    PyObject *type, *value, *traceback;
    py.PyErr_Fetch(&type, &value, &traceback);
    py.PyErr_NormalizeException(&type, &value, &traceback);
    const char* name = "exception";
    PyObject* type_name = type ? py.PyObject_GetAttrString(type, "__name__") : NULL;
    if (type_name) name = py.PyUnicode_AsUTF8(type_name);
    PyObject* text = value ? py.PyObject_Str(value) : NULL;
    const char* message = text ? py.PyUnicode_AsUTF8(text) : NULL;
    snprintf(out, size, "%s: %s", name ? name : "exception", message ? message : "");
    py.PyErr_Clear();
    if (text) py.Py_DecRef(text);
    if (type_name) py.Py_DecRef(type_name);
    if (type) py.Py_DecRef(type);
    if (value) py.Py_DecRef(value);
    if (traceback) py.Py_DecRef(traceback);
}

/* The Python facts a message names: version and executable. */
static void python_identity(char* out, size_t size)
{
    const char* version = py.Py_GetVersion();
    PyObject* executable = py.PySys_GetObject("executable"); /* borrowed */
    const char* path = executable ? py.PyUnicode_AsUTF8(executable) : NULL;
    snprintf(out, size, "Python %.*s at %s", (int)strcspn(version, " "), version,
             path && path[0] ? path : "(unknown executable)");
    if (!path) py.PyErr_Clear();
}

/* numpy and the FMU's code import in the interpreter; else why not, in one line. */
static int check_imports(const char* resources, char* why, size_t size)
{
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int ok = 1;
    char text[1024], identity[1024];
    PyObject* sys_path = py.PySys_GetObject("path"); /* borrowed */
    PyObject* folder = py.PyUnicode_DecodeFSDefault(resources);
    if (sys_path && folder && py.PySequence_Contains(sys_path, folder) == 0)
        py.PyList_Insert(sys_path, 0, folder);
    if (folder) py.Py_DecRef(folder);
    py.PyErr_Clear();
    static const char* modules[] = {"numpy", CBV_ENTRY_MODULE};
    for (size_t i = 0; ok && i < sizeof modules / sizeof *modules; ++i) {
        PyObject* module = py.PyImport_ImportModule(modules[i]);
        if (module) {
            py.Py_DecRef(module);
            continue;
        }
        ok = 0;
        exception_text(text, sizeof text);
        python_identity(identity, sizeof identity);
        if (i == 0)
            snprintf(why, size, "%s: numpy cannot be imported by the FMU's %s (%s); the FMU "
                     "needs numpy installed for that Python", CBV_MODEL, identity, text);
        else
            snprintf(why, size, "%s: the FMU's code (%s in %s) cannot be imported by %s: %s",
                     CBV_MODEL, CBV_ENTRY_MODULE, resources, identity, text);
    }
    py.PyGILState_Release(gil);
    return ok;
}

/* A file: URI as a path: "file:///a%20b" and "file:/a%20b" give "/a b". */
static void uri_to_path(const char* uri, char* out, size_t size)
{
    if (strncmp(uri, "file://", 7) == 0) uri += 7;
    else if (strncmp(uri, "file:", 5) == 0) uri += 5;
    size_t n = 0;
    for (; *uri && n + 1 < size; ++uri) {
        unsigned int byte;
        if (uri[0] == '%' && sscanf(uri + 1, "%2x", &byte) == 1) {
            out[n++] = (char)byte;
            uri += 2;
        } else {
            out[n++] = *uri;
        }
    }
    out[n] = '\0';
    size_t end = strlen(out);
    while (end > 1 && out[end - 1] == '/') out[--end] = '\0';
}

/* The host's logger formats the message printf-style (FMI 2.0), but Python hosts
 * (fmpy) take the format string as the text and cannot read varargs: the text itself
 * is the format, with each '%' doubled so that a formatting host prints it. */
static void escape_percent(const char* text, char* out, size_t size)
{
    size_t n = 0;
    for (const char* p = text ? text : ""; *p && n + 2 < size; ++p) {
        if (*p == '%') out[n++] = '%';
        out[n++] = *p;
    }
    out[n] = '\0';
}

static void log_error(const fmi2CallbackFunctions* functions, fmi2String instance,
                      const char* message)
{
    char escaped[4096];
    escape_percent(message, escaped, sizeof escaped);
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, instance ? instance : CBV_MODEL,
                          fmi2Error, "logStatusError", escaped);
    else
        fprintf(stderr, "%s\n", message);
}

/* --- instances ------------------------------------------------------------------------
 * The host holds an Instance; the runtime's component is inside. Between the two this
 * layer keeps FMI's status rules, which pythonfmu's Python side cannot: its callbacks
 * can only answer fmi2OK (or fmi2Discard from doStep), and an exception that escapes
 * them is fmi2Fatal and frees the Python object the runtime still points at.
 *
 * - The runtime always logs (loggingOn true) into relay(): a message the FMU logs with
 *   status fmi2Error marks the instance failed and makes the call return fmi2Error;
 *   messages reach the host's logger when it turned logging on, errors always.
 * - A failed instance refuses every call that would compute or change it, with a
 *   logged message and fmi2Error, until fmi2Reset or fmi2SetFMUstate succeeds.
 * - fmi2Fatal from the runtime means its Python object is gone: the instance is dead,
 *   every call but fmi2FreeInstance answers fmi2Error, and that one frees only the
 *   layer's part (the runtime would release the Python object a second time).
 * - fmi2SetString refuses a value that is not UTF-8 before Python sees it. */
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;   /* the host's callbacks */
    fmi2CallbackFunctions relayed; /* what the runtime gets: relay() with this instance */
    char name[256];
    int logging;                  /* the host wants debug messages */
    int failed, dead;
    int error_logged;             /* during the current call */
    char first_error[512];
} Instance;

static void host_log(const Instance* self, fmi2String name, fmi2Status status,
                     fmi2String category, const char* text)
{
    char escaped[4096];
    escape_percent(text, escaped, sizeof escaped);
    if (self->host.logger)
        self->host.logger(self->host.componentEnvironment, name ? name : self->name, status,
                          category, escaped);
}

static void relay(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                  fmi2String category, fmi2String message, ...)
{
    Instance* self = (Instance*)env;
    if (status >= fmi2Error) {
        self->error_logged = 1;
        if (!self->first_error[0])
            snprintf(self->first_error, sizeof self->first_error, "%s", message ? message : "");
    }
    if (self->logging || status >= fmi2Error) host_log(self, name, status, category, message);
}

static void say(Instance* self, fmi2Status status, const char* format, ...)
{
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    host_log(self, NULL, status, status >= fmi2Error ? "logStatusError" : "logStatusWarning",
             text);
}

/* A call the instance must refuse (failed or dead), logged; 0 if it may go on. */
static int refuse(Instance* self, const char* function)
{
    if (self->dead) {
        say(self, fmi2Error, "%s: %s refused: the instance died earlier (%s); free it",
            CBV_MODEL, function, self->first_error);
        return 1;
    }
    if (self->failed) {
        say(self, fmi2Error, "%s: %s refused: the instance failed earlier (%s); reset it or "
            "restore a state saved before", CBV_MODEL, function, self->first_error);
        return 1;
    }
    self->error_logged = 0;
    return 0;
}

/* The status the host gets for what the runtime answered. */
static fmi2Status settle(Instance* self, fmi2Status status, const char* function)
{
    if (status == fmi2Fatal) {
        self->dead = 1;
        if (!self->first_error[0])
            snprintf(self->first_error, sizeof self->first_error, "%s failed in the runtime",
                     function);
        say(self, fmi2Error, "%s: %s failed and the instance cannot go on (%s)", CBV_MODEL,
            function, self->first_error);
        return fmi2Error;
    }
    if (self->error_logged) {
        self->failed = 1;
        return status > fmi2Error ? status : fmi2Error;
    }
    return status;
}

EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                      fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                      const fmi2CallbackFunctions* functions,
                                      fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!setup()) {
        log_error(functions, instanceName, failure);
        return NULL;
    }
    char resources[4096], uri[4096 + 8], why[3072];
    uri_to_path(fmuResourceLocation ? fmuResourceLocation : "", resources, sizeof resources);
    if (!check_imports(resources, why, sizeof why)) {
        log_error(functions, instanceName, why);
        return NULL;
    }
    Instance* self = calloc(1, sizeof *self);
    if (!self) {
        log_error(functions, instanceName, CBV_MODEL ": out of memory");
        return NULL;
    }
    if (functions) self->host = *functions;
    self->relayed = self->host;
    self->relayed.logger = relay;
    self->relayed.componentEnvironment = self;
    snprintf(self->name, sizeof self->name, "%s", instanceName ? instanceName : CBV_MODEL);
    self->logging = loggingOn == fmi2True;
    /* pythonfmu's runtime decodes only %20 of the URI: hand it the decoded path. */
    snprintf(uri, sizeof uri, "file://%s", resources);
    pthread_mutex_lock(&setup_lock);
    self->inner = runtime.fmi2Instantiate(instanceName, fmuType, fmuGUID, uri, &self->relayed,
                                          visible, fmi2True);
    finalize_runtime_state();
    pthread_mutex_unlock(&setup_lock);
    if (!self->inner) {
        free(self);
        return NULL;
    }
    return self;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Instance* self = (Instance*)c;
    if (!self) return;
    if (!self->dead && runtime.fmi2FreeInstance) runtime.fmi2FreeInstance(self->inner);
    free(self);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String categories[])
{
    Instance* self = (Instance*)c;
    if (!self || self->dead) return fmi2Error;
    self->logging = on == fmi2True;
    /* The runtime keeps logging everything to relay(); only its categories filter. */
    return runtime.fmi2SetDebugLogging(self->inner, fmi2True, on ? n : 0, on ? categories : NULL);
}

/* Length of the valid UTF-8 prefix of text (RFC 3629: no overlongs, no surrogates). */
static size_t utf8_valid(const unsigned char* text)
{
    const unsigned char* p = text;
    while (*p) {
        unsigned char b = *p;
        int n = b < 0x80 ? 0 : (b >> 5) == 0x6 ? 1 : (b >> 4) == 0xE ? 2 : (b >> 3) == 0x1E ? 3 : -1;
        if (n < 0 || (n == 1 && b < 0xC2) || b > 0xF4) break;
        int ok = 1;
        for (int k = 1; k <= n; ++k)
            if ((p[k] & 0xC0) != 0x80) ok = 0;
        if (!ok) break;
        if (n == 2 && ((b == 0xE0 && p[1] < 0xA0) || (b == 0xED && p[1] > 0x9F))) break;
        if (n == 3 && ((b == 0xF0 && p[1] < 0x90) || (b == 0xF4 && p[1] > 0x8F))) break;
        p += n + 1;
    }
    return (size_t)(p - text);
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String value[])
{
    Instance* self = (Instance*)c;
    if (!self || refuse(self, "fmi2SetString")) return fmi2Error;
    for (size_t i = 0; i < n; ++i) {
        const unsigned char* text = (const unsigned char*)(value[i] ? value[i] : "");
        size_t valid = utf8_valid(text);
        if (text[valid]) {
            say(self, fmi2Error, "%s: fmi2SetString: the value for value reference %u is not "
                "UTF-8 text (byte 0x%02x at position %zu); nothing was set", CBV_MODEL, vr[i],
                text[valid], valid);
            return fmi2Error;
        }
    }
    return settle(self, runtime.fmi2SetString(self->inner, vr, n, value), "fmi2SetString");
}

/* Reset and a restored state are how a failed instance comes back (the FMU's Python
 * side leaves its error state with them); a dead one does not. */
static fmi2Status revive(Instance* self, fmi2Status status, const char* function)
{
    self->failed = 0;
    status = settle(self, status, function);
    if (status <= fmi2Warning) self->first_error[0] = '\0';
    return status;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance* self = (Instance*)c;
    if (!self || self->dead) return self ? (refuse(self, "fmi2Reset"), fmi2Error) : fmi2Error;
    self->error_logged = 0;
    return revive(self, runtime.fmi2Reset(self->inner), "fmi2Reset");
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance* self = (Instance*)c;
    if (!self || self->dead)
        return self ? (refuse(self, "fmi2SetFMUstate"), fmi2Error) : fmi2Error;
    self->error_logged = 0;
    return revive(self, runtime.fmi2SetFMUstate(self->inner, state), "fmi2SetFMUstate");
}

/* The other functions: G refuses on a failed instance, P (reading values, states,
 * terminating) goes on for a failed one but not a dead one; S is written out above. */
#define FORWARD(ret, name, params, args, kind) FORWARD_##kind(ret, name, params, args)
#define FORWARD_S(ret, name, params, args)
#define FORWARD_G(ret, name, params, args)                                               \
    EXPORT ret name params                                                               \
    {                                                                                    \
        Instance* self = (Instance*)c;                                                   \
        if (!self || !runtime.name || refuse(self, #name)) return fmi2Error;             \
        {                                                                                \
            fmi2Component c = self->inner;                                               \
            return settle(self, runtime.name args, #name);                               \
        }                                                                                \
    }
#define FORWARD_P(ret, name, params, args)                                               \
    EXPORT ret name params                                                               \
    {                                                                                    \
        Instance* self = (Instance*)c;                                                   \
        if (!self || !runtime.name) return fmi2Error;                                    \
        if (self->dead) return (refuse(self, #name), fmi2Error);                         \
        int failed = self->failed;                                                       \
        self->error_logged = 0;                                                          \
        fmi2Status status;                                                               \
        {                                                                                \
            fmi2Component c = self->inner;                                               \
            status = settle(self, runtime.name args, #name);                             \
        }                                                                                \
        self->failed |= failed;                                                          \
        return status;                                                                   \
    }
FMI_FUNCTIONS(FORWARD)
#undef FORWARD
