"""Compile generated C plus its Cython wrapper into an extension, once.

A model's sources (the Cython wrapper ``<module>.pyx`` and the emitted C files
and headers) are hashed together with the compiler flags and the versions of
the tools that turn them into a binary (:func:`build_key`). The extension is
built in a subprocess into ``cache_dir() / "<module>-<key[:16]>"`` and loaded
from there by file path; a second call, in this process or any later one, loads
the cached binary without running the compiler. Concurrent builds of the same
module are serialised by a file lock, and a finished build appears in the cache
in one atomic rename, so a reader never sees half a build.

This module does not import sympy: loading a model that is already built must
stay cheap.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.machinery
import importlib.metadata
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
import types
from pathlib import Path
from typing import Callable

from appell.errors import BuildError

__all__ = [
    "COMPILE_ARGS",
    "build_key",
    "cache_dir",
    "compile_module",
    "find_c_compiler",
    "load_preset",
    "tool_versions",
]

#: Flags added to every compile. Never -Ofast / -ffast-math: the tests compare
#: against reference values to round-off and rely on IEEE semantics.
COMPILE_ARGS = ["-O2"]

# Within one process a Cython extension can be initialised only once per file,
# so every loaded module is kept here by (module_name, key).
_LOADED: dict[tuple[str, str], types.ModuleType] = {}
_PROCESS_LOCK = threading.RLock()

_COMPLETE = "complete"
_BUILD_JSON = "build.json"
_CYTHON_DIR = "_cython"  # Cython writes <module>.c here, so a C source may have that name too
_OBJ_DIR = "_build"
_SOURCE_SUFFIXES = (".pyx", ".pxd", ".pxi", ".c", ".h")
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

# Run by sys.executable inside the fresh build directory; argv[1] is a JSON
# configuration. Two steps so a failure can say whether Cython or the C
# compiler stopped.
_BUILD_SCRIPT = r"""
import json, sys
cfg = json.loads(sys.argv[1])
from setuptools import Extension
if cfg["step"] == "cython":
    from Cython.Build import cythonize
    cythonize([Extension(cfg["module"], [cfg["pyx"]])], language_level=3,
              build_dir=cfg["cython_dir"], force=True)
else:
    import numpy
    from setuptools import setup
    ext = Extension(
        cfg["module"],
        sources=cfg["sources"],
        include_dirs=[cfg["include_dir"], numpy.get_include()],
        define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")],
        extra_compile_args=cfg["compile_args"],
    )
    setup(name=cfg["module"], ext_modules=[ext],
          script_args=["build_ext", "--inplace", "--build-temp", cfg["obj_dir"] + "/temp",
                       "--build-lib", cfg["obj_dir"] + "/lib"])
"""


def cache_dir() -> Path:
    """Directory that holds built models: ``$APPELL_CACHE`` or ``~/.cache/appell``.

    Created on demand; returned as an absolute path so later changes of the
    current directory do not move it.
    """
    env = os.environ.get("APPELL_CACHE")
    path = Path(env) if env else Path.home() / ".cache" / "appell"
    path = path.expanduser().absolute()
    path.mkdir(parents=True, exist_ok=True)
    return path


@functools.lru_cache(maxsize=None)
def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def tool_versions() -> dict[str, str]:
    """Versions of everything that shapes a built binary (part of the cache key)."""
    from appell import __version__

    return {
        "python": sys.version,
        "cython": _version("Cython"),
        "numpy": _version("numpy"),
        "setuptools": _version("setuptools"),
        "appell": __version__,
    }


def build_key(sources: dict[str, str]) -> str:
    """SHA-256 hex digest naming a build.

    Covers the sorted ``(file name, text)`` pairs, :data:`COMPILE_ARGS` and
    :func:`tool_versions`, so any change to the equations, the flags or the
    tools gives a new key and never a stale binary.
    """
    payload = {
        "sources": sorted([str(name), str(text)] for name, text in sources.items()),
        "compile_args": list(COMPILE_ARGS),
        "versions": tool_versions(),
    }
    blob = json.dumps(payload, sort_keys=True, ensure_ascii=False).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()


def find_c_compiler() -> tuple[str, str | None]:
    """The C compiler setuptools will call: ``(program name, path or None)``.

    Taken from ``$CC`` or else Python's own build configuration; the path is
    ``None`` when that program is not on ``PATH``. Tests use this to skip
    locally when no compiler is installed.
    """
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    try:
        prog = shlex.split(cc)[0]
    except (ValueError, IndexError):
        prog = cc.strip() or "cc"
    return prog, shutil.which(prog)


def _check_compiler(module_name: str) -> None:
    if os.name == "nt":  # setuptools locates MSVC itself; nothing on PATH to check
        return
    prog, path = find_c_compiler()
    if path is None:
        origin = "$CC" if os.environ.get("CC") else "Python's build configuration"
        message = (
            f"building {module_name} needs a C compiler: looked for {prog!r} "
            f"(from {origin}) and it is not on PATH. Install one: "
            "`apt install gcc` (Debian/Ubuntu), `dnf install gcc` (Fedora), "
            "`xcode-select --install` (macOS); or set CC to a compiler you have."
        )
        raise BuildError(message, log=message)


def _check_sources(module_name: str, sources: dict[str, str]) -> None:
    if not _IDENTIFIER.match(module_name):
        raise ValueError(f"module name {module_name!r} is not an identifier [A-Za-z_][A-Za-z0-9_]*")
    pyx = f"{module_name}.pyx"
    if pyx not in sources:
        raise ValueError(f"sources for {module_name} need the Cython wrapper {pyx!r}; got {sorted(sources)}")
    for name, text in sources.items():
        if not isinstance(name, str) or Path(name).name != name or name.startswith("."):
            raise ValueError(f"source name {name!r} must be a plain file name (no directories)")
        if not name.endswith(_SOURCE_SUFFIXES):
            raise ValueError(f"source {name!r}: expected one of {', '.join(_SOURCE_SUFFIXES)}")
        if name.endswith(".pyx") and name != pyx:
            raise ValueError(f"source {name!r}: only one Cython module, {pyx!r}, is built")
        if not isinstance(text, str):
            raise TypeError(f"source {name!r} must be text (str), got {type(text).__name__}")


def _extension_file(directory: Path, module_name: str) -> Path | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = directory / f"{module_name}{suffix}"
        if candidate.is_file():
            return candidate
    return None


def _is_complete(directory: Path, module_name: str) -> bool:
    return (directory / _COMPLETE).is_file() and _extension_file(directory, module_name) is not None


def _load(module_name: str, directory: Path) -> types.ModuleType:
    path = _extension_file(directory, module_name)
    if path is None:
        raise BuildError(f"no compiled extension for {module_name} in {directory}", log="")
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise BuildError(f"cannot load {path} as an extension module", log="")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_STEP_TEXT = {
    "cython": (
        "translating the Cython wrapper",
        "the .pyx wrapper has an error (see the Cython messages in .log)",
    ),
    "compile": (
        "compiling and linking the C code",
        "the C compiler rejected the sources (its messages are in .log); for C that appell "
        "generated this is a bug in the code generator, please report it with the log",
    ),
}


def _run_step(step: str, module_name: str, workdir: Path, config: dict) -> str:
    """Run one build step in a subprocess in ``workdir``; return its output."""
    cfg = dict(config, step=step, module=module_name)
    proc = subprocess.run(
        [sys.executable, "-c", _BUILD_SCRIPT, json.dumps(cfg)],
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        errors="replace",
    )
    log = proc.stdout or ""
    if proc.returncode != 0:
        what, hint = _STEP_TEXT[step]
        missing = re.search(r"command '([^']+)' failed: No such file or directory", log)
        if missing:
            hint = (
                f"the program {missing.group(1)!r} could not be run; install a C compiler: "
                "`apt install gcc` (Debian/Ubuntu), `xcode-select --install` (macOS), or set CC"
            )
        tail = "\n".join(log.rstrip().splitlines()[-25:])
        raise BuildError(
            f"building {module_name} failed while {what} (step {step!r}, exit code {proc.returncode}): "
            f"{hint}.\nLast lines of the output:\n{tail}",
            log=log,
        )
    return log


def _build_into(tmp: Path, module_name: str, sources: dict[str, str], key: str) -> None:
    """Write ``sources`` into the empty directory ``tmp`` and build there."""
    start = time.perf_counter()
    for name, text in sources.items():
        (tmp / name).write_text(text, encoding="utf-8")
    pyx = f"{module_name}.pyx"
    log = _run_step("cython", module_name, tmp, {"pyx": pyx, "cython_dir": _CYTHON_DIR})
    c_sources = [f"{_CYTHON_DIR}/{module_name}.c"] + sorted(n for n in sources if n.endswith(".c"))
    log += _run_step(
        "compile",
        module_name,
        tmp,
        {
            "sources": c_sources,
            "include_dir": str(tmp),
            "compile_args": list(COMPILE_ARGS),
            "obj_dir": _OBJ_DIR,
        },
    )
    extension = _extension_file(tmp, module_name)
    if extension is None:
        raise BuildError(
            f"building {module_name} finished but left no extension file in {tmp}",
            log=log,
        )
    shutil.rmtree(tmp / _OBJ_DIR, ignore_errors=True)
    seconds = time.perf_counter() - start
    info = {
        "module": module_name,
        "key": key,
        "versions": tool_versions(),
        "compile_args": list(COMPILE_ARGS),
        "sources": sorted(sources),
        "extension": extension.name,
        "seconds": round(seconds, 3),
        "built": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    (tmp / _BUILD_JSON).write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    (tmp / "build.log").write_text(log, encoding="utf-8")
    (tmp / _COMPLETE).write_text(key + "\n", encoding="utf-8")


def compile_module(
    module_name: str,
    sources: dict[str, str],
    *,
    progress: Callable[[str], None] | None = None,
) -> types.ModuleType:
    """Build (or fetch from the cache) and load the extension ``module_name``.

    Parameters
    ----------
    module_name
        Name of the extension and of its Cython wrapper ``<module_name>.pyx``.
    sources
        File name -> text: exactly one ``<module_name>.pyx`` plus the ``*.c``
        and ``*.h`` files it needs (``*.pxd`` / ``*.pxi`` are accepted too).
    progress
        Optional callable given short status lines while a build runs.

    Returns the loaded module; it is not put in ``sys.modules``. Raises
    :class:`~appell.errors.BuildError`, carrying the full tool output in
    ``.log``, when Cython or the C compiler fails or no compiler exists.
    """
    _check_sources(module_name, sources)
    key = build_key(sources)
    say = progress or (lambda message: None)
    with _PROCESS_LOCK:
        cached = _LOADED.get((module_name, key))
        if cached is not None:
            return cached
        root = cache_dir()
        tag = f"{module_name}-{key[:16]}"
        target = root / tag
        if not _is_complete(target, module_name):
            _build_locked(root, tag, target, module_name, sources, key, say)
        module = _load(module_name, target)
        _LOADED[(module_name, key)] = module
        return module


def _build_locked(root, tag, target, module_name, sources, key, say) -> None:
    from filelock import FileLock, Timeout

    lock = FileLock(str(root / f"{tag}.lock"))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        say(f"waiting for another process building {module_name} ...")
        lock.acquire()
    try:
        if _is_complete(target, module_name):
            return
        _check_compiler(module_name)
        # Temporary directories of this tag left by a build that died are ours
        # to remove: nobody else can be using them while we hold the lock.
        for stale in root.glob(f".{tag}-tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{tag}-tmp-", dir=root))
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; the cache entry should not be
        try:
            say(f"compiling {module_name} ...")
            start = time.perf_counter()
            _build_into(tmp, module_name, sources, key)
            if target.exists() and not _is_complete(target, module_name):
                shutil.rmtree(target)  # a damaged entry (marker removed by hand, ...)
            try:
                os.replace(tmp, target)
            except OSError:
                if not _is_complete(target, module_name):
                    raise
                # another process won the race (lock not honoured): keep theirs
            say(f"done in {time.perf_counter() - start:.1f} s")
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    finally:
        lock.release()


def load_built(module_name: str, directory: Path) -> types.ModuleType:
    """Load the extension ``module_name`` built earlier into ``directory`` (once per process)."""
    directory = Path(directory)
    with _PROCESS_LOCK:
        for (name, _), module in _LOADED.items():
            if name == module_name and Path(module.__file__).parent == directory:
                return module
        if not _is_complete(directory, module_name):
            raise BuildError(f"{directory} holds no complete build of {module_name}")
        module = _load(module_name, directory)
        key = (directory / _COMPLETE).read_text(encoding="utf-8").strip()
        _LOADED[(module_name, key)] = module
        return module


def load_preset(module_name: str) -> types.ModuleType | None:
    """The preset extension ``appell._presets.<module_name>`` shipped in the wheel, or None."""
    full = f"appell._presets.{module_name}"
    try:
        return importlib.import_module(full)
    except ModuleNotFoundError as exc:
        if exc.name in (full, "appell._presets"):
            return None
        raise
