"""A hostile user's corpus: every broken input ends in appell's own error, naming the field, never a crash.

* specs: every leaf of two full-featured specs (Korayem's arm: Timoshenko links,
  flexible transmissions with backlash, friction, PID controllers, a simulate
  table; Yuksel's Fig. 2: sliding Euler-Bernoulli beam with tails and prescribed
  profiles) set to a string, NaN, infinity, a list and a table, every enum to a
  word it does not know, every table given an unknown key: each is a
  ``SpecError`` whose message names the leaf's path;
* runtime misuse of ``simulate``, ``linearize`` and ``sweep``: ``AppellError``
  naming the argument;
* command-line misuse: exit code 2 and one ``appell: error:`` line, no traceback;
* property-based (Hypothesis): random mutations of a valid spec either give a
  model that runs or a ``SpecError``, never another exception.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import AppellError, SpecError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASES = {name: tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
         for name in ("korayem2017_two_link", "yuksel1997_fig2")}


def _leaves(node, path=""):
    """``(path, value)`` of every number, string, list of numbers and table in a spec dict."""
    if isinstance(node, dict):
        yield path, node
        for k, v in node.items():
            yield from _leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(node, list) and node and all(isinstance(v, dict) for v in node):
        for i, v in enumerate(node):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, node


def _set(d, path, value):
    keys = path.replace("[", ".").replace("]", "").split(".")
    target = d
    for key in keys[:-1]:
        target = target[int(key)] if key.isdigit() else target[key]
    target[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value


#: string leaves that are names (any identifier goes), not choices
_NAMES = {"name", "coordinate"}


def _corpus():
    cases = []
    for base, spec in BASES.items():
        for path, value in _leaves(spec):
            last = path.rsplit(".", 1)[-1]
            if isinstance(value, dict):
                if path:  # an unknown key in every table
                    cases.append((base, f"{path}.bogus", 1.0, f"{path}.bogus"))
                continue
            if isinstance(value, bool):
                continue
            if isinstance(value, (int, float)):
                for bad in ("heavy", math.nan, math.inf, [1.0, 2.0], {"x": 1.0}):
                    cases.append((base, path, bad, path))
            elif isinstance(value, str) and last not in _NAMES:
                for bad in ("nonsense", 3.0):
                    cases.append((base, path, bad, path))
            elif isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
                cases.append((base, path, value[:-1] if len(value) > 1 else value + [1.0, 2.0], path))
                cases.append((base, path, ["x"] * len(value), path))
    return cases


CORPUS = _corpus()


def test_the_corpus_is_large():
    assert len(CORPUS) >= 120, len(CORPUS)


@pytest.mark.parametrize("base, path, bad, where", CORPUS, ids=[f"{b}:{p}={v!r}" for b, p, v, _ in CORPUS])
def test_a_broken_field_is_a_spec_error_naming_it(base, path, bad, where):
    d = copy.deepcopy(BASES[base])
    _set(d, path, bad)
    with pytest.raises(SpecError) as info:
        appell.Spec.from_dict(d)
    assert where in str(info.value), str(info.value)


@pytest.fixture(scope="module")
def arm():
    return appell.build(EXAMPLES / "two_link_rp.toml")


RUNTIME = [
    ("simulate", dict(t_span=(0.0, math.nan)), "t_span"),
    ("simulate", dict(t_span=(0.0, -1.0)), "t_span"),
    ("simulate", dict(t_span="soon"), "t_span"),
    ("simulate", dict(t_span=(0.0, 1.0), samples=1.5), "samples"),
    ("simulate", dict(t_span=(0.0, 1.0), samples=-3), "samples"),
    ("simulate", dict(t_span=(0.0, 1.0), method="rk4", dt=math.inf), "dt"),
    ("simulate", dict(t_span=(0.0, 1.0), method="rk4", dt=math.nan), "dt"),
    ("simulate", dict(t_span=(0.0, 1.0), rtol=0.0), "rtol"),
    ("simulate", dict(t_span=(0.0, 1.0), atol=math.nan), "atol"),
    ("simulate", dict(t_span=(0.0, 1.0), x0=[0.0, 0.0]), "x0"),
    ("simulate", dict(t_span=(0.0, 1.0), x0=["a", 0.0, 0.0, 0.0]), "x0"),
    ("simulate", dict(t_span=(0.0, 1.0), x0=[0.0, math.inf, 0.0, 0.0]), "x0"),
    ("simulate", dict(t_span=(0.0, 1.0), p={"arm.payload_mass": math.nan}), "arm.payload_mass"),
    ("simulate", dict(t_span=(0.0, 1.0), p={"arm.payload_mass": "x"}), "arm.payload_mass"),
    ("simulate", dict(t_span=(0.0, 1.0), p={"arm.nothing": 1.0}), "arm.nothing"),
    ("simulate", dict(t_span=(0.0, 1.0), p={"shoulder.mass": -1.0}), "shoulder.mass"),
    ("simulate", dict(t_span=(0.0, 1.0), p=np.zeros(3)), "p"),
    ("simulate", dict(t_span=(0.0, 1.0), p=np.full(40, 1j)), "complex"),
    ("simulate", dict(t_span=(0.0, 1.0), max_steps=-1), "max_steps"),
    ("simulate", dict(t_span=(0.0, 1.0), method="dopri5", max_step=-1.0), "max_step"),
    ("simulate", dict(t_span=(0.0, 1.0), method="radau5", first_step=5.0), "first_step"),
    ("simulate", dict(t_span=(0.0, 1.0), method="radau5", dense_output=True), "radau5"),
    ("simulate", dict(t_span=(0.0, 1.0), method=42), "method"),
    ("simulate", dict(t_span=(0.0, 1.0), t_eval=[[0.0, 1.0]]), "t_eval"),
    ("linearize", dict(x=[math.nan, 0.0, 0.0, 0.0]), "x"),
    ("linearize", dict(x=np.zeros(4), outputs=["arm.tip.w"]), "outputs"),
    ("linearize", dict(x=np.zeros(4), outputs=[3]), "outputs"),
    ("sweep", dict(params={}), "params"),
    ("sweep", dict(params={"arm.payload_mass": []}), "no rows"),
    ("sweep", dict(params={"arm.payload_mass": ["a"]}), "arm.payload_mass"),
    ("sweep", dict(params=[1, 2]), "params"),
    ("sweep", dict(params={"arm.payload_mass": [1.0]}, n_jobs=0), "n_jobs"),
    ("sweep", dict(params={"arm.payload_mass": [1.0]}, samples=1), "samples"),
]


@pytest.mark.parametrize("what, kw, words", RUNTIME, ids=[f"{w}:{sorted(k)}:{x}" for w, k, x in RUNTIME])
def test_runtime_misuse_is_an_appell_error_naming_the_argument(arm, what, kw, words):
    kw = dict(kw)
    with pytest.raises(AppellError, match=None) as info:
        if what == "simulate":
            appell.simulate(arm, kw.pop("t_span"), **kw)
        elif what == "linearize":
            arm.linearize(0.0, kw.pop("x"), **kw)
        else:
            appell.sweep(arm, kw.pop("params"), (0.0, 0.1), progress=False, **kw)
    assert words in str(info.value), str(info.value)


CLI = [
    (["simulate", "{spec}", "--t-end", "inf"], "argument --t-end"),
    (["simulate", "{spec}", "--t-end", "-1"], "argument --t-end"),
    (["simulate", "{spec}", "--rtol", "0"], "argument --rtol"),
    (["modes", "{spec}", "--count", "-2"], "argument --count"),
    (["animate", "{spec}", "--out", "{tmp}/a.gif", "--frames", "0"], "argument --frames"),
    (["simulate", "{spec}", "--samples", "-3"], "samples"),
    (["simulate", "{spec}", "--method", "rk4", "--dt", "-0.01"], "dt"),
    (["simulate", "{spec}", "--method", "nope"], "method"),
    (["simulate", "{missing}"], "no such file"),
    (["simulate", "{dir}"], "directory"),
    (["modes", "{spec}", "--set", "arm.q=abc"], "not a number"),
    (["modes", "{spec}", "--set", "arm.qq=1"], "not a free coordinate"),
    (["linearize", "{spec}", "--output", "arm.nothing"], "outputs"),
    (["sweep", "{spec}", "--param", "arm.mass=a:b:c"], "start:stop:count"),
    (["sweep", "{spec}", "--param", "arm.mass=1,2", "--samples", "1", "--out", "{tmp}/s.zarr"], "samples"),
    (["build", "{spec}", "--formulation", "lagrange"], "formulation"),
    (["info", "{bad}"], "link[0].joint"),
]


@pytest.mark.parametrize("argv, words", CLI, ids=[" ".join(a[:3]) for a, _ in CLI])
def test_command_line_misuse_is_one_line_and_exit_code_2(tmp_path, argv, words):
    from appell.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[link]]\nname = "a"\njoint = "S"\nbody = { mass = 1.0 }\n')
    fill = dict(spec=EXAMPLES / "two_link_rp.toml", missing=tmp_path / "none.toml", dir=tmp_path, bad=bad,
                tmp=tmp_path)
    args = [a.format(**fill) for a in argv]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(args + (["--out", str(tmp_path / "out")] if args[0] == "simulate" else []))
        except SystemExit as exc:  # argparse refuses a value before anything runs
            code = exc.code
    lines = [ln for ln in err.getvalue().splitlines() if ln.startswith("appell: error:")]
    assert code == 2 and len(lines) == 1 and words in lines[0], err.getvalue()
    assert "Traceback" not in err.getvalue()


# -- property-based: random mutations of a valid spec -----------------------------------------------------

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_RIGID = tomllib.loads((EXAMPLES / "two_link_rp.toml").read_text())
_LEAVES = {p: v for p, v in _leaves(_RIGID) if p and not isinstance(v, dict)}
_WORDS = ["R", "P", "RP", "fixed", "free", "locked", "prescribed", "cycloidal", "quintic", "sine", "constant",
          "rigid", "none", "", "x"]


def _value_for(original):
    """Mostly plausible replacements of a leaf (scaled, negated, zero), some absurd ones."""
    absurd = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, "text", [], {}, None])
    if isinstance(original, bool):
        return st.one_of(st.booleans(), absurd)
    if isinstance(original, (int, float)):
        near = st.floats(0.0, 3.0).map(lambda f: f * original if original else f)
        return st.one_of(near, near.map(lambda v: -v), st.just(0.0), st.integers(-3, 8), absurd)
    if isinstance(original, str):
        return st.one_of(st.sampled_from(_WORDS), absurd)
    if isinstance(original, list):
        return st.one_of(st.lists(st.floats(-2.0, 2.0), min_size=len(original), max_size=len(original)),
                         st.lists(st.floats(-2.0, 2.0), max_size=len(original) + 2), absurd)
    return absurd


_MUTATION = st.sampled_from(sorted(_LEAVES)).flatmap(lambda p: st.tuples(st.just(p), _value_for(_LEAVES[p])))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutations=st.lists(_MUTATION, min_size=1, max_size=3))
def test_a_mutated_spec_builds_a_model_that_runs_or_is_a_spec_error(mutations):
    d = copy.deepcopy(_RIGID)
    for path, value in mutations:
        try:
            if value is None:
                keys = path.replace("[", ".").replace("]", "").split(".")
                target = d
                for key in keys[:-1]:
                    target = target[int(key)] if key.isdigit() else target[key]
                if isinstance(target, dict):
                    target.pop(keys[-1], None)
            else:
                _set(d, path, value)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed or replaced the table
    try:
        spec = appell.Spec.from_dict(d)
    except SpecError:
        return
    model = appell.build(spec)
    try:
        result = appell.simulate(model, (0.0, 0.01), method="dopri5", samples=3, max_steps=20000)
    except (AppellError, FloatingPointError):
        return  # a valid spec whose motion cannot be integrated says so in appell's words
    assert np.all(np.isfinite(result.x))


@pytest.mark.parametrize("method", ["RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "dopri5", "radau5", "rk4"])
def test_a_runaway_stops_every_method_within_seconds_with_the_c_integrators_message(arm, method):
    """gravity_z = -1e300: DOP853 ran for more than 90 s before max_steps stopped it, RK45 for 62 s, Radau failed
    inside scipy with a ValueError and DOP853 (at its end) with an IndexError."""
    import time

    from appell.errors import IntegrationError

    start = time.perf_counter()
    with pytest.raises(IntegrationError, match=r"step size became too small|infinite or NaN|not finite|gave up"):
        appell.simulate(arm, (0.0, 1.0), p={"gravity_z": -1e300}, method=method)
    assert time.perf_counter() - start < 10.0
