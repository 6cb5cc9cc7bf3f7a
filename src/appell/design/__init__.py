"""Design tools: from simulation to decisions.

The tools here use a built model and :func:`appell.simulate`, and nothing in the
rest of appell imports them (the arrows go one way):

- :mod:`appell.design.fit` -- identification of runtime parameters (and the initial
  state) from measured time series by least squares with the forward-sensitivity
  Jacobian (``simulate(..., sensitivities=[...])``), with covariance and confidence
  intervals;
- :mod:`appell.design.casadi_bridge` -- ``model.to_casadi()``: the compiled rhs and its
  analytic Jacobians as a :class:`casadi.Function`, for optimal control with IPOPT
  (needs the ``casadi`` extra).

The derivatives they stand on are compiled C: ``build(spec, parameters=[...])``
emits ``d x_dot / d p`` by forward differentiation through the same recursion as
the equations (:mod:`appell.codegen.derivatives`), and the C integrators step the
variational equations with the state.
"""

from .casadi_bridge import to_casadi
from .fit import FitResult, fit, read_data

__all__ = ["FitResult", "fit", "read_data", "to_casadi"]
