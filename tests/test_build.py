"""Build and cache of compiled model libraries (appell.extensions).

A tiny hand-written C library that adds two doubles (split over two
translation units, so the parallel compile is exercised) stands in for a
generated model and is called through ctypes, so these tests exercise only
the build machinery. Without a C compiler they skip locally and fail in CI.
"""

import ctypes

import json
import multiprocessing
import os
import subprocess
import sys
from pathlib import Path

import pytest

from appell import extensions as build
from appell.errors import BuildError

SRC = str(Path(build.__file__).resolve().parents[1])

_prog, _cc_path = build.find_c_compiler()
if _cc_path is None and not os.environ.get("CI"):
    pytest.skip(f"no C compiler ({_prog!r} not on PATH)", allow_module_level=True)


def adder_sources(module, body="return a + b;", c_name="adder.c"):
    """Sources of a library whose ``adder_add(a, b)`` (in ``c_name``) runs ``body`` through a second unit."""
    return {
        "adder.h": "double adder_add(double a, double b);\ndouble adder_body(double a, double b);\n",
        c_name: '#include "adder.h"\n\ndouble adder_add(double a, double b) { return adder_body(a, b); }\n',
        "adder_body.c": '#include "adder.h"\n\ndouble adder_body(double a, double b) { %s }\n' % body,
    }


class Adder:
    """The built adder library, called through ctypes."""

    def __init__(self, directory, module):
        self.directory = Path(directory)
        self.lib = ctypes.CDLL(str(self.directory / f"{module}{build.LIBRARY_SUFFIX}"))
        self.lib.adder_add.restype = ctypes.c_double
        self.lib.adder_add.argtypes = [ctypes.c_double, ctypes.c_double]

    def add(self, a, b):
        return self.lib.adder_add(a, b)


def compile_adder(module, sources, **kw):
    return Adder(build.compile_library(module, sources, **kw), module)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("APPELL_CACHE", str(root))
    return root


def build_dirs(root, module):
    return sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith(module))


def leftovers(root):
    return [p.name for p in root.iterdir() if p.name.startswith(".")]


def run_python(code, cache_root, cwd):
    env = dict(os.environ, APPELL_CACHE=str(cache_root))
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, check=True
    ).stdout


def test_cache_dir_follows_env_and_is_created(tmp_path, monkeypatch):
    monkeypatch.setenv("APPELL_CACHE", str(tmp_path / "a" / "b"))
    assert build.cache_dir() == tmp_path / "a" / "b"
    assert (tmp_path / "a" / "b").is_dir()
    monkeypatch.delenv("APPELL_CACHE")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert build.cache_dir() == tmp_path / "home" / ".cache" / "appell"


def test_key_depends_on_sources_flags_and_versions(monkeypatch):
    src = adder_sources("m")
    key = build.build_key(src)
    assert len(key) == 64 and key == build.build_key(dict(reversed(list(src.items()))))
    assert build.build_key(adder_sources("m", "return a - b;")) != key
    assert build.build_key({**src, "extra.h": ""}) != key
    monkeypatch.setattr(build, "COMPILE_ARGS", ["-O1"])
    assert build.build_key(src) != key
    monkeypatch.undo()
    monkeypatch.setattr(build, "tool_versions", lambda: {"compiler": "0"})
    assert build.build_key(src) != key
    assert not any("-Ofast" in a or "fast-math" in a for a in build.COMPILE_ARGS)


def test_builds_loads_and_reuses_the_cache(cache, tmp_path):
    messages = []
    mod = compile_adder("adder_basic", adder_sources("adder_basic"), progress=messages.append, jobs=2)
    assert mod.add(1.5, 2.25) == 3.75
    assert messages[0] == "compiling adder_basic (2 units, 2 at once) ..." and messages[-1].startswith("compiled and linked in ")
    assert [m.split(" (")[0] for m in messages[1:3]] == ["compiled 1/2 units", "compiled 2/2 units"]
    (target,) = build_dirs(cache, "adder_basic")
    key = build.build_key(adder_sources("adder_basic"))
    assert target.name == f"adder_basic-{key[:16]}"
    assert (target / "complete").is_file()
    info = json.loads((target / "build.json").read_text())
    assert info["key"] == key and info["seconds"] > 0 and info["versions"]["appell"]
    assert (target / "adder.c").read_text() == adder_sources("adder_basic")["adder.c"]
    assert leftovers(cache) == []

    # again: the same directory, no compiler
    messages.clear()
    again = compile_adder("adder_basic", adder_sources("adder_basic"), progress=messages.append)
    assert again.directory == target and messages == []

    # a new process loads the cached binary without compiling
    stamp = (target / "build.json").stat().st_mtime_ns
    out = run_python(
        "import ctypes\n"
        "from appell import extensions as build\n"
        "from test_sources import sources\n"
        "msgs = []\n"
        "d = build.compile_library('adder_basic', sources, progress=msgs.append)\n"
        "lib = ctypes.CDLL(str(d / 'adder_basic.so'))\n"
        "lib.adder_add.restype = ctypes.c_double\n"
        "print(lib.adder_add(ctypes.c_double(2.0), ctypes.c_double(3.0)), msgs)\n",
        cache,
        cwd=_write_sources_module(tmp_path, adder_sources("adder_basic")),
    )
    assert out.split() == ["5.0", "[]"]
    assert (target / "build.json").stat().st_mtime_ns == stamp
    assert build_dirs(cache, "adder_basic") == [target]


def _write_sources_module(tmp_path, sources):
    d = tmp_path / "srcmod"
    d.mkdir(exist_ok=True)
    (d / "test_sources.py").write_text(f"sources = {sources!r}\n")
    return d


def test_changed_source_gets_a_new_directory(cache):
    first = compile_adder("adder_change", adder_sources("adder_change"))
    second = compile_adder("adder_change", adder_sources("adder_change", "return a - b;"))
    assert first.add(5.0, 2.0) == 7.0
    assert second.add(5.0, 2.0) == 3.0
    assert len(build_dirs(cache, "adder_change")) == 2


def test_c_syntax_error_raises_build_error_with_compiler_output(cache):
    sources = adder_sources("adder_broken", "return a + ;")
    with pytest.raises(BuildError) as info:
        compile_adder("adder_broken", sources)
    err = info.value
    assert "adder_broken" in str(err) and "compiling adder_body.c" in str(err)
    assert "adder_body.c" in err.log and "error" in err.log
    assert "expected expression" in err.log or "expected" in err.log
    assert build_dirs(cache, "adder_broken") == []
    assert leftovers(cache) == []


def test_missing_compiler_says_what_to_install(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(BuildError) as info:
        compile_adder("adder_nocc", adder_sources("adder_nocc"))
    assert "no-such-compiler-xyz" in str(info.value) and "apt install gcc" in str(info.value)


def test_rejects_bad_source_sets(cache):
    with pytest.raises(ValueError, match="at least one .c file"):
        build.compile_library("m", {"adder.h": ""})
    with pytest.raises(ValueError, match="plain file name"):
        build.compile_library("m", {"m.c": "", "sub/x.c": ""})
    with pytest.raises(ValueError, match="expected one of"):
        build.compile_library("m", {"m.c": "", "m.pyx": ""})
    with pytest.raises(ValueError, match="identifier"):
        build.compile_library("1m", {"1m.c": ""})


def _build_in_child(cache_root, barrier, queue):
    os.environ["APPELL_CACHE"] = cache_root
    from appell import extensions as child_build

    messages = []
    barrier.wait()
    directory = child_build.compile_library("adder_race", adder_sources("adder_race"), progress=messages.append)
    queue.put((Adder(directory, "adder_race").add(20.0, 22.0), any(m.startswith("compiling") for m in messages)))


def _race(target, n, cache):
    """Run ``target(cache, barrier, queue)`` in ``n`` fresh processes started together; their results."""
    ctx = multiprocessing.get_context("spawn")
    barrier, queue = ctx.Barrier(n), ctx.Queue()
    procs = [ctx.Process(target=target, args=(str(cache), barrier, queue)) for _ in range(n)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=300) for _ in procs]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    return results


def test_concurrent_builds_share_one_directory(cache):
    results = _race(_build_in_child, 2, cache)
    assert [r[0] for r in results] == [42.0, 42.0]
    assert sorted(r[1] for r in results) == [False, True]  # exactly one compiled
    assert len(build_dirs(cache, "adder_race")) == 1
    assert leftovers(cache) == []


def test_module_works_from_another_directory(tmp_path, monkeypatch):
    # a relative APPELL_CACHE is pinned when used; the load must not depend on the cwd
    work = tmp_path / "work"
    elsewhere = tmp_path / "elsewhere"
    work.mkdir()
    elsewhere.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("APPELL_CACHE", "rel_cache")
    # the C file may share the module's name
    mod = compile_adder("adder_cwd", adder_sources("adder_cwd", c_name="adder_cwd.c"))
    monkeypatch.chdir(elsewhere)
    assert mod.add(1.0, 1.0) == 2.0
    assert list(elsewhere.iterdir()) == []
    assert build_dirs(work / "rel_cache", "adder_cwd")
    assert mod.directory.is_absolute()


def test_load_preset_missing_returns_none():
    assert build.load_preset("no_such_preset_model") is None


def test_importing_build_does_not_import_sympy(tmp_path):
    out = run_python(
        "import appell.extensions, sys; assert 'sympy' not in sys.modules; print('ok')",
        tmp_path / "cache",
        cwd=tmp_path,
    )
    assert out.strip() == "ok"


def test_a_damaged_library_is_rebuilt_not_opened(cache):
    sources = adder_sources("adder_damaged")
    first = compile_adder("adder_damaged", sources)
    library = first.directory / f"adder_damaged{build.LIBRARY_SUFFIX}"
    good = library.read_bytes()
    for damage in (good[:1000], b"", b"garbage" * 100):  # an interrupted copy, an emptied file, another file
        # a new file put in its place (this process still maps the old one: writing into it would crash us)
        (library.parent / "damage.tmp").write_bytes(damage)
        os.replace(library.parent / "damage.tmp", library)
        messages = []
        again = compile_adder("adder_damaged", sources, progress=messages.append)
        assert again.directory == first.directory
        assert any(m.startswith("replacing the damaged cache entry") for m in messages), messages
        assert library.read_bytes() == good
        assert again.add(2.0, 0.5) == 2.5
    assert leftovers(cache) == []


def test_a_damaged_model_in_the_cache_heals_in_a_new_process(cache, tmp_path):
    code = (
        "import appell\n"
        "spec = {'name': 'heal_probe', 'link': [{'name': 'a', 'joint': 'R', 'front_length': 0.3,"
        " 'body': {'mass': 1.0, 'com': [0.15, 0.0, 0.0]}}]}\n"
        "msgs = []\n"
        "m = appell.build(spec, progress=msgs.append)\n"
        "print(m.module_file)\n"
        "print(m.rhs(0.0, m.x0)[1])\n"
        "print(any(s.startswith('deriving') for s in msgs), any(s.startswith('replacing') for s in msgs))\n"
    )
    first = run_python(code, cache, cwd=tmp_path).split()
    assert first[2:] == ["True", "False"]
    Path(first[0]).write_bytes(Path(first[0]).read_bytes()[:1000])
    second = run_python(code, cache, cwd=tmp_path).split()
    # recompiled from the sources in the entry, into the same entry, without deriving: same numbers
    assert second[:2] == first[:2] and second[2:] == ["False", "True"]


_RACE_SPEC = {"name": "derive_race", "link": [{"name": "a", "joint": "R", "front_length": 0.3,
                                              "body": {"mass": 1.0, "com": [0.15, 0.0, 0.0]}},
                                             {"name": "b", "joint": "P", "front_length": 0.2,
                                              "body": {"mass": 0.5, "com": [0.1, 0.0, 0.0]}}]}


def _model_in_child(cache_root, barrier, queue):
    os.environ["APPELL_CACHE"] = cache_root
    import appell

    messages = []
    barrier.wait()
    model = appell.build(_RACE_SPEC, progress=messages.append)
    queue.put((float(model.rhs(0.0, model.x0)[2]), sum(m.startswith("deriving") for m in messages)))


def test_concurrent_builders_of_a_new_model_derive_it_once(cache):
    results = _race(_model_in_child, 4, cache)
    assert len({r[0] for r in results}) == 1
    assert sorted(r[1] for r in results) == [0, 0, 0, 1]  # one derived; the others waited and loaded its build


def test_a_cache_path_that_is_a_file_is_a_clear_error(tmp_path, monkeypatch):
    path = tmp_path / "not_a_dir"
    path.write_text("")
    monkeypatch.setenv("APPELL_CACHE", str(path))
    with pytest.raises(BuildError, match=r"is a file, not a directory; point APPELL_CACHE"):
        build.cache_dir()


def _fake_compiler(tmp_path, body):
    script = tmp_path / "fake-cc"
    script.write_text("#!/bin/sh\n" + body + "\n")
    script.chmod(0o755)
    return str(script)


@pytest.mark.skipif(os.name == "nt", reason="a POSIX shell script stands in for the compiler")
def test_a_killed_or_silent_compiler_is_reported_as_such(cache, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", _fake_compiler(tmp_path, 'case "$*" in *--version*) exit 0;; esac\nkill -9 $$'))
    with pytest.raises(BuildError, match="stopped by signal 9"):
        compile_adder("adder_killed", adder_sources("adder_killed"))
    monkeypatch.setenv("CC", _fake_compiler(tmp_path, "exit 1"))  # CC=false
    with pytest.raises(BuildError, match="failed without saying why; check that CC"):
        compile_adder("adder_silent", adder_sources("adder_silent"))
    assert leftovers(cache) == []


@pytest.mark.skipif(os.name == "nt", reason="SIGKILL and a POSIX shell")
def test_a_build_killed_midway_leaves_nothing_that_stops_the_next(cache, tmp_path):
    import signal
    import time

    # a compiler that takes its time, so the build can be killed while it runs
    real = build.find_c_compiler()[1]
    slow = _fake_compiler(tmp_path, f'sleep 2\nexec "{real}" "$@"')
    code = ("import os\nfrom appell import extensions as build\nfrom test_sources import sources\n"
            "build.compile_library('adder_killed_build', sources)\n")
    cwd = _write_sources_module(tmp_path, adder_sources("adder_killed_build"))
    env = dict(os.environ, APPELL_CACHE=str(cache), CC=slow)
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")])
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=cwd, env=env, start_new_session=True)
    deadline = time.time() + 60
    while not list(cache.glob(".adder_killed_build-*-tmp-*")) and time.time() < deadline:
        time.sleep(0.05)  # wait until the build has its temporary directory
    assert list(cache.glob(".adder_killed_build-*-tmp-*")), "the build never started"
    os.killpg(proc.pid, signal.SIGKILL)  # the builder and its compilers, as an OOM killer would
    proc.wait(timeout=30)
    gone = time.time() + 10
    while time.time() < gone:  # the compilers die after the builder; wait for the group, not just its leader
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    assert build_dirs(cache, "adder_killed_build") == []  # no half build took the entry's place
    mod = compile_adder("adder_killed_build", adder_sources("adder_killed_build"))  # the lock died with it
    assert mod.add(1.0, 2.0) == 3.0
    assert leftovers(cache) == []  # the dead build's temporary directory was cleared


def test_an_entry_without_its_marker_is_rebuilt_in_a_new_process(cache, tmp_path):
    """A build interrupted between writing the library and its ``complete`` marker is built again."""
    sources = adder_sources("adder_marker")
    first = compile_adder("adder_marker", sources)
    (first.directory / build._COMPLETE).unlink()
    code = ("import json, ctypes; from appell import extensions as b;"
            f"d = b.compile_library('adder_marker', json.loads({json.dumps(json.dumps(sources))}));"
            "lib = ctypes.CDLL(str(d / ('adder_marker' + b.LIBRARY_SUFFIX)));"
            "lib.adder_add.restype = ctypes.c_double; lib.adder_add.argtypes = [ctypes.c_double] * 2;"
            "print(lib.adder_add(1.0, 2.0), d)")
    out = run_python(code, cache, cwd=tmp_path).split()
    assert out[0] == "3.0" and Path(out[1]) == first.directory
    assert (first.directory / build._COMPLETE).exists()


def test_a_read_only_cache_serves_built_models_and_refuses_new_ones_clearly(cache, monkeypatch):
    """Root ignores permission bits, so the read-only cache is injected at os.access."""
    import appell

    spec = {"name": "ro_cache", "link": [{"name": "a", "joint": "R", "body": {"mass": 1.0, "com": [0.1, 0, 0]}}]}
    built = appell.build(spec)
    real = os.access
    monkeypatch.setattr(build.os, "access", lambda p, mode: False if Path(p) == Path(cache) else real(p, mode))
    again = appell.build(spec)  # built before: loads without writing
    assert again.module_file == built.module_file
    new = dict(spec, name="ro_cache_new", link=[dict(spec["link"][0], joint="P")])
    with pytest.raises(BuildError, match="is not writable; point APPELL_CACHE at a directory you can write"):
        appell.build(new)
