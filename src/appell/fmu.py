"""FMU out: a model as an FMI 2.0 Functional Mock-up Unit, model exchange and co-simulation.

``appell export SPEC --fmu OUT.fmu`` (or :func:`export_fmu`) compiles the model's C,
appell's runtime and driver (the files of ``appell export --c``) and an FMI
wrapper into ``binaries/<platform>/<model>.so`` and zips it with its
``modelDescription.xml`` and its sources. Variables, by value reference:
the continuous states (the model's ``x`` and the PID integrals), their
derivatives, the parameters (``model.param_names``, fixed), one input per free
joint (a generalised force added to the spec's input; a joint with a flexible
transmission takes it on its motor) and the outputs: the base-frame
coordinates of every point (``"<point>.x"`` ...) and the tip deflections.
Co-simulation steps with appell's dopri5 at rtol 1e-10 (atol 1e-12) inside each
communication step. The FMI headers come from FMPy (the ``fmu`` extra).
"""

from __future__ import annotations

import platform
import shutil
import string
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .errors import AppellError

_WRAPPER = r"""/* fmu.c -- the FMI 2.0 interface of ${module} (model exchange and co-simulation): written by appell. */
#include <stdlib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "${module}.h"
#include "appell_driver.h"
#include "${module}_setup.h"

enum { NQ = ${PREFIX}_NQ, NPR = ${PREFIX}_NPR, NP = ${PREFIX}_NP, N = 2 * ${PREFIX}_NQ + SETUP_NZ,
       NOUT = 3 * ${PREFIX}_NPOINTS + ${PREFIX}_NDEFLECTIONS, NU = ${nu} };
enum { VR_DER = N, VR_PARAM = 2 * N, VR_INPUT = 2 * N + NP, VR_OUT = 2 * N + NP + NU, VR_END = VR_OUT + NOUT };
static const int input_q[NU + 1] = {${input_q}};
/* the spec's bounds on the parameters (lower; strict: the bound itself is refused too), checked when the
   initialisation starts */
static const double p_lower[NP + 1] = {${p_lower}};
static const int p_strict[NP + 1] = {${p_strict}};
static const char *const p_names[NP + 1] = {${p_names}};

typedef struct {
    appell_drive d;
    double p[NP + 1], pr[3 * NPR + 1], u[NQ + 1], err[SETUP_NC + 1], uext[NQ + 1], uin[NU + 1];
    double s[N], ds[N], out[NOUT + 1], work[9 * N], jwork[APPELL_DRIVE_JWORK(NQ, SETUP_NZ)], J[N * N], time;
    int dirty, failed;
    fmi2CallbackFunctions cb;
    char name[64];
} Instance;

static void compute(Instance *c)
{
    if (!c->dirty)
        return;
    c->failed = appell_drive_deriv(&c->d, c->time, c->s, c->ds) != 0;
    ${module}_points(c->time, c->s, c->pr, c->p, c->out);
    c->dirty = 0;
}

static void log_error(Instance *c, const char *message)
{
    if (c->cb.logger)
        c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "error", "%s", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging)
{
    (void)type; (void)location; (void)visible; (void)logging;
    if (!guid || strcmp(guid, "${guid}") != 0)
        return NULL;
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c)
        return NULL;
    if (functions)
        c->cb = *functions;
    strncpy(c->name, name ? name : "${module}", sizeof c->name - 1);
    memcpy(c->p, setup_p, sizeof(double) * NP);
    memcpy(c->s, setup_s0, sizeof(double) * N);
    appell_drive d = {&${module}_model, c->p, setup_kind, setup_offset, setup_data, SETUP_NC, setup_measure,
                      setup_act, setup_zslot, setup_kp, setup_ki, setup_kd, c->pr, c->u, c->err, 0, c->uext,
                      c->jwork};
    c->d = d;
    c->dirty = 1;
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)c)->time = start;
    ((Instance *)c)->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    for (int k = 0; k < NP; ++k) {
        double v = c->p[k];
        if (!isfinite(v) || v < p_lower[k] || (p_strict[k] && v == p_lower[k])) {
            char message[256];
            snprintf(message, sizeof message, "fmi2EnterInitializationMode: parameter %s = %g; it must be %s %g",
                     p_names[k], v, p_strict[k] ? ">" : ">=", p_lower[k]);
            if (!isfinite(v))
                snprintf(message, sizeof message, "fmi2EnterInitializationMode: parameter %s = %g; it must be finite",
                         p_names[k], v);
            log_error(c, message);
            return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *i = (Instance *)c;
    memcpy(i->p, setup_p, sizeof(double) * NP);
    memcpy(i->s, setup_s0, sizeof(double) * N);
    memset(i->uext, 0, sizeof i->uext);
    memset(i->uin, 0, sizeof i->uin);
    i->time = 0.0;
    i->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    for (size_t k = 0; k < nvr; ++k) {
        fmi2ValueReference r = vr[k];
        if (r < VR_DER) {
            value[k] = c->s[r];
        } else if (r < VR_PARAM) {
            compute(c);
            value[k] = c->ds[r - VR_DER];
        } else if (r < VR_INPUT) {
            value[k] = c->p[r - VR_PARAM];
        } else if (r < VR_OUT) {
            value[k] = c->uin[r - VR_INPUT];
        } else if (r < VR_END) {
            compute(c);
            value[k] = c->out[r - VR_OUT];
        } else {
            log_error(c, "fmi2GetReal: unknown value reference");
            return fmi2Error;
        }
    }
    return c->failed ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    for (size_t k = 0; k < nvr; ++k) {
        fmi2ValueReference r = vr[k];
        if (r < VR_DER) {
            c->s[r] = value[k];
        } else if (r >= VR_PARAM && r < VR_INPUT) {
            c->p[r - VR_PARAM] = value[k];
        } else if (r >= VR_INPUT && r < VR_OUT) {
            int j = r - VR_INPUT;
            c->uext[input_q[j]] += value[k] - c->uin[j];
            c->uin[j] = value[k];
        } else {
            log_error(c, "fmi2SetReal: this variable cannot be set");
            return fmi2Error;
        }
    }
    c->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
/* derivatives (unknowns) by states (knowns), from the model's analytic Jacobian */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference z[], size_t nz,
                                        const fmi2ValueReference v[], size_t nv, const fmi2Real dv[], fmi2Real dz[])
{
    Instance *c = (Instance *)comp;
    if (appell_drive_jacobian(&c->d, c->time, c->s, c->J)) {
        log_error(c, "fmi2GetDirectionalDerivative: the Jacobian cannot be formed here");
        return fmi2Error;
    }
    for (size_t i = 0; i < nz; ++i) {
        if (z[i] < VR_DER || z[i] >= VR_PARAM) {
            log_error(c, "fmi2GetDirectionalDerivative: the unknowns must be state derivatives");
            return fmi2Error;
        }
        double acc = 0.0;
        for (size_t k = 0; k < nv; ++k) {
            if (v[k] >= VR_DER) {
                log_error(c, "fmi2GetDirectionalDerivative: the knowns must be states");
                return fmi2Error;
            }
            acc += c->J[(z[i] - VR_DER) * N + v[k]] * dv[k];
        }
        dz[i] = acc;
    }
    return fmi2OK;
}

/* model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate)
{
    (void)c; (void)no_set_prior;
    *enter_event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Instance *)c)->time = t;
    ((Instance *)c)->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    if (n != N)
        return fmi2Error;
    memcpy(((Instance *)c)->s, x, sizeof(double) * N);
    ((Instance *)c)->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t n)
{
    Instance *c = (Instance *)comp;
    if (n != N)
        return fmi2Error;
    compute(c);
    memcpy(dx, c->ds, sizeof(double) * N);
    if (c->failed)
        log_error(c, "the mass matrix is not positive definite or an input is not finite");
    return c->failed ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) { (void)c; (void)z; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    if (n != N)
        return fmi2Error;
    memcpy(x, ((Instance *)c)->s, sizeof(double) * N);
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    (void)c;
    for (size_t k = 0; k < n; ++k) x[k] = 1.0;
    return fmi2OK;
}

/* co-simulation: appell's dopri5 over each communication step */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{ (void)c; (void)vr; (void)order; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{ (void)c; (void)vr; (void)order; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *c = (Instance *)comp;
    double atol[N], end = t + h, out[N];
    appell_system sys = appell_drive_system(&c->d, SETUP_NZ);
    appell_counts counts;
    (void)no_set_prior;
    for (int k = 0; k < N; ++k) atol[k] = 1e-12;
    int rc = appell_dopri5(&sys, t, end, c->s, 1e-10, atol, &end, 1, 1e300, 0.0, 0, c->work, out, &counts);
    if (rc) {
        log_error(c, "fmi2DoStep: the integration stopped (diverged, or the mass matrix is not positive definite)");
        return fmi2Error;
    }
    memcpy(c->s, out, sizeof(double) * N);
    c->time = end;
    c->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
"""


def _fmi_headers() -> Path:
    try:
        import fmpy
    except ImportError:
        raise AppellError('export --fmu needs the FMI headers of FMPy: pip install "appell[fmu]"') from None
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise AppellError(f"export --fmu: no fmi2Functions.h in {path}; reinstall fmpy")
    return path


def _compile_shared(prog, include, sources, library, objects) -> None:
    """Compile ``sources`` (one compiler process per file, as many at once as there are cores; each
    file with the flags a model build gives it, :func:`appell.extensions.unit_args`) and link them
    into the shared ``library``."""
    from concurrent.futures import ThreadPoolExecutor

    from .extensions import default_jobs, unit_args

    objects.mkdir()

    def run(cmd):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            raise AppellError(f"export --fmu: compiling the FMU failed:\n{proc.stderr[-2000:]}")

    def one(c):
        obj = objects / f"{c.stem}.o"
        run([prog, *unit_args(c.name), "-fPIC", "-I", str(include), "-c", str(c), "-o", str(obj)])
        return obj

    with ThreadPoolExecutor(max(1, min(default_jobs(), len(sources)))) as pool:
        built = list(pool.map(one, sources))
    run([prog, "-shared", "-o", str(library), *map(str, built), "-lm"])


def _platform_dir() -> str:
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}.get(platform.system(), "linux")
    return f"{system}{64 if platform.architecture()[0] == '64bit' else 32}"


def _bounds_in_c(model) -> dict:
    """The spec's lower bounds of the parameters as C initialisers (``-HUGE_VAL`` where any number goes)."""
    lower, strict = model._bounds
    return {"p_lower": ", ".join(repr(float(v)) if np.isfinite(v) else "-HUGE_VAL" for v in lower) or "0",
            "p_strict": ", ".join(str(int(b)) for b in strict) or "0",
            "p_names": ", ".join(f'"{n}"' for n in model.param_names) or '""'}


def _description(model, module, guid, nz, inputs, outputs):
    sim = model.spec.simulate
    names = list(model.x_names) + [f"pid{k}_integral" for k in range(nz)]
    x0 = [float(v) for v in model.x0] + [0.0] * nz
    rows, n = [], len(names)

    def var(name, vr, attrs, real):
        rows.append(f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" {attrs}>{real}</ScalarVariable>')

    for k, name in enumerate(names):
        var(name, k, 'causality="local" variability="continuous" initial="exact"', f'<Real start="{x0[k]!r}"/>')
    for k, name in enumerate(names):
        var(f"der({name})", n + k, 'causality="local" variability="continuous" initial="calculated"',
            f'<Real derivative="{k + 1}"/>')
    p = model.params()
    lower, _ = model._bounds
    for k, name in enumerate(model.param_names):
        bound = f' min="{float(lower[k])!r}"' if np.isfinite(lower[k]) else ""
        var(name, 2 * n + k, 'causality="parameter" variability="fixed" initial="exact"',
            f'<Real start="{float(p[k])!r}"{bound}/>')
    base = 2 * n + len(model.param_names)
    for k, name in enumerate(inputs):
        var(f"{name}.input", base + k, 'causality="input" variability="continuous"', '<Real start="0.0"/>')
    base += len(inputs)
    for k, name in enumerate(outputs):
        var(name, base + k, 'causality="output" variability="continuous" initial="calculated"', "<Real/>")
    out_idx = [base + k + 1 for k in range(len(outputs))]
    der_idx = [n + k + 1 for k in range(n)]
    unknowns = "\n".join(f'      <Unknown index="{i}"/>' for i in out_idx)
    ders = "\n".join(f'      <Unknown index="{i}"/>' for i in der_idx)
    initial = "\n".join(f'      <Unknown index="{i}"/>' for i in sorted(der_idx + out_idx))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model.name}" guid="{guid}"
    description="{model.name}: appell model ({model.formulation}), derived and compiled by appell"
    generationTool="appell" variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="{module}" canNotUseMemoryManagementFunctions="true"
      providesDirectionalDerivative="true"/>
  <CoSimulation modelIdentifier="{module}" canHandleVariableCommunicationStepSize="true"
      canNotUseMemoryManagementFunctions="true"/>
  <DefaultExperiment startTime="0.0" stopTime="{float(sim.t_end)!r}" tolerance="{float(sim.rtol)!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <Derivatives>
{ders}
    </Derivatives>
    <InitialUnknowns>
{initial}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def export_fmu(model, path, force=False, progress=None) -> Path:
    """``model`` as an FMI 2.0 FMU (model exchange and co-simulation) at ``path`` (see the module docstring)."""
    from .drive import integral_count, pack
    from .export import export_c
    from .extensions import find_c_compiler
    from .linear import input_names
    from .models import model_id, module_name

    path = Path(path)
    if path.suffix != ".fmu":
        raise AppellError(f"--fmu {path}: give a file name ending in .fmu")
    if path.exists() and not force:
        raise AppellError(f"--fmu {path}: exists already; give another file, or --force to overwrite it")
    headers = _fmi_headers()
    prog, cc = find_c_compiler()
    if cc is None:
        raise AppellError(f"export --fmu needs a C compiler ({prog!r} is not on PATH); install gcc or set CC")
    module = module_name(model.spec, model.formulation, jacobian=True)
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "appell:" + model_id(model.spec, model.formulation))) + "}"
    inputs = input_names(model)
    input_q = [model.q_names.index(model._input_target(n)) for n in inputs]
    outputs = [f"{p}.{a}" for p in model.point_names for a in "xyz"] + list(model.deflection_names)
    with tempfile.TemporaryDirectory(prefix="appell-fmu-") as tmp:
        src = Path(tmp) / "sources"
        export_c(model, src, progress=progress, door="export --fmu")
        (src / "main.c").unlink()
        for name in ("Makefile", "CMakeLists.txt"):
            (src / name).unlink()
        for header in headers.glob("fmi2*.h"):
            shutil.copy(header, src / header.name)
        drive_nz = integral_count(pack(model))
        (src / "fmu.c").write_text(string.Template(_WRAPPER).substitute(
            module=module, PREFIX=module.upper(), guid=guid, nu=len(inputs),
            input_q=", ".join(map(str, input_q)) or "0", **_bounds_in_c(model)), encoding="utf-8")
        binaries = Path(tmp) / "binaries" / _platform_dir()
        binaries.mkdir(parents=True)
        library = binaries / f"{module}.so"
        _compile_shared(prog, src, sorted(src.glob("*.c")), library, Path(tmp) / "objects")
        description = _description(model, module, guid, drive_nz, inputs, outputs)
        partial = path.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", description)
            z.write(library, f"binaries/{_platform_dir()}/{library.name}")
            for f in sorted(src.iterdir()):
                z.write(f, f"sources/{f.name}")
        partial.replace(path)
    return path


__all__ = ["export_fmu"]
