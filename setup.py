"""Extension declarations only; all metadata is in pyproject.toml.

Two Cython extensions are compiled at install: ``appell._model``
(src/appell/_model.pyx), the one Python entry point of every compiled model,
and ``appell._drive`` (src/appell/_drive.pyx), which closes control loops in
C. Every directory ``generated/<module>/`` holding C files is a preset model:
its plain C (no Python in it) is compiled into ``appell._presets.<module>``,
a shared library that ``appell._model`` opens by path (it is not a Python
module), so the examples run without a compiler on the user's machine.
"""

import os
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).parent.resolve()
GENERATED = HERE / "generated"
COMPILE_ARGS = ["-O2"]  # same as appell.extensions.COMPILE_ARGS; never -Ofast
DERIVATIVE_ARGS = ["-O1"]  # same as appell.extensions.DERIVATIVE_ARGS: the units <model>_deriv<k>.c


def preset_extensions():
    exts = []
    if not GENERATED.is_dir():
        return exts
    for directory in sorted(p for p in GENERATED.iterdir() if p.is_dir()):
        c_files = sorted(directory.glob("*.c"))
        if not c_files:
            continue
        # setuptools wants paths relative to the project root
        exts.append(
            Extension(
                f"appell._presets.{directory.name}",
                sources=[p.relative_to(HERE).as_posix() for p in c_files],
                include_dirs=[directory.relative_to(HERE).as_posix()],
                # headers: rebuild when they change, and ship them in an sdist
                depends=[p.relative_to(HERE).as_posix() for p in sorted(directory.glob("*.h"))],
                extra_compile_args=COMPILE_ARGS,
                libraries=[] if os.name == "nt" else ["m"],
            )
        )
    return exts


def cython_extensions():
    import numpy
    from Cython.Build import cythonize

    exts = [
        # the generic wrapper that opens any model's library and calls it through its table
        Extension("appell._model", sources=["src/appell/_model.pyx"], extra_compile_args=COMPILE_ARGS),
        # profiles, inputs and controllers in C around any model's rhs
        # (the integrators and profiles are appell_runtime.c, which `appell export --c` ships too)
        Extension("appell._drive", sources=["src/appell/_drive.pyx", "src/appell/runtime/appell_runtime.c"],
                  include_dirs=["src/appell/runtime"], depends=["src/appell/runtime/appell_runtime.h"],
                  extra_compile_args=COMPILE_ARGS),
    ]
    for ext in exts:
        ext.include_dirs.append(numpy.get_include())
        ext.define_macros.append(("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION"))
    return cythonize(exts, language_level=3, build_dir="build/cython")


class BuildExt(build_ext):
    """build_ext with the extensions built in parallel (one per core) and a preset's derivative
    units (``<model>_deriv<k>.c``) compiled with :data:`DERIVATIVE_ARGS`, as appell.extensions
    compiles them for a model built at run time."""

    def finalize_options(self):
        super().finalize_options()
        if self.parallel is None:
            self.parallel = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1

    def build_extensions(self):
        compile_sources = self.compiler.compile

        def compile_split(sources, *args, **kwargs):
            deriv = [s for s in sources if Path(s).stem.rsplit("_", 1)[-1].startswith("deriv")]
            rest = [s for s in sources if s not in deriv]
            objects = compile_sources(rest, *args, **kwargs) if rest else []
            if deriv:
                kwargs = dict(kwargs, extra_postargs=list(kwargs.get("extra_postargs") or []) + DERIVATIVE_ARGS)
                objects += compile_sources(deriv, *args, **kwargs)
            return objects

        self.compiler.compile = compile_split
        super().build_extensions()


setup(ext_modules=preset_extensions() + cython_extensions(), cmdclass={"build_ext": BuildExt})
