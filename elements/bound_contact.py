"""Common frame of the contact elements whose geometry comes from node coordinates
(flexible_ring_contact, blade_casing_contact): parameter defaults, ``check(ctx)`` binding the
coordinates, ``refresh()`` re-binding after a parameter change, and force / Jacobian as views
of the one-pass ``evaluate``."""
from __future__ import annotations

import numpy as np

from windmill_fe.element import NonlinearElement, first_sample, time_last_states

from .contact_laws import with_defaults


def coords_callable(coords):
    """Accept a callable ids -> (n, 3) [m], a Model (``.coords``), or a mapping id -> xyz."""
    if hasattr(coords, "coords") and callable(coords.coords):
        return coords.coords
    if callable(coords):
        return coords
    if isinstance(coords, dict):
        return lambda ids: np.array([coords[int(i)] for i in np.atleast_1d(ids)], float)
    raise TypeError("coords must be a callable ids -> (n, 3), a Model or a dict id -> xyz")


class CoordinateBoundContact(NonlinearElement):
    """Subclasses implement ``refresh()`` (re-read ``params``, then call :meth:`_rebind`),
    ``bind(coords) -> problems`` (setting ``_bound``) and ``evaluate``."""

    def __init__(self, params, name="", spool=None, group=None):
        super().__init__(with_defaults(type(self), params), name, spool, group)
        self._bound = False
        self._coords = None
        self.refresh()

    def refresh(self):
        raise NotImplementedError

    def bind(self, coords) -> list[tuple[str, str]]:
        raise NotImplementedError

    def _rebind(self):
        """Bind again to the stored coordinates (after ``params`` changed), if bound before."""
        if self._bound:
            self._bound = False
            problems = self.bind(self._coords)
            if problems:
                raise ValueError(f"{self.name}: " + "; ".join(f"{k}: {m}" for k, m in problems))

    def evaluate(self, u, v, phase, jacobian: bool = True):
        """(f, ∂f/∂u, ∂f/∂v) of states (n_loc, n_t) or one sample (n_loc,): checks the element
        is bound to its node coordinates, then :meth:`evaluate_bound` (the subclass's)."""
        u, v, single = time_last_states(u, v)
        if single:
            return first_sample(self.evaluate(u, v, phase, jacobian))
        self._require_bound()
        return self.evaluate_bound(u, v, phase, jacobian)

    def evaluate_bound(self, u, v, phase, jacobian: bool):
        """(f, ∂f/∂u, ∂f/∂v) of float states (n_loc, n_t), time last (the element's forces)."""
        raise NotImplementedError

    def _require_bound(self):
        if not self._bound:
            raise RuntimeError(f"{self.name}: {self.type_name} needs its node coordinates: "
                               "load the model with windmill_fe.io (which calls check(ctx)) or "
                               "call element.bind(model)")

    def check(self, ctx):
        return self.bind(ctx.coords)

    @property
    def velocity_dependent(self) -> bool:
        """Friction, tangential or normal contact damping: the force depends on velocities
        (and then on the spool speeds: surface slip, rates)."""
        return self.mu > 0 or self.c_t > 0 or self.law.c > 0

    def force(self, u, v, phase):
        return self.evaluate(u, v, phase, jacobian=False)[0]

    def jacobian(self, u, v, phase):
        return self.evaluate(u, v, phase, jacobian=True)[1:]
