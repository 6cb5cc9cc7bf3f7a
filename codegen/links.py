"""Link models: what a link contributes to the Gibbs function, in its collar frame.

A link sits between its collar frame ``C`` (after the revolute joint) and its
tip frame ``T`` (where the payload sits and the next link hangs). Its other
coordinates, the *internal* ones (the prismatic ``eta`` and, for flexible
beams, the modal coordinates), move its own mass relative to ``C`` and move
``T`` relative to ``C``. A link model states

* the tip frame relative to the collar: rotation ``R``, position ``p``,
  relative angular velocity ``w_rel`` (collar frame), as expressions of the
  internal coordinates;
* its own Gibbs function's gradient for given collar accelerations: the
  inertial wrench about the collar and ``dS/dq_ddot`` of each internal coordinate;
* its Hessian blocks (spatial inertia at the collar, coupling wrenches,
  internal block) for the mass matrix;
* kinetic energy, elastic potential and generalised forces of its own.

:class:`RigidLink` is a rigid body sliding with ``eta``;
:class:`appell.codegen.flexible.FlexibleLink` holds beam sections. The
formulations (:mod:`.gibbs_appell`) only talk to this interface.
"""

from __future__ import annotations

import sympy as sp

from appell.layout import INERTIA_KEYS

from .bodies import LinkGibbs, RigidBody
from .rates import Directional
from .spatial import SpatialInertia, Wrench
from .vectors import E_X, IDENTITY, ZERO, ZERO3, add, cross, scale


class LinkModel:
    """Bookkeeping shared by all link kinds; subclasses fill in the physics."""

    def __init__(self, link, layout, symbols, b, frame):
        self.link, self.layout, self.s, self.b, self.frame = link, layout, symbols, b, frame
        self.name = link.name
        self.p = symbols.p
        self.internal = [c for c in frame.coordinates if c.info.kind != "q"]
        self.payload = _payload(link, layout, symbols, frame.index)
        self.tip_load = _tip_load(link, symbols)
        self._rates = {}  # named intermediates of the internal coordinates -> their time derivatives

    def rate_of(self, sym, rate):
        """Register the time derivative of a named intermediate (a Symbol), for :meth:`dt`."""
        if isinstance(sym, sp.Symbol):
            self._rates[sym] = rate
            self._dt = None

    # -- time derivatives along the internal coordinates -------------------------
    def dt(self, expr):
        """``d/dt`` of an expression of the internal coordinates and their rates (and of the named
        intermediates registered with :meth:`rate_of`), in one memoised pass (:mod:`.rates`)."""
        if getattr(self, "_dt", None) is None:
            rates = {}
            for c in self.internal:
                if c.q != 0:
                    rates[c.q] = c.qd
                if c.qd != 0:
                    rates[c.qd] = c.qdd
            rates.update(self._rates)
            self._dt = Directional(rates)
        return self._dt(expr)

    def partial(self, expr, sym):
        """``d expr / d sym``, memoised per symbol over the link's shared subtrees (:mod:`.rates`)."""
        cache = self.__dict__.setdefault("_partials", {})
        d = cache.get(sym)
        if d is None:
            d = cache[sym] = Directional({sym: 1})
        return d(expr)

    def free_qdd_zero(self):
        """Substitution that sets the accelerations of free internal coordinates to zero."""
        return {c.qdd: ZERO for c in self.internal if c.info.is_free}

    # -- interface ------------------------------------------------------------------
    tip_R = None  # rows of the rotation tip -> collar; None means identity

    def tip_p(self):
        raise NotImplementedError

    def tip_w_rel(self):
        return ZERO3

    def tip_dp(self):
        """Rate of the tip position relative to the collar (collar frame)."""
        return tuple(self.dt(e) for e in self.tip_p())

    def tip_ddp(self, bias):
        zero = self.free_qdd_zero() if bias else {}
        return tuple(self.dt(e).xreplace(zero) for e in self.tip_dp())

    def tip_dw(self, bias):
        return ZERO3

    def tip_screw(self, name):
        """Partial velocity and angular velocity of the tip frame for coordinate ``name``, tip frame."""
        c = next(c for c in self.internal if c.info.name == name)
        return tuple(self.partial(e, c.q) for e in self.tip_p()), ZERO3

    def own_gibbs(self, aC, alC, wC, bias):
        """``(Wrench about the collar, {coordinate name: dS/dq_ddot})`` of the link's own mass.

        ``bias``: the accelerations of the free coordinates are taken as zero.
        """
        raise NotImplementedError

    def own_inertia(self):
        """``(SpatialInertia at the collar, {name: coupling Wrench}, {(name_k, name_l): h_kl})``."""
        raise NotImplementedError

    def kinetic_energy(self, vC, wC):
        raise NotImplementedError

    def elastic_potential(self):
        return ZERO

    def generalized_forces(self):
        """Elastic and damping generalised forces on the internal coordinates (not gravity)."""
        return {}

    def deflections(self):
        """Local tip deflections, ``{suffix: expr}`` (``"tip_v"`` ...)."""
        return {}


class RigidLink(LinkModel):
    """A rigid body that slides with ``eta`` along the collar's x axis."""

    def __init__(self, link, layout, symbols, b, frame):
        super().__init__(link, layout, symbols, b, frame)
        n, p = self.name, self.p
        bodies = []
        if layout.massive[frame.index]:
            bodies.append(RigidBody(p[f"{n}.mass"], (p[f"{n}.com_x"], p[f"{n}.com_y"], p[f"{n}.com_z"]),
                                    tuple(p[f"{n}.{k}"] for k in INERTIA_KEYS)))
        self.gibbs = LinkGibbs(bodies)
        self.rho = (frame.eta, ZERO, ZERO)  # material origin from the collar
        self.eta = next((c for c in self.internal if c.info.kind == "eta"), None)

    def tip_p(self):
        return (self.frame.l0 + self.frame.eta, ZERO, ZERO)

    def own_gibbs(self, aC, alC, wC, bias):
        if self.gibbs.is_empty:
            return Wrench.zero(), {c.info.name: ZERO for c in self.internal}
        f = self.frame
        etadd = f.etadd.xreplace(self.free_qdd_zero()) if bias else f.etadd
        aO = add(aC, cross(alC, self.rho), cross(wC, cross(wC, self.rho)), scale(2, cross(wC, scale(f.etad, E_X))),
                 scale(etadd, E_X))
        aO = self.b.vec(aO, f"{self.name}_aO{'0' if bias else ''}")
        W = self.gibbs.wrench(aO, alC, wC)
        g = {self.eta.info.name: W.f[0]} if self.eta else {}
        return W.to_parent(IDENTITY, self.rho), g

    def own_inertia(self):
        if not hasattr(self, "_inertia"):
            self._inertia = self._own_inertia()
        return self._inertia

    def _own_inertia(self):
        if self.gibbs.is_empty:
            return SpatialInertia.zero(), {}, {}
        I = self.gibbs.inertia
        coupling, block = {}, {}
        if self.eta:
            coupling[self.eta.info.name] = I.apply(E_X, ZERO3).to_parent(IDENTITY, self.rho)
            block[(self.eta.info.name, self.eta.info.name)] = I.m
        return I.to_parent(IDENTITY, self.rho), coupling, block

    def kinetic_energy(self, vC, wC):
        if self.gibbs.is_empty:
            return ZERO
        vO = add(vC, cross(wC, self.rho), scale(self.frame.etad, E_X))
        return self.gibbs.inertia.kinetic_energy(vO, wC)


def _payload(link, layout, symbols, index):
    """The payload as a rigid body at the tip frame's origin, or None."""
    if not layout.payloads[index]:
        return None
    p, n = symbols.p, link.name
    return LinkGibbs([RigidBody(p[f"{n}.payload_mass"], ZERO3, tuple(p[f"{n}.payload_{k}"] for k in INERTIA_KEYS))])


def _tip_load(link, symbols):
    """The external wrench at the tip frame as a Wrench *of inertial kind* (its negative), or None."""
    if link.tip_load is None:
        return None
    p, n = symbols.p, link.name
    return Wrench(tuple(-p[f"{n}.tip_force_{a}"] for a in "xyz"), tuple(-p[f"{n}.tip_moment_{a}"] for a in "xyz"))


def link_model(link, layout, symbols, b, frame) -> LinkModel:
    """The model class of a link's beam theory."""
    if link.beam == "rigid":
        return RigidLink(link, layout, symbols, b, frame)
    from .flexible import FlexibleLink

    return FlexibleLink(link, layout, symbols, b, frame)
