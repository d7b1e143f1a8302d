/*
 * pythonfmu_shim.c -- FMI 2.0 co-simulation bootstrap for pythonfmu FMUs in any host.
 *
 * Shipped as binaries/linux64/<ModelId>.so; pythonfmu's own library is shipped beside it as
 * binaries/linux64/<ModelId>_pythonfmu.so. pythonfmu's library does not link libpython, so
 * a plain C host cannot load it. On the first fmi2Instantiate this shim:
 *
 *   1. looks for a Python runtime already in the process, by symbol (Py_IsInitialized), in the
 *      global scope and then in every loaded object (a statically linked interpreter such as
 *      Debian's python3 has no libpython*.so to find by name). One that is there is used as
 *      it is; one that is loaded RTLD_LOCAL is promoted to the global scope (RTLD_NOLOAD), so
 *      a second libpython is never loaded into a process that has one.
 *   2. otherwise dlopens the libpython recorded in resources/pythonfmu_shim.txt (then its
 *      fallbacks) with RTLD_NOW | RTLD_GLOBAL, and starts it itself: program name = the
 *      recorded interpreter (so its venv and site-packages are found, no environment variable
 *      needed), no signal handlers, the GIL released afterwards. pythonfmu then finds Python
 *      initialised and does not start (nor, at exit, finalise) it. The shim never finalises
 *      Python: pythonfmu 0.7 finalises it from a C++ static destructor inside exit(), after
 *      the exit-time destructors of extension modules loaded later (scipy) have run, which
 *      corrupts the heap. Python's stdout/stderr are flushed on every fmi2FreeInstance.
 *   3. dlopens the real library RTLD_NOW | RTLD_LOCAL and forwards every call to it, and
 *      registers an exit handler that resets pythonfmu's static interpreter state through its
 *      finalizePythonInterpreter() before pythonfmu's own exit-time destructors run (they
 *      release that std::shared_ptr twice: a use-after-free write into the heap, in every host).
 *
 * An instance that returned fmi2Fatal is quarantined: no further call reaches pythonfmu (FMI
 * 2.0 allows none), and its fmi2FreeInstance is not forwarded, because pythonfmu 0.7 has
 * already released the instance's Python objects and would release them again (a small leak
 * instead of heap corruption).
 *
 * When no usable Python is found, fmi2Instantiate logs what is missing and returns NULL.
 *
 * resources/pythonfmu_shim.txt, one "key = value" a line ('#' starts a comment):
 *   libpython = <path or soname>   tried in order; the first one is "the recorded one"
 *   executable = <path>            sys.executable of the build interpreter (recorded one only)
 *   site_dir = <path>              added with site.addsitedir (recorded one only), repeatable
 *   real_library = <file name>     in binaries/linux64 (default <ModelId>_pythonfmu.so)
 *
 * Build: gcc -std=c11 -O2 -fPIC -shared -fvisibility=hidden -Wl,-Bsymbolic \
 *            -I<fmpy>/c-code -o <ModelId>.so pythonfmu_shim.c -ldl -lpthread
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <link.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

#define SHIM "pythonfmu shim"
#define MAX_LIBS 8
#define MAX_SITES 16
#define WHERE_LEN (PATH_MAX + 64)
#define TRIED_LEN (MAX_LIBS * (PATH_MAX + 200))

/* ---------------------------------------------------------------- the real library */

typedef struct {
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetStringTYPE *GetString;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetStringTYPE *SetString;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE *GetDirectionalDerivative;
    fmi2SetRealInputDerivativesTYPE *SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE *GetRealOutputDerivatives;
    fmi2DoStepTYPE *DoStep;
    fmi2CancelStepTYPE *CancelStep;
    fmi2GetStatusTYPE *GetStatus;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2GetIntegerStatusTYPE *GetIntegerStatus;
    fmi2GetBooleanStatusTYPE *GetBooleanStatus;
    fmi2GetStringStatusTYPE *GetStringStatus;
} real_api;

static real_api real;
static void *real_handle;
static void (*real_finalize)(void);  /* pythonfmu's finalizePythonInterpreter */
static int ready;              /* 1: Python present and the real library loaded */
static int started_python;     /* 1: this shim started the interpreter (a host without Python) */
static pthread_mutex_t init_lock = PTHREAD_MUTEX_INITIALIZER;

/* Python C API, looked up at run time: the shim links no libpython */
static int (*py_IsInitialized)(void);
static int (*py_GILState_Ensure)(void);
static void (*py_GILState_Release)(int);
static int (*py_RunSimpleString)(const char *);

/* ---------------------------------------------------------------- one instance */

typedef struct {
    fmi2Component real;        /* pythonfmu's component */
    int fatal;                 /* pythonfmu returned fmi2Fatal: quarantined */
    const fmi2CallbackFunctions *cb;
    char name[128];
} shim_instance;

static void say(const fmi2CallbackFunctions *cb, const char *instance, fmi2Status status,
                const char *fmt, ...) {
    char msg[4096], escaped[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the logger's message is a printf format: pass the text itself, with every '%' doubled,
     * so that hosts that format it and hosts that print it as it is both show the text */
    size_t j = 0;
    for (size_t i = 0; msg[i] && j + 2 < sizeof escaped; i++) {
        if (msg[i] == '%') escaped[j++] = '%';
        escaped[j++] = msg[i];
    }
    escaped[j] = 0;
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, instance ? instance : "", status,
                   status == fmi2OK ? "logAll" : "logStatusError", escaped);
    else
        fprintf(stderr, "%s: %s\n", SHIM, msg);
}

/* ---------------------------------------------------------------- configuration */

typedef struct {
    char libs[MAX_LIBS][PATH_MAX];
    int nlibs;
    char executable[PATH_MAX];
    char sites[MAX_SITES][PATH_MAX];
    int nsites;
    char real_library[PATH_MAX];
    char dir[PATH_MAX];        /* binaries/linux64 of this FMU */
    char config[PATH_MAX + 64];
} shim_config;

static char *trim(char *s) {
    while (*s == ' ' || *s == '\t') s++;
    char *e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\n' || e[-1] == '\r')) *--e = 0;
    return s;
}

/* Where this shim lives, and what resources/pythonfmu_shim.txt says. */
static int read_config(shim_config *c, char *err, size_t errlen) {
    Dl_info info;
    memset(c, 0, sizeof *c);
    if (!dladdr((void *)&read_config, &info) || !info.dli_fname) {
        snprintf(err, errlen, "cannot tell where the shim library was loaded from");
        return -1;
    }
    char self[PATH_MAX];
    if (!realpath(info.dli_fname, self)) snprintf(self, sizeof self, "%s", info.dli_fname);
    char *slash = strrchr(self, '/');
    const char *base = slash ? slash + 1 : self;
    snprintf(c->dir, sizeof c->dir, "%.*s", slash ? (int)(slash - self) : 1, slash ? self : ".");
    size_t stem = strlen(base);
    if (stem > 3 && !strcmp(base + stem - 3, ".so")) stem -= 3;
    snprintf(c->real_library, sizeof c->real_library, "%.*s_pythonfmu.so", (int)stem, base);
    snprintf(c->config, sizeof c->config, "%s/../../resources/pythonfmu_shim.txt", c->dir);

    FILE *f = fopen(c->config, "r");
    if (!f) {
        snprintf(err, errlen, "cannot read %s", c->config);
        return -1;
    }
    char line[PATH_MAX + 64];
    while (fgets(line, sizeof line, f)) {
        char *hash = strchr(line, '#');
        if (hash) *hash = 0;
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = 0;
        char *key = trim(line), *value = trim(eq + 1);
        if (!*value) continue;
        if (!strcmp(key, "libpython") && c->nlibs < MAX_LIBS)
            snprintf(c->libs[c->nlibs++], PATH_MAX, "%s", value);
        else if (!strcmp(key, "executable"))
            snprintf(c->executable, PATH_MAX, "%s", value);
        else if (!strcmp(key, "site_dir") && c->nsites < MAX_SITES)
            snprintf(c->sites[c->nsites++], PATH_MAX, "%s", value);
        else if (!strcmp(key, "real_library"))
            snprintf(c->real_library, PATH_MAX, "%s", value);
    }
    fclose(f);
    return 0;
}

/* ---------------------------------------------------------------- finding Python */

typedef struct {
    char **names;
    int n, cap;
} object_list;

static int collect_object(struct dl_phdr_info *info, size_t size, void *data) {
    (void)size;
    object_list *l = data;
    if (!info->dlpi_name || !info->dlpi_name[0]) return 0;
    if (l->n == l->cap) {
        int cap = l->cap ? 2 * l->cap : 64;
        char **names = realloc(l->names, (size_t)cap * sizeof *names);
        if (!names) return 1;
        l->names = names;
        l->cap = cap;
    }
    if ((l->names[l->n] = strdup(info->dlpi_name))) l->n++;
    return 0;
}

/* A Python runtime already in the process: the object that defines Py_IsInitialized, made
 * global if it was loaded RTLD_LOCAL. Returns 1 and a handle for dlsym (which may be
 * RTLD_DEFAULT, a null pointer), or 0 if there is none. */
static int present_python(void **handle, char *where, size_t wlen) {
    void *sym = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    Dl_info info;
    if (sym) {
        snprintf(where, wlen, "%s", dladdr(sym, &info) && info.dli_fname ? info.dli_fname : "?");
        *handle = RTLD_DEFAULT;
        return 1;
    }
    /* not in the global scope: look in every loaded object (dlopen is not allowed inside
     * the dl_iterate_phdr callback, hence the list) */
    object_list objects = {NULL, 0, 0};
    int found = 0;
    dl_iterate_phdr(collect_object, &objects);
    for (int i = 0; i < objects.n && !found; i++) {
        void *h = dlopen(objects.names[i], RTLD_LAZY | RTLD_NOLOAD);
        if (!h) continue;
        sym = dlsym(h, "Py_IsInitialized");
        dlclose(h);
        if (!sym || !dladdr(sym, &info) || !info.dli_fname) continue;
        void *g = dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
        if (g) {
            snprintf(where, wlen, "%s (promoted to the global scope)", info.dli_fname);
            *handle = g;
            found = 1;
        }
    }
    for (int i = 0; i < objects.n; i++) free(objects.names[i]);
    free(objects.names);
    return found;
}

static int bind_python(void *h, char *err, size_t errlen) {
    py_IsInitialized = (int (*)(void))dlsym(h, "Py_IsInitialized");
    py_GILState_Ensure = (int (*)(void))dlsym(h, "PyGILState_Ensure");
    py_GILState_Release = (void (*)(int))dlsym(h, "PyGILState_Release");
    py_RunSimpleString = (int (*)(const char *))dlsym(h, "PyRun_SimpleString");
    if (!py_IsInitialized || !py_GILState_Ensure || !py_GILState_Release || !py_RunSimpleString) {
        snprintf(err, errlen, "the Python runtime lacks PyGILState_Ensure/PyRun_SimpleString");
        return -1;
    }
    return 0;
}

/* Start the interpreter in a process that had none running. */
static int start_python(void *h, const shim_config *c, int recorded, char *err, size_t errlen) {
    void (*initialize_ex)(int) = (void (*)(int))dlsym(h, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(h, "PyEval_SaveThread");
    void (*set_program_name)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(h, "Py_SetProgramName");
    wchar_t *(*decode_locale)(const char *, size_t *) =
        (wchar_t * (*)(const char *, size_t *)) dlsym(h, "Py_DecodeLocale");
    if (!initialize_ex || !save_thread) {
        snprintf(err, errlen, "the Python runtime lacks Py_InitializeEx/PyEval_SaveThread");
        return -1;
    }
    /* the recorded interpreter as program name: Python finds its prefix, its venv
     * (pyvenv.cfg) and its site-packages from it, whatever PATH says */
    if (recorded && c->executable[0] && set_program_name && decode_locale) {
        wchar_t *w = decode_locale(c->executable, NULL);  /* kept for the process lifetime */
        if (w) set_program_name(w);
    }
    initialize_ex(0);  /* 0: leave the host's signal handlers alone */
    if (!py_IsInitialized()) {
        snprintf(err, errlen, "Py_InitializeEx did not initialise Python");
        return -1;
    }
    if (recorded && c->nsites) {  /* normally already there; needed where Py_SetProgramName is gone */
        size_t cap = (size_t)c->nsites * (PATH_MAX + 8) + 128, n = 0;
        char *code = malloc(cap);  /* on the heap: the host's thread may have a small stack */
        if (code) {
            n += (size_t)snprintf(code, cap, "import site, sys\nfor d in (");
            for (int i = 0; i < c->nsites; i++)
                n += (size_t)snprintf(code + n, cap - n, "'''%s''', ", c->sites[i]);
            snprintf(code + n, cap - n, "):\n    d in sys.path or site.addsitedir(d)\n");
            py_RunSimpleString(code);
            free(code);
        }
    }
    save_thread();  /* release the GIL: pythonfmu takes it with PyGILState_Ensure on every call */
    started_python = 1;
    return 0;
}

static void reset_pythonfmu_state(void) {
    if (real_finalize) real_finalize();  /* Python is not finalised: pythonfmu did not start it */
}

static int load_real(const shim_config *c, char *err, size_t errlen) {
    char path[PATH_MAX * 2];
    if (c->real_library[0] == '/')
        snprintf(path, sizeof path, "%s", c->real_library);
    else
        snprintf(path, sizeof path, "%s/%s", c->dir, c->real_library);
    real_handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real_handle) {
        snprintf(err, errlen, "cannot load pythonfmu's library: %s", dlerror());
        return -1;
    }
#define BIND(f)                                                                          \
    if (!(*(void **)&real.f = dlsym(real_handle, "fmi2" #f))) {                          \
        snprintf(err, errlen, "pythonfmu's library %.1000s has no fmi2" #f, path);         \
        return -1;                                                                       \
    }
    BIND(SetDebugLogging) BIND(Instantiate) BIND(FreeInstance) BIND(SetupExperiment)
    BIND(EnterInitializationMode) BIND(ExitInitializationMode) BIND(Terminate) BIND(Reset)
    BIND(GetReal) BIND(GetInteger) BIND(GetBoolean) BIND(GetString)
    BIND(SetReal) BIND(SetInteger) BIND(SetBoolean) BIND(SetString)
    BIND(GetFMUstate) BIND(SetFMUstate) BIND(FreeFMUstate)
    BIND(SerializedFMUstateSize) BIND(SerializeFMUstate) BIND(DeSerializeFMUstate)
    BIND(GetDirectionalDerivative) BIND(SetRealInputDerivatives) BIND(GetRealOutputDerivatives)
    BIND(DoStep) BIND(CancelStep) BIND(GetStatus) BIND(GetRealStatus) BIND(GetIntegerStatus)
    BIND(GetBooleanStatus) BIND(GetStringStatus)
#undef BIND
    /* pythonfmu 0.7 resets its static std::shared_ptr<PyState> twice when the process exits
     * with its library loaded: the C++ static destructor (an exit handler) frees the control
     * block, then the library's ELF destructor assigns nullptr to the destroyed shared_ptr and
     * decrements a count inside the freed block (heap corruption: "corrupted unsorted chunks",
     * "corrupted double-linked list"). Reset it once, properly, through pythonfmu's own entry
     * point, in an exit handler registered after the library's: it runs before theirs (LIFO),
     * and also when the host unloads this shim. */
    real_finalize = (void (*)(void))dlsym(real_handle, "finalizePythonInterpreter");
    if (real_finalize) atexit(reset_pythonfmu_state);
    return 0;
}

/* Make Python and the real library available; on failure say why (err) and return -1. */
static int ensure_ready(const fmi2CallbackFunctions *cb, const char *instance, int verbose,
                        char *err, size_t errlen) {
    pthread_mutex_lock(&init_lock);
    if (ready) {
        pthread_mutex_unlock(&init_lock);
        return 0;
    }
    /* the big buffers on the heap: a host may call fmi2Instantiate on a thread with a small stack */
    shim_config *c = calloc(1, sizeof *c);
    char *where = calloc(1, WHERE_LEN), *tried = calloc(1, TRIED_LEN);
    int rc = -1;
    if (!c || !where || !tried) {
        snprintf(err, errlen, "out of memory");
        goto done;
    }
    if (read_config(c, err, errlen)) goto done;
    void *h = NULL;
    if (present_python(&h, where, WHERE_LEN)) {  /* a host with Python (fmpy in a Python process): use it as it is */
        if (bind_python(h, err, errlen)) goto done;
        if (!py_IsInitialized()) {  /* linked but not started by the host: start it */
            Dl_info info;
            char a[PATH_MAX], b[PATH_MAX];
            int recorded = c->nlibs && dladdr((void *)py_IsInitialized, &info) && info.dli_fname &&
                           realpath(info.dli_fname, a) && realpath(c->libs[0], b) && !strcmp(a, b);
            if (start_python(h, c, recorded, err, errlen)) goto done;
        }
    } else {  /* a host without Python: load the recorded libpython, or a fallback */
        size_t n = 0;
        for (int i = 0; i < c->nlibs && !h; i++) {  /* h is NULL here */
            h = dlopen(c->libs[i], RTLD_NOW | RTLD_GLOBAL);
            if (h) {
                snprintf(where, WHERE_LEN, "%s", c->libs[i]);
                if (bind_python(h, err, errlen) || start_python(h, c, i == 0, err, errlen)) goto done;
            } else if (n < TRIED_LEN) {
                n += (size_t)snprintf(tried + n, TRIED_LEN - n, "\n  %s", dlerror());
            }
        }
        if (!h) {
            snprintf(err, errlen,
                     "no Python runtime in this process and none could be loaded (the libpython "
                     "entries of %.1000s):%.2000s\nThis FMU needs the CPython it was built with, with "
                     "numpy and scipy installed.",
                     c->config, c->nlibs ? tried : "\n  (none listed)");
            goto done;
        }
    }
    if (load_real(c, err, errlen)) goto done;
    if (verbose)
        say(cb, instance, fmi2OK, SHIM ": Python from %s%s; forwarding to %s/%s", where,
            started_python ? ", started by the shim" : ", already running in the host", c->dir,
            c->real_library);
    ready = 1;
    rc = 0;
done:
    free(c);
    free(where);
    free(tried);
    pthread_mutex_unlock(&init_lock);
    return rc;
}

static void flush_python_streams(void) {
    if (!started_python) return;  /* a Python host flushes its own streams */
    int g = py_GILState_Ensure();
    py_RunSimpleString("import sys\nfor s in (sys.stdout, sys.stderr):\n    s and s.flush()\n");
    py_GILState_Release(g);
}

/* ---------------------------------------------------------------- FMI 2.0 entry points */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    char err[4096];
    if (ensure_ready(functions, instanceName, loggingOn, err, sizeof err)) {
        say(functions, instanceName, fmi2Error, SHIM ": cannot instantiate: %s", err);
        return NULL;
    }
    shim_instance *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->cb = functions;
    snprintf(s->name, sizeof s->name, "%s", instanceName ? instanceName : "");
    s->real = real.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                               visible, loggingOn);
    if (!s->real) {
        free(s);
        return NULL;
    }
    return s;
}

/* the instance, or a refusal if it is quarantined after fmi2Fatal */
#define INSTANCE(c)                                                                          \
    shim_instance *s = (shim_instance *)(c);                                                 \
    if (!s) return fmi2Error;                                                                \
    if (s->fatal) {                                                                          \
        say(s->cb, s->name, fmi2Fatal, SHIM ": %s refused: the instance returned fmi2Fatal " \
            "earlier and may only be freed", __func__);                                      \
        return fmi2Fatal;                                                                    \
    }
#define FORWARD(call)                                 \
    do {                                              \
        fmi2Status st_ = (call);                      \
        if (st_ == fmi2Fatal) s->fatal = 1;           \
        return st_;                                   \
    } while (0)

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    shim_instance *s = (shim_instance *)c;
    if (!s) return;
    if (s->fatal)  /* pythonfmu 0.7 already released its Python objects when it went fatal */
        say(s->cb, s->name, fmi2Warning, SHIM ": fmi2FreeInstance not forwarded after fmi2Fatal "
            "(pythonfmu would release its Python objects a second time); the instance is leaked");
    else
        real.FreeInstance(s->real);
    free(s);
    flush_python_streams();
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    INSTANCE(c) FORWARD(real.SetDebugLogging(s->real, on, n, cat));
}
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    INSTANCE(c) FORWARD(real.SetupExperiment(s->real, tolDefined, tol, start, stopDefined, stop));
}
FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c) FORWARD(real.EnterInitializationMode(s->real));
}
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c) FORWARD(real.ExitInitializationMode(s->real));
}
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { INSTANCE(c) FORWARD(real.Terminate(s->real)); }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { INSTANCE(c) FORWARD(real.Reset(s->real)); }

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    INSTANCE(c) FORWARD(real.GetReal(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    INSTANCE(c) FORWARD(real.GetInteger(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    INSTANCE(c) FORWARD(real.GetBoolean(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    INSTANCE(c) FORWARD(real.GetString(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    INSTANCE(c) FORWARD(real.SetReal(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer v[]) {
    INSTANCE(c) FORWARD(real.SetInteger(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean v[]) {
    INSTANCE(c) FORWARD(real.SetBoolean(s->real, vr, n, v));
}
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String v[]) {
    INSTANCE(c) FORWARD(real.SetString(s->real, vr, n, v));
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    INSTANCE(c) FORWARD(real.GetFMUstate(s->real, state));
}
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    INSTANCE(c) FORWARD(real.SetFMUstate(s->real, state));
}
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    INSTANCE(c) FORWARD(real.FreeFMUstate(s->real, state));
}
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    INSTANCE(c) FORWARD(real.SerializedFMUstateSize(s->real, state, size));
}
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte b[], size_t size) {
    INSTANCE(c) FORWARD(real.SerializeFMUstate(s->real, state, b, size));
}
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                               fmi2FMUstate *state) {
    INSTANCE(c) FORWARD(real.DeSerializeFMUstate(s->real, b, size, state));
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz,
                                                    const fmi2Real du[], fmi2Real dz[]) {
    INSTANCE(c) FORWARD(real.GetDirectionalDerivative(s->real, u, nu, z, nz, du, dz));
}
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real v[]) {
    INSTANCE(c) FORWARD(real.SetRealInputDerivatives(s->real, vr, n, order, v));
}
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real v[]) {
    INSTANCE(c) FORWARD(real.GetRealOutputDerivatives(s->real, vr, n, order, v));
}
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    INSTANCE(c) FORWARD(real.DoStep(s->real, t, h, noPrior));
}
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { INSTANCE(c) FORWARD(real.CancelStep(s->real)); }
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    INSTANCE(c) FORWARD(real.GetStatus(s->real, k, v));
}
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    INSTANCE(c) FORWARD(real.GetRealStatus(s->real, k, v));
}
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    INSTANCE(c) FORWARD(real.GetIntegerStatus(s->real, k, v));
}
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    INSTANCE(c) FORWARD(real.GetBooleanStatus(s->real, k, v));
}
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    INSTANCE(c) FORWARD(real.GetStringStatus(s->real, k, v));
}

/* Unloaded by the host (dlclose): unload pythonfmu's library too, as a host would have done
 * without the shim. Python itself stays (it cannot be restarted once numpy is imported). */
__attribute__((destructor)) static void shim_unload(void) {
    if (real_handle) dlclose(real_handle);
    real_handle = NULL;
}
