"""appell: equations of motion of flexible manipulators, derived symbolically, run compiled.

    import appell
    spec = appell.Spec.from_toml("examples/two_link_rp.toml")
    model = appell.build(spec)            # derives, emits C, compiles once; cached
    result = appell.simulate(model, (0.0, 2.0))

Loading and running a model that is already built does not import sympy.
"""

__version__ = "0.1.0"

from .errors import AppellError, BuildError, IntegrationError, NameNotFound, SpecError  # noqa: E402
from .limits import MotionLimitError  # noqa: E402
from .models import Model, build  # noqa: E402
from .profiles import Constant, Cycloidal, FromCallable, Quintic, Sine, Table  # noqa: E402
from .results import Result  # noqa: E402
from .simulate import simulate  # noqa: E402
from .sweep import grid, sweep  # noqa: E402
from .spec import (  # noqa: E402
    Backlash, Body, Controller, Coordinate, Friction, Link, Material, Offset, Payload, Section, Spec, TipLoad,
    Transmission,
)

__all__ = [
    "AppellError", "BuildError", "SpecError", "IntegrationError", "NameNotFound", "MotionLimitError", "Model", "build", "simulate", "Result",
    "sweep", "grid", "export", "fmu", "design", "fit",
    "Spec", "Link", "Coordinate", "Offset", "Body", "Material", "Section", "Payload",
    "Transmission", "Backlash", "Friction", "Controller", "TipLoad",
    "Constant", "Cycloidal", "Quintic", "Sine", "Table", "FromCallable",
]


def __getattr__(name):
    """``appell.export``, ``appell.fmu`` and ``appell.design`` load on first use (an FMU's XML tooling and
    scipy's optimisers cost an import); ``appell.fit`` is :func:`appell.design.fit`."""
    if name in ("export", "fmu", "design"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    if name == "fit":
        from .design import fit

        return fit
    raise AttributeError(f"module 'appell' has no attribute {name!r}")
