"""Compile a model's generated C into a shared library, once, and load it.

A model's sources (the emitted C files and headers: plain C99, no Python in
them) are hashed together with the compiler flags and the compiler's identity
(:func:`build_key`). The translation units are compiled in parallel
(``jobs``, default: the cores this process may use), linked into
``<module>.so`` in ``cache_dir() / "<module>-<key[:16]>"`` and opened by the
generic wrapper :class:`appell._model.Compiled`, compiled once at install; a
second call, in this process or any later one, loads the cached library
without running the compiler. Concurrent builds of the same module are
serialised by a file lock, and a finished build appears in the cache in one
atomic rename, so a reader never sees half a build.

This module does not import sympy: loading a model that is already built must
stay cheap.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sysconfig
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

from appell.errors import BuildError

__all__ = [
    "COMPILE_ARGS",
    "build_key",
    "cache_dir",
    "compile_library",
    "compile_module",
    "default_jobs",
    "find_c_compiler",
    "load_built",
    "load_preset",
    "open_library",
    "tool_versions",
]

#: Flags added to every compile. Never -Ofast / -ffast-math: the tests compare
#: against reference values to round-off and rely on IEEE semantics.
COMPILE_ARGS = ["-O2"]
#: Flags of the derivative units (``<module>_deriv<k>.c``: the parts of the analytic derivatives)
#: instead of :data:`COMPILE_ARGS`. On the flexible chain N = 2, ``-O1`` compiles an ``id_jacobian``
#: unit in 0.59x the CPU time of ``-O2`` (the library with derivatives in 0.70x), for a Jacobian 6 %
#: slower per call in a C harness (1 % fewer instructions under callgrind); the derivatives are
#: called once per Jacobian, not once per step.
DERIVATIVE_ARGS = ["-O1"]
_DERIVATIVE_UNIT = re.compile(r"_deriv\d+\.c\Z")
#: where compiled part units are kept by the hash of their text (cache_dir() / OBJECTS)
OBJECTS = "objects"


def unit_args(name: str) -> list[str]:
    """The optimisation flags of the translation unit ``name``."""
    return list(DERIVATIVE_ARGS if _DERIVATIVE_UNIT.search(name) else COMPILE_ARGS)

# Within one process every loaded library is kept here by (module_name, key).
_LOADED: dict[tuple[str, str], object] = {}
_PROCESS_LOCK = threading.RLock()

_COMPLETE = "complete"
_BUILD_JSON = "build.json"
_OBJ_DIR = "_build"
_SOURCE_SUFFIXES = (".c", ".h")
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: file name suffix of a built model library
LIBRARY_SUFFIX = ".so"


def cache_dir(writable: bool = True) -> Path:
    """Directory that holds built models: ``$APPELL_CACHE`` or ``~/.cache/appell``.

    Created on demand and checked to be writable (``writable=False``: only
    looked up, for loading what is built, so a read-only cache of built models
    serves); returned as an absolute path so later changes of the current
    directory do not move it.
    """
    env = os.environ.get("APPELL_CACHE")
    path = Path(env) if env else Path.home() / ".cache" / "appell"
    path = path.expanduser().absolute()
    origin = "$APPELL_CACHE" if env else "the default cache (~/.cache/appell; set APPELL_CACHE to move it)"
    if not writable:
        if path.exists() and not path.is_dir():
            raise BuildError(f"the model cache {path} ({origin}) is a file, not a directory; point APPELL_CACHE "
                             "at a directory (it is created if missing)")
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise BuildError(f"the model cache {path} ({origin}) is a file, not a directory; point APPELL_CACHE "
                         "at a directory (it is created if missing)") from None
    except OSError as exc:
        raise BuildError(f"the model cache {path} ({origin}) cannot be created: {exc.strerror}; point "
                         "APPELL_CACHE at a directory you can write") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise BuildError(f"the model cache {path} ({origin}) is not writable; point APPELL_CACHE at a "
                         "directory you can write") from None
    return path


def tool_versions() -> dict[str, str]:
    """What shapes a built library besides its sources (part of the cache key): the
    compiler's identity, the platform and appell's version."""
    from appell import __version__

    return {"compiler": _compiler_identity(tuple(_compiler_command())), "platform": sysconfig.get_platform(),
            "appell": __version__}


@functools.lru_cache(maxsize=None)
def _compiler_identity(cc: tuple) -> str:
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
        first = (out.stdout or out.stderr).strip().splitlines()
        return " ".join(cc) + ": " + (first[0] if first else "")
    except (OSError, subprocess.SubprocessError):
        return " ".join(cc) + ": not runnable"


def build_key(sources: dict[str, str]) -> str:
    """SHA-256 hex digest naming a build.

    Covers the sorted ``(file name, text)`` pairs, :data:`COMPILE_ARGS` and
    :func:`tool_versions`, so any change to the equations, the flags or the
    tools gives a new key and never a stale binary.
    """
    payload = {
        "sources": sorted([str(name), str(text)] for name, text in sources.items()),
        "compile_args": list(COMPILE_ARGS),
        "derivative_args": list(DERIVATIVE_ARGS),
        "versions": tool_versions(),
    }
    blob = json.dumps(payload, sort_keys=True, ensure_ascii=False).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()


def _compiler_command() -> list[str]:
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    try:
        return shlex.split(cc) or ["cc"]
    except ValueError:
        return [cc.strip() or "cc"]


def find_c_compiler() -> tuple[str, str | None]:
    """The C compiler models are built with: ``(program name, path or None)``.

    Taken from ``$CC`` or else Python's own build configuration; the path is
    ``None`` when that program is not on ``PATH``. Tests use this to skip
    locally when no compiler is installed.
    """
    prog = _compiler_command()[0]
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
    if not any(name.endswith(".c") for name in sources):
        raise ValueError(f"sources for {module_name} need at least one .c file; got {sorted(sources)}")
    for name, text in sources.items():
        if not isinstance(name, str) or Path(name).name != name or name.startswith("."):
            raise ValueError(f"source name {name!r} must be a plain file name (no directories)")
        if not name.endswith(_SOURCE_SUFFIXES):
            raise ValueError(f"source {name!r}: expected one of {', '.join(_SOURCE_SUFFIXES)}")
        if not isinstance(text, str):
            raise TypeError(f"source {name!r} must be text (str), got {type(text).__name__}")


def _library_file(directory: Path, module_name: str) -> Path:
    return directory / f"{module_name}{LIBRARY_SUFFIX}"


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _is_complete(directory: Path, module_name: str) -> bool:
    """A finished build whose library is byte for byte what the build wrote.

    The ``complete`` marker holds the build key and the library's SHA-256; a
    library truncated or overwritten since (an interrupted copy, a full disk)
    is not complete, so it is rebuilt instead of being opened (``dlopen`` of a
    truncated file can kill the process).
    """
    marker, library = directory / _COMPLETE, _library_file(directory, module_name)
    try:
        recorded = marker.read_text(encoding="utf-8").split()
        return len(recorded) == 2 and library.is_file() and _file_sha256(library) == recorded[1]
    except (OSError, UnicodeDecodeError):
        return False


def open_library(path, module_name: str):
    """The model library at ``path`` opened by the generic wrapper (:class:`appell._model.Compiled`)."""
    from appell._model import Compiled

    return Compiled(str(path), module_name)


def default_jobs() -> int:
    """Compiler processes run at once: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _run(cmd: list[str], workdir: Path, what: str, module_name: str) -> str:
    """Run one compiler command in ``workdir``; its output, or a BuildError that says what failed."""
    try:
        proc = subprocess.run(cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              stdin=subprocess.DEVNULL, text=True, errors="replace")
    except OSError as exc:
        message = (f"building {module_name} failed while {what}: the program {cmd[0]!r} could not be run "
                   f"({exc.strerror}); install a C compiler: `apt install gcc` (Debian/Ubuntu), "
                   "`xcode-select --install` (macOS), or set CC")
        raise BuildError(message, log=message) from None
    log = " ".join(cmd) + "\n" + (proc.stdout or "")
    if proc.returncode != 0:
        if proc.returncode < 0:
            hint = (f"the compiler was stopped by signal {-proc.returncode} (killed, perhaps out of memory); "
                    "try again with fewer jobs (`appell build --jobs 1`)")
        elif not (proc.stdout or "").strip():
            hint = (f"the compiler {cmd[0]!r} failed without saying why; check that CC names a working C "
                    "compiler (`cc --version`)")
        else:
            hint = ("the C compiler rejected the sources (its messages are in .log); for C that appell "
                    "generated this is a bug in the code generator, please report it with the log")
        tail = "\n".join(log.rstrip().splitlines()[-25:])
        raise BuildError(
            f"building {module_name} failed while {what} (exit code {proc.returncode}): {hint}.\n"
            f"Last lines of the output:\n{tail}",
            log=log,
        )
    return log


def _build_into(tmp: Path, module_name: str, sources: dict[str, str], key: str, jobs: int, say) -> dict:
    """Write ``sources`` into the empty directory ``tmp``, compile the units in parallel, link."""
    from concurrent.futures import ThreadPoolExecutor

    start = time.perf_counter()
    for name, text in sources.items():
        (tmp / name).write_text(text, encoding="utf-8")
    objdir = tmp / _OBJ_DIR
    objdir.mkdir()
    cc = _compiler_command()
    units = sorted(n for n in sources if n.endswith(".c"))
    # the largest units first, so the parallel compile ends together
    order = sorted(units, key=lambda n: (-len(sources[n]), n))
    done, logs, lock, reused = [0], {}, threading.Lock(), [0]
    objects = tmp.parent / OBJECTS

    def compile_unit(name):
        flags = [*unit_args(name), "-fPIC"]
        obj = objdir / f"{name[:-2]}.o"
        stored = _stored_object(objects, cc, flags, sources[name])
        if stored is not None and stored.is_file():
            shutil.copyfile(stored, obj)
            log, what = f"{name}: the object compiled before ({stored.name})\n", "reused"
        else:
            log = _run([*cc, *flags, "-I", str(tmp), "-c", name, "-o", f"{_OBJ_DIR}/{name[:-2]}.o"], tmp,
                       f"compiling {name}", module_name)
            what = "compiled"
            if stored is not None:
                _store_object(obj, stored)
        with lock:
            done[0] += 1
            reused[0] += what == "reused"
            logs[name] = log
            say(f"{what} {done[0]}/{len(units)} units ({time.perf_counter() - start:.1f} s)")

    jobs = max(1, min(jobs, len(units)))
    if jobs == 1:
        for name in order:
            compile_unit(name)
    else:
        with ThreadPoolExecutor(jobs) as pool:
            for future in [pool.submit(compile_unit, n) for n in order]:
                future.result()
    compiled_at = time.perf_counter()
    library = _library_file(tmp, module_name)
    link = _run([*cc, "-shared", "-o", library.name, *(f"{_OBJ_DIR}/{n[:-2]}.o" for n in units), "-lm"], tmp,
                "linking", module_name)
    shutil.rmtree(objdir, ignore_errors=True)
    digest = _file_sha256(library)
    seconds = time.perf_counter() - start
    info = {
        "module": module_name,
        "key": key,
        "versions": tool_versions(),
        "compile_args": list(COMPILE_ARGS),
        "sources": sorted(sources),
        "library": library.name,
        "library_sha256": digest,
        "jobs": jobs,
        "units_reused": reused[0],
        "seconds": round(seconds, 3),
        "compile_seconds": round(compiled_at - start, 3),
        "built": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    (tmp / _BUILD_JSON).write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    (tmp / "build.log").write_text("".join(logs[n] for n in units) + link, encoding="utf-8")
    (tmp / _COMPLETE).write_text(f"{key}\n{digest}\n", encoding="utf-8")
    return info


def _stored_object(objects: Path, cc: list, flags: list, text: str) -> Path | None:
    """Where the object of the self-contained unit ``text`` (it includes system headers only:
    the part files of the emitter) compiled with ``flags`` is kept, or None for a unit that
    includes a file of its own build (the model's main file). The name is the hash of the text,
    the flags and the compiler's identity, so an object serves only the same compile."""
    if '#include "' in text:
        return None
    blob = json.dumps([text, flags, tool_versions()], sort_keys=True).encode("utf-8")
    return objects / f"{hashlib.sha256(blob).hexdigest()[:40]}.o"


def _store_object(obj: Path, stored: Path) -> None:
    """Keep ``obj`` at ``stored`` (atomically; a read-only cache keeps nothing)."""
    try:
        stored.parent.mkdir(exist_ok=True)
        tmp = stored.with_suffix(f".{os.getpid()}-{threading.get_ident()}.tmp")
        shutil.copyfile(obj, tmp)
        os.replace(tmp, stored)
    except OSError:
        pass


def compile_library(module_name: str, sources: dict[str, str], *, progress: Callable[[str], None] | None = None,
                    jobs: int | None = None) -> Path:
    """Build (or find in the cache) the shared library of ``sources``; its directory.

    ``sources`` maps file names to text: the ``*.c`` translation units and the
    ``*.h`` headers they include. ``jobs`` compiler processes run at once
    (default :func:`default_jobs`). Raises :class:`~appell.errors.BuildError`,
    carrying the full compiler output in ``.log``, when the compiler fails or
    there is none.
    """
    _check_sources(module_name, sources)
    return _library_dir(module_name, sources, build_key(sources), progress, jobs)


def _library_dir(module_name, sources, key, progress, jobs) -> Path:
    root = cache_dir()
    tag = f"{module_name}-{key[:16]}"
    target = root / tag
    if not _is_complete(target, module_name):
        _build_locked(root, tag, target, module_name, sources, key, progress or (lambda message: None),
                      jobs or default_jobs())
    return target


def compile_module(module_name: str, sources: dict[str, str], *, progress: Callable[[str], None] | None = None,
                   jobs: int | None = None):
    """The compiled model ``module_name`` of the generated ``sources``, built once and opened.

    Returns the :class:`appell._model.Compiled` wrapper, the same object for the
    same sources within a process (see :func:`compile_library` for the rest).
    """
    _check_sources(module_name, sources)
    key = build_key(sources)
    with _PROCESS_LOCK:
        cached = _LOADED.get((module_name, key))
        if cached is not None:
            return cached
        target = _library_dir(module_name, sources, key, progress, jobs)
        module = open_library(_library_file(target, module_name), module_name)
        _LOADED[(module_name, key)] = module
        return module


@contextlib.contextmanager
def waiting_lock(path, say, waiting: str):
    """Hold the file lock ``path``; if another process holds it, say ``waiting`` and wait for it."""
    from filelock import FileLock, Timeout

    lock = FileLock(str(path))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        say(waiting)
        lock.acquire()
    try:
        yield
    finally:
        lock.release()


def _remove_dead_builds(root: Path, own_tag: str) -> None:
    """Remove the temporary directories that builds which died left in the cache: those of our own
    tag (we hold its lock) and those of any other tag whose lock nobody holds."""
    from filelock import FileLock, Timeout

    for stale in root.glob(".*-tmp-*"):
        tag = stale.name[1:].rsplit("-tmp-", 1)[0]
        if tag == own_tag:
            _remove_tree(stale)
            continue
        lock = FileLock(str(root / f"{tag}.lock"))
        try:
            lock.acquire(timeout=0)
        except Timeout:
            continue  # that build is alive
        try:
            _remove_tree(stale)
        finally:
            lock.release()


def _remove_tree(path: Path, attempts: int = 10) -> None:
    """Remove ``path``, trying again for a second when a compiler of the dead build, killed but not yet
    gone (a starved CPU delays a SIGKILL), still writes into it while it is removed."""
    for _ in range(attempts):
        shutil.rmtree(path, ignore_errors=True)
        if not path.exists():
            return
        time.sleep(0.1)


def _build_locked(root, tag, target, module_name, sources, key, say, jobs) -> None:
    with waiting_lock(root / f"{tag}.lock", say, f"waiting for another process building {module_name} ..."):
        if _is_complete(target, module_name):
            return
        _check_compiler(module_name)
        _remove_dead_builds(root, tag)
        tmp = Path(tempfile.mkdtemp(prefix=f".{tag}-tmp-", dir=root))
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; the cache entry should not be
        try:
            units = sum(1 for n in sources if n.endswith(".c"))
            say(f"compiling {module_name} ({units} units, {min(jobs, units)} at once) ...")
            start = time.perf_counter()
            _build_into(tmp, module_name, sources, key, jobs, say)
            if target.exists() and not _is_complete(target, module_name):
                say(f"replacing the damaged cache entry {target}")
                shutil.rmtree(target)  # a damaged entry (marker removed by hand, library truncated, ...)
            try:
                os.replace(tmp, target)
            except OSError:
                if not _is_complete(target, module_name):
                    raise
                # another process won the race (lock not honoured): keep theirs
            say(f"compiled and linked in {time.perf_counter() - start:.1f} s")
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def load_built(module_name: str, directory: Path):
    """The model ``module_name`` built earlier into ``directory``, opened (once per process)."""
    directory = Path(directory)
    with _PROCESS_LOCK:
        for (name, _), module in _LOADED.items():
            if name == module_name and Path(module.path).parent == directory:
                return module
        if not _is_complete(directory, module_name):
            raise BuildError(f"{directory} holds no complete build of {module_name}")
        module = open_library(_library_file(directory, module_name), module_name)
        key = (directory / _COMPLETE).read_text(encoding="utf-8").split()[0]
        _LOADED[(module_name, key)] = module
        return module


def load_preset(module_name: str):
    """The preset model ``appell._presets.<module_name>`` compiled at install, opened, or None.

    setup.py compiles each preset's plain C into the package directory under the
    name an extension module would have; it is opened by path, not imported.
    """
    try:
        spec = importlib.util.find_spec(f"appell._presets.{module_name}")
    except ModuleNotFoundError:
        return None
    if spec is None or not spec.origin or not os.path.isfile(spec.origin):
        return None
    with _PROCESS_LOCK:
        key = ("preset", spec.origin)
        if key not in _LOADED:
            _LOADED[key] = open_library(spec.origin, module_name)
        return _LOADED[key]
