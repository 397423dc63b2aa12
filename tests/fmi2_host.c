/* A plain C host of FMI 2.0 co-simulation FMUs: dlopen and the FMI functions,
 * nothing else (no Python, no FMI library), as a C or C++ tool loads an FMU.
 *
 *   fmi2_host CONFIG STOP DT [CYCLES]
 *
 * CONFIG has one item a line, FMUs in the order they are initialized:
 *   fmu NAME UNPACKED_DIR MODEL_IDENTIFIER GUID
 *   param NAME R|I|S VALUE_REFERENCE VALUE      (S: the rest of the line)
 *   link FROM VR TO VR                          (output of FROM to input of TO)
 *   record NAME VR                              (printed after every step)
 *
 * The run is an explicit Jacobi scheme started as cbv-cosim's master starts it: each
 * FMU is set up, given its parameters and, before it leaves Initialization Mode, the
 * outputs of the FMUs initialized before it; then the remaining inputs. Every step
 * all FMUs step on the outputs of the previous communication point. One line per
 * step on stdout: t and the recorded values, %.17g.
 *
 * With CYCLES, each FMU is first loaded, instantiated, freed and unloaded CYCLES
 * times; "rss_kib BEFORE AFTER" on stderr gives the resident memory after the first
 * cycle and after the last.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void* fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef void (*logger_fn)(void*, const char*, fmi2Status, const char*, const char*, ...);
typedef struct {
    logger_fn logger;
    void* (*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void*);
    void (*stepFinished)(void*, fmi2Status);
    void* componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    char name[64], dir[2048], model[128], guid[128];
    void* lib;
    fmi2Component c;
    fmi2Component (*instantiate)(const char*, int, const char*, const char*,
                                 const fmi2CallbackFunctions*, int, int);
    void (*free_instance)(fmi2Component);
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit_init)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*do_step)(fmi2Component, double, double, int);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference*, size_t, double*);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference*, size_t, const double*);
    fmi2Status (*set_integer)(fmi2Component, const fmi2ValueReference*, size_t, const int*);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference*, size_t,
                             const char* const*);
} Fmu;

typedef struct { int fmu; char type; fmi2ValueReference vr; char value[4096]; } Param;
typedef struct { int from, to; fmi2ValueReference out, in; double value; } Link;
typedef struct { int fmu; fmi2ValueReference vr; } Record;

static Fmu fmus[8];
static Param params[128];
static Link links[64];
static Record records[64];
static int n_fmus, n_params, n_links, n_records;

static void logger(void* env, const char* instance, fmi2Status status, const char* category,
                   const char* message, ...)
{
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] status %d %s: ", instance, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void die(const char* what, const char* name)
{
    fprintf(stderr, "host: %s failed for %s\n", what, name);
    exit(3);
}

static int find(const char* name)
{
    for (int i = 0; i < n_fmus; ++i)
        if (strcmp(fmus[i].name, name) == 0) return i;
    fprintf(stderr, "host: no fmu %s\n", name);
    exit(2);
}

static void load(Fmu* f)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", f->dir, f->model);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "host: %s\n", dlerror());
        exit(4);
    }
#define SYM(field, symbol)                                                               \
    if (!(*(void**)&f->field = dlsym(f->lib, symbol))) die("dlsym " symbol, f->name);
    SYM(instantiate, "fmi2Instantiate") SYM(free_instance, "fmi2FreeInstance")
    SYM(setup, "fmi2SetupExperiment") SYM(enter, "fmi2EnterInitializationMode")
    SYM(exit_init, "fmi2ExitInitializationMode") SYM(terminate, "fmi2Terminate")
    SYM(do_step, "fmi2DoStep") SYM(get_real, "fmi2GetReal") SYM(set_real, "fmi2SetReal")
    SYM(set_integer, "fmi2SetInteger") SYM(set_string, "fmi2SetString")
#undef SYM
}

static void instantiate(Fmu* f)
{
    char uri[4096];
    snprintf(uri, sizeof uri, "file://%s/resources", f->dir);
    f->c = f->instantiate(f->name, 1 /* fmi2CoSimulation */, f->guid, uri, &callbacks, 0, 0);
    if (!f->c) die("fmi2Instantiate", f->name);
}

static long rss_kib(void)
{
    FILE* status = fopen("/proc/self/status", "r");
    char line[256];
    long kib = -1;
    while (status && fgets(line, sizeof line, status))
        if (sscanf(line, "VmRSS: %ld", &kib) == 1) break;
    if (status) fclose(status);
    return kib;
}

static void read_config(const char* file)
{
    FILE* in = fopen(file, "r");
    if (!in) die("fopen", file);
    char line[8192], a[2048], b[2048], c[128], d[128];
    while (fgets(line, sizeof line, in)) {
        line[strcspn(line, "\n")] = '\0';
        if (sscanf(line, "fmu %63s %2047s %127s %127s", a, b, c, d) == 4) {
            Fmu* f = &fmus[n_fmus++];
            strcpy(f->name, a), strcpy(f->dir, b), strcpy(f->model, c), strcpy(f->guid, d);
        } else if (strncmp(line, "param ", 6) == 0) {
            Param* p = &params[n_params++];
            int offset = 0;
            if (sscanf(line, "param %63s %c %u %n", a, &p->type, &p->vr, &offset) < 3)
                die("parse", line);
            p->fmu = find(a);
            strcpy(p->value, line + offset);
        } else if (sscanf(line, "link %63s %u %63s %u", a, &links[n_links].out, b,
                          &links[n_links].in) == 4) {
            links[n_links].from = find(a), links[n_links].to = find(b), ++n_links;
        } else if (sscanf(line, "record %63s %u", a, &records[n_records].vr) == 2) {
            records[n_records++].fmu = find(a);
        } else if (line[0]) {
            die("parse", line);
        }
    }
    fclose(in);
}

static void read_link(Link* l)
{
    if (fmus[l->from].get_real(fmus[l->from].c, &l->out, 1, &l->value) > fmi2Warning)
        die("fmi2GetReal", fmus[l->from].name);
}

static void write_link(const Link* l)
{
    if (fmus[l->to].set_real(fmus[l->to].c, &l->in, 1, &l->value) > fmi2Warning)
        die("fmi2SetReal", fmus[l->to].name);
}

int main(int argc, char** argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: %s CONFIG STOP DT [CYCLES]\n", argv[0]);
        return 2;
    }
    read_config(argv[1]);
    const double stop = atof(argv[2]), dt = atof(argv[3]);
    const int cycles = argc > 4 ? atoi(argv[4]) : 0;
    long rss_first = -1;
    for (int k = 0; k < cycles; ++k) {
        for (int i = 0; i < n_fmus; ++i) {
            load(&fmus[i]);
            instantiate(&fmus[i]);
            fmus[i].free_instance(fmus[i].c);
            dlclose(fmus[i].lib);
        }
        if (k == 0) rss_first = rss_kib();
    }
    if (cycles) fprintf(stderr, "rss_kib %ld %ld\n", rss_first, rss_kib());

    for (int i = 0; i < n_fmus; ++i) {
        Fmu* f = &fmus[i];
        load(f);
        instantiate(f);
        if (f->setup(f->c, 0, 0.0, 0.0, 1, stop) > fmi2Warning) die("setup", f->name);
        for (int j = 0; j < n_params; ++j) {
            Param* p = &params[j];
            if (p->fmu != i) continue;
            fmi2Status s;
            if (p->type == 'R') {
                double v = strtod(p->value, NULL);
                s = f->set_real(f->c, &p->vr, 1, &v);
            } else if (p->type == 'I') {
                int v = atoi(p->value);
                s = f->set_integer(f->c, &p->vr, 1, &v);
            } else {
                const char* v = p->value;
                s = f->set_string(f->c, &p->vr, 1, &v);
            }
            if (s > fmi2Warning) die("set parameter", f->name);
        }
        if (f->enter(f->c) > fmi2Warning) die("enter initialization", f->name);
        for (int j = 0; j < n_links; ++j)
            if (links[j].to == i && links[j].from < i) read_link(&links[j]), write_link(&links[j]);
        if (f->exit_init(f->c) > fmi2Warning) die("exit initialization", f->name);
    }
    for (int j = 0; j < n_links; ++j)
        if (links[j].from >= links[j].to) read_link(&links[j]), write_link(&links[j]);
    for (int j = 0; j < n_links; ++j) read_link(&links[j]);

    const long n_steps = (long)(stop / dt + 0.5);
    for (long n = 0; n < n_steps; ++n) {
        const double t = n * dt;
        for (int i = 0; i < n_fmus; ++i) {
            for (int j = 0; j < n_links; ++j)
                if (links[j].to == i) write_link(&links[j]);
            if (fmus[i].do_step(fmus[i].c, t, dt, 1) > fmi2Warning) die("fmi2DoStep", fmus[i].name);
        }
        for (int j = 0; j < n_links; ++j) read_link(&links[j]);
        printf("%.17g", (n + 1) * dt);
        for (int j = 0; j < n_records; ++j) {
            double v;
            Fmu* f = &fmus[records[j].fmu];
            if (f->get_real(f->c, &records[j].vr, 1, &v) > fmi2Warning) die("record", f->name);
            printf(" %.17g", v);
        }
        putchar('\n');
    }
    for (int i = 0; i < n_fmus; ++i) {
        fmus[i].terminate(fmus[i].c);
        fmus[i].free_instance(fmus[i].c);
        dlclose(fmus[i].lib);
    }
    return 0;
}
