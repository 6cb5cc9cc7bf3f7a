"""Building a model from a spec, and the compiled model users call.

``build`` finds the compiled extension of a spec without touching sympy when it
exists (a preset installed with appell, or an earlier build in the cache);
only a new topology or a changed generator derives, emits and compiles.

A model is identified by its topology, its formulation and a fingerprint of
the generator's own source files; physical numbers are runtime parameters, so
changing a mass or a length never recompiles.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
import sys
import threading
from pathlib import Path

import numpy as np

from . import __version__
from .extensions import cache_dir, compile_module, load_built, load_preset, waiting_lock
from .errors import AppellError, NameNotFound, SpecError
from .layout import PART_KIND, Layout, default_params
from .profiles import Constant, as_profile
from .shapes import is_shape_param
from .spec import Coordinate

FORMULATIONS = {"gibbs-appell": "ga", "newton-euler": "ne", "gibbs-appell-4x4": "ga4", "gibbs-appell-on": "gaon"}


#: digests of source trees by the (name, mtime, size) of their files: one build asks for the
#: fingerprint several times over (with and without derivatives, index and preset, shape table), and
#: an edited file (new mtime or size) is read again
_DIGESTS: dict[tuple, str] = {}


def _files_digest(root: Path, files) -> str:
    """sha256 over the relative names and bytes of ``files`` under ``root``; read again whenever a
    file's modification time or size changes (so an edited generator is never missed)."""
    stats = tuple((p.relative_to(root).as_posix(), st.st_mtime_ns, st.st_size)
                  for p, st in ((p, p.stat()) for p in files))
    digest = _DIGESTS.get((str(root), stats))
    if digest is None:
        h = hashlib.sha256()
        for path in files:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
        digest = _DIGESTS[(str(root), stats)] = h.hexdigest()
    return digest


def codegen_fingerprint() -> str:
    """sha256 over the generator's Python files and templates (read as bytes, no import)."""
    spec = importlib.util.find_spec("appell.codegen")
    root = Path(next(iter(spec.submodule_search_locations)))
    files = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".tmpl") and "__pycache__" not in p.parts)
    return _files_digest(root, files)


def runtime_fingerprint() -> str:
    """sha256 over what the runtime computes parameter values with besides the spec: appell's own
    Python files (:mod:`appell.shapes` among them), and the versions of Python, numpy and scipy
    (the mode roots and shapes go through their ``exp``, ``cos`` and ``brentq``)."""
    root = Path(__file__).resolve().parent
    found = importlib.util.find_spec("scipy")
    scipy_version = Path(found.origin).with_name("version.py") if found and found.origin else None
    extra = scipy_version.read_bytes() if scipy_version is not None and scipy_version.is_file() else b"?"
    h = hashlib.sha256(_files_digest(root, sorted(root.glob("*.py"))).encode())
    for part in (sys.version.encode(), np.__version__.encode(), extra):
        h.update(part + b"\0")
    return h.hexdigest()


def _check_formulation(formulation: str) -> str:
    if formulation not in FORMULATIONS:
        raise AppellError(
            f"formulation {formulation!r} is not available; choose one of {', '.join(map(repr, FORMULATIONS))}"
        )
    return formulation


def _parameters_tag(parameters) -> str:
    """A short tag of the parameter derivatives' names (part of the library's name)."""
    return hashlib.sha256(("\0".join(parameters) + "\1").encode()).hexdigest()[:8]


def module_name(spec, formulation: str = "gibbs-appell", jacobian: bool = False, parameters=None) -> str:
    """Name of the compiled library: spec name, formulation (``j`` appended with the analytic
    Jacobian, ``s<hash>`` with the derivatives along ``parameters``) and topology hash."""
    tag = FORMULATIONS[_check_formulation(formulation)] + ("j" if jacobian or parameters is not None else "")
    if parameters is not None:
        tag += "s" + _parameters_tag(parameters)
    return f"{spec.name}_{tag}_{Layout(spec).topology_hash()[:10]}"


def model_id(spec, formulation: str = "gibbs-appell", jacobian: bool = False, parameters=None) -> str:
    """What decides the generated code: topology, formulation, derivatives or not (and along which
    parameters), generator source, appell version."""
    topo = json.dumps(Layout(spec).topology(), sort_keys=True, separators=(",", ":"))
    parts = [topo, formulation, codegen_fingerprint(), __version__] + \
        (["jacobian"] if jacobian or parameters is not None else [])
    if parameters is not None:
        parts.append("parameters:" + "\0".join(parameters))
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


_ROTATION_ENTRY = re.compile(r"\.offset_R[123][123]$")


def check_parameters(spec, parameters) -> tuple:
    """The names of ``parameters`` (runtime parameters of ``spec`` to differentiate along), checked
    and in a canonical order (sorted, no repeats), or None for no parameter derivatives (``[]``:
    the derivatives along the state alone, for sensitivities to the initial state): a name that is
    no runtime parameter of the spec is an error naming it. The shape integrals
    (``"<link>.front.int[...]"``) are runtime parameters too; the derivation checks those names."""
    if parameters is None:
        return None
    if isinstance(parameters, str):
        parameters = [parameters]
    names = list(parameters)
    for n in names:
        if not isinstance(n, str):
            raise SpecError(f"parameters: expected parameter names (str), got {type(n).__name__} {n!r}")
    rotation = sorted(n for n in set(names) if _ROTATION_ENTRY.search(n))
    if rotation:
        raise SpecError(f"parameters: {rotation} cannot be differentiated: they are entries of a collar offset's "
                        "rotation matrix, and the nine entries of a rotation are not free parameters (changing one "
                        "alone leaves SO(3), where the equations use the rotation's orthogonality); give the "
                        "derivative along a rotation as a combination of entries yourself, or vary the offset's "
                        "rpy in the spec")
    known = set(Layout(spec).param_names)
    unknown = sorted(n for n in set(names) if n not in known and not is_shape_param(n))
    if unknown:
        raise NameNotFound(f"parameters: {unknown} are not runtime parameters of {spec.name!r}; the model's "
                           "parameters are model.param_names (e.g. 'arm.youngs_modulus', 'arm.payload_mass')")
    return tuple(sorted(set(names)))


def _as_spec(spec):
    from .spec import Spec

    if isinstance(spec, (str, os.PathLike)):
        return Spec.from_toml(spec)
    if isinstance(spec, dict):
        return Spec.from_dict(spec)
    if not isinstance(spec, Spec):
        raise SpecError(f"expected an appell.Spec, a TOML path or a dict, got {type(spec).__name__}")
    return spec.validate()


def _index_path(name: str, mid: str, writable: bool = False) -> Path:
    return cache_dir(writable) / "index" / f"{name}-{mid[:16]}.json"


def _load_indexed(name: str, mid: str, progress=None, jobs=None):
    """The model the index names; a damaged library is recompiled from the sources beside it (no
    derivation), and anything else amiss gives None (the caller derives again)."""
    path = _index_path(name, mid)
    try:
        directory = Path(json.loads(path.read_text())["directory"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    try:
        module = load_built(name, directory)
    except (OSError, ImportError, AppellError):
        try:
            sources = {p.name: p.read_text(encoding="utf-8") for p in sorted(directory.glob("*.[ch]"))}
            module = compile_module(name, sources, progress=progress, jobs=jobs) if sources else None
        except (OSError, ValueError, UnicodeDecodeError, ImportError, AppellError):
            module = None
    return module if getattr(module, "MODEL_ID", None) == mid else None


def generate_sources(spec, formulation: str = "gibbs-appell", progress=None, count_parts=False, jacobian=False,
                     parameters=None):
    """Derive and emit a spec: ``(files, info)`` with the C sources and header.

    ``count_parts`` adds the op counts of the mass matrix and the forcing alone to
    ``info["ops"]`` (they are emitted together, in ``rhs_terms``); ``jacobian`` adds
    the analytic derivatives (``id_jacobian``, ``jacobian``), ``parameters`` (names) the derivatives
    along those runtime parameters (``id_tangent``, ``points_tangent``, ``sensitivity``; with the Jacobian).
    """
    from appell.codegen.generate import generate  # sympy is imported here, and only here

    parameters = check_parameters(spec, parameters)
    jacobian = jacobian or parameters is not None
    # the part functions take the plain library's name, so libraries with and without the
    # derivatives share the part files of the plain functions (each compiled once, extensions)
    return generate(spec, formulation, module_name(spec, formulation, jacobian, parameters),
                    model_id(spec, formulation, jacobian, parameters), progress, count_parts, jacobian, parameters,
                    part_prefix=module_name(spec, formulation))


#: what ``formulation="auto"`` chooses between: the one of fewer rhs operations
AUTO = ("gibbs-appell", "gibbs-appell-on")


def _auto_path(spec, writable=False) -> Path:
    key = hashlib.sha256("\0".join([model_id(spec, AUTO[0]), model_id(spec, AUTO[1])]).encode()).hexdigest()
    return cache_dir(writable) / "index" / f"{spec.name}-auto-{key[:16]}.json"


def rhs_op_counts(spec, progress=None, _sources=None) -> dict:
    """``{formulation: rhs operations}`` of the formulations ``formulation="auto"`` chooses between
    (``None`` for one that does not cover the spec), from emitting each (no compilation); stored in the
    cache by both model ids, so it is computed once per topology and generator."""
    spec = _as_spec(spec)
    path = _auto_path(spec)
    try:
        return dict(json.loads(path.read_text())["rhs_ops"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    counts = {}
    for formulation in AUTO:
        try:
            files, info = generate_sources(spec, formulation, progress)
        except AppellError as exc:  # a feature the formulation does not cover
            (progress or (lambda m: None))(f"{formulation}: {exc}")
            counts[formulation] = None
            continue
        counts[formulation] = sum(info["ops"]["rhs"].values())
        if _sources is not None:
            _sources[formulation] = files
    target = _auto_path(spec, writable=True)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"rhs_ops": counts}))
    os.replace(tmp, target)
    return counts


def choose_formulation(spec, progress=None, _sources=None) -> str:
    """The formulation ``formulation="auto"`` builds: of :data:`AUTO`, the one whose rhs has the fewest
    operations (the default where the O(N) formulation does not cover the spec, or on a tie)."""
    counts = rhs_op_counts(spec, progress, _sources)
    covered = [f for f in AUTO if counts.get(f) is not None]
    return min(covered, key=lambda f: (counts[f], AUTO.index(f)))


def build(spec, formulation: str = "gibbs-appell", *, jacobian: bool = False, parameters=None, progress=None,
          jobs=None) -> "Model":
    """The compiled model of ``spec`` (an ``appell.Spec``, a TOML path or a dict).

    Compiles once per topology and generator; later calls load the cached
    library without importing sympy. ``jacobian=True`` compiles the analytic
    derivatives in too (they roughly double the C of a flexible model, so they
    are built when first needed: :meth:`Model.jacobian`, :meth:`Model.linearize`,
    ``method="radau5"`` and scipy's implicit methods build them then; a model
    that has them is used for a build without them too). ``formulation="auto"`` builds the one of
    :data:`AUTO` with the fewer rhs operations (:func:`choose_formulation`). ``progress`` is an
    optional callable receiving one-line status messages (each stage with its
    time, the compile unit by unit); ``jobs`` compiler processes run at once
    (default: the cores available).

    ``parameters`` (names of runtime parameters, ``model.param_names``) compiles in the
    derivatives of the rhs along them, ``d x_dot / d p`` (with the Jacobian; one library per set
    of names, cached like the others): :meth:`Model.param_jacobian` and the forward
    sensitivities of ``simulate(..., sensitivities=[...])``.
    """
    spec = _as_spec(spec)
    sources = {}
    if formulation == "auto":
        formulation = choose_formulation(spec, progress, sources)
    _check_formulation(formulation)
    parameters = check_parameters(spec, parameters)
    module = None
    if parameters is not None:
        module = _find_built(spec, formulation, True, progress, jobs, parameters)
    else:
        for with_jacobian in (True, False) if not jacobian else (True,):
            module = _find_built(spec, formulation, with_jacobian, progress, jobs)
            if module is not None:
                break
    if module is None:
        jacobian = jacobian or parameters is not None
        name, mid = module_name(spec, formulation, jacobian, parameters), model_id(spec, formulation, jacobian,
                                                                                   parameters)
        module = _derive_and_compile(spec, formulation, name, mid, progress, jobs, jacobian, parameters,
                                     None if jacobian else sources.get(formulation))
    return Model(module, spec, formulation, shape_values=_stored_shape_values(module, spec))


def _shape_names(compiled) -> tuple:
    """The shape parameters of a compiled model (``"<link>.<section>.int[...]"``, ``"...at1[...]"``)."""
    return tuple(n for n in compiled.PARAM_NAMES if is_shape_param(n))


def _shape_table_path(compiled, spec, names, writable=False):
    """Where the shape values of ``spec`` on ``compiled`` are stored, and the key they are stored under.

    The key covers everything the values are computed from: the whole spec (beam theory, modes,
    lengths, section, material ...), the model (its id covers the generator's source), the
    parameter names and :func:`runtime_fingerprint` (the code that computes them), so a table
    is never used for anything but exactly what it was computed for."""
    try:
        blob = json.dumps(spec.to_dict(), sort_keys=True, separators=(",", ":"), default=repr)
    except (TypeError, ValueError):
        return None, None
    parts = [compiled.MODEL_ID, runtime_fingerprint(), blob, "\0".join(names)]
    key = hashlib.sha256("\0\0".join(parts).encode()).hexdigest()
    return cache_dir(writable) / "shapes" / f"{compiled.name}-{key[:32]}.json", key


def _stored_shape_values(compiled, spec) -> dict | None:
    """The shape integrals and tip values of ``spec`` on ``compiled`` (name -> value), computed once
    and then read from the cache (``cache_dir() / "shapes"``): the integrals cost Python time
    (seconds for a beam with many modes), a stored table milliseconds. None when the model has
    none; a missing, damaged or foreign table is computed again and (where the cache is
    writable) stored."""
    names = _shape_names(compiled)
    if not names:
        return None
    try:
        path, key = _shape_table_path(compiled, spec, names)
    except AppellError:
        path = key = None
    if path is not None:
        try:
            table = json.loads(path.read_text())
            if table["key"] == key and tuple(table["names"]) == names and len(table["values"]) == len(names):
                values = [float(v) for v in table["values"]]
                if all(np.isfinite(values)):
                    return dict(zip(names, values))
        except (OSError, ValueError, KeyError, TypeError):
            pass
    values = compute_shape_values(spec, names)
    try:
        path, key = _shape_table_path(compiled, spec, names, writable=True)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}-{threading.get_ident()}.tmp")  # threads of a sweep too
            tmp.write_text(json.dumps({"key": key, "model": compiled.name, "names": list(names),
                                       "values": [values[n] for n in names]}))
            os.replace(tmp, path)
    except (OSError, AppellError):  # a read-only cache: computed each time, as before
        pass
    return values


def compute_shape_values(spec, names) -> dict:
    """The default values of the shape parameters ``names`` (``"<link>.<section>.int[...]"``,
    ``"...at1[...]"``) from the spec's beams, computed by :mod:`appell.shapes`."""
    from .shapes import shape_param_value

    return {n: shape_param_value(spec, n) for n in names}


class _FirstUse:
    """The progress of a build that a first use starts (``model.jacobian``, ``radau5``, ...)
    where the caller asked for none: two lines on stderr, when the build begins and when it
    ends, so a wait of seconds to minutes is never silent. Nothing when the library is cached."""

    def __init__(self, what: str):
        self.what, self.start = what, None

    def __call__(self, message: str) -> None:
        import time

        if self.start is None:
            self.start = time.perf_counter()
            print(f"appell: building {self.what} (first use; compiled once, then cached) ...", file=sys.stderr,
                  flush=True)
        elif message.startswith("compiled and linked"):
            print(f"appell: built {self.what} in {time.perf_counter() - self.start:.1f} s", file=sys.stderr,
                  flush=True)


def _rebuild(spec_dict, formulation, jacobian, parameters=None):
    """The model of a pickled :class:`Model` (see ``Model.__reduce__``)."""
    from .spec import Spec

    return build(Spec.from_dict(spec_dict), formulation, jacobian=jacobian, parameters=parameters)


def _find_built(spec, formulation, jacobian, progress, jobs, parameters=None):
    """The preset or cached library of this model, or None."""
    name, mid = module_name(spec, formulation, jacobian, parameters), model_id(spec, formulation, jacobian,
                                                                               parameters)
    module = load_preset(name)
    if module is not None and getattr(module, "MODEL_ID", None) != mid:
        module = None
    return module if module is not None else _load_indexed(name, mid, progress, jobs)


def _derive_and_compile(spec, formulation, name, mid, progress, jobs, jacobian=False, parameters=None, files=None):
    """Derive, emit and compile under a lock keyed by the model id, so processes that build the
    same new model at once derive it once: the others wait, then load what the first built.
    ``files``: the sources, where they were emitted already (``formulation="auto"``)."""
    say = progress or (lambda message: None)
    index = _index_path(name, mid, writable=True)
    index.parent.mkdir(parents=True, exist_ok=True)
    with waiting_lock(index.with_suffix(".lock"), say, f"waiting for another process deriving {name} ..."):
        module = _load_indexed(name, mid)
        if module is not None:
            return module
        if files is None:
            files, _ = generate_sources(spec, formulation, progress, jacobian=jacobian, parameters=parameters)
        module = compile_module(name, files, progress=progress, jobs=jobs)
        tmp = index.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"module": name, "directory": str(Path(module.path).parent)}))
        os.replace(tmp, index)
        return module


#: parameter name endings (after the link's name) and the bound the spec puts on them: (lower, strict)
_LOWER_BOUNDS = (
    ("_backlash_stiffness", 0.0, False), ("_backlash_half_width", 0.0, False),
    ("_gear_ratio", 0.0, True), ("_stiffness", 0.0, True), ("_stribeck_velocity", 0.0, True),
    ("_exponent", 0.0, True), ("_rotor_inertia", 0.0, False), ("_damping", 0.0, False),
    ("_coulomb", 0.0, False), ("_static", 0.0, False), ("_viscous", 0.0, False),
    ("_regularization", 0.0, False),
    (".mass", 0.0, False), (".payload_mass", 0.0, False), (".density", 0.0, False),
    (".youngs_modulus", 0.0, False), (".shear_modulus", 0.0, False), (".shear_coefficient", 0.0, False),
    (".area", 0.0, False), (".Iy", 0.0, False), (".Iz", 0.0, False), (".length", 0.0, False),
    ("Ixx", 0.0, False), ("Iyy", 0.0, False), ("Izz", 0.0, False),  # diagonal inertia entries, body or payload
    (".front_length", 0.0, False), (".kelvin_voigt", 0.0, False), (".air", 0.0, False),
)


def param_lower_bound(name: str):
    """``(lower, strict)`` the spec puts on the parameter ``name``, or None (any finite number)."""
    if "[" in name:  # shape integrals and tip values, computed by appell
        return None
    for ending, lower, strict in _LOWER_BOUNDS:
        if name.endswith(ending):
            return lower, strict
    return None


def _bounds(names, spec=None):
    """Arrays ``(lower, strict)`` over ``names`` (``-inf`` where any finite number goes); a flexible
    link's ``length`` and ``front_length`` must be positive, as the spec requires."""
    flexible = {link.name for link in spec.links if link.beam != "rigid"} if spec is not None else set()
    bounds = []
    for n in names:
        link, _, key = n.partition(".")
        if link in flexible and key in ("length", "front_length"):
            bounds.append((0.0, True))
        else:
            bounds.append(param_lower_bound(n) or (-np.inf, False))
    return np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds], dtype=bool)


def _check_params(names, values, lower, strict):
    """Refuse a non-finite or out-of-range parameter value, naming the first."""
    bad = ~np.isfinite(values) | (values < lower) | (strict & (values == lower))
    if not bad.any():
        return
    k = int(np.argmax(bad))
    name, x = names[k], values[k]
    if not np.isfinite(x):
        raise SpecError(f"p[{name!r}]: {x} is not a finite number; give a finite number")
    op = ">" if strict[k] else ">="
    raise SpecError(f"p[{name!r}]: must be {op} {lower[k]:g}, got {x:g}; give a value {op} {lower[k]:g}")


class Model:
    """A compiled model: dynamics functions with names, defaults and the spec's motions.

    Arrays follow :mod:`appell.layout`: ``x = [q, q_dot]`` over ``q_names``; ``p``
    is ``None`` (the spec's values), a dict of overrides by ``param_names`` or a
    full vector; ``u`` is ``None`` (the spec's inputs at ``t``), a dict by
    coordinate name (missing ones are zero; a joint with a flexible transmission
    passes its input to its motor, as in the spec) or a vector over ``q_names``
    (per coordinate, as it stands: a value at a joint acts on the link side).
    """

    def __init__(self, compiled, spec, formulation="gibbs-appell", *, shape_values=None):
        layout = Layout(spec)
        names = tuple(compiled.PARAM_NAMES)
        physical = tuple(layout.param_names)
        if names[: len(physical)] != physical or not all(map(is_shape_param, names[len(physical):])) \
                or tuple(compiled.Q_NAMES) != tuple(layout.q_names):
            raise AppellError(f"compiled model {compiled.name} does not match the spec's layout; rebuild it")
        self.spec, self.layout, self.formulation = spec, layout, formulation
        self._c = compiled
        self.name = spec.name
        self.q_names = list(layout.q_names)
        self.x_names = list(layout.x_names)
        self.prescribed_names = list(layout.prescribed_names)
        self.effort_names = list(layout.effort_names)
        self.param_names = list(names)
        self.point_names = list(layout.point_names)
        self.deflection_names = list(layout.deflection_names)
        self.joint_force_names = list(layout.joint_force_names)
        self.default_params = default_params(spec, layout)
        shapes = names[len(physical):]
        if shape_values is None or any(n not in shape_values for n in shapes):
            shape_values = compute_shape_values(spec, shapes)
        self.default_params.update((n, shape_values[n]) for n in shapes)
        self.ops = dict(compiled.OPS)
        self.module_file = compiled.path
        self._p = np.array([self.default_params[n] for n in self.param_names], dtype=float)
        self._param_index = {n: k for k, n in enumerate(self.param_names)}
        self._bounds = _bounds(self.param_names, spec)
        coords = {f"{spec.links[i].name}.{kind}": c for i, kind, c in spec.coordinates()}
        for link in spec.links:  # a flexible transmission's motor takes its joint's input
            for part, kind in PART_KIND.items():
                tr, joint = link.transmission.get(part), coords.get(f"{link.name}.{kind}")
                if tr is not None and tr.flexible:
                    start = joint.initial if tr.motor_initial is None else tr.motor_initial
                    rate = joint.initial_rate if tr.motor_initial_rate is None else tr.motor_initial_rate
                    coords[f"{link.name}.{kind}_motor"] = Coordinate("free", initial=start, initial_rate=rate,
                                                                     input=joint.input)
                    coords[f"{link.name}.{kind}"] = Coordinate(joint.mode, initial=joint.initial,
                                                               initial_rate=joint.initial_rate)
        modal = Coordinate("free")  # modal coordinates start undeformed and at rest, with no input
        coords.update((c.name, modal) for c in layout.coordinates if c.name not in coords)
        self._prescribed = [
            coords[n].profile if coords[n].mode == "prescribed" else Constant(coords[n].initial)
            for n in self.prescribed_names
        ]
        self._inputs = [coords[n].input for n in self.q_names]
        self.x0 = np.array([coords[n].initial for n in self.q_names] + [coords[n].initial_rate for n in self.q_names])
        self._has_inputs = any(f is not None for f in self._inputs)
        self._pr_const = np.zeros(3 * len(self._prescribed))
        self._u0 = np.zeros(len(self.q_names))
        self._fast = not self._prescribed and not self._has_inputs
        self._open_loop = None  # the C drive of the spec's prescribed motions and inputs, made on first use

    def __repr__(self):
        return f"<appell.Model {self.name!r} {self.formulation}: {len(self.q_names)} free, {len(self.prescribed_names)} prescribed>"

    def __reduce__(self):
        """A model pickles as its spec, formulation and whether it has derivatives, never as a pointer:
        unpickled (in another process, on a Dask worker) it loads the compiled library from that
        machine's cache or builds it. Inputs replaced with :meth:`with_inputs` are not carried."""
        return _rebuild, (self.spec.to_dict(), self.formulation, self.has_jacobian, self.sensitivity_params)

    # -- arguments -------------------------------------------------------------
    def params(self, p=None) -> np.ndarray:
        """The parameter vector for ``p`` (``None``, dict of overrides, or full vector), checked as
        the spec's values are: finite, and masses, moduli, lengths, stiffnesses ... not negative
        (:func:`param_lower_bound`). ``model.rhs(t, x, p)`` with a ready float64 vector skips
        this check (it is the hot path); :func:`appell.simulate` always makes it."""
        if p is None:
            return self._p
        if isinstance(p, dict):
            unknown = sorted(set(p) - set(self.param_names))
            if unknown:
                raise NameNotFound(f"p: unknown parameter(s) {unknown}; the model's parameters are model.param_names")
            out = self._p.copy()
            for k, v in p.items():
                try:
                    out[self._param_index[k]] = v
                except (TypeError, ValueError):
                    raise SpecError(f"p[{k!r}]: expected a number, got {type(v).__name__} {v!r}") from None
            _check_params(self.param_names, out, *self._bounds)
            return out
        if np.iscomplexobj(p):
            raise SpecError(f"p: expected {self._p.size} real numbers over model.param_names, got complex values")
        try:
            out = np.ascontiguousarray(p, dtype=float)
        except (TypeError, ValueError):
            raise SpecError(f"p: expected {self._p.size} numbers over model.param_names, got {type(p).__name__}") \
                from None
        if out.shape != self._p.shape:
            raise SpecError(f"p: expected {self._p.size} values (model.param_names), got shape {out.shape}")
        _check_params(self.param_names, out, *self._bounds)
        return out

    def prescribed(self, t) -> np.ndarray:
        """``[q_p, q_p_dot, q_p_ddot]`` of the prescribed and locked coordinates at ``t``."""
        if not self._prescribed:
            return self._pr_const
        vals = np.array([f(t) for f in self._prescribed], dtype=float)
        return np.ascontiguousarray(vals.T.ravel())

    def inputs(self, t, u=None) -> np.ndarray:
        """Generalised forces on the free coordinates at ``t`` (see the class docstring)."""
        if u is None:
            if not self._has_inputs:
                return self._u0
            return np.array([0.0 if f is None else f(t)[0] for f in self._inputs])
        if isinstance(u, dict):
            unknown = sorted(set(u) - set(self.q_names))
            if unknown:
                raise NameNotFound(f"u: unknown coordinate(s) {unknown}; inputs act on model.q_names")
            out = np.zeros(len(self.q_names))
            for name, value in u.items():  # by name, a joint's input acts on its motor (as in the spec)
                out[self.q_names.index(self._input_target(name))] += float(value)
            return out
        out = np.ascontiguousarray(u, dtype=float)
        if out.shape != self._u0.shape:
            raise ValueError(f"u: expected {self._u0.size} values (model.q_names), got shape {out.shape}")
        return out

    @staticmethod
    def _vec(x):
        return np.ascontiguousarray(x, dtype=float)

    # -- dynamics -------------------------------------------------------------
    def rhs(self, t, x, p=None, u=None) -> np.ndarray:
        """``x_dot = [q_dot, M^-1 f]``."""
        if self._fast and u is None and not isinstance(p, dict):
            try:  # float64 arrays of the right shapes go straight to C, which checks them
                return self._c.rhs(t, x, self._pr_const, self._p if p is None else p, self._u0)
            except (TypeError, ValueError):
                pass
        elif p is None and u is None:
            return (self._open_loop or self.drive(controllers=[]))(t, x)
        return self._c.rhs(t, self._vec(x), self.prescribed(t), self.params(p), self.inputs(t, u))

    def drive(self, p=None, inputs=None, controllers=None):
        """The C drive (:class:`appell._drive.Drive`): ``drive(t, [x, z]) -> [x_dot, z_dot]`` with the
        prescribed motions, inputs and controllers evaluated in C (``z``: the PID integrals).

        ``controllers=None`` takes the spec's ``[[controller]]`` tables, ``[]`` none.
        """
        from .drive import make_drive

        if p is None and inputs is None and controllers == [] and self._open_loop is not None:
            return self._open_loop
        d = make_drive(self, p, inputs, controllers)
        if p is None and inputs is None and controllers == []:
            self._open_loop = d
        return d

    def reactions(self, t, x, qdd=None, p=None) -> dict:
        """Per link, the wrench ``[fx, fy, fz, nx, ny, nz]`` (N, N m) that its parent exerts on it and
        on everything outboard, at the collar origin in the collar frame, when the free coordinates
        accelerate at ``qdd`` (default: the accelerations of the spec's inputs at ``t``). The
        mechanism's reaction: rotor inertia and friction act on the drive side, not in it."""
        x = self._vec(x)
        if qdd is None:
            qdd = self.rhs(t, x, p)[len(self.q_names):]
        w = self._c.reactions(t, x, self._vec(qdd), self.prescribed(t), self.params(p))
        if np.isnan(w).all() and len(w):
            raise AppellError(f"the {self.formulation} formulation does not provide joint reactions; "
                              "build with formulation='gibbs-appell'")
        return {name: w[k] for k, name in enumerate(self.layout.links)}

    def joint_forces(self, t, x, p=None) -> dict:
        """Transmission (``"<joint>.transmission"``) and friction (``"<coordinate>.friction"``) forces,
        N m or N: the torque the transmission passes to the link, the friction against the velocity."""
        vals = self._c.joint_forces(t, self._vec(x), self.prescribed(t), self.params(p))
        return dict(zip(self.joint_force_names, vals.tolist()))

    def mass_matrix(self, t, x, p=None) -> np.ndarray:
        if not self._prescribed and not isinstance(p, dict):
            try:
                return self._c.mass_matrix(t, x, self._pr_const, self._p if p is None else p)
            except (TypeError, ValueError):
                pass
        return self._c.mass_matrix(t, self._vec(x), self.prescribed(t), self.params(p))

    def forcing(self, t, x, p=None, u=None) -> np.ndarray:
        return self._c.forcing(t, self._vec(x), self.prescribed(t), self.params(p), self.inputs(t, u))

    def inverse_dynamics(self, t, q, qd, qdd, p=None) -> np.ndarray:
        """Generalised forces realising ``qdd``, over ``effort_names`` (free, then prescribed)."""
        pr = self._pr_const if not self._prescribed else self.prescribed(t)
        if not isinstance(p, dict):
            try:
                return self._c.inverse_dynamics_split(t, q, qd, qdd, pr, self._p if p is None else p)
            except (TypeError, ValueError):
                pass
        return self._c.inverse_dynamics_split(t, self._vec(q), self._vec(qd), self._vec(qdd), pr, self.params(p))

    def energy(self, t, x, p=None):
        """``(kinetic, potential)`` in J; potential of gravity, zero at the base origin."""
        T, V = self._c.energy(t, self._vec(x), self.prescribed(t), self.params(p))
        return float(T), float(V)

    def points(self, t, x, p=None) -> dict:
        """Base-frame positions (m) of every collar and tip, and the local tip deflections (m)
        of every flexible section (``"<link>.tip_v"`` ..., in the section's frame)."""
        flat = self._c.points(t, self._vec(x), self.prescribed(t), self.params(p))
        out = {n: flat[3 * k : 3 * k + 3] for k, n in enumerate(self.point_names)}
        out.update(zip(self.deflection_names, flat[3 * len(self.point_names):].tolist()))
        return out

    def modes(self, t, x, p=None):
        """Natural frequencies and mode shapes of the model linearised at ``x``.

        The stiffness is ``K = -df/dq`` (the analytic derivative of the inverse dynamics at
        zero rates and accelerations, no inputs: it includes gravity and geometric stiffening
        at that configuration), the mass ``M(q)``; the undamped eigenproblem
        ``K v = omega^2 M v`` is solved and sorted by frequency. Returns
        :class:`~appell.modal.Modes` (``omega`` in rad/s, ``frequency`` in Hz, ``vectors``
        as columns over ``q_names``).
        """
        from .modal import linearised_modes

        return linearised_modes(self, t, x, p)

    # -- derivatives -----------------------------------------------------------
    @property
    def has_jacobian(self) -> bool:
        """Whether the library holds the analytic derivatives (else the first use builds them)."""
        return bool(self._c.HAS_JACOBIAN)

    @property
    def sensitivity_params(self):
        """The runtime parameters whose derivatives the library holds (``build(..., parameters=...)``),
        or None when it has no parameter derivatives at all."""
        return self._c.SENSITIVITY_PARAMS

    def build_sensitivities(self, parameters, progress=None, jobs=None):
        """The compiled library with the derivatives along ``parameters`` (names of
        :attr:`param_names`), built (once, cached) unless this model's has them all; the model then
        uses it for everything. Returns the library."""
        wanted = check_parameters(self.spec, parameters)
        unknown = [n for n in wanted if n not in self._param_index]
        if unknown:
            raise NameNotFound(f"parameters: {unknown} are not runtime parameters of this model; see "
                               "model.param_names")
        have = self.sensitivity_params
        if have is None or not set(wanted) <= set(have):
            full = build(self.spec, self.formulation, parameters=sorted(set(wanted) | set(have or ())),
                         progress=progress or _FirstUse(f"the derivatives along {', '.join(wanted)}" if wanted else
                                                        "the tangent functions"), jobs=jobs)
            self._c, self.ops, self.module_file = full._c, full.ops, full.module_file
            self._open_loop = None
        return self._c

    def _param_seeds(self, names):
        """``(ns, n_built)`` unit seeds of the built parameter derivatives for ``names``."""
        built = self.sensitivity_params or ()
        missing = [n for n in names if n not in built]
        if missing:
            raise NameNotFound(f"parameters: the library has no derivatives along {missing} (it has "
                               f"{list(built) or 'none'}); model.build_sensitivities({missing!r}) builds them, "
                               "or build(spec, parameters=[...])")
        seeds = np.zeros((len(names), len(built)))
        for k, n in enumerate(names):
            seeds[k, built.index(n)] = 1.0
        return seeds

    def param_jacobian(self, t, x, p=None, u=None, params=None) -> np.ndarray:
        """``d(rhs)/dp`` (nx x len(params)) at ``(t, x)`` with the inputs ``u`` held, for the runtime
        parameters ``params`` (default: every one the library was built for, :attr:`sensitivity_params`),
        analytic: ``d qdd/dp = -M^-1 d tau/dp`` at the current ``qdd``, from the same recursion. The
        shape integrals are parameters of their own (computed from the spec's beams when the model
        opens), so a column is the derivative with the beam's basis held, as :func:`appell.simulate`
        runs with ``p`` overridden; a name not built raises, saying how to build it."""
        names = list(self.sensitivity_params or () if params is None else
                     ([params] if isinstance(params, str) else params))
        if params is not None:
            self.build_sensitivities(names)
        seeds = self._param_seeds(names)
        nx = len(self.x_names)
        _, d = self._c.sensitivity(t, self._vec(x), self.prescribed(t), self.params(p), self.inputs(t, u),
                                   np.zeros((len(names), nx)), seeds, None)
        return np.ascontiguousarray(d.T)

    def input_jacobian(self, t, x, p=None) -> np.ndarray:
        """``d(rhs)/du`` (nx x nq) over the generalised forces on ``q_names``: ``[0; M^-1]``."""
        nq = len(self.q_names)
        M = self.mass_matrix(t, x, p)
        return np.vstack([np.zeros((nq, nq)), np.linalg.solve(M, np.eye(nq))])

    def build_jacobian(self, progress=None, jobs=None):
        """The compiled library with the analytic derivatives, built (once, cached) if this model's has
        none; the model then uses it for everything. Returns the library (``appell._model.Compiled``)."""
        if not self._c.HAS_JACOBIAN:
            full = build(self.spec, self.formulation, jacobian=True,
                         progress=progress or _FirstUse("the analytic Jacobian"), jobs=jobs)
            self._c, self.ops, self.module_file = full._c, full.ops, full.module_file
            self._open_loop = None
        return self._c

    def jacobian(self, t, x, p=None, u=None) -> np.ndarray:
        """``d(rhs)/dx`` (nx x nx over ``x_names``) at ``(t, x)`` with the inputs ``u`` held (``None``:
        the spec's inputs at ``t``), analytic: the emitted derivatives of the inverse dynamics
        through the recursion, ``d qdd/dx = -M^-1 d tau/dx`` at the current ``qdd``."""
        c = self.build_jacobian()
        return c.jacobian(t, self._vec(x), self.prescribed(t), self.params(p), self.inputs(t, u))

    def linearize(self, t, x, u=None, p=None, outputs=None):
        """The state space ``(A, B, C, D)`` at ``(t, x, u)``: :class:`appell.linear.StateSpace` with
        ``A = d rhs/dx``, ``B = d rhs/du`` over the free joints' inputs (``u_names``), and ``C``,
        ``D`` for ``outputs`` (names of states, points -- ``"arm.tip"`` or ``"arm.tip.z"`` -- or tip
        deflections such as ``"arm.tip_v"``)."""
        from .linear import linearize

        return linearize(self, t, x, u, p, outputs)

    def shape(self, t, x, p=None, n=20, exaggerate=1.0) -> dict:
        """Base-frame points along every section of every link (``"<link>.front"``, ``"<link>.tail"``:
        ``(n, 3)`` from the collar out), the beams deformed as the model has them (deflections and
        foreshortening times ``exaggerate``); see :mod:`appell.drawing`."""
        from .drawing import shape

        return shape(self, t, x, p, n, exaggerate)

    def input_profile(self, name):
        return self._inputs[self.q_names.index(name)]

    def _input_target(self, name):
        """The coordinate an input named ``name`` acts on: a joint's motor if it has one."""
        return name + "_motor" if name + "_motor" in self.q_names else name

    def with_inputs(self, inputs: dict):
        """A copy whose spec inputs are replaced for the named free coordinates."""
        clone = object.__new__(Model)
        clone.__dict__.update(self.__dict__)
        clone._inputs = list(self._inputs)
        for name, value in inputs.items():
            if name not in self.q_names:
                raise NameNotFound(f"inputs: {name!r} is not a free coordinate; free coordinates are {self.q_names}")
            profile = None if value is None else as_profile(value, f"inputs[{name!r}]")
            clone._inputs[self.q_names.index(self._input_target(name))] = profile
        clone._has_inputs = any(f is not None for f in clone._inputs)
        clone._fast = not clone._prescribed and not clone._has_inputs
        clone._open_loop = None
        return clone
