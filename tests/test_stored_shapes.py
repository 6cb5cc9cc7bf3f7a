"""Opening a built model: the shape integrals are computed once and stored, never served stale.

A model's shape parameters (``"<link>.<section>.int[...]"``, ``"...at1[...]"``) cost Python time
to compute (seconds for a beam with many modes), so :func:`appell.build` stores them with the
cache entry and reads them back on later opens. These tests hold the stored and the memoised
values to the computation as it was before (a plain Gauss-Legendre sum per key, every factor
evaluated afresh), bit for bit, and check that a table is only used for exactly what it was
computed for: the same spec, model and runtime code.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import appell
import appell.models as am
from appell import shapes

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# -- the reference: the computation as it stood, nothing remembered ---------------------------------

def _reference_running(sf, f, g, xi):
    xi = np.atleast_1d(np.asarray(xi, float))
    x, w = shapes._gauss()
    nodes = np.outer(xi, x)
    return xi * np.sum(w * sf(*f, nodes) * sf(*g, nodes), axis=1)


def _reference_factor(sf, f, xi):
    if f[0] == "xi":
        return np.asarray(xi, float) ** f[1]
    if f[0] == "H":
        return _reference_running(sf, ("phi", f[1], 1), ("phi", f[2], 1), xi)
    if f[0] == "T":
        return _reference_running(sf, ("chi", f[1], 1), ("chi", f[2], 0), xi)
    if f[0] == "D":
        j, k = f[1], f[2]
        return sf("chi", j, 1, xi) * sf("chi", k, 0, xi) + sf("chi", j, 0, xi) * sf("chi", k, 1, xi)
    return sf(f[0], f[1], f[2], xi)


def reference_value(spec, name):
    """A shape parameter's value as ``shape_param_value`` computed it before anything was memoised."""
    m = shapes._SHAPE_PARAM.match(name)
    link = next(link for link in spec.links if link.name == m["link"])
    sf = shapes.section_shapes(spec, link, m["section"])  # the link's basis (issue 25), fresh
    if m["kind"] == "int":
        x, w = shapes._gauss()
        values = np.ones_like(x)
        for f in shapes.parse_key(m["key"]):
            values = values * _reference_factor(sf, f, x)
        return float(np.sum(w * values))
    value = 1.0
    for f in shapes.parse_key(m["key"]):
        value *= float(np.squeeze(_reference_factor(sf, f, np.array([1.0]))))
    return value


def shape_names(model):
    return [n for n in model.param_names if shapes.is_shape_param(n)]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("APPELL_CACHE", str(root))
    return root


# -- values -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("example", ["korayem2017_two_link", "yuksel1997_fig2", "rotating_extending_link"])
def test_stored_and_memoised_shape_values_equal_the_reference_bit_for_bit(cache, example):
    """Timoshenko links (Korayem), Euler-Bernoulli front and tail (Fig. 2): the values a model opens
    with, first computed and then read from the stored table, are the reference's to the bit."""
    spec = appell.Spec.from_toml(EXAMPLES / f"{example}.toml")
    first = appell.build(spec)
    names = shape_names(first)
    assert names
    reference = {n: reference_value(spec, n) for n in names}
    assert {n: first.default_params[n] for n in names} == reference
    tables = list((cache / "shapes").glob(f"{first._c.name}-*.json"))
    assert len(tables) == 1
    again = appell.build(spec)  # read back from the table
    assert {n: again.default_params[n] for n in names} == reference
    assert np.array_equal(again.params(), first.params())


def test_a_changed_runtime_parameter_gives_todays_values(cache):
    """A length or modulus changed through ``p=`` changes that parameter only: the shape integrals
    stay the spec's (admissible functions, README), as they did before they were stored."""
    spec = appell.Spec.from_toml(EXAMPLES / "korayem2017_two_link.toml")
    model = appell.build(spec)
    overrides = {"forearm.front_length": 0.45, "forearm.length": 0.75, "forearm.youngs_modulus": 6.5e10,
                 "upper.shear_modulus": 2.4e10, "upper.area": 2.2e-4}
    vector = model.params(overrides)
    expected = np.array([overrides[n] if n in overrides else
                         reference_value(spec, n) if shapes.is_shape_param(n) else model.default_params[n]
                         for n in model.param_names])
    assert np.array_equal(vector, expected)
    x = model.x0 + 0.01
    assert np.array_equal(model.rhs(0.1, x, overrides), model.rhs(0.1, x, expected))


def test_a_changed_spec_gets_its_own_values_never_the_stored_ones(cache):
    """Changing a Timoshenko link's front length in the spec changes its slenderness, so its
    shapes: the table stored for the first spec must not serve the second."""
    data = appell.Spec.from_toml(EXAMPLES / "korayem2017_two_link.toml").to_dict()
    spec = appell.Spec.from_dict(data)
    first = appell.build(spec)
    data["link"][1]["front_length"] = 0.45
    changed = appell.Spec.from_dict(data)
    second = appell.build(changed)
    names = shape_names(second)
    assert {n: second.default_params[n] for n in names} == {n: reference_value(changed, n) for n in names}
    moved = [n for n in names if n.startswith("forearm.") and first.default_params[n] != second.default_params[n]]
    assert moved  # the slenderness did move the forearm's integrals
    assert len(list((cache / "shapes").glob(f"{first._c.name}-*.json"))) == 2


def test_a_stale_or_damaged_table_is_computed_again(cache, monkeypatch):
    """A table written by other runtime code (another fingerprint), or damaged on disk, is not read."""
    spec = appell.Spec.from_toml(EXAMPLES / "yuksel1997_fig2.toml")
    model = appell.build(spec)
    names = shape_names(model)
    reference = {n: model.default_params[n] for n in names}
    (table,) = (cache / "shapes").glob(f"{model._c.name}-*.json")
    calls = []
    real = am.compute_shape_values
    monkeypatch.setattr(am, "compute_shape_values", lambda s, n: calls.append(1) or real(s, n))
    appell.build(spec)
    assert calls == []  # read from the table
    data = json.loads(table.read_text())
    data["values"][0] += 1.0  # a table that lies about its values under the same key ...
    data["names"] = data["names"][1:] + data["names"][:1]  # ... in a shuffled order is refused
    table.write_text(json.dumps(data))
    def opened():
        defaults = appell.build(spec).default_params
        return {n: defaults[n] for n in names}

    assert opened() == reference and calls == [1]
    table.write_text("{not json")
    assert opened() == reference and calls == [1, 1]
    monkeypatch.setattr(am, "runtime_fingerprint", lambda: "other runtime code")
    assert opened() == reference and calls == [1, 1, 1]


def test_the_table_key_follows_the_runtime_code_and_the_generator(tmp_path):
    """The fingerprints that key the stored values change with the files they cover."""
    root = tmp_path / "tree"
    root.mkdir()
    (root / "a.py").write_text("x = 1\n")
    first = am._files_digest(root, [root / "a.py"])
    (root / "a.py").write_text("x = 22\n")  # a new size, so a new stat, even within one mtime tick
    assert am._files_digest(root, [root / "a.py"]) != first
    assert len(am.runtime_fingerprint()) == 64 and len(am.codegen_fingerprint()) == 64


def test_a_read_only_cache_still_opens_with_the_right_values(cache, monkeypatch):
    spec = appell.Spec.from_toml(EXAMPLES / "rotating_extending_link.toml")
    real = os.access
    cache.mkdir(parents=True, exist_ok=True)
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == Path(cache) else real(p, mode))
    model = appell.build(spec)  # a preset: nothing to write but its table, which it cannot
    names = shape_names(model)
    assert {n: model.default_params[n] for n in names} == {n: reference_value(spec, n) for n in names}
    assert not (cache / "shapes").exists()


def test_importing_appell_leaves_scipy_integrate_optimize_and_sympy_out(tmp_path):
    """``import appell`` is cheap: scipy's integrators and optimisers and sympy load when used."""
    code = ("import sys, appell; heavy = [m for m in ('sympy', 'scipy.integrate', 'scipy.optimize', "
            "'appell.fmu') if m in sys.modules]; print(heavy)")
    env = dict(os.environ, APPELL_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
