r"""The contacts' kinematics on the nonlinear plant, vectorized over contacts.

A step reads each distinct joint's placement once; every contact point (the robot's, fixed in
its link, and the object's, fixed in the object) follows as :math:`p = R\,p_{local} + o`, and
every velocity and generalized force comes from the one world Jacobian ``J`` of
``computeJointJacobians`` (columns: the spatial velocity at the world origin, ``(v_0, ω)``)
through the velocity columns of each body's support:

* point velocities :math:`v_p = v_0 + \omega \times p = v_0 - [p]_\times \omega`;
* the generalized force of contact wrenches :math:`(f_i, m_i)` (world axes) on the object at
  :math:`p_{o,i}`, and their reactions on the links at :math:`p_{r,i}`:
  :math:`-\sum_i J_{rel,i}^T (f_i, m_i)`, as the wrenches moved to the world origin,
  :math:`(f, m + p \times f)`, through ``Jᵀ`` and each body's columns.

This is what ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` of every contact frame gives
(tested against it), without building 2 nc Jacobians a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from geograsp.model.grasp import GraspModel

Array = np.ndarray

_SKEW = np.array([0, 2, 1, 2, 0, 0, 1, 0, 0])
_SKEW_SIGN = np.array([0.0, -1.0, 1.0, 1.0, 0.0, -1.0, -1.0, 1.0, 0.0])
"""``[p]×`` of the rows of ``p`` as ``(p[:, _SKEW] * _SKEW_SIGN).reshape(-1, 3, 3)``."""


@dataclass(frozen=True)
class PointState:
    """The contacts' kinematics at one state.

    Attributes:
        Rrel: per contact, its link's rotation relative to the reference (nc × 3 × 3).
        X: per contact, the displacement ``(p_r − p_o, θ_r − θ_o)`` and the relative velocity
            ``(v_r − v_o, ω_r − ω_o)``, world axes (nc × 2 × 6) [m, rad; m/s, rad/s].
        Sp: ``[p]×`` of every point (2 nc × 3 × 3). J: the world Jacobian (6 × nv).
    """

    Rrel: Array
    X: Array
    Sp: Array
    J: Array


@dataclass(frozen=True)
class ContactKinematics:
    """Index tables of the contacts' kinematics in the combined model (built once a plant).

    Attributes:
        joints: the distinct joint ids whose placements a step reads.
        robot_joint: per contact, the index in ``joints`` of its link's joint.
        object_joint: the index in ``joints`` of the object's joint.
        point_joint: the index in ``joints`` of each point's body: the contacts' robot points,
            then their object points (2 nc).
        local_h: each point in its joint's frame, homogeneous (2 nc × 4) [m].
        R_r0T: per contact, its link's rotation at the reference, transposed (nc × 3 × 3).
        D0r: the reference row directions as (force, moment) pairs (t × 2 × 3).
        mask: per point, the velocity columns that move its body (2 nc × nv).
        angular: per contact, rows with a moment part (soft finger, complete);
            has_angular: any of them.
    """

    joints: tuple[int, ...]
    robot_joint: Array
    object_joint: int
    point_joint: Array
    local_h: Array
    R_r0T: Array
    D0r: Array
    mask: Array
    angular: Array
    has_angular: bool

    def evaluate(self, model: Any, data: Any, x: Array, v: Array, R_o0: Array) -> PointState:
        """The kinematics at configuration ``x`` and velocity ``v`` (``R_o0``: the object's
        reference rotation); runs ``computeJointJacobians`` on ``data``."""
        import pinocchio as pin

        pin.computeJointJacobians(model, data, x)
        nc = len(self.robot_joint)
        oMi = data.oMi
        H = np.array([oMi[j].homogeneous for j in self.joints])  # one read a joint
        # the robot points, then the object points (world) [m]: p = R p_local + o
        P = (H[self.point_joint, :3, :] @ self.local_h[:, :, None])[:, :, 0]
        Rrel = H[self.robot_joint, :3, :3] @ self.R_r0T  # a robot frame turns with its joint
        X = np.zeros((nc, 2, 6))
        X[:, 0, :3] = P[:nc] - P[nc:]
        if self.has_angular:
            rot_o = pin.log3(H[self.object_joint, :3, :3] @ R_o0.T)
            for i in np.nonzero(self.angular)[0]:
                X[i, 0, 3:] = pin.log3(Rrel[i]) - rot_o
        J = np.asarray(data.J)
        Sp = (P[:, _SKEW] * _SKEW_SIGN).reshape(-1, 3, 3)
        V = (J @ (self.mask * v).T).T  # (v_0, ω) of each point's body
        Vp = V[:, :3] - (Sp @ V[:, 3:, None])[:, :, 0]
        X[:, 1, :3] = Vp[:nc] - Vp[nc:]
        X[:, 1, 3:] = V[:nc, 3:] - V[nc:, 3:]
        return PointState(Rrel, X, Sp, J)

    def generalized(self, s: PointState, W: Array) -> Array:
        """``−Σ_i J_rel,iᵀ (f_i, m_i)`` (nv,) for the contact wrenches ``W`` (nc × 6, world
        axes) on the object, their reactions on the links."""
        W2 = np.concatenate((W, -W))  # on the links (reaction), on the object
        W2[:, 3:] += (s.Sp @ W2[:, :3, None])[:, :, 0]  # m + p × f at the world origin
        return np.asarray(-(self.mask * (W2 @ s.J)).sum(axis=0))


def _support_mask(model: Any, joint: int) -> Array:
    """The velocity columns of the joints from the root to ``joint`` (0: none)."""
    mask = np.zeros(model.nv)
    if joint > 0:
        for j in model.supports[joint]:
            if j > 0:
                jm = model.joints[j]
                mask[jm.idx_v : jm.idx_v + jm.nv] = 1.0
    return mask


def contact_kinematics(
    full: Any,
    gm: GraspModel,
    robot_frames: list[int],
    object_joint: int,
    R_r0: list[Array],
    angular: tuple[bool, ...],
) -> ContactKinematics:
    """The tables of the combined model ``full`` for the contacts of ``gm`` (their robot frames,
    the object's joint id, each link's reference rotation, which contacts have moment rows)."""
    jr_ids = [full.frames[f].parentJoint for f in robot_frames]
    joints = sorted({*jr_ids, object_joint})
    pos = {j: k for k, j in enumerate(joints)}
    Ro, po = gm.object_rotation, gm.object_position
    nc = len(jr_ids)
    return ContactKinematics(
        joints=tuple(int(j) for j in joints),
        robot_joint=np.array([pos[j] for j in jr_ids], dtype=int),
        object_joint=pos[object_joint],
        point_joint=np.array([pos[j] for j in jr_ids] + [pos[object_joint]] * nc, dtype=int),
        local_h=np.array(
            [[*c.point_in_joint, 1.0] for c in gm.contacts]
            + [[*(Ro.T @ (c.point - po)), 1.0] for c in gm.contacts]
        ).reshape(-1, 4),
        R_r0T=np.array(R_r0).reshape(-1, 3, 3).transpose(0, 2, 1).copy(),
        D0r=np.concatenate([c.directions for c in gm.contacts]).reshape(-1, 2, 3),
        mask=np.array(
            [_support_mask(full, j) for j in jr_ids] + [_support_mask(full, object_joint)] * nc
        ).reshape(-1, full.nv),
        angular=np.array(angular, dtype=bool),
        has_angular=any(angular),
    )


def _fix_hessian(H: Any) -> Array:
    """Pinocchio 4.1 returns the (6, nv, nv) kinematic Hessian with a column-major buffer read
    as C order; reshape it to ``H[a, i, k] = ∂J[a, i]/∂x_k`` (see docs, Pinocchio notes)."""
    H = np.asarray(H)
    return H.ravel(order="C").reshape(H.shape, order="F")


__all__ = ["ContactKinematics", "PointState", "contact_kinematics", "fd_state_matrix"]


def fd_state_matrix(plant: Any, eps: float = 1e-6) -> Array:
    """Central differences of ``(x, v) ↦ (v, v̇)`` at ``plant.x0`` with ``plant.tau_o`` for any
    plant with ``nv``, ``integrate`` and ``acceleration`` (this module's, or a coupled one)."""
    n = plant.nv
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    z = np.zeros(n)
    x0, u = plant.x0, plant.tau_o
    for k in range(n):
        e = np.zeros(n)
        e[k] = eps
        ap = plant.acceleration(plant.integrate(x0, e), z, u)
        am = plant.acceleration(plant.integrate(x0, -e), z, u)
        A[n:, k] = (ap - am) / (2 * eps)
        A[n:, n + k] = (plant.acceleration(x0, e, u) - plant.acceleration(x0, -e, u)) / (2 * eps)
    return A
