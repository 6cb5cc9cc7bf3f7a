"""appell.codegen: symbolic derivation (sympy) and C emission.

Everything that needs sympy lives in this package; the runtime in ``appell``
never imports it for a model that is already built.
"""

from .eom import EquationsOfMotion


def derive(spec, formulation: str = "gibbs-appell") -> EquationsOfMotion:
    """The equations of motion of ``spec`` by the named formulation."""
    from .generate import derive as _derive

    return _derive(spec, formulation)


__all__ = ["EquationsOfMotion", "derive"]
