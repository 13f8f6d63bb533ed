r"""The nonlinear plant of a robot whose joints are coupled or passive
(:mod:`geograsp.model.actuation`): the full plant (:mod:`geograsp.model.plant`) in the model
coordinates :math:`\xi = [z;\ q_p]`.

The joints are held exactly on the coupling, :math:`q = q_0 + T (\xi - \xi_0)` (one-dof joints,
so the map is linear and :math:`\dot T = 0`), and the combined velocity is
:math:`v = \bar T \dot\xi` with :math:`\bar T = \mathrm{diag}(T, I_d)`. The equations of motion
are the full ones projected on the coupling (Lagrange with the constraint eliminated):

.. math:: \bar T^T M \bar T\,\ddot\xi = \bar T^T (Q - c) + [u;\ s_p - K_p \delta q_p - D_p
   \dot q_p;\ 0],

with ``Q`` the full generalized force at zero joint torque, ``u`` the actuators' generalized
forces and ``s_p = (Tᵀ τ_o)_p`` the passive springs' preload (their rest position holds the
grasp at ``q0``). Mass matrix by ``crba`` and bias by ``rnea`` (the articulated-body algorithm
works on the full joints only). At the reference configuration its Jacobian is eq. (1) of the
reduced model with the geometric stiffness ``T̄ᵀ K_geo T̄``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geograsp.model.actuation import Actuation
from geograsp.model.contact_law import ContactForces
from geograsp.model.plant_kinematics import fd_state_matrix

Array = np.ndarray


@dataclass(frozen=True)
class CoupledPlant:
    """:class:`~geograsp.model.plant.GraspPlant` ``base`` in the coordinates of ``actuation``.

    Attributes:
        x0: the full reference configuration (robot q then object q), as the base's.
        nv_r: the model coordinates' count ``m + n_p``; d: object dofs.
        tau_o: the actuators' preload ``(Tᵀ τ_o)[:m]``.
    """

    base: Any = field(repr=False)
    actuation: Actuation = field(repr=False)
    Tbar: Array = field(repr=False)
    Tpinv: Array = field(repr=False)
    x0: Array
    nv_r: int
    d: int
    tau_o: Array
    spring_preload: Array = field(repr=False)

    def __getattr__(self, name: str) -> Any:
        """Everything not in the model coordinates (the contact law, the kinematics, the
        Pinocchio model) is the full plant's."""
        if name.startswith("__") or name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    @property
    def nv(self) -> int:
        """``m + n_p + d``."""
        return self.nv_r + self.d

    def integrate(self, x: Array, dxi: Array) -> Array:
        """``x ⊕ T̄ dξ``."""
        return np.asarray(self.base.integrate(x, self.Tbar @ dxi))

    def difference(self, x0: Array, x1: Array) -> Array:
        """``ξ(x1) − ξ(x0)``: the full difference mapped back (exact on the coupling)."""
        return np.asarray(self.Tpinv @ self.base.difference(x0, x1))

    def step(
        self,
        x: Array,
        v: Array,
        u: Array,
        wrench: Array | None = None,
        slip: Array | None = None,
        dt: float | None = None,
    ) -> tuple[Array, ContactForces]:
        """``(ξ̈, contact law)`` at ``(x, ξ̇)`` under actuator forces ``u`` (m); ``dt`` [s]
        the step the slip offsets are for."""

        b = self.base
        Tb = self.Tbar
        vf = Tb @ v
        Q, cf = b._generalized_force(x, vf, np.zeros(b.nv_r), wrench, slip, dt)
        c = b.bias(x, vf)
        M = b.mass_matrix(x)
        Mx = Tb.T @ M @ Tb
        Qx = Tb.T @ (Q - c)
        a = self.actuation
        m, npas = a.actuators, len(a.passive)
        Qx[:m] += u
        if npas:
            dq = self.difference(self.x0, x)[m : m + npas]
            Qx[m : m + npas] += self.spring_preload - a.K_p * dq - a.D_p * v[m : m + npas]
        return np.linalg.solve(Mx, Qx), cf

    def acceleration(self, x: Array, v: Array, u: Array) -> Array:
        return self.step(x, v, u)[0]

    def contact_law(
        self, x: Array, v: Array, slip: Array | None = None, dt: float | None = None
    ) -> ContactForces:
        return self.base.contact_law(x, self.Tbar @ v, slip, dt)

    def contact_forces(self, x: Array, v: Array, slip: Array | None = None) -> Array:
        return self.contact_law(x, v, slip).t

    def geometric_stiffness(self) -> Array:
        """``T̄ᵀ K_geo T̄`` at the reference configuration."""
        Tb = self.Tbar
        return np.asarray(Tb.T @ self.base.geometric_stiffness() @ Tb)

    def linearize_fd(self, eps: float = 1e-6) -> Array:
        """Central finite-difference Jacobian of ``(ξ, ξ̇) ↦ (ξ̇, ξ̈)`` at the reference state
        with ``u = u_o``."""
        return fd_state_matrix(self, eps)


def coupled_plant(base: Any, actuation: Actuation) -> CoupledPlant:
    """The coupled plant over ``base`` (a :class:`~geograsp.model.plant.GraspPlant`)."""
    T, d = actuation.T, base.d
    Tb = np.zeros((T.shape[0] + d, T.shape[1] + d))
    Tb[: T.shape[0], : T.shape[1]] = T
    Tb[T.shape[0] :, T.shape[1] :] = np.eye(d)
    gen = T.T @ base.tau_o  # generalized preload forces on ξ
    m = actuation.actuators
    return CoupledPlant(
        base=base,
        actuation=actuation,
        Tbar=Tb,
        Tpinv=np.linalg.pinv(Tb),
        x0=base.x0,
        nv_r=T.shape[1],
        d=d,
        tau_o=gen[:m],
        spring_preload=gen[m:],
    )


__all__ = ["CoupledPlant", "coupled_plant"]
