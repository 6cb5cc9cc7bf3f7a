"""Identify a flexible arm from its measured tip: Young's modulus, Kelvin-Voigt damping, payload and
Coulomb friction of the rotating, extending boom (``rotating_extending_link.toml`` with friction at
its joint) from a noisy synthetic tip path, by least squares on the forward-sensitivity Jacobian.

    python examples/identify_boom.py

The measured path is the model's own at the spec's values plus 20 um of noise on x, y and z; the
fit starts 15-100 % off and reports each estimate with its standard error and 95 % interval.
(The issue's example names the Korayem arm; this smaller flexible model iterates in seconds.)
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

import appell
from appell.design import fit

HERE = Path(__file__).resolve().parent
NAMES = ["boom.youngs_modulus", "boom.kelvin_voigt", "boom.payload_mass", "boom.q_coulomb"]
OUTPUTS = ["boom.tip.x", "boom.tip.y", "boom.tip.z"]
START = {"boom.youngs_modulus": 6.0e10, "boom.kelvin_voigt": 2e-4, "boom.payload_mass": 0.25, "boom.q_coulomb": 0.03}


def boom_spec():
    text = (HERE / "rotating_extending_link.toml").read_text()
    text = text.replace('name = "rotating_extending_link"', 'name = "fit_boom"', 1)
    text += 'friction = { revolute = { coulomb = 0.05, viscous = 0.02, regularization = 0.01 } }\n'
    return appell.Spec.from_dict(tomllib.loads(text))


def identify(sigma=2e-5, t_end=1.5, samples=151, seed=2026):
    """``(model, truth, FitResult)`` of the example."""
    model = appell.build(boom_spec(), parameters=NAMES)
    t = np.linspace(0.0, t_end, samples)
    tip = appell.simulate(model, (0.0, t_end), t_eval=t, rtol=1e-10, atol=1e-13).points()["boom.tip"]
    rng = np.random.default_rng(seed)
    data = {"t": t, **{o: tip[:, k] + sigma * rng.standard_normal(samples) for k, o in enumerate(OUTPUTS)}}
    truth = {n: float(model.params()[model.param_names.index(n)]) for n in NAMES}
    return model, truth, fit(model, data, START, outputs=OUTPUTS, weights=1 / sigma)


if __name__ == "__main__":
    model, truth, result = identify()
    print(result.summary())
    for n in NAMES:
        print(f"{n:<24} truth {truth[n]:.6g}: estimate {(result.estimates[n] - truth[n]) / result.stderr[n]:+.2f} sigma off")
