"""Seed 000 (Yüksel & Gürgöze 1997) §4 "Numerical results": its statements about Figs. 2–7,
checked on our simulations of ``examples/yuksel1997_fig2.toml`` … ``fig7.toml``.

All six figures are parameter sets of one compiled topology (``yuksel1997``); each is
simulated once per module over the paper's window ``0 <= t <= 0.5 s`` (T = 0.5 s). The
paper's horizontal tip deflection ``xA`` is our local ``v`` (``arm.tip_v``), its vertical
``zA`` our ``w`` (``arm.tip_w``); ``arm.tail_tip_*`` are the tail section's.

Statements and how they are measured:

(a) Fig. 2: "the vibrations along zA have higher frequencies than the vibrations along
    xA" (Iz < Iy). Linearised modes (``model.modes``) at the simulated states at t = 0
    and 0.5, each mode assigned to front/tail v/w by its kinetic-energy share; and the
    dominant frequency of the *vibration part* of each tip signal (below).
(b) Fig. 3 vs 2: the larger end mass (0.30 vs 0.15 kg) causes larger tip deflections.
(c) Fig. 4 (retraction): the front deflections decrease and the tail's increase as the
    beam slides; Fig. 2 (extension): the front's increase and the tail's decrease. The
    envelope is the RMS over the first vs the last quarter of the motion.
(d) Fig. 5 vs 2 (rz_t = 2 m vs 0.5 m): the faster vertical translation changes the
    deflections in zA but not in xA.
(e) Fig. 6 vs 2 (gamma_t = 2 pi vs pi): the faster rotation gives larger deflections in
    xA and only slightly different ones in zA.
(f) Fig. 7 (square section, Iy = Iz): both directions behave alike: the linearised v
    and w frequencies coincide, and so do the dominant vibration frequencies, unlike
    Fig. 2.
Plus §4's convergence remark: with 2 and 3 modes per direction the Fig. 2 tip
deflections differ little (here: by under 5 % of their peak); the 3-mode model is a
second topology, built from the Fig. 2 spec.

Vibration part and dominant frequency. The prescribed motion forces a slow deflection
(and gravity a sag in w) on which the vibrations ride. The quasi-static deflection at
time t is the linear solution ``K q = f`` of the modal coordinates at zero deflection
and zero modal rates (``K`` from ``model.modes``, ``f`` the forcing with the prescribed
motion at t); the vibration part is the simulated deflection minus that one. Its
dominant frequency is the RMS ("mean-square", Rice) frequency
``sqrt(int r'^2 dt / int r^2 dt) / 2 pi``, which needs no windowing or threshold and
has no frequency-bin resolution limit on a 0.5 s record; the zero-crossing rate (with a
hysteresis of 10 % of the peak) is printed alongside and checked where the section
vibrates through many cycles. The samples are 4 times denser than the examples' 501 so
that the tail's w vibration (up to ~320 Hz at the end of Fig. 2) is resolved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import appell

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
T_END = 0.5
SAMPLES = 2001
SIMULATE = {"method": "DOP853", "rtol": 1e-8, "atol": 1e-11, "samples": SAMPLES}
DEFLECTIONS = ("arm.tip_v", "arm.tip_w", "arm.tail_tip_v", "arm.tail_tip_w")
# coordinate groups of the arm's modal coordinates (front v, front w, tail v, tail w)
GROUPS = {"front v": "arm.v", "front w": "arm.w", "tail v": "arm.tail_v", "tail w": "arm.tail_w"}


def fig_spec(fig):
    return appell.Spec.from_toml(EXAMPLES / f"yuksel1997_fig{fig}.toml")


@dataclass
class Run:
    """One simulated figure: the model, the result and the tip deflections over ``t``."""

    model: object
    result: object
    t: np.ndarray
    y: dict
    _quasi_static: dict = field(default=None, repr=False)

    def quasi_static(self):
        """The linear quasi-static tip deflections at every sample (see the module doc)."""
        if self._quasi_static is None:
            m = self.model
            n = len(m.q_names)
            x0, u0 = np.zeros(2 * n), np.zeros(n)
            rows = []
            for t in self.t:
                K = m.modes(t, x0).K
                q = np.linalg.solve(K, m.forcing(t, x0, None, u0))
                pts = m.points(t, np.concatenate([q, np.zeros(n)]))
                rows.append([float(pts[name]) for name in DEFLECTIONS])
            rows = np.array(rows)
            self._quasi_static = {name: rows[:, k] for k, name in enumerate(DEFLECTIONS)}
        return self._quasi_static

    def vibration(self, name):
        return self.y[name] - self.quasi_static()[name]

    def state_at(self, t):
        return self.result.x[int(np.argmin(np.abs(self.t - t)))]


def simulate(model):
    result = appell.simulate(model, (0.0, T_END), **SIMULATE)
    pts = result.points()
    return Run(model, result, result.t, {name: np.asarray(pts[name], dtype=float) for name in DEFLECTIONS})


@pytest.fixture(scope="module")
def run(build_model):
    """``run(fig) -> Run``, simulating each figure once per module."""
    cache = {}

    def get(fig):
        if fig not in cache:
            cache[fig] = simulate(build_model(fig_spec(fig)))
        return cache[fig]

    return get


# --------------------------------------------------------------------------
# Measures
# --------------------------------------------------------------------------


def peak(y):
    return float(np.max(np.abs(y)))


def rms(y):
    return float(np.sqrt(np.mean(np.square(y))))


def rms_frequency(t, r):
    """``sqrt(int r'^2 / int r^2) / 2 pi`` (Hz)."""
    rd = np.gradient(r, t)
    return float(math.sqrt(np.trapezoid(rd**2, t) / np.trapezoid(r**2, t)) / (2 * math.pi))


def crossing_rate(t, r, hysteresis=0.1):
    """Zero crossings per second / 2 (Hz), counting a crossing only when the signal passes
    from beyond ``+h`` to beyond ``-h`` or back, ``h = hysteresis * max|r|``."""
    h = hysteresis * peak(r)
    side = np.where(r > h, 1, np.where(r < -h, -1, 0))
    side = side[side != 0]
    return float(np.count_nonzero(side[1:] != side[:-1]) / 2 / (t[-1] - t[0]))


def dominant(run, name):
    r = run.vibration(name)
    return rms_frequency(run.t, r), crossing_rate(run.t, r)


def modal_groups(model, t, x):
    """Linearised frequencies (Hz) of ``model`` at ``(t, x)`` by coordinate group.

    Each mode goes to the group holding its largest share of ``v^T M v``; returns
    ``({group: sorted frequencies}, smallest share of a mode in its group)``.
    """
    modes = model.modes(t, x)
    Mv = modes.M @ modes.vectors
    share = modes.vectors * Mv / np.sum(modes.vectors * Mv, axis=0)
    index = {g: [i for i, q in enumerate(modes.names) if q.rstrip("0123456789") == prefix]
             for g, prefix in GROUPS.items()}
    assert sorted(i for idx in index.values() for i in idx) == list(range(len(modes.names))), modes.names
    out, purity = {g: [] for g in GROUPS}, 1.0
    for k, f in enumerate(modes.frequency):
        s = {g: float(share[idx, k].sum()) for g, idx in index.items()}
        g = max(s, key=s.get)
        out[g].append(float(f))
        purity = min(purity, s[g])
    return {g: sorted(v) for g, v in out.items()}, purity


def block_frequencies(model, t, x, direction):
    """Frequencies (Hz) of the v (``"v"``) or w (``"w"``) coordinates alone, from the
    blocks of ``M`` and ``K``, and the largest v–w coupling entry relative to the block."""
    import scipy.linalg

    modes = model.modes(t, x)
    iv = [i for i, q in enumerate(modes.names) if q.startswith(("arm.v", "arm.tail_v"))]
    iw = [i for i, q in enumerate(modes.names) if q.startswith(("arm.w", "arm.tail_w"))]
    idx = iv if direction == "v" else iw
    M, K = modes.M[np.ix_(idx, idx)], modes.K[np.ix_(idx, idx)]
    coupling = max(np.abs(modes.M[np.ix_(iv, iw)]).max() / np.abs(M).max(),
                   np.abs(modes.K[np.ix_(iv, iw)]).max() / np.abs(K).max())
    w2 = np.sort(scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True))
    return np.sqrt(w2) / (2 * math.pi), coupling


# --------------------------------------------------------------------------
# (a) Fig. 2: frequencies in zA (w) above those in xA (v)
# --------------------------------------------------------------------------


@pytest.mark.parametrize("t", [0.0, 0.5])
def test_fig2_linearised_w_frequencies_above_v(run, t):
    r = run(2)
    groups, purity = modal_groups(r.model, t, r.state_at(t))
    assert purity > 0.9, f"modes are not pure front/tail v/w at t = {t}: smallest share {purity:.3f}"
    expected = math.sqrt(1.406e-7 / 1.563e-8)  # sqrt(Iy / Iz) = 3.0 for equal mass
    for section in ("front", "tail"):
        v, w = groups[f"{section} v"], groups[f"{section} w"]
        assert len(v) == len(w) == 2, groups
        ratios = [b / a for a, b in zip(v, w)]
        msg = (f"Fig. 2, t = {t}, {section}: v modes {np.round(v, 3)} Hz, w modes {np.round(w, 3)} Hz, "
               f"w/v = {np.round(ratios, 4)} (sqrt(Iy/Iz) = {expected:.4f})")
        print(msg)
        assert min(ratios) > 2.5, msg


def test_fig2_vibrations_in_w_faster_than_in_v(run):
    r = run(2)
    for section in ("tip", "tail_tip"):
        (fv, zv), (fw, zw) = dominant(r, f"arm.{section}_v"), dominant(r, f"arm.{section}_w")
        msg = (f"Fig. 2 {section}: vibration RMS frequency v {fv:.2f} Hz, w {fw:.2f} Hz (w/v = {fw / fv:.2f}); "
               f"zero-crossing rate v {zv:.1f} Hz, w {zw:.1f} Hz (w/v = {zw / zv:.2f})")
        print(msg)
        assert fw > 2.0 * fv, msg
        assert zw > 2.0 * zv, msg


# --------------------------------------------------------------------------
# (b) Fig. 3 vs Fig. 2: the heavier end mass deflects more
# --------------------------------------------------------------------------


def test_fig3_heavier_end_mass_deflects_more(run):
    r2, r3 = run(2), run(3)
    for name in ("arm.tip_v", "arm.tip_w"):
        ratio = peak(r3.y[name]) / peak(r2.y[name])
        msg = (f"peak |{name}| Fig. 3 (M = 0.30) {peak(r3.y[name]):.4e} m / Fig. 2 (M = 0.15) "
               f"{peak(r2.y[name]):.4e} m = {ratio:.4f}")
        print(msg)
        assert ratio > 1.1, msg


# --------------------------------------------------------------------------
# (c) Fig. 4 (retraction) and Fig. 2 (extension): front and tail envelopes
# --------------------------------------------------------------------------


def quarter_ratio(run, name):
    first, last = run.t <= 0.25 * T_END, run.t >= 0.75 * T_END
    a, b = rms(run.y[name][first]), rms(run.y[name][last])
    return b / a, a, b


@pytest.mark.parametrize("fig, front, tail", [(4, "fall", "grow"), (2, "grow", "fall")],
                         ids=["fig4-retraction", "fig2-extension"])
def test_deflection_envelope_follows_section_length(run, fig, front, tail):
    r = run(fig)
    eta = r.result["arm.eta"]
    lengths = (0.7 + eta[0], 0.7 + eta[-1])
    for section, trend in (("tip", front), ("tail_tip", tail)):
        for d in ("v", "w"):
            name = f"arm.{section}_{d}"
            ratio, a, b = quarter_ratio(r, name)
            msg = (f"Fig. {fig} (front {lengths[0]:.2f} -> {lengths[1]:.2f} m): RMS {name} last/first quarter "
                   f"= {b:.3e} / {a:.3e} = {ratio:.3f} (expected to {trend})")
            print(msg)
            if trend == "fall":
                assert ratio < 0.5, msg
            else:
                assert ratio > 2.0, msg


# --------------------------------------------------------------------------
# (d) Fig. 5 vs Fig. 2: faster vertical translation changes w, not v
# --------------------------------------------------------------------------


def test_fig5_faster_translation_changes_w_not_v(run):
    r2, r5 = run(2), run(5)
    for section in ("tip", "tail_tip"):
        v, w = f"arm.{section}_v", f"arm.{section}_w"
        dv = peak(r5.y[v] - r2.y[v]) / peak(r2.y[v])
        dw = peak(r5.y[w] - r2.y[w]) / peak(r2.y[w])
        msg = (f"Fig. 5 vs 2, {section}: max|dv| / max|v| = {dv:.3e}, max|dw| / max|w| = {dw:.3f} "
               f"(peak |w| {peak(r5.y[w]):.3e} vs {peak(r2.y[w]):.3e} m)")
        print(msg)
        assert dv < 1e-3, msg
        assert dw > 0.5, msg


# --------------------------------------------------------------------------
# (e) Fig. 6 vs Fig. 2: faster rotation raises v, w only slightly different
# --------------------------------------------------------------------------


def test_fig6_faster_rotation_raises_v(run):
    r2, r6 = run(2), run(6)
    for section in ("tip", "tail_tip"):
        v, w = f"arm.{section}_v", f"arm.{section}_w"
        ratio = peak(r6.y[v]) / peak(r2.y[v])
        dw = peak(r6.y[w] - r2.y[w]) / peak(r2.y[w])
        msg = (f"Fig. 6 vs 2, {section}: peak |v| {peak(r6.y[v]):.4e} / {peak(r2.y[v]):.4e} m = {ratio:.4f}; "
               f"max|dw| / max|w| = {dw:.3e}")
        print(msg)
        assert ratio > 1.5, msg
        assert 1e-4 < dw < 0.1, msg


# --------------------------------------------------------------------------
# (f) Fig. 7: the square section behaves alike in both directions
# --------------------------------------------------------------------------


@pytest.mark.parametrize("t", [0.0, 0.5])
def test_fig7_linearised_v_and_w_frequencies_coincide(run, t):
    """At the undeformed beam (the simulated state at t = 0; at t = 0.5 the final joint
    configuration with the modal coordinates set to zero) the v and w frequencies coincide;
    at the deformed simulated state of t = 0.5 they still pair up closely, where Fig. 2's
    differ by the factor sqrt(Iy / Iz) = 3."""
    r7, r2 = run(7), run(2)
    n = len(r7.model.q_names)
    x = np.zeros(2 * n)
    fv, cv = block_frequencies(r7.model, t, x, "v")
    fw, cw = block_frequencies(r7.model, t, x, "w")
    gap = float(np.max(np.abs(fw - fv) / fv))
    f2v, _ = block_frequencies(r2.model, t, x, "v")
    f2w, _ = block_frequencies(r2.model, t, x, "w")
    msg = (f"Fig. 7, t = {t}, undeformed: v {np.round(fv, 5)} Hz, w {np.round(fw, 5)} Hz, "
           f"max relative gap {gap:.2e} (v-w coupling {max(cv, cw):.1e}); "
           f"Fig. 2 w1/v1 = {f2w[0] / f2v[0]:.3f}")
    print(msg)
    assert max(cv, cw) < 1e-12, msg
    assert gap < 1e-6, msg

    # deformed state of the simulation: sorted frequencies come in (v, w) pairs
    f = r7.model.modes(t, r7.state_at(t)).frequency
    pair_gap = float(np.max(np.abs(f[1::2] - f[0::2]) / f[0::2]))
    msg = f"Fig. 7, t = {t}, simulated state: frequencies {np.round(f, 4)} Hz, max pair gap {pair_gap:.2e}"
    print(msg)
    assert pair_gap < 0.01, msg


def test_fig7_vibration_frequencies_alike_in_v_and_w(run):
    r7, r2 = run(7), run(2)
    for section in ("tip", "tail_tip"):
        (fv, zv), (fw, zw) = dominant(r7, f"arm.{section}_v"), dominant(r7, f"arm.{section}_w")
        (f2v, _), (f2w, _) = dominant(r2, f"arm.{section}_v"), dominant(r2, f"arm.{section}_w")
        msg = (f"Fig. 7 {section}: vibration RMS frequency v {fv:.2f} Hz, w {fw:.2f} Hz "
               f"(|w - v| / v = {abs(fw - fv) / fv:.3f}); zero-crossing rate v {zv:.1f}, w {zw:.1f} Hz; "
               f"Fig. 2 RMS frequency w/v = {f2w / f2v:.2f}")
        print(msg)
        assert abs(fw - fv) / fv < 0.10, msg
        if section == "tail_tip":  # many cycles in the window: the crossing count resolves it
            assert abs(zw - zv) / zv < 0.10, msg


# --------------------------------------------------------------------------
# Convergence: 2 vs 3 modes per direction, Fig. 2
# --------------------------------------------------------------------------


def test_fig2_two_and_three_modes_agree(run, build_model):
    spec = fig_spec(2)
    spec.links[1].modes = 3
    spec.name = "yuksel1997_3modes"
    r3 = simulate(build_model(spec))
    assert len(r3.model.q_names) == 12, r3.model.q_names
    r2 = run(2)
    for name in DEFLECTIONS:
        diff = peak(r3.y[name] - r2.y[name]) / peak(r2.y[name])
        msg = f"Fig. 2, {name}: max|3 modes - 2 modes| / max|2 modes| = {diff:.2e} (peak {peak(r2.y[name]):.4e} m)"
        print(msg)
        assert diff < 0.05, msg
