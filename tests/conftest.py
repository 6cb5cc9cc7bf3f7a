"""Shared fixtures and helpers of the numerical tests.

Compiling a topology costs seconds, so every test module builds its models
through the session-scoped ``build_model`` fixture, which compiles each
topology once per run; random physical parameters then go in as runtime
overrides (``p`` dicts), so one compiled model serves many random chains.

Without ``$APPELL_CACHE`` the builds go to a temporary directory of the
session (one for all workers of a ``pytest -n`` run: the cache's file locks
make a worker wait for a topology another one is compiling), never into the
user's cache.

The helpers at the bottom build references that do not use appell's
derivation: random physically valid parameters and the same chain as a
Pinocchio model.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
ROTATION_KEYS = tuple(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))


# --------------------------------------------------------------------------
# Fixtures
# --------------------------------------------------------------------------


@pytest.fixture(scope="session", autouse=True)
def appell_cache(tmp_path_factory):
    """The build cache of the run: ``$APPELL_CACHE`` if set, else a session temp dir."""
    if os.environ.get("APPELL_CACHE"):
        yield os.environ["APPELL_CACHE"]
        return
    if os.environ.get("PYTEST_XDIST_WORKER"):  # one cache for all workers of a pytest-xdist run
        path = tmp_path_factory.getbasetemp().parent / "appell_cache"
        path.mkdir(exist_ok=True)
    else:
        path = tmp_path_factory.mktemp("appell_cache")
    os.environ["APPELL_CACHE"] = str(path)
    try:
        yield str(path)
    finally:
        os.environ.pop("APPELL_CACHE", None)


@pytest.fixture(scope="session")
def build_model(appell_cache):
    """``build_model(spec, jacobian=False) -> appell Model``, compiling each topology once per run.

    Models are memoised by their extension's module name (one per topology);
    a second spec of a compiled topology (other profiles, other numbers) gets a
    model of its own around the same compiled extension. ``jacobian=True`` compiles
    the derivatives in at once, for a model whose tests need them (``modes``,
    ``linearize``, ``jacobian``, ``radau5``): built plain first, the topology would be
    compiled twice; the library with derivatives serves the plain uses too.
    """
    import appell.models as am

    built = {}

    def build(spec, jacobian=False):
        name = am.module_name(spec)
        if name not in built or (jacobian and not built[name].has_jacobian):
            built[name] = am.build(spec, jacobian=jacobian)
        model = built[name]
        if model.spec is spec or model.spec.to_dict() == spec.to_dict():
            return model
        return am.Model(model._c, spec, model.formulation)

    return build


# --------------------------------------------------------------------------
# Specs and random parameters
# --------------------------------------------------------------------------


def chain_spec(joints, name="chain", coordinates=None):
    """A rigid serial chain ``l0, l1, ...`` with the given joint types, every link
    with a body and a payload (placeholder numbers: tests override them).

    ``coordinates`` maps a link index to its coordinate tables, e.g.
    ``{1: {"revolute": {"mode": "locked", "initial": 0.4}}}``.
    """
    from appell.spec import Spec

    links = []
    for i, joint in enumerate(joints):
        link = {
            "name": f"l{i}",
            "joint": joint,
            "front_length": 0.3,
            "body": {"mass": 1.0, "com": [0.1, 0.0, 0.0], "inertia": [0.02, 0.02, 0.02, 0.0, 0.0, 0.0]},
            "payload": {"mass": 0.2, "inertia": [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]},
        }
        link.update((coordinates or {}).get(i, {}))
        links.append(link)
    return Spec.from_dict({"name": name, "link": links})


def rpy_matrix(roll, pitch, yaw):
    """``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr, cp, sp_, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                               math.cos(yaw), math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp_], [0, 1, 0], [-sp_, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def random_inertia(rng, scale):
    """A physically valid inertia tensor ``Q diag(I1, I2, I3) Q^T``.

    The principal moments are ``(e2 + e3, e1 + e3, e1 + e2)`` for positive
    second moments ``e``, so they satisfy the triangle inequality.
    """
    e = rng.uniform(0.1, 1.0, 3) * scale
    moments = np.array([e[1] + e[2], e[0] + e[2], e[0] + e[1]])
    Q = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3))
    return Q @ np.diag(moments) @ Q.T


def inertia_entries(J):
    """``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` of a symmetric 3x3 tensor."""
    return [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]


def inertia_matrix(entries):
    ixx, iyy, izz, ixy, ixz, iyz = entries
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def random_params(rng, model, gravity=True):
    """Random physical parameters of ``model``'s chain as a ``p`` override dict.

    Offsets (translation and a random rpy rotation), front lengths, masses,
    centres of mass, inertias of the bodies and payloads present in the
    topology, and a gravity vector of random direction and magnitude 9.81
    (zero with ``gravity=False``).
    """
    names = set(model.param_names)
    p = {}
    g = rng.normal(size=3)
    g *= 9.81 / np.linalg.norm(g) if gravity else 0.0
    p.update(zip(("gravity_x", "gravity_y", "gravity_z"), map(float, g)))
    for link in model.spec.links:
        n = link.name
        p.update(zip((f"{n}.offset_x", f"{n}.offset_y", f"{n}.offset_z"), map(float, rng.normal(size=3) * 0.2)))
        R = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3))
        p.update({f"{n}.offset_{k}": float(R[i, j]) for (i, j), k in zip(np.ndindex(3, 3), ROTATION_KEYS)})
        p[f"{n}.front_length"] = float(rng.uniform(0.1, 0.6))
        if f"{n}.mass" in names:
            p[f"{n}.mass"] = float(rng.uniform(0.5, 2.0))
            p.update(zip((f"{n}.com_x", f"{n}.com_y", f"{n}.com_z"), map(float, rng.normal(size=3) * 0.1)))
            p.update(zip((f"{n}.{k}" for k in INERTIA_KEYS), map(float, inertia_entries(random_inertia(rng, 0.02)))))
        if f"{n}.payload_mass" in names:
            p[f"{n}.payload_mass"] = float(rng.uniform(0.1, 0.5))
            J = random_inertia(rng, 0.005)
            p.update(zip((f"{n}.payload_{k}" for k in INERTIA_KEYS), map(float, inertia_entries(J))))
    assert set(p) <= names, sorted(set(p) - names)
    return p


def full_params(model, p):
    """Every parameter value of ``model`` with the overrides ``p`` applied, by name."""
    return dict(zip(model.param_names, model.params(p)))


def coordinate_kinds(spec):
    """``{name: "q" | "eta"}`` of every joint coordinate of ``spec``."""
    return {f"{spec.links[i].name}.{kind}": kind for i, kind, _ in spec.coordinates()}


def random_coordinates(rng, names, kinds):
    """Random positions: angles in (-pi, pi), slides in (-0.5, 0.5) m."""
    return np.array([rng.uniform(-math.pi, math.pi) if kinds[n] == "q" else rng.uniform(-0.5, 0.5) for n in names])


def random_state(rng, model):
    """A random ``x = [q, q_dot]`` of ``model``'s free coordinates."""
    kinds = coordinate_kinds(model.spec)
    q = random_coordinates(rng, model.q_names, kinds)
    return np.concatenate([q, rng.normal(size=len(q))])


def rel_err(value, reference):
    """``|value - reference| / |reference|`` (Frobenius / Euclidean norms)."""
    value, reference = np.asarray(value, dtype=float), np.asarray(reference, dtype=float)
    assert value.shape == reference.shape, (value.shape, reference.shape)
    return float(np.linalg.norm(value - reference) / np.linalg.norm(reference))


# --------------------------------------------------------------------------
# The same chain in Pinocchio
# --------------------------------------------------------------------------


class PinChain:
    """A Pinocchio model of an appell rigid chain at given parameters.

    Each link gets an RZ joint at ``SE3(R_off, offset + [l0_parent, 0, 0])``
    in its parent's last joint frame, then a PX joint; its body and payload
    (at ``(l0, 0, 0)``) are appended to the last joint of the link. Joints are
    named like appell's coordinates (``"l1.q"``, ``"l1.eta"``).
    """

    def __init__(self, spec, params):
        import pinocchio as pin

        self.pin = pin
        m = pin.Model()
        parent, prev_l0 = 0, 0.0
        self.index = {}  # coordinate name -> index in pin's q and v
        self.last_joint, self.first_joint = {}, {}
        for link in spec.links:
            n = link.name
            R = np.array([[params[f"{n}.offset_R{i}{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)])
            t = np.array([params[f"{n}.offset_x"] + prev_l0, params[f"{n}.offset_y"], params[f"{n}.offset_z"]])
            place = pin.SE3(R, t)
            first = None
            for kind, has, jm in (("q", link.has_revolute, pin.JointModelRZ), ("eta", link.has_prismatic,
                                                                                pin.JointModelPX)):
                if not has:
                    continue
                parent = m.addJoint(parent, jm(), place, f"{n}.{kind}")
                self.index[f"{n}.{kind}"] = m.joints[parent].idx_q
                first = parent if first is None else first
                place = pin.SE3.Identity()
            if first is None:
                raise NotImplementedError("PinChain models R, P and RP joints only")
            self.first_joint[n], self.last_joint[n] = first, parent
            l0 = params[f"{n}.front_length"]
            if f"{n}.mass" in params:
                com = np.array([params[f"{n}.com_{a}"] for a in "xyz"])
                J = inertia_matrix([params[f"{n}.{k}"] for k in INERTIA_KEYS])
                m.appendBodyToJoint(parent, pin.Inertia(params[f"{n}.mass"], com, J), pin.SE3.Identity())
            if f"{n}.payload_mass" in params:
                J = inertia_matrix([params[f"{n}.payload_{k}"] for k in INERTIA_KEYS])
                m.appendBodyToJoint(parent, pin.Inertia(params[f"{n}.payload_mass"], np.array([l0, 0.0, 0.0]), J),
                                    pin.SE3.Identity())
            prev_l0 = l0
        m.gravity.linear = np.array([params["gravity_x"], params["gravity_y"], params["gravity_z"]])
        self.model, self.data = m, m.createData()
        self.spec, self.params = spec, params

    def vector(self, values: dict) -> np.ndarray:
        """Pinocchio's q (or v, a) vector from values by coordinate name."""
        out = np.zeros(self.model.nq)
        for name, k in self.index.items():
            out[k] = values[name]
        return out

    def by_name(self, vec) -> dict:
        return {name: float(vec[k]) for name, k in self.index.items()}

    def crba(self, q):
        M = self.pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def rnea(self, q, v, a):
        return self.pin.rnea(self.model, self.data, q, v, a).copy()

    def energy(self, q, v):
        pin = self.pin
        T = pin.computeKineticEnergy(self.model, self.data, q, v)
        V = pin.computePotentialEnergy(self.model, self.data, q)
        return float(T), float(V)

    def points(self, q):
        """Base-frame collar and tip of every link, as appell's ``points`` names them."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        out = {}
        for link in self.spec.links:
            n = link.name
            first = self.data.oMi[self.first_joint[n]]
            collar = first.translation.copy()
            if not link.has_revolute:  # the PX joint frame has slid by eta from the collar
                collar -= q[self.index[f"{n}.eta"]] * first.rotation[:, 0]
            last = self.data.oMi[self.last_joint[n]]
            out[f"{n}.collar"] = collar
            out[f"{n}.tip"] = last.act(np.array([self.params[f"{n}.front_length"], 0.0, 0.0]))
        return out


def central(fun, x, step=1e-6):
    """Central differences of ``fun`` at ``x``, one column per entry."""
    f0 = fun(x)
    out = np.empty((len(f0), len(x)))
    for j in range(len(x)):
        h = step * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        out[:, j] = (fun(xp) - fun(xm)) / (2 * h)
    return out
