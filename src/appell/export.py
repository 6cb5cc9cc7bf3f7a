"""C out: a model as a standalone C library and program, built with a plain C compiler, no Python.

``appell export SPEC --c DIR`` (or :func:`export_c`) writes into ``DIR``:

* the model's generated C and header, with its analytic derivatives (``<model>.c``, ``<model>_part*.c``, ``<model>_deriv*.c``,
  ``<model>.h``);
* ``appell_runtime.c/.h`` (the integrators rk4 and dopri5 and the profiles: the same file appell's
  Python drive runs) and ``appell_driver.c/.h`` (prescribed profiles, input profiles and PD/PID
  controllers around the model's rhs);
* ``<model>_setup.c/.h``: the spec's numbers (parameters, initial state, profiles, controllers, the
  run's end time, tolerances and samples) as C arrays;
* ``main.c``: integrates the spec's run with dopri5 (rk4 when the spec's method is rk4, radau5 with the
  model's analytic Jacobian when it is an implicit one) and prints
  ``t`` and the state as CSV (``./<model> rhs`` prints the rhs at the initial state instead);
* ``Makefile`` and ``CMakeLists.txt``.

Python profiles and computed-torque controllers have no C form here and are refused.
"""

from __future__ import annotations

from pathlib import Path

from .errors import AppellError

RUNTIME = Path(__file__).resolve().parent / "runtime"
#: the spec's method -> the standalone program's integrator (0 dopri5, 1 rk4, 2 radau5 for the implicit ones)
C_METHOD = {"rk4": 1, "radau5": 2, "radau": 2, "bdf": 2, "lsoda": 2}

_MAIN = """/* main.c -- the spec's run of ${module}, in C: written by `appell export --c`. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "${module}.h"
#include "appell_driver.h"
#include "${module}_setup.h"

int main(int argc, char **argv)
{
    enum { NQ = ${PREFIX}_NQ, NPR = ${PREFIX}_NPR, N = 2 * ${PREFIX}_NQ + SETUP_NZ };
    static double work[2 * N * N + 23 * N], cwork[2 * (N * N + N)], jwork[APPELL_DRIVE_JWORK(NQ, SETUP_NZ)];
    static double out[SETUP_SAMPLES * N];
    static int iwork[2 * N];
    double pr[3 * NPR + 1], u[NQ + 1], err[SETUP_NC + 1], s[N], te[SETUP_SAMPLES];
    appell_drive drive = {&${module}_model, setup_p, setup_kind, setup_offset, setup_data, SETUP_NC,
                          setup_measure, setup_act, setup_zslot, setup_kp, setup_ki, setup_kd, pr, u, err, 0,
                          NULL, jwork};
    appell_implicit_counts icounts;
    appell_system sys = appell_drive_system(&drive, SETUP_NZ);
    appell_counts counts;
    int rc;
    memcpy(s, setup_s0, sizeof s);
    if (argc > 1 && strcmp(argv[1], "rhs") == 0) { /* the rhs at the initial state, t = 0 */
        rc = appell_drive_deriv(&drive, 0.0, s, out);
        for (int i = 0; i < N; ++i) printf("%.17g\\n", out[i]);
        return rc;
    }
    for (int k = 0; k < SETUP_SAMPLES; ++k) te[k] = SETUP_T_END * k / (SETUP_SAMPLES - 1);
    te[SETUP_SAMPLES - 1] = SETUP_T_END;
    if (SETUP_METHOD == 1) { /* rk4 */
        long steps = (long)(SETUP_T_END / SETUP_DT - 1e-9) + 1;
        rc = appell_rk4(&sys, 0.0, SETUP_T_END, SETUP_DT, steps, te, SETUP_SAMPLES, s, work, out, &counts);
    } else if (SETUP_METHOD == 2) { /* radau5, the model's analytic Jacobian */
        rc = appell_radau5(&sys, appell_drive_jacobian, 0.0, SETUP_T_END, s, SETUP_RTOL, setup_atol, te,
                           SETUP_SAMPLES, 1e300, 0.0, 0, work, cwork, iwork, out, &counts, &icounts);
    } else {
        rc = appell_dopri5(&sys, 0.0, SETUP_T_END, s, SETUP_RTOL, setup_atol, te, SETUP_SAMPLES, 1e300, 0.0,
                           0, work, out, &counts);
    }
    printf("t");
    for (int i = 0; i < N; ++i) printf(",%s", setup_names[i]);
    printf("\\n");
    for (long k = 0; k < counts.outputs; ++k) {
        printf("%.17g", te[k]);
        for (int i = 0; i < N; ++i) printf(",%.17g", out[k * N + i]);
        printf("\\n");
    }
    if (rc)
        fprintf(stderr, "${module}: the run stopped at t = %g (status %d)\\n", counts.t_fail, rc);
    return rc;
}
"""

_MAKEFILE = """# Makefile -- the standalone ${program} (model ${module}), written by `appell export --c`
CC ?= cc
CFLAGS ?= -O2
SOURCES = ${sources}

${program}: $$(SOURCES)
\t$$(CC) $$(CFLAGS) -I. -o $$@ $$(SOURCES) -lm

clean:
\trm -f ${program}
"""

_CMAKE = """# CMakeLists.txt -- the standalone ${module}, written by `appell export --c`
cmake_minimum_required(VERSION 3.10)
project(${program} C)
set(CMAKE_C_STANDARD 99)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_library(${module}_model ${library_sources})
target_include_directories(${module}_model PUBLIC $${CMAKE_CURRENT_SOURCE_DIR})
find_library(MATH m)
if(MATH)
  target_link_libraries(${module}_model PUBLIC $${MATH})
endif()
add_executable(${program} main.c)
target_link_libraries(${program} PRIVATE ${module}_model)
"""


def _c_array(ctype, name, values):
    """A C array definition; doubles printed to round-trip exactly."""
    spell = (lambda v: repr(float(v))) if ctype == "double" else (lambda v: str(int(v)))
    items = ", ".join(spell(v) for v in values) or "0"
    return f"const {ctype} {name}[] = {{{items}}};"


def _setup(model, module, drive):
    """``(header, source)`` of the spec's numbers."""
    from .drive import integral_count

    sim = model.spec.simulate
    nz = integral_count(drive)
    names = list(model.x_names) + [f"pid{k}_integral" for k in range(nz)]
    method = C_METHOD.get(str(sim.method).lower(), 0)
    n = len(names)
    atol = [float(sim.atol)] * n
    x0 = list(model.x0) + [0.0] * nz
    nc = len(drive["law"])
    header = "\n".join([
        f"/* {module}_setup.h -- the spec's numbers for {module}: written by `appell export --c`. */",
        f"#ifndef {module.upper()}_SETUP_H", f"#define {module.upper()}_SETUP_H",
        f"#define SETUP_NZ {nz}", f"#define SETUP_NC {nc}", f"#define SETUP_SAMPLES {int(sim.samples)}",
        f"#define SETUP_T_END {float(sim.t_end)!r}", f"#define SETUP_RTOL {float(sim.rtol)!r}",
        f"#define SETUP_DT {float(sim.dt or 1e-3)!r}", f"#define SETUP_METHOD {method}",
        "extern const double setup_p[], setup_s0[], setup_atol[], setup_data[], setup_kp[], setup_ki[], setup_kd[];",
        "extern const int setup_kind[], setup_offset[], setup_measure[], setup_act[], setup_zslot[];",
        "extern const char *const setup_names[];", "#endif", ""])
    source = "\n".join([
        f"/* {module}_setup.c -- the spec's numbers for {module}: written by `appell export --c`. */",
        f'#include "{module}_setup.h"', "",
        "/* parameters, over the model's param_names (see the model header) */",
        _c_array("double", "setup_p", model.params()),
        "/* the initial state [x, PID integrals] */", _c_array("double", "setup_s0", x0),
        _c_array("double", "setup_atol", atol),
        "/* profiles: prescribed coordinates, inputs over q_names, controller references */",
        _c_array("int", "setup_kind", drive["kinds"]), _c_array("int", "setup_offset", drive["offsets"]),
        _c_array("double", "setup_data", drive["data"] + [0.0] * 4),
        "/* PD/PID controllers */",
        _c_array("int", "setup_measure", drive["measure"]), _c_array("int", "setup_act", drive["act"]),
        _c_array("int", "setup_zslot", drive["zslot"]), _c_array("double", "setup_kp", drive["kp"]),
        _c_array("double", "setup_ki", drive["ki"]), _c_array("double", "setup_kd", drive["kd"]),
        "const char *const setup_names[] = {" + ", ".join(f'"{x}"' for x in names) + "};", ""])
    return header, source


_NO_CONTROLLER = ("computed-torque controllers are not in the standalone driver (PD and PID are); use pd or pid, "
                  "or drive the exported model from your own C")


def program_name(model) -> str:
    """The standalone program's name: the model's (the library keeps the hashed module name, so that two
    builds of different topologies never mix)."""
    return model.name if model.name not in ("appell_runtime", "appell_driver", "main") else model.name + "_run"


def refuse_unexportable(spec, door="export --c"):
    """Refuse, before any work, a spec whose motion has no C form here (computed-torque controllers); ``door``
    (``"export --c"``, ``"export --fmu"``) starts the message."""
    if any(c.law not in ("pd", "pid") for c in spec.controllers):
        raise AppellError(f"{door}: {_NO_CONTROLLER}")


def export_c(model, directory, force=False, progress=None, door="export --c") -> list[Path]:
    """Write ``model`` (an :class:`appell.Model`) and a program running its spec's motion as plain C into
    ``directory`` (see the module docstring); the paths written. ``door`` names the caller in errors."""
    import string

    from .drive import pack
    from .models import generate_sources, module_name

    drive = pack(model)
    if 6 in drive["kinds"]:
        raise AppellError(f"{door}: a profile is a Python function, which has no C form; give it as a "
                          "constant, cycloidal, quintic, sine or table profile")
    if any(law != 0 for law in drive["law"]):
        raise AppellError(f"{door}: {_NO_CONTROLLER}")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise AppellError(f"--c {directory}: is a file, not a directory; give a directory for the files")
    if directory.exists() and any(directory.iterdir()) and not force:
        raise AppellError(f"--c {directory}: is not empty; give a new directory, or --force to write into it")
    directory.mkdir(parents=True, exist_ok=True)
    module = module_name(model.spec, model.formulation, jacobian=True)
    files, _ = generate_sources(model.spec, model.formulation, progress, jacobian=True)
    header, source = _setup(model, module, drive)
    files = dict(files)
    files[f"{module}_setup.h"] = header
    files[f"{module}_setup.c"] = source
    files["appell_model.h"] = f'/* the model appell_driver.c drives */\n#include "{module}.h"\n'
    subs = dict(module=module, PREFIX=module.upper(), program=program_name(model))
    files["main.c"] = string.Template(_MAIN).substitute(subs)
    for name in ("appell_runtime.c", "appell_runtime.h", "appell_driver.c", "appell_driver.h"):
        files[name] = (RUNTIME / name).read_text(encoding="utf-8")
    library = sorted(n for n in files if n.endswith(".c") and n != "main.c")
    files["Makefile"] = string.Template(_MAKEFILE).substitute(subs, sources=" ".join(library + ["main.c"]))
    files["CMakeLists.txt"] = string.Template(_CMAKE).substitute(subs, library_sources=" ".join(library))
    written = []
    for name, text in sorted(files.items()):
        path = directory / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


__all__ = ["export_c", "refuse_unexportable", "program_name"]
