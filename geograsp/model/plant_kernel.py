r"""The nonlinear plant's per-step contact arithmetic, compiled (numba): the contact points and
their relative motion, the trial force rows, the all-sticking test and the generalized force.

A step of the plant is a few hundred small array operations on 2 nc points; interpreted, each
costs a microsecond or more of dispatch, which made the step ~0.2 ms on the Allegro grasp
against ~10 µs of Pinocchio. These loops are the same equations as
:mod:`geograsp.model.plant_kinematics` describes, written out per point and row, and compiled
once (cached on disk; the first call in a fresh install compiles for a few seconds).

Inputs are those of one step: ``H`` the joint placements (nj × 4 × 4, homogeneous, world),
``J`` the world Jacobian of ``computeJointJacobians`` (6 × nv, spatial velocity at the world
origin ``(v_0, ω)``), ``v`` the velocity; the rest are the plant's index tables
(:class:`geograsp.model.plant_kinematics.ContactKinematics`, :class:`geograsp.model.cones.Cones`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from geograsp.model.contact_law import ON_LIMIT

Array = np.ndarray


@njit(cache=True)
def trial_forces(
    H: Array,
    point_joint: Array,
    local_h: Array,
    robot_joint: Array,
    R_r0T: Array,
    D0r: Array,
    row_contact: Array,
    theta: Array,
    J: Array,
    mask: Array,
    v: Array,
    t_o: Array,
    K: Array,
    B: Array,
    slip: Array,
    normal: Array,
    mu: Array,
    fric_idx: Array,
    fric_w: Array,
    schur_w: Array,
) -> tuple[Array, Array, Array, Array, Array, bool]:
    r"""``(t, elastic, r, D, P, sticking)`` at one state.

    Per point ``p`` (the nc robot points, then the nc object points) its world position
    :math:`P_p = R_j\,p_{local} + o_j` and velocity :math:`v_0 + \omega \times P_p` from its
    body's columns of ``J``; per contact ``i`` the link's turn :math:`R_{rel} = R_r R_{r0}^T`,
    the rows :math:`D_i(q) = D_{i0}\,{\rm diag}(R_{rel}^T, R_{rel}^T)` (``D``, t × 6), the
    displacement ``r = D (p_r − p_o, θ)`` (``theta``: the rotation part per contact, nc × 3,
    zero for contacts without moment rows) and its rate ``ṙ``; then the trial rows
    ``elastic = t_o + K (r − slip)``, ``t = elastic + B ṙ`` and whether every limited contact
    sticks (elastic normal force with the friction springs unloaded, ``el_n − wᵀ el_F`` over
    the friction rows ``fric_idx`` with weights ``schur_w``, and trial normal force positive,
    :math:`\|f_t\|^2 + (\mu m/\mu_t)^2 + \|\mu m_r/\rho\|^2 \le (\mu f_n)^2`, the friction
    rows weighted by ``fric_w``, to :data:`~geograsp.model.contact_law.ON_LIMIT`). Index ``T``
    in ``normal`` and ``fric_idx`` is a missing row (zero), as in
    :class:`~geograsp.model.contact_law.ContactLaw`.
    """
    nc = robot_joint.shape[0]
    npt = point_joint.shape[0]
    nv = v.shape[0]
    T = D0r.shape[0]
    P = np.empty((npt, 3))
    Vp = np.empty((npt, 6))  # (point velocity, body angular velocity)
    for p in range(npt):
        j = point_joint[p]
        for a in range(3):
            P[p, a] = (
                H[j, a, 0] * local_h[p, 0]
                + H[j, a, 1] * local_h[p, 1]
                + H[j, a, 2] * local_h[p, 2]
                + H[j, a, 3]
            )
        V = np.zeros(6)
        for k in range(nv):
            if mask[p, k] != 0.0:
                vk = v[k]
                for a in range(6):
                    V[a] += J[a, k] * vk
        # v_0 + ω × P
        Vp[p, 0] = V[0] + V[4] * P[p, 2] - V[5] * P[p, 1]
        Vp[p, 1] = V[1] + V[5] * P[p, 0] - V[3] * P[p, 2]
        Vp[p, 2] = V[2] + V[3] * P[p, 1] - V[4] * P[p, 0]
        Vp[p, 3] = V[3]
        Vp[p, 4] = V[4]
        Vp[p, 5] = V[5]
    Rrel = np.empty((nc, 3, 3))
    for i in range(nc):
        j = robot_joint[i]
        for a in range(3):
            for b in range(3):
                Rrel[i, a, b] = (
                    H[j, a, 0] * R_r0T[i, 0, b]
                    + H[j, a, 1] * R_r0T[i, 1, b]
                    + H[j, a, 2] * R_r0T[i, 2, b]
                )
    D = np.empty((T, 6))
    r = np.empty(T)
    rdot = np.empty(T)
    for row in range(T):
        i = row_contact[row]
        x = 0.0
        xd = 0.0
        for h in range(2):  # force part, moment part: D0 Rrelᵀ = (Rrel D0ᵀ)ᵀ
            for a in range(3):
                d = (
                    Rrel[i, a, 0] * D0r[row, h, 0]
                    + Rrel[i, a, 1] * D0r[row, h, 1]
                    + Rrel[i, a, 2] * D0r[row, h, 2]
                )
                D[row, 3 * h + a] = d
                if h == 0:
                    x += d * (P[i, a] - P[nc + i, a])
                else:
                    x += d * theta[i, a]
                xd += d * (Vp[i, 3 * h + a] - Vp[nc + i, 3 * h + a])
        r[row] = x
        rdot[row] = xd
    e = r - slip
    elastic = t_o + K @ e
    t = elastic + B @ rdot
    sticking = True
    te = np.zeros(T + 1)
    te[:T] = t
    ee = np.zeros(T + 1)
    ee[:T] = elastic
    for c in range(normal.shape[0]):
        fn = te[normal[c]]
        fn_el = elastic[normal[c]]  # every limited contact has a real normal row
        ft2 = 0.0
        for k in range(fric_idx.shape[1]):
            fn_el -= schur_w[c, k] * ee[fric_idx[c, k]]
            ft2 += (te[fric_idx[c, k]] * fric_w[c, k]) ** 2
        if not (fn_el > 0.0 and fn > 0.0 and ft2 <= (ON_LIMIT * mu[c] * fn) ** 2):
            sticking = False
    return t, elastic, r, D, P, sticking


@njit(cache=True)
def generalized_force(
    P: Array, D: Array, t: Array, row_contact: Array, mask: Array, J: Array
) -> Array:
    r"""``−Σ_i J_rel,iᵀ D_i(q)ᵀ t_i`` (nv,): contact ``i``'s world wrench :math:`(f, m) =
    D_i(q)^T t_i` on the object at its object point and the opposite on the link at its robot
    point, each moved to the world origin, :math:`(f, m + P \times f)`, and mapped through its
    body's columns of ``Jᵀ``."""
    npt = P.shape[0]
    nc = npt // 2
    nv = J.shape[1]
    W = np.zeros((nc, 6))
    for row in range(D.shape[0]):
        i = row_contact[row]
        for a in range(6):
            W[i, a] += D[row, a] * t[row]
    gen = np.zeros(nv)
    w = np.empty(6)
    for p in range(npt):
        i = p if p < nc else p - nc
        s = 1.0 if p < nc else -1.0  # on the link (reaction), on the object
        for a in range(6):
            w[a] = s * W[i, a]
        w[3] += P[p, 1] * w[2] - P[p, 2] * w[1]
        w[4] += P[p, 2] * w[0] - P[p, 0] * w[2]
        w[5] += P[p, 0] * w[1] - P[p, 1] * w[0]
        for k in range(nv):
            if mask[p, k] != 0.0:
                acc = 0.0
                for a in range(6):
                    acc += J[a, k] * w[a]
                gen[k] -= acc
    return gen


__all__ = ["generalized_force", "trial_forces"]
