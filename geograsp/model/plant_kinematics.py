r"""The contacts' kinematics on the nonlinear plant: the index tables a step uses.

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
(tested against it), without building 2 nc Jacobians a step. The loops themselves are in
:mod:`geograsp.model.plant_kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from geograsp.model.geometry import GRAVITY, PLANAR_DOFS, skew

if TYPE_CHECKING:
    from geograsp.model.grasp import GraspModel

Array = np.ndarray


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

    def rotations(self, H: Array, R_o0: Array) -> Array:
        """Per contact the rotation part of its displacement, ``log(R_r R_r0ᵀ) − log(R_o
        R_o0ᵀ)`` [rad] (nc × 3; zero rows for contacts without moment rows), from the joint
        placements ``H`` (``joints`` order) and the object's reference rotation ``R_o0``."""
        nc = len(self.robot_joint)
        theta = np.zeros((nc, 3))
        if self.has_angular:
            import pinocchio as pin

            rot_o = pin.log3(H[self.object_joint, :3, :3] @ R_o0.T)
            for i in np.nonzero(self.angular)[0]:
                Rrel = H[self.robot_joint[i], :3, :3] @ self.R_r0T[i]  # turns with its joint
                theta[i] = pin.log3(Rrel) - rot_o
        return theta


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


def geometric_stiffness(plant: Any) -> Array:
    """``K_geo`` ((nv_r + d) × (nv_r + d)) of a :class:`~geograsp.model.plant.GraspPlant` at
    its reference configuration (see that module's docstring)."""
    import pinocchio as pin

    x = plant.x0
    rm = plant.grasp.robot._model
    Kg = np.zeros((plant.nv, plant.nv))
    Kg[: plant.nv_r, : plant.nv_r] = np.asarray(
        pin.computeGeneralizedGravityDerivatives(rm, rm.createData(), x[: rm.nq])
    )
    o = plant.grasp.scene.object
    if o.gravity:
        # g_o(R) = [Rᵀ m g; c × Rᵀ m g]; body rotation δθ: ∂(Rᵀ m g)/∂δθ = [Rᵀ m g]×
        f = plant.R_o0.T @ (o.mass * GRAVITY)
        dg = np.zeros((6, 6))
        dg[:3, 3:] = skew(f)
        dg[3:, 3:] = skew(o.com) @ skew(f)
        sel = PLANAR_DOFS if plant.d == 3 else list(range(6))
        Kg[plant.nv_r :, plant.nv_r :] -= dg[np.ix_(sel, sel)]
    plant._kinematics(x)
    pin.computeJointKinematicHessians(plant._model, plant._data)
    k = 0
    for i, c in enumerate(plant.grasp.contacts):
        w = c.directions.T @ plant.grasp.t_o[k : k + c.rows]
        Hr = _fix_hessian(
            pin.getFrameKinematicHessian(
                plant._model, plant._data, plant.robot_frames[i], pin.LOCAL_WORLD_ALIGNED
            )
        )
        Ho = _fix_hessian(
            pin.getFrameKinematicHessian(
                plant._model, plant._data, plant.object_frames[i], pin.LOCAL_WORLD_ALIGNED
            )
        )
        Kg += np.einsum("a,aik->ik", w, Hr - Ho)
        # the rows turn with the link: ∂(R_rel w)/∂x = −[w]× J_ω of the link
        Jr, Jo = plant._jacobians(i)
        Jw = Jr[3:]
        Kg -= (Jr - Jo).T @ np.vstack([skew(w[:3]) @ Jw, skew(w[3:]) @ Jw])
        k += c.rows
    return Kg


__all__ = ["ContactKinematics", "contact_kinematics", "fd_state_matrix", "geometric_stiffness"]
