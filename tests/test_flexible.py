"""Flexible links against references that do not use appell's derivation or shapes.

* clamped Euler–Bernoulli link: the clamped–free frequencies ``beta_n^2 sqrt(EI / rho A L^4)``
  in both bending planes, and the energies of a pure modal state;
* with a tip mass: the root of the tip-mass frequency equation (checked here
  against a finite-element model first);
* clamped Timoshenko link at L/r = 10, 20, 50: a Timoshenko finite-element model
  (linear elements, reduced-integration shear, consistent mass with rotary
  inertia, Richardson-extrapolated; checked against Euler–Bernoulli at large
  slenderness);
* free R/P motion with gravity, flexible tail, payload and rotary inertia, with
  stiffening on and off, and a rigid link on the deformed tip: ``T + V`` is conserved;
* Kelvin–Voigt and air damping: ``E(t) - E(0)`` equals the work of the damping
  forces, taken as the difference of ``forcing`` with and without damping;
* the mass matrix is symmetric positive definite over random states, and the
  compiled code equals the lambdified sympy expressions;
* a beam spinning above its first bending frequency stays bounded with geometric
  stiffening and diverges without it, and the linearised stiffness of the spinning
  beam equals ``K_el + Omega^2 (K_geo - M_vv)`` with the centrifugal axial force
  of seed 000's axial-force form, built here from the exact eigenfunctions.

Topologies (compiled once each per run): clamped EB with a payload slot, clamped
Timoshenko, free RP with stiffening, free RP without, free RP + rigid R, and a
link with both coordinates prescribed with and without stiffening (7 in all).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from conftest import rel_err
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import appell

# --------------------------------------------------------------------------
# References (independent of appell.shapes)
# --------------------------------------------------------------------------

BETA_L = (1.8751040687, 4.6940911330, 7.8547574382)  # clamped–free EB, published values

ALU = {"density": 2700.0, "youngs_modulus": 7.0e10, "shear_modulus": 2.6e10, "shear_coefficient": 0.8333}
STRIP = {"area": 7.5e-4, "Iy": 1.406e-9, "Iz": 1.563e-10}  # a thin strip (the numbers only need to be consistent)


def eb_beta(n):
    """First ``n`` roots of ``1 + cos b cosh b = 0``, bracketed near ``(2k - 1) pi / 2``."""
    f = lambda b: 1.0 + math.cos(b) * math.cosh(b)
    return [brentq(f, (k - 0.5) * math.pi - 0.6, (k - 0.5) * math.pi + 0.6, xtol=1e-15) for k in range(1, n + 1)]


def eb_mode(beta, xi, d=0):
    """``d``-th xi-derivative of ``cosh - cos - sigma (sinh - sin)`` (clamped–free, int_0^1 phi^2 = 1)."""
    s = (math.cosh(beta) + math.cos(beta)) / (math.sinh(beta) + math.sin(beta))
    x = beta * np.asarray(xi, dtype=float)
    ch, sh, c, sn = np.cosh(x), np.sinh(x), np.cos(x), np.sin(x)
    hyp = [(ch, sh), (sh, ch)][d % 2]
    trig = [(c, sn), (-sn, c), (-c, -sn), (sn, -c)][d % 4]
    # d/dx cos = -sin, d/dx sin = cos: trig[d] = (cos^(d), sin^(d))
    return beta**d * (hyp[0] - trig[0] - s * (hyp[1] - trig[1]))


def gauss(n=200):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def tip_mass_beta(mu, bracket=(0.3, 1.9)):
    """Lowest root of the clamped–free EB equation with a tip point mass ``M = mu rho A L``:
    ``1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0``.

    From ``phi = A (cosh - cos) + B (sinh - sin)`` (clamped), ``phi''(L) = 0`` and
    ``EI phi'''(L) = -M omega^2 phi(L)`` with ``M omega^2 / EI = mu b^4 / L^3``.
    """
    f = lambda b: 1.0 + math.cos(b) * math.cosh(b) + mu * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))
    return brentq(f, *bracket, xtol=1e-15)


def timoshenko_fe(L, rhoA, rhoI, EI, kGA, n_el=400, tip_mass=0.0, count=6):
    """Lowest ``count`` circular frequencies of a clamped–free Timoshenko beam (or EB with huge kGA).

    Two-node elements, DOFs (v, psi) per node; bending ``EI psi'^2``, shear ``kGA (v' - psi)^2``
    integrated at the midpoint (no shear locking), consistent mass ``rhoA v^2 + rhoI psi^2``; an
    optional point mass on the tip deflection. Richardson-extrapolated from ``n_el`` and ``2 n_el``
    elements (the error is O(h^2)).
    """

    def solve(n):
        h = L / n
        kb = EI / h * np.array([[0, 0, 0, 0], [0, 1, 0, -1], [0, 0, 0, 0], [0, -1, 0, 1]], float)
        B = np.array([-1.0 / h, -0.5, 1.0 / h, -0.5])
        ke = kb + kGA * h * np.outer(B, B)
        m2 = h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        me = np.zeros((4, 4))
        me[np.ix_([0, 2], [0, 2])] = rhoA * m2
        me[np.ix_([1, 3], [1, 3])] = rhoI * m2
        rows, cols, kv, mv = [], [], [], []
        for e in range(n):
            dofs = np.arange(2 * e, 2 * e + 4)
            rows.append(np.repeat(dofs, 4))
            cols.append(np.tile(dofs, 4))
            kv.append(ke.ravel())
            mv.append(me.ravel())
        N = 2 * (n + 1)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        K = scipy.sparse.coo_matrix((np.concatenate(kv), (rows, cols)), shape=(N, N)).tocsc()
        M = scipy.sparse.coo_matrix((np.concatenate(mv), (rows, cols)), shape=(N, N)).tolil()
        M[N - 2, N - 2] += tip_mass
        free = np.arange(2, N)  # clamp v and psi at node 0
        K, M = K[free][:, free], M.tocsc()[free][:, free]
        # shift-invert about 0: the lowest frequencies stay accurate however stiff the shear is
        w2 = scipy.sparse.linalg.eigsh(K, k=count, M=M, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-14)
        return np.sqrt(np.sort(w2))

    coarse, fine = solve(n_el), solve(2 * n_el)
    return (4.0 * fine - coarse) / 3.0


# --------------------------------------------------------------------------
# Specs (one name per topology: the name is part of the compiled topology)
# --------------------------------------------------------------------------


def clamped_eb_spec():
    """Euler–Bernoulli link, joint locked, 3 modes, no rotary inertia or stiffening, a payload slot."""
    return appell.Spec.from_dict({
        "name": "flex_clamped_eb", "gravity": [0.0, 0.0, 0.0],
        "link": [{
            "name": "arm", "joint": "R", "revolute": {"mode": "locked", "initial": 0.0},
            "length": 1.0, "front_length": 1.0, "beam": "euler-bernoulli", "modes": 3,
            "material": dict(ALU), "section": dict(STRIP),
            "payload": {"mass": 0.0, "inertia": [0.0] * 6},
        }],
    })


def _zero_twist_bending_energy(a, b, EIz, EIy, l=1.0, n=4001):
    """``1/2 int (EIz k_1^2 + EIy k_2^2) ds`` of the inextensible centreline whose slopes along the arc
    are ``v' = sum a_j phi_j'(s / l) / l`` (and ``w'``), in the frame transported without twist from
    the clamp's ``(e_y, e_z)`` (``n_i' = -(t' . n_i) t``): geometry only, none of the model's algebra."""
    s = np.linspace(0.0, l, n)
    betas = eb_beta(len(a))

    def mode(c, si, d):
        return sum(cj * eb_mode(betas[j], si / l, d) for j, cj in enumerate(c)) / l**d

    def slopes(si):
        v1, w1, v2, w2 = mode(a, si, 1), mode(b, si, 1), mode(a, si, 2), mode(b, si, 2)
        c = np.sqrt(1.0 - v1**2 - w1**2)
        return np.array([c, v1, w1]), np.array([-(v1 * v2 + w1 * w2) / c, v2, w2])  # t, t'

    def rhs(si, y):
        t, dt = slopes(si)
        n1, n2 = y[:3], y[3:]
        return np.concatenate([-(dt @ n1) * t, -(dt @ n2) * t])

    sol = solve_ivp(rhs, (0.0, l), [0, 1, 0, 0, 0, 1], t_eval=s, rtol=1e-12, atol=1e-14, method="DOP853")
    k1, k2 = np.empty(n), np.empty(n)
    for i, si in enumerate(s):
        _, dt = slopes(si)
        k1[i], k2[i] = dt @ sol.y[:3, i], dt @ sol.y[3:, i]
    return 0.5 * scipy.integrate.simpson(EIz * k1**2 + EIy * k2**2, x=s)


@pytest.mark.parametrize("section", ["round", "strip"])
def test_curvature_nonlinearity_equals_the_zero_twist_bending_energy(build_model, section):
    """The consistent form's strain energy (the curvature nonlinearity of Crespo da Silva & Glynn, with the
    bending-bending-twist term of an asymmetric section) against the bending energy of the same bent
    centreline computed from its geometry: with both planes bent, the fourth-order parts agree to a
    relative O(slope^2), and the disagreement falls by ~4x when the amplitude halves."""
    sec = {"area": 4e-5, "Iy": 1.3e-11, "Iz": 1.3e-11} if section == "round" else {"area": 4e-5, "Iy": 1.33e-9,
                                                                                      "Iz": 1.33e-11}
    d = clamped_eb_spec().to_dict()
    d["name"] = "flex_clamped_consistent"
    d["link"][0].update(stiffening="consistent", section=sec)
    model = build_model(appell.Spec.from_dict(d))
    E = ALU["youngs_modulus"]
    EIz, EIy = E * sec["Iz"], E * sec["Iy"]
    n = len(model.q_names)
    idx = {name: k for k, name in enumerate(model.q_names)}
    betas = eb_beta(3)
    errors = []
    for scale in (0.03, 0.015):  # tip deflections about 6 and 3 % of the length
        a, b = np.array([1.0, -0.3, 0.1]) * scale, np.array([0.7, 0.25, -0.1]) * scale
        x = np.zeros(2 * n)
        for j in range(3):
            x[idx[f"arm.v{j + 1}"]], x[idx[f"arm.w{j + 1}"]] = a[j], b[j]
        V = model.energy(0.0, x)[1]
        # the linear part, 1/2 EI int v''^2 (int phi_j''^2 = beta_j^4 for these shapes, l = 1)
        V_lin = sum(0.5 * E * I * c**2 * betas[j] ** 4 for j in range(3) for I, c in ((sec["Iz"], a[j]), (sec["Iy"], b[j])))
        exact = _zero_twist_bending_energy(a, b, EIz, EIy)
        errors.append(abs((V - V_lin) / (exact - V_lin) - 1.0))
        assert abs(V - V_lin) > 1e-3 * V_lin  # the quartic part is there
    assert errors[0] < 0.05, errors
    assert errors[1] < 0.35 * errors[0], errors  # the rest is of sixth order


TBT_L = 1.0
TBT_GAMMA = ALU["youngs_modulus"] / (5.0 / 6.0 * ALU["shear_modulus"])


def clamped_tbt_spec(slenderness):
    """Timoshenko link of square section (Iy = Iz) with L / r = ``slenderness``, joint locked, 3 modes."""
    r = TBT_L / slenderness
    side = r * math.sqrt(12.0)
    A, I = side**2, side**4 / 12.0
    return appell.Spec.from_dict({
        "name": "flex_clamped_tbt", "gravity": [0.0, 0.0, 0.0],
        "link": [{
            "name": "arm", "joint": "R", "revolute": {"mode": "locked", "initial": 0.0},
            "length": TBT_L, "front_length": TBT_L, "beam": "timoshenko", "modes": 3,
            "material": {**ALU, "shear_coefficient": 5.0 / 6.0}, "section": {"area": A, "Iy": I, "Iz": I},
        }],
    })


def rp_spec(stiffening=True, second=False):
    """A flexible RP link (free R and P) with a flexible tail, rotary inertia and a payload, gravity
    on, on a slightly tilted collar; optionally a rigid R link on its deformed tip."""
    arm = {
        "name": "arm", "joint": "RP",
        "offset": {"xyz": [0.05, -0.02, 0.3], "rpy": [0.08, -0.05, 0.4]},
        "revolute": {"mode": "free", "initial": 0.3, "initial_rate": 2.0},
        "prismatic": {"mode": "free", "initial": 0.05, "initial_rate": 0.1},
        "length": 1.4, "front_length": 0.7, "beam": "euler-bernoulli", "modes": 2, "tail": "flexible",
        "rotary_inertia": True, "stiffening": stiffening,
        "material": dict(ALU), "section": {"area": 7.5e-4, "Iy": 1.406e-9, "Iz": 5.0e-10},
        "payload": {"mass": 0.15, "inertia": [2e-5, 3e-5, 4e-5, 1e-6, -2e-6, 1.5e-6]},
    }
    links = [arm]
    name = "flex_rp_stiff" if stiffening else "flex_rp_plain"
    if second:
        links.append({
            "name": "hand", "joint": "R", "front_length": 0.2,
            "offset": {"xyz": [0.0, 0.01, 0.03], "rpy": [0.9, 0.2, 0.0]},
            "body": {"mass": 0.3, "com": [0.1, 0.02, -0.01], "inertia": [1e-3, 2e-3, 2.5e-3, 1e-4, 0.0, -2e-4]},
            "revolute": {"mode": "free", "initial": -0.4, "initial_rate": 1.5},
        })
        name = "flex_rp_hand"
    return appell.Spec.from_dict({"name": name, "gravity": [0.0, 0.0, -9.81], "link": links})


SPIN_L = 1.0
SPIN_PAYLOAD = 0.1


def spin_spec(omega, stiffening=True, slide=None, rotate=None, basis=None):
    """A flexible RP link whose revolute coordinate is prescribed at constant speed ``omega``
    (a two-point table: linear in t) and whose slide is prescribed (held at 0 unless ``slide``
    gives a profile); the front section is clamped at the rotation axis; rigid tail; payload;
    no gravity, no rotary inertia; 3 modes in the default basis (or ``basis``)."""
    revolute = rotate or {"mode": "prescribed", "profile": "table", "t": [0.0, 100.0], "values": [0.0, 100.0 * omega]}
    prismatic = slide or {"mode": "prescribed", "profile": "constant", "value": 0.0}
    return appell.Spec.from_dict({
        "name": "flex_spin_stiff" if stiffening else "flex_spin_plain", "gravity": [0.0, 0.0, 0.0],
        "link": [{
            "name": "arm", "joint": "RP", "revolute": revolute, "prismatic": prismatic,
            "length": 1.4, "front_length": SPIN_L, "beam": "euler-bernoulli", "modes": 3, "tail": "rigid",
            "stiffening": stiffening, "material": dict(ALU), "section": dict(STRIP),
            "payload": {"mass": SPIN_PAYLOAD, "inertia": [0.0] * 6},
            **({"basis": basis} if basis else {}),
        }],
    })


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------


def plane_of_modes(modes):
    """``"v"`` or ``"w"`` per mode, by where its vector lives."""
    iv = [k for k, n in enumerate(modes.names) if ".v" in n or ".tail_v" in n]
    iw = [k for k, n in enumerate(modes.names) if ".w" in n or ".tail_w" in n]
    out = []
    for k in range(len(modes.omega)):
        vec = modes.vectors[:, k]
        out.append("v" if np.linalg.norm(vec[iv]) > np.linalg.norm(vec[iw]) else "w")
    return out


def modal_indices(model):
    return [k for k, n in enumerate(model.q_names) if n.split(".")[-1][0] in "vw" or ".tail_" in n]


def random_flexible_state(rng, model, modal=0.02, eta_range=0.55):
    """Random angles, slides that keep front and tail lengths positive, modal deflections of
    order ``modal`` and random rates."""
    n = len(model.q_names)
    q = np.zeros(n)
    for k, name in enumerate(model.q_names):
        kind = name.split(".")[-1]
        if kind == "q":
            q[k] = rng.uniform(-math.pi, math.pi)
        elif kind == "eta":
            q[k] = rng.uniform(-eta_range, eta_range)  # front 0.7 + eta, tail 0.7 - eta
        else:
            q[k] = rng.normal() * modal
    qd = rng.normal(size=n)
    qd[modal_indices(model)] *= 0.5
    return np.concatenate([q, qd])


def perturbed_start(model, rng, modal=1e-3, modal_rate=0.02):
    """The spec's start with random modal deflections and rates, mode ``j`` scaled by ``1 / j^2``
    (so the stiff higher modes do not carry most of the energy)."""
    x0 = model.x0.copy()
    n = len(model.q_names)
    idx = modal_indices(model)
    scale = np.array([1.0 / int(model.q_names[k][-1]) ** 2 for k in idx])
    x0[idx] = rng.normal(size=len(idx)) * modal * scale
    x0[[n + k for k in idx]] = rng.normal(size=len(idx)) * modal_rate * scale
    return x0


def elastic_energy(model, t, x, p=None):
    """The strain energy: ``V`` minus ``V`` with a zero Young's modulus (gravity only)."""
    p = dict(p or {})
    names = [n for n in model.param_names if n.endswith(".youngs_modulus")]
    return model.energy(t, x, p)[1] - model.energy(t, x, {**p, **{n: 0.0 for n in names}})[1]


def energy_run(model, x0, t_end, p=None):
    pv = model.params(p)
    sol = solve_ivp(model.rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-12, args=(pv,),
                    t_eval=np.linspace(0.0, t_end, 401))
    assert sol.success, sol.message
    TV = np.array([model.energy(t, x, pv) for t, x in zip(sol.t, sol.y.T)])
    return sol, TV


# --------------------------------------------------------------------------
# 1. Clamped Euler–Bernoulli link
# --------------------------------------------------------------------------


def test_clamped_euler_bernoulli_frequencies_both_planes(build_model):
    model = build_model(clamped_eb_spec(), jacobian=True)  # modes() takes the derivatives
    rhoA = ALU["density"] * STRIP["area"]
    E = ALU["youngs_modulus"]
    for length in (1.0, 0.63):  # the front length is a runtime parameter
        p = {"arm.front_length": length, "arm.length": length}
        modes = model.modes(0.0, model.x0, p)
        planes = plane_of_modes(modes)
        for plane, I in (("v", STRIP["Iz"]), ("w", STRIP["Iy"])):
            got = np.array([w for w, pl in zip(modes.omega, planes) if pl == plane])
            ref = np.array(BETA_L) ** 2 * math.sqrt(E * I / (rhoA * length**4))
            assert got.shape == (3,), (plane, planes)
            err = np.abs(got / ref - 1.0).max()
            assert err < 1e-6, f"plane {plane}, l = {length}: {got} vs {ref} (rel {err:.2e})"


def test_clamped_euler_bernoulli_energies_of_a_modal_state(build_model):
    """``V = 1/2 sum EI beta_j^4 / l^3 a_j^2`` and ``T = 1/2 rho A l sum a_j_dot^2`` (orthonormal modes)."""
    model = build_model(clamped_eb_spec(), jacobian=True)  # the same library as the frequency tests
    rng = np.random.default_rng(11)
    rhoA = ALU["density"] * STRIP["area"]
    E = ALU["youngs_modulus"]
    beta = np.array(BETA_L)
    l = 0.8
    p = {"arm.front_length": l, "arm.length": l}
    n = len(model.q_names)
    for _ in range(3):
        x = np.concatenate([rng.normal(size=n) * 1e-3, rng.normal(size=n) * 1e-2])
        a = dict(zip(model.q_names, x[:n]))
        ad = dict(zip(model.q_names, x[n:]))
        V_ref = sum(0.5 * E * I * beta[j] ** 4 / l**3 * a[f"arm.{d}{j + 1}"] ** 2
                    for d, I in (("v", STRIP["Iz"]), ("w", STRIP["Iy"])) for j in range(3))
        T_ref = 0.5 * rhoA * l * sum(v**2 for v in ad.values())
        T, V = model.energy(0.0, x, p)
        assert rel_err(V, V_ref) < 1e-8
        assert rel_err(T, T_ref) < 1e-8
    # one mode at a time: the tip deflection is phi_j(1) a_j, |phi_j(1)| = 2
    for j, b in enumerate(beta):
        for d in "vw":
            x = np.zeros(2 * n)
            x[model.q_names.index(f"arm.{d}{j + 1}")] = 1.3e-3
            tip = model.points(0.0, x, p)[f"arm.tip_{d}"]
            assert abs(abs(tip) - abs(eb_mode(b, 1.0)) * 1.3e-3) < 1e-9 * 2.6e-3, (d, j, tip)
    assert abs(abs(eb_mode(beta[0], 1.0)) - 2.0) < 1e-9


# --------------------------------------------------------------------------
# 2. Tip mass
# --------------------------------------------------------------------------


def test_tip_mass_frequency_equation_matches_finite_elements():
    """The reference equation itself, against an EB-limit finite-element beam with a tip mass."""
    L, rhoA, EI = 1.0, 2.0, 10.0
    for mu in (0.0, 0.2, 1.0):
        b = tip_mass_beta(mu)
        w_ref = b**2 * math.sqrt(EI / (rhoA * L**4))
        r = L / 3e3  # slender enough for Euler–Bernoulli to ~1e-6 in the first mode
        w_fe = timoshenko_fe(L, rhoA, rhoA * r**2, EI, EI / r**2 / TBT_GAMMA, n_el=200, tip_mass=mu * rhoA * L,
                             count=1)[0]
        assert abs(w_fe / w_ref - 1.0) < 1e-5, (mu, w_fe, w_ref)
    assert abs(tip_mass_beta(0.0) - BETA_L[0]) < 1e-9


@pytest.mark.parametrize("mu", [0.1, 0.5, 2.0])
def test_clamped_link_with_tip_mass_first_frequency(build_model, mu):
    model = build_model(clamped_eb_spec(), jacobian=True)  # modes() takes the derivatives
    rhoA = ALU["density"] * STRIP["area"]
    E = ALU["youngs_modulus"]
    L = 1.0
    modes = model.modes(0.0, model.x0, {"arm.payload_mass": mu * rhoA * L})
    planes = plane_of_modes(modes)
    b = tip_mass_beta(mu)
    for plane, I in (("v", STRIP["Iz"]), ("w", STRIP["Iy"])):
        first = min(w for w, pl in zip(modes.omega, planes) if pl == plane)
        ref = b**2 * math.sqrt(E * I / (rhoA * L**4))
        err = first / ref - 1.0
        # Rayleigh–Ritz: an upper bound, within 0.5 % with 3 modes
        assert -1e-9 < err < 5e-3, f"mu = {mu}, plane {plane}: {first} vs {ref} (rel {err:.2e})"


# --------------------------------------------------------------------------
# 3. Timoshenko
# --------------------------------------------------------------------------


def test_timoshenko_finite_elements_reach_euler_bernoulli():
    """The FE reference tends to EB as the slenderness grows, with the O((r/L)^2) gap of shear
    and rotary inertia; and shows the published shear effect at L/r = 10."""
    L, rhoA, EI = 1.0, 2.0, 10.0
    ref = np.array(BETA_L) ** 2 * math.sqrt(EI / (rhoA * L**4))
    gaps = {}
    for s in (3e2, 1e3, 3e3):
        r = L / s
        w = timoshenko_fe(L, rhoA, rhoA * r**2, EI, EI / r**2 / TBT_GAMMA, n_el=200, count=3)
        gaps[s] = w / ref - 1.0
        assert np.all(gaps[s] < 0.0)  # shear and rotary inertia only lower the frequencies
    assert np.abs(gaps[3e3]).max() < 3e-5, gaps
    # the gap scales as (r / L)^2
    assert np.allclose(gaps[3e2] / gaps[1e3], (1e3 / 3e2) ** 2, rtol=0.02), gaps
    # at L/r = 10 the lowering is large
    r = L / 10.0
    w10 = timoshenko_fe(L, rhoA, rhoA * r**2, EI, EI / r**2 / TBT_GAMMA, n_el=200, count=3)
    assert np.all(w10 < 0.95 * ref)


# building a Timoshenko model takes ~15 s here (its shape integrals), so two of three are slow
@pytest.mark.parametrize("slenderness", [pytest.param(10.0, marks=pytest.mark.slow), 20.0,
                                         pytest.param(50.0, marks=pytest.mark.slow)])
def test_clamped_timoshenko_frequencies(build_model, slenderness):
    spec = clamped_tbt_spec(slenderness)
    model = build_model(spec, jacobian=True)  # modes() takes the derivatives
    sec = spec.links[0].section
    rho, E = ALU["density"], ALU["youngs_modulus"]
    G, kappa = ALU["shear_modulus"], 5.0 / 6.0
    A, I = sec.area, sec.Iz
    ref = timoshenko_fe(TBT_L, rho * A, rho * I, E * I, kappa * G * A, n_el=400, count=3)
    # below the cut-off b < s^2 / sqrt(gamma), b^2 = rho A L^4 omega^2 / (E I)
    b = ref * math.sqrt(rho * A * TBT_L**4 / (E * I))
    below = b < slenderness**2 / math.sqrt(TBT_GAMMA)
    assert below.sum() >= 2
    modes = model.modes(0.0, model.x0)
    got = np.sort(modes.omega)  # Iy = Iz: every frequency twice (v and w)
    expect = np.repeat(ref, 2)
    err = np.abs(got / expect - 1.0)[np.repeat(below, 2)]
    assert err.max() < 1e-3, f"L/r = {slenderness}: {got} vs {expect} (rel {err})"
    # and shear and rotary inertia matter: Euler–Bernoulli would be off by far more than the tolerance
    eb = np.array(BETA_L) ** 2 * math.sqrt(E * I / (rho * A * TBT_L**4))
    assert np.abs(ref / eb - 1.0).max() > 0.05


# --------------------------------------------------------------------------
# 4. Energy conservation
# --------------------------------------------------------------------------


def _check_conservation(model, seed, t_end):
    rng = np.random.default_rng(seed)
    x0 = perturbed_start(model, rng)
    sol, TV = energy_run(model, x0, t_end)
    E = TV.sum(axis=1)
    drift = np.abs(E - E[0]).max() / TV[:, 0].max()
    ie = model.q_names.index("arm.eta")
    assert np.all(np.abs(sol.y[ie]) < 0.6), "the slide ran out of the beam"
    # the run exchanges energy: kinetic energy changes, the beam deflects and slides
    assert np.ptp(TV[:, 0]) > 1e-2 * TV[:, 0].max()
    Vel = [elastic_energy(model, t, x) for t, x in zip(sol.t[::20], sol.y.T[::20])]
    assert np.ptp(Vel) > 1e-3 * TV[:, 0].max()
    assert np.ptp(sol.y[ie]) > 0.02
    idx = modal_indices(model)
    assert np.abs(sol.y[idx]).max() > 1e-3
    return drift, sol, TV


@pytest.mark.parametrize("stiffening", ["consistent", "second-order", "exact-map", False],
                         ids=["consistent", "second-order", "exact-map", "no-stiffening"])
def test_energy_is_conserved_free_rp_flexible_link(build_model, stiffening):
    """Every stiffening form conserves the energy its equations come from (second-order: the truncated
    ``T' + V'``), to 1e-8 of the kinetic energy."""
    spec = rp_spec(bool(stiffening))
    if stiffening:
        spec.links[0].stiffening = stiffening
        spec.name += "_" + stiffening.replace("-", "_")
    model = build_model(spec)
    drift, _, _ = _check_conservation(model, 5, 1.0)
    assert drift < 1e-8, f"relative energy drift {drift:.3e} over 1 s"


def test_energy_is_conserved_timoshenko_link_with_stiffening_carrying_a_rigid_link(build_model):
    d = rp_spec(True, second=True).to_dict()
    d["name"] = "flex_rp_hand_tbt"
    arm = d["link"][0]
    arm["beam"] = "timoshenko"
    model = build_model(appell.Spec.from_dict(d))
    drift, sol, _ = _check_conservation(model, 7, 0.4)
    assert np.ptp(sol.y[model.q_names.index("hand.q")]) > 0.1
    assert drift < 1e-8, f"relative energy drift {drift:.3e} over 0.4 s"


def test_energy_is_conserved_timoshenko_link_on_a_sliding_beam_with_a_flexible_tail(build_model):
    """The free two-link flexible chain of ``test_positive_definite`` (an Euler–Bernoulli beam sliding
    through its free RP joint with a flexible tail, a Timoshenko link on its tip, gravity), started
    with both beams deflected by several per cent: ``T + V`` conserved to 1e-8 of ``T``."""
    from test_positive_definite import free_chain_spec

    model = build_model(free_chain_spec())
    n = len(model.q_names)
    x0 = np.zeros(2 * n)
    rng = np.random.default_rng(11)
    for k, name in enumerate(model.q_names):
        kind = name.rsplit(".", 1)[1]
        if kind == "q":
            x0[k], x0[n + k] = rng.uniform(-1.0, 1.0), rng.normal() * 2.0
        elif kind == "eta":
            x0[n + k] = 0.3
        else:
            j = int(kind.lstrip("tail_vw"))
            x0[k], x0[n + k] = rng.normal() * 0.01 / j**2, rng.normal() * 0.05 / j**2
    sol, TV = energy_run(model, x0, 0.3)
    points = [model.points(t, x) for t, x in zip(sol.t[::40], sol.y.T[::40])]
    assert max(abs(pt["boom.tip_v"]) for pt in points) / 0.5 > 0.01  # the beams do deflect
    assert max(abs(pt["forearm.tip_w"]) + abs(pt["forearm.tip_v"]) for pt in points) / 0.4 > 0.005
    E = TV.sum(axis=1)
    drift = np.abs(E - E[0]).max() / TV[:, 0].max()
    assert drift < 1e-8, f"relative energy drift {drift:.3e} over 0.3 s"


def test_energy_is_conserved_flexible_link_carrying_a_rigid_link(build_model):
    model = build_model(rp_spec(True, second=True))
    drift, sol, _ = _check_conservation(model, 6, 0.6)
    ih = model.q_names.index("hand.q")
    assert np.ptp(sol.y[ih]) > 0.3
    assert drift < 1e-8, f"relative energy drift {drift:.3e} over 0.6 s"


# --------------------------------------------------------------------------
# 5. Power balance with Kelvin–Voigt and air damping
# --------------------------------------------------------------------------


def _power_balance(model, p_damped, x0, t_end):
    """``E(t) - E(0)`` and the work ``W(t) = int Q_d . qd dt`` of the damping forces, with
    ``Q_d(x) = forcing(x, damped) - forcing(x, undamped)`` integrated alongside the motion."""
    n = len(model.q_names)
    pd, pu = model.params(p_damped), model.params({k: 0.0 for k in p_damped})

    def f(t, y):
        x = y[:-1]
        Qd = model.forcing(t, x, pd) - model.forcing(t, x, pu)
        return np.append(model.rhs(t, x, pd), Qd @ x[n:])

    t = np.linspace(0.0, t_end, 301)
    sol = solve_ivp(f, (0.0, t_end), np.append(x0, 0.0), method="DOP853", rtol=1e-11, atol=1e-12, t_eval=t)
    assert sol.success, sol.message
    TV = np.array([model.energy(tt, x, pd) for tt, x in zip(sol.t, sol.y[:-1].T)])
    E = TV.sum(axis=1)
    return E - E[0], sol.y[-1], TV


@pytest.mark.parametrize("case", ["kelvin-voigt", "air", "both"])
def test_power_balance_with_damping(build_model, case):
    model = build_model(rp_spec(True))
    rng = np.random.default_rng(21)
    x0 = perturbed_start(model, rng, modal=3e-3, modal_rate=0.1)
    p = {"arm.kelvin_voigt": 4e-3 if case != "air" else 0.0, "arm.air": {"air": 1.0, "both": 0.3}.get(case, 0.0)}
    dE, W, TV = _power_balance(model, p, x0, 0.5)
    dissipated = -W[-1]
    assert dissipated > 0.0 and np.all(np.diff(W) <= 1e-15 * dissipated), "damping must only dissipate"
    # a meaningful fraction of the energy the damping can reach (kinetic + elastic)
    reachable = TV[0, 0] + elastic_energy(model, 0.0, x0, p)
    assert dissipated > 0.02 * reachable, (dissipated, reachable)
    err = np.abs(dE - W).max() / dissipated
    assert err < 1e-6, f"{case}: |E(t) - E(0) - W(t)| / W = {err:.3e} (dissipated {dissipated:.4e} J)"


# --------------------------------------------------------------------------
# 6. Mass matrix and compiled code
# --------------------------------------------------------------------------


@pytest.mark.parametrize("stiffening, modal", [("second-order", 0.002), ("exact-map", 0.02)])
@pytest.mark.parametrize("which", ["rp", "rp+hand"])
def test_mass_matrix_symmetric_positive_definite(build_model, which, stiffening, modal):
    """Symmetric, positive definite and ``T = qd M qd / 2``. The exact map's mass matrix is a Gram matrix
    at every deformation (tip deflections here up to the section's length); the second-order one is
    the Gram matrix of the linear fields plus the foreshortening's second-order terms, asked here for
    tip deflections up to 10 % of the section (it is indefinite from about 25 %: README, Geometric
    stiffening)."""
    spec = rp_spec(True, second=(which == "rp+hand"))
    for link in spec.links[:1]:
        link.stiffening = stiffening
    spec.name += "_" + stiffening.replace("-", "_")
    model = build_model(spec)
    rng = np.random.default_rng(31)
    worst, largest = 0.0, 0.0
    for _ in range(30):
        x = random_flexible_state(rng, model, modal=modal)
        points, l = model.points(0.0, x), 0.7 + x[model.q_names.index("arm.eta")]
        largest = max(largest, abs(points["arm.tip_v"]) / l, abs(points["arm.tip_w"]) / l)
        M = model.mass_matrix(0.0, x)
        worst = max(worst, np.abs(M - M.T).max() / np.abs(M).max())
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        assert lam.min() > 1e-9 * lam.max(), lam
        # T = 1/2 qd M qd
        T, _ = model.energy(0.0, x)
        assert rel_err(T, 0.5 * x[len(M):] @ M @ x[len(M):]) < 1e-11
    assert worst < 1e-13
    assert largest > (0.05 if stiffening == "second-order" else 0.5)  # the states do deform the beam


def _compare_lambdified(model, spec, states, times, p):
    from appell.codegen import derive

    fns = derive(spec).lambdify()
    pv = model.params(p)
    n = len(model.q_names)
    worst = {}
    for t, x in zip(times, states):
        q, qd = x[:n], x[n:]
        pr = model.prescribed(t)
        qdd = np.random.default_rng(int(1e3 * t)).normal(size=n)
        u = np.zeros(n)
        pairs = {
            "mass_matrix": (model.mass_matrix(t, x, pv), np.array(fns["mass_matrix"](q, pr, pv), float)),
            "forcing": (model.forcing(t, x, pv, u), np.array(fns["forcing"](q, qd, pr, pv, u), float).ravel()),
            "inverse_dynamics": (model.inverse_dynamics(t, q, qd, qdd, pv),
                                 np.array(fns["inverse_dynamics"](q, qd, qdd, pr, pv), float).ravel()),
            "energy": (np.array(model.energy(t, x, pv)), np.array(fns["energy"](q, qd, pr, pv), float).ravel()),
        }
        pts = model.points(t, x, pv)
        flat = np.concatenate([np.atleast_1d(pts[k]) for k in model.point_names + model.deflection_names])
        pairs["points"] = (flat, np.array(fns["points"](q, pr, pv), float).ravel())
        for name, (a, b) in pairs.items():
            a = np.asarray(a).reshape(b.shape)
            worst[name] = max(worst.get(name, 0.0), rel_err(a, b))
    return worst


@pytest.mark.slow
def test_compiled_equals_lambdified_free_rp(build_model):
    spec = rp_spec(True)
    model = build_model(spec)
    rng = np.random.default_rng(41)
    states = [random_flexible_state(rng, model) for _ in range(4)]
    worst = _compare_lambdified(model, spec, states, [0.0] * 4, {"arm.kelvin_voigt": 2e-3, "arm.air": 0.2})
    assert max(worst.values()) < 1e-10, worst


@pytest.mark.slow
def test_compiled_equals_lambdified_prescribed_coordinates(build_model):
    spec = spin_spec(3.0, True,
                     slide={"mode": "prescribed", "profile": "sine", "amplitude": 0.1, "frequency": 1.3, "phase": 0.2},
                     rotate={"mode": "prescribed", "profile": "cycloidal", "start": 0.1, "travel": 2.0, "duration": 1.0})
    model = build_model(spec)
    rng = np.random.default_rng(42)
    n = len(model.q_names)
    states = [np.concatenate([rng.normal(size=n) * 0.02, rng.normal(size=n)]) for _ in range(4)]
    times = [0.13, 0.37, 0.61, 0.9]
    p = {"gravity_x": 1.0, "gravity_y": -2.0, "gravity_z": -9.0, "arm.kelvin_voigt": 2e-3, "arm.air": 0.2}
    worst = _compare_lambdified(model, spec, states, times, p)
    assert max(worst.values()) < 1e-10, worst
    # both coordinates are prescribed: inverse dynamics returns their efforts after the modal ones
    assert set(model.prescribed_names) == {"arm.q", "arm.eta"} and len(model.effort_names) == n + 2


@pytest.mark.parametrize("stiffening", [True, False])
def test_mass_matrix_spd_with_prescribed_sliding(build_model, stiffening):
    spec = spin_spec(3.0, stiffening,
                     slide={"mode": "prescribed", "profile": "sine", "amplitude": 0.3, "frequency": 1.0})
    model = build_model(spec)
    rng = np.random.default_rng(43)
    n = len(model.q_names)
    for k in range(30):
        t = rng.uniform(0.0, 2.0)
        x = np.concatenate([rng.normal(size=n) * 0.02, rng.normal(size=n)])
        M = model.mass_matrix(t, x)
        assert np.abs(M - M.T).max() < 1e-13 * np.abs(M).max()
        assert np.linalg.eigvalsh(M).min() > 0.0


# --------------------------------------------------------------------------
# 7. Spinning beam: bounded with stiffening, divergent without
# --------------------------------------------------------------------------


def _first_bending():
    """In-plane first frequency of the spinning link at rest (tip-mass equation)."""
    rhoA = ALU["density"] * STRIP["area"]
    b = tip_mass_beta(SPIN_PAYLOAD / (rhoA * SPIN_L))
    return b**2 * math.sqrt(ALU["youngs_modulus"] * STRIP["Iz"] / (rhoA * SPIN_L**4))


@pytest.mark.parametrize("stiffening", [True, False], ids=["stiffening", "no-stiffening"])
def test_spinning_beam_above_first_frequency(build_model, stiffening):
    w1 = _first_bending()
    Omega = 2.0 * w1
    model = build_model(spin_spec(Omega, stiffening), jacobian=True)
    n = len(model.q_names)
    x0 = np.zeros(2 * n)
    x0[model.q_names.index("arm.v1")] = 1e-3
    x0[model.q_names.index("arm.w1")] = 1e-3
    p = model.params(None)
    limit = 0.05 * SPIN_L

    def escape(t, x, p):
        return abs(model.points(t, x, p)["arm.tip_v"]) - 2.0 * limit

    escape.terminal = True
    t_end = 3.0  # about 20 periods of the stiffened first mode
    sol = solve_ivp(model.rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-8, atol=1e-11, args=(p,),
                    events=escape, t_eval=np.linspace(0.0, t_end, 3001))
    assert sol.success, sol.message
    tip_v = np.array([model.points(t, x, p)["arm.tip_v"] for t, x in zip(sol.t, sol.y.T)])
    tip_w = np.array([model.points(t, x, p)["arm.tip_w"] for t, x in zip(sol.t, sol.y.T)])
    assert np.abs(tip_w).max() < limit  # out of plane: stable either way
    # the prescribed motion really spins at Omega
    pr = model.prescribed(1.0)
    assert abs(pr[model.prescribed_names.index("arm.q") + len(model.prescribed_names)] - Omega) < 1e-9 * Omega
    # the linearised in-plane stiffness at the spinning state: positive only with stiffening
    modes = model.modes(1.0, x0 * 0.0)
    w2 = np.sort(scipy.linalg.eigvals(modes.K, modes.M).real)
    if stiffening:
        assert sol.t[-1] == t_end
        assert np.abs(tip_v).max() < limit, f"bounded spin: tip_v reached {np.abs(tip_v).max():.3e}"
        assert w2[0] > 0.0
    else:
        assert np.abs(tip_v).max() > limit, f"without stiffening tip_v stayed at {np.abs(tip_v).max():.3e}"
        assert sol.t[-1] < t_end
        assert w2[0] < 0.0


# --------------------------------------------------------------------------
# 8. Stiffening against the centrifugal axial force (seed 000's linearisation)
# --------------------------------------------------------------------------


def _spinning_beam_matrices(l, rhoA, E, Iz, Iy, Mp, n):
    """``(K_el_v, K_el_w, K_geo, M_vv, phi(1))`` from the exact EB eigenfunctions of ``x / l``;
    ``K_geo`` per ``Omega^2``."""
    beta = eb_beta(n)
    xi, w = gauss(200)
    phi = np.array([eb_mode(b, xi) for b in beta])
    d1 = np.array([eb_mode(b, xi, 1) for b in beta]) / l  # d/dx
    d2 = np.array([eb_mode(b, xi, 2) for b in beta]) / l**2
    tip = np.array([eb_mode(b, 1.0) for b in beta])
    x = l * xi
    P = rhoA * (l**2 - x**2) / 2.0 + Mp * l  # centrifugal axial force per Omega^2
    K_geo = (d1 * P * w * l) @ d1.T  # int_0^l P phi_j' phi_k' dx
    M_vv = rhoA * l * (phi * w) @ phi.T + Mp * np.outer(tip, tip)
    K_el_v = E * Iz * l * (d2 * w) @ d2.T
    K_el_w = E * Iy * l * (d2 * w) @ d2.T
    return K_el_v, K_el_w, K_geo, M_vv, tip


@pytest.mark.parametrize("ratio", [0.7, 2.5])
def test_stiffening_equals_centrifugal_axial_force(build_model, ratio):
    """K = -df/dq of the spinning beam at a = 0: ``K_vv = K_el + Omega^2 (K_geo - M_vv)``,
    ``K_ww = K_el + Omega^2 K_geo``; errors measured against each mode's elastic stiffness. The reference
    matrices are the clamped–free eigenfunctions' (closed form), so the model takes that basis."""
    Omega = ratio * _first_bending()
    model = build_model(spin_spec(Omega, True, basis="clamped-free"), jacobian=True)
    n = len(model.q_names)
    rhoA = ALU["density"] * STRIP["area"]
    x0 = np.zeros(2 * n)
    t = 0.7
    modes = model.modes(t, x0)
    iv = [model.q_names.index(f"arm.v{j}") for j in (1, 2, 3)]
    iw = [model.q_names.index(f"arm.w{j}") for j in (1, 2, 3)]
    Kel_v, Kel_w, Kgeo, Mvv, tip = _spinning_beam_matrices(SPIN_L, rhoA, ALU["youngs_modulus"], STRIP["Iz"],
                                                           STRIP["Iy"], SPIN_PAYLOAD, 3)
    # the modes' signs, from the tip deflection of each modal coordinate alone
    sv, sw = [], []
    for j in range(3):
        for idx, signs, key in ((iv, sv, "arm.tip_v"), (iw, sw, "arm.tip_w")):
            x = x0.copy()
            x[idx[j]] = 1e-6
            signs.append(np.sign(model.points(t, x)[key] / 1e-6 * tip[j]))
    Dv, Dw = np.diag(sv), np.diag(sw)
    K, M = modes.K, modes.M
    ref_v = Dv @ (Kel_v + Omega**2 * (Kgeo - Mvv)) @ Dv
    ref_w = Dw @ (Kel_w + Omega**2 * Kgeo) @ Dw
    Sv, Sw = np.diag(np.diag(Kel_v) ** -0.5), np.diag(np.diag(Kel_w) ** -0.5)
    err_v = np.abs(Sv @ (K[np.ix_(iv, iv)] - ref_v) @ Sv).max()
    err_w = np.abs(Sw @ (K[np.ix_(iw, iw)] - ref_w) @ Sw).max()
    assert rel_err(M[np.ix_(iv, iv)], Dv @ Mvv @ Dv) < 1e-9
    assert err_v < 1e-6, f"in-plane K at Omega = {Omega:.4f}: {err_v:.2e}\n{K[np.ix_(iv, iv)]}\n{ref_v}"
    assert err_w < 1e-6, f"out-of-plane K at Omega = {Omega:.4f}: {err_w:.2e}\n{K[np.ix_(iw, iw)]}\n{ref_w}"
    assert np.abs(Sv @ K[np.ix_(iv, iw)] @ Sw).max() < 1e-8  # the planes do not couple at a = 0
    # the centrifugal terms are a sizeable part of K, and the in-plane softening is present
    assert np.abs(Sv @ (Omega**2 * (Kgeo - Mvv)) @ Sv).max() > 0.05
    assert np.abs(Sv @ (Omega**2 * Mvv) @ Sv).max() > 0.1
