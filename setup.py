"""Extension declarations only; all metadata is in pyproject.toml.

``appell._drive`` (src/appell/_drive.pyx) closes control loops in C. Every
directory ``generated/<module>/`` that holds ``<module>.pyx`` and C
files becomes the extension ``appell._presets.<module>``: the preset models
ship compiled, so they run without a compiler on the user's machine.
"""

from pathlib import Path

from setuptools import Extension, setup

HERE = Path(__file__).parent.resolve()
GENERATED = HERE / "generated"


def preset_extensions():
    exts = []
    if not GENERATED.is_dir():
        return exts
    for directory in sorted(p for p in GENERATED.iterdir() if p.is_dir()):
        name = directory.name
        pyx = directory / f"{name}.pyx"
        c_files = sorted(directory.glob("*.c"))
        if not pyx.is_file() or not c_files:
            continue
        # setuptools wants paths relative to the project root
        exts.append(
            Extension(
                f"appell._presets.{name}",
                sources=[pyx.relative_to(HERE).as_posix()],
                include_dirs=[directory.relative_to(HERE).as_posix()],
                # headers: rebuild when they change, and ship them in an sdist
                depends=[p.relative_to(HERE).as_posix() for p in sorted(directory.glob("*.h"))],
                extra_compile_args=["-O2"],  # same as appell.build.COMPILE_ARGS; never -Ofast
            )
        )
    return exts


def drive_extension():
    """``appell._drive``: profiles, inputs and controllers in C around any model's rhs."""
    return Extension("appell._drive", sources=["src/appell/_drive.pyx"], extra_compile_args=["-O2"])


def ext_modules():
    exts = preset_extensions() + [drive_extension()]
    import numpy
    from Cython.Build import cythonize

    for ext in exts:
        ext.include_dirs.append(numpy.get_include())
        ext.define_macros.append(("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION"))
    # Cython's C goes under build/, so generated/ keeps only the golden files.
    # The model's C files are added only after cythonize: it would copy them
    # into build_dir too, where <module>.c would collide with its own output.
    exts = cythonize(exts, language_level=3, build_dir="build/cython")
    for ext in exts:
        directory = GENERATED / ext.name.rpartition(".")[2]
        ext.sources += [p.relative_to(HERE).as_posix() for p in sorted(directory.glob("*.c"))]
    return exts


setup(ext_modules=ext_modules())
