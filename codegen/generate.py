"""Spec -> equations of motion -> C sources and header."""

from __future__ import annotations

import time

import importlib

from .emit import emit
from .joints import add_joint_models

# formulation name -> module of appell.codegen with derive(spec) -> EquationsOfMotion
_FORMULATIONS = {
    "gibbs-appell": "gibbs_appell",
    "newton-euler": "newton_euler",
    "gibbs-appell-4x4": "gibbs_appell_4x4",
    "gibbs-appell-on": "gibbs_appell_on",
}


def derive(spec, formulation: str = "gibbs-appell"):
    """The mechanism's equations by ``formulation``, then the joint models (the same for all)."""
    if formulation not in _FORMULATIONS:
        from appell.errors import AppellError

        raise AppellError(f"formulation {formulation!r} is not available; choose one of {sorted(_FORMULATIONS)}")
    module = importlib.import_module(f".{_FORMULATIONS[formulation]}", __package__)
    return add_joint_models(module.derive(spec.validate()), spec)


def generate(spec, formulation, module_name, model_id, progress=None, count_parts=False, jacobian=False,
             parameters=None, part_prefix=None):
    """``(files, info)``: the sources of ``module_name`` and the timings and op counts; ``jacobian``
    adds the analytic derivatives, ``parameters`` (runtime parameter names) the derivatives along them;
    ``part_prefix`` names the part functions (:func:`~appell.codegen.emit.emit`)."""
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    say(f"deriving {spec.name} ({formulation}, {len(spec.links)} links) ...")
    eom = derive(spec, formulation)
    eom.notes["model_id"] = model_id
    t1 = time.perf_counter()
    say(f"derived in {t1 - t0:.2f} s ({len(eom.defs)} intermediates); emitting C"
        + (" with the Jacobian ..." if jacobian else " ..."))
    unknown = [n for n in parameters or () if n not in eom.param_names]
    if unknown:
        from appell.errors import NameNotFound

        raise NameNotFound(f"parameters: {unknown} are not runtime parameters of {spec.name!r} (its shape "
                           f"integrals are {[n for n in eom.param_names if '[' in n][:4]} ...)")
    files, info = emit(eom, module_name, count_parts, jacobian=jacobian, parameters=parameters,
                       part_prefix=part_prefix)
    t2 = time.perf_counter()
    say(f"emitted in {t2 - t1:.2f} s ({info['units']} C files, rhs {sum(info['ops']['rhs'].values())} ops)")
    info.update(derive_seconds=t1 - t0, emit_seconds=t2 - t1, eom=eom)
    return files, info
