"""Identify the Korayem arm from its measured tip
===============================================

Young's modulus, Kelvin-Voigt damping and payload of the forearm and the Coulomb friction of its
slide, for the spatial two-link arm of Korayem & Dehkordi (2017) (``korayem2017_two_link.toml``:
Timoshenko links, flexible transmissions with backlash, Stribeck friction, gravity), from a noisy
synthetic tip path, by least squares on the forward-sensitivity Jacobian
(:func:`appell.design.fit`).

The arm is driven open loop (the sensitivities are those of open-loop runs): a sine torque on each
revolute motor (the elevation's about the spec's gravity feed-forward) and a sine force on the slide,
for 1.5 s, integrated by ``radau5``. The measured path is the model's own at the spec's values plus
20 um of noise on x, y and z (151 samples); the fit starts 10-30 % off (the first bending modes move
with sqrt(E), and a start far off in E turns their phase by many cycles over the run, which Gauss-Newton
resolves only in many iterations) and stops when an iteration lowers the cost by less than 1e-6 of it;
it reports each estimate with its standard error and 95 % interval.

    python examples/identify_korayem.py
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

import appell
from appell.design import fit

HERE = Path(__file__).resolve().parent
NAMES = ["forearm.youngs_modulus", "forearm.kelvin_voigt", "forearm.payload_mass", "forearm.eta_coulomb"]
OUTPUTS = ["forearm.tip.x", "forearm.tip.y", "forearm.tip.z"]
START = {"forearm.youngs_modulus": 6.3e10, "forearm.kelvin_voigt": 1.3e-4, "forearm.payload_mass": 0.45,
         "forearm.eta_coulomb": 4.5}
SIGMA, T_END, SAMPLES = 2e-5, 1.5, 151
RUN = dict(method="radau5", rtol=1e-8, atol=1e-10)


def korayem_open_loop():
    """The Korayem arm without its controllers, driven by sine torques and a sine slide force."""
    d = tomllib.loads((HERE / "korayem2017_two_link.toml").read_text())
    d["name"] = "korayem_open"
    d.pop("controller")
    upper, forearm = d["link"]
    upper["revolute"]["torque"] = {"profile": "sine", "amplitude": 3.0, "frequency": 1.0}
    forearm["revolute"]["torque"] = {"profile": "sine", "amplitude": 2.0, "frequency": 1.5, "offset": 2.688}
    forearm["prismatic"]["force"] = {"profile": "sine", "amplitude": 15.0, "frequency": 1.0}
    return appell.Spec.from_dict(d)


def measurement(model, sigma=SIGMA, seed=2026):
    """``(data, truth)``: the tip path at the spec's values with noise ``sigma`` (m), and the truth."""
    t = np.linspace(0.0, T_END, SAMPLES)
    tip = appell.simulate(model, (0.0, T_END), t_eval=t, method="radau5", rtol=1e-10, atol=1e-12).points()["forearm.tip"]
    rng = np.random.default_rng(seed)
    data = {"t": t, **{o: tip[:, k] + sigma * rng.standard_normal(SAMPLES) for k, o in enumerate(OUTPUTS)}}
    truth = {n: float(model.params()[model.param_names.index(n)]) for n in NAMES}
    return data, truth


def identify(jac="sensitivities", model=None, data=None):
    """``(model, truth, FitResult)`` of the example; ``jac="2-point"`` fits with finite differences."""
    model = model or appell.build(korayem_open_loop(), parameters=NAMES)
    if data is None:
        data, truth = measurement(model)
    else:
        truth = {n: float(model.params()[model.param_names.index(n)]) for n in NAMES}
    return model, truth, fit(model, data, START, outputs=OUTPUTS, weights=1 / SIGMA, jac=jac, ftol=1e-6, **RUN)


if __name__ == "__main__":
    model, truth, result = identify()
    print(result.summary())
    print(f"{result.runs} runs, {result.seconds:.1f} s")
    for n in NAMES:
        print(f"{n:<26} truth {truth[n]:.6g}: estimate {(result.estimates[n] - truth[n]) / result.stderr[n]:+.2f} sigma off")
