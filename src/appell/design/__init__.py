"""Design tools: from simulation to decisions.

The tools here use a built model and :func:`appell.simulate`, and nothing in the
rest of appell imports them (the arrows go one way):

- :mod:`appell.design.fit` -- identification of runtime parameters (and the initial
  state) from measured time series by least squares with the forward-sensitivity
  Jacobian (``simulate(..., sensitivities=[...])``), with covariance and confidence
  intervals;
- :mod:`appell.design.casadi_bridge` -- ``model.to_casadi()``: the compiled rhs and its
  analytic Jacobians as a :class:`casadi.Function`, for optimal control with IPOPT
  (needs the ``casadi`` extra); :mod:`appell.design.casadi_external` -- the same through CasADi's
  external-function C interface (a generated C wrapper around the model's library, no Python per call);
- :mod:`appell.design.shooting` -- direct multiple shooting with appell's own C integrator: one
  interval as a :class:`casadi.Function` ``F(x0, u) -> x1`` (``F(x0, u, p)`` with runtime parameters
  as decision variables) whose Jacobian is the run's forward sensitivities, and :func:`piecewise_constant` to replay the optimal held inputs in
  :func:`appell.simulate`.

The derivatives they stand on are compiled C: ``build(spec, parameters=[...])``
emits ``d x_dot / d p`` by forward differentiation through the same recursion as
the equations (:mod:`appell.codegen.derivatives`), and the C integrators step the
variational equations with the state.
"""

from .casadi_bridge import to_casadi
from .casadi_external import to_casadi_external
from .fit import FitResult, fit, read_data
from .shooting import piecewise_constant, shooting_step

__all__ = ["FitResult", "fit", "piecewise_constant", "read_data", "shooting_step", "to_casadi",
           "to_casadi_external"]
