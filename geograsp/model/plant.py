r"""The nonlinear grasp plant: robot (Pinocchio), rigid object, spring-damper contacts.

Robot and object live in one Pinocchio model (the robot's own joints first, then a free-flyer
object joint, or a planar one for ``plane: xy``), built fresh for each grasp so that the contact
frames can be added *before* ``createData`` (the cached robot model is never edited). Gravity is
applied explicitly (the combined model's gravity is zero): the robot's through its own
``computeGeneralizedGravity``, the object's as a world force ``m g`` at its centre of mass when
the scene turns it on. The scene's extra object wrench is a follower wrench (constant in object
axes).

Contact ``i`` has a robot point ``p_r(q)`` fixed in its link and an object point ``p_o(u)``
fixed in the object, both at the contact point in the reference configuration, and row
directions that turn with the link, :math:`D_i(q) = D_{i0}\,{\rm diag}(R_{rel}^T, R_{rel}^T)`
with :math:`R_{rel} = R_r R_{r0}^T`. Its trial force rows are

.. math:: t_i = t_{o,i} + K_i\,(r_i - s_i) + B_i D_i(q) (v_r - v_o), \qquad
   r_i = D_i(q) \begin{bmatrix} p_r - p_o \\ \log(R_r R_{r0}^T) - \log(R_o R_{o0}^T)
   \end{bmatrix}

(``s_i`` the slip offsets), limited by :mod:`geograsp.model.contact_law`: no tension, Coulomb
friction with an elliptic torsion limit. The world wrench :math:`D_i(q)^T t_i` acts on the
object at ``p_o`` and its opposite on the link at ``p_r``. The equations of motion are
:math:`M(x)\,\dot v = Q - c(x, v)` with the generalized force
:math:`Q = [\tau - g_r(q);\ g_o(u) + w] - \sum_i J_{rel,i}^T D_i(q)^T t_i` and Coriolis terms
``c``. At the reference configuration with :math:`\tau = \tau_o` and a preload inside the cones
this is a sticking equilibrium, and its Jacobian is eq. (1) plus the geometric stiffness

.. math:: K_{geo} = \frac{\partial g}{\partial x} + \sum_i \sum_a (D_i^T t_{o,i})_a\,
   \frac{\partial J_{rel,i}[a]}{\partial x}
   - \sum_i J_{rel,i}^T \begin{bmatrix} [F_i]_\times \\ [M_i]_\times \end{bmatrix} J_{\omega,i}

(kinematic Hessians; :math:`(F_i, M_i) = D_{i0}^T t_{o,i}` and :math:`J_{\omega,i}` the
angular Jacobian of contact ``i``'s link: the preload turning with it), which the paper
neglects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from geograsp.model.contact_law import ContactForces, ContactLaw
from geograsp.model.geometry import GRAVITY, PLANAR_DOFS, skew
from geograsp.model.plant_kinematics import (
    ContactKinematics,
    contact_kinematics,
    fd_state_matrix,
    geometric_stiffness,
)
from geograsp.threads import single_threaded

if TYPE_CHECKING:  # a type only: grasp.py builds the plant for GraspModel.linearize
    from geograsp.model.grasp import GraspModel

Array = np.ndarray


@dataclass(frozen=True)
class GraspPlant:
    """The nonlinear plant of a grasp model (Pinocchio objects private; do not edit them).

    Attributes:
        grasp: the grasp model it was built from.
        x0: reference configuration of the combined model (robot q then object q).
        nv_r: robot velocity dimension; d: object dofs.
    """

    grasp: GraspModel = field(repr=False)
    _model: Any = field(repr=False)
    _data: Any = field(repr=False)
    _robot_data: Any = field(repr=False)
    x0: Array
    nv_r: int
    d: int
    robot_frames: tuple[int, ...]
    object_frames: tuple[int, ...]
    R_r0: tuple[Array, ...] = field(repr=False)
    R_o0: Array = field(repr=False)
    tau_o: Array = field(repr=False)
    D0: Array = field(repr=False)
    angular: tuple[bool, ...] = field(repr=False)
    law: ContactLaw = field(repr=False)
    kin: ContactKinematics = field(repr=False)

    @property
    def model(self) -> Any:
        """A copy of the combined Pinocchio model (the plant's own model and Data stay private:
        a frame added to a model after its Data exists corrupts memory)."""
        import pinocchio as pin

        return pin.Model(self._model)

    @property
    def nv(self) -> int:
        """Velocity dimension of the combined model, ``nv_r + d``."""
        return self.nv_r + self.d

    # ------------------------------------------------------------------------------------
    def _kinematics(self, x: Array, v: Array | None = None) -> None:
        import pinocchio as pin

        pin.computeJointJacobians(self._model, self._data, x)
        pin.updateFramePlacements(self._model, self._data)

    def _jacobians(self, i: int) -> tuple[Array, Array]:
        """World-aligned Jacobians (6 × nv) of contact ``i``'s robot and object points."""
        import pinocchio as pin

        Jr = pin.getFrameJacobian(
            self._model, self._data, self.robot_frames[i], pin.LOCAL_WORLD_ALIGNED
        )
        Jo = pin.getFrameJacobian(
            self._model, self._data, self.object_frames[i], pin.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(Jr), np.asarray(Jo)

    def _jrel(self, i: int) -> Array:
        Jr, Jo = self._jacobians(i)
        return Jr - Jo

    def _contacts(
        self, x: Array, v: Array, slip: Array | None = None, dt: float | None = None
    ) -> ContactForces:
        r"""The contact law of the module docstring at state ``(x, v)`` with slip offsets
        ``slip`` (t,; None: zero), from one kinematics pass (``dt`` [s]: the step the new
        offsets are for, see :meth:`~geograsp.model.contact_law.ContactLaw.limit`).

        The arithmetic over contacts is compiled (:mod:`geograsp.model.plant_kernel`); a step
        where some contact slips or separates goes through the return mapping of
        :meth:`geograsp.model.contact_law.ContactLaw.limit`."""
        import pinocchio as pin

        from geograsp.model.plant_kernel import generalized_force, trial_forces

        kin, law, g = self.kin, self.law, self.grasp
        pin.computeJointJacobians(self._model, self._data, x)
        oMi = self._data.oMi
        H = np.array([oMi[j].homogeneous for j in kin.joints])  # one read a joint
        J = np.asarray(self._data.J)
        cn = law.cones
        t, elastic, _r, D, P, sticking = trial_forces(
            H, kin.point_joint, kin.local_h, kin.robot_joint, kin.R_r0T, kin.D0r,
            law.row_contact, kin.rotations(H, self.R_o0), J, kin.mask, v, g.t_o, g.K, g.B,
            self._no_slip if slip is None else slip, cn.normal, cn.mu, law.fric_idx, law.fric_w,
            law.schur_w,
        )  # fmt: skip
        if sticking:
            state, new_slip = np.zeros(len(g.contacts), dtype=np.int8), None
        else:
            t, state, new_slip = law.limit(t, elastic, slip, dt)
        gen = generalized_force(P, D, t, law.row_contact, kin.mask, J)
        return ContactForces(t=t, generalized=gen, rows=D, state=state, slip=new_slip)

    @cached_property
    def _no_slip(self) -> Array:
        return np.zeros(self.grasp.t)

    def contact_forces(self, x: Array, v: Array, slip: Array | None = None) -> Array:
        """Contact force rows ``t`` (t,) at state ``(x, v)`` [N, N·m]."""
        return self._contacts(x, v, slip).t

    def contact_law(
        self, x: Array, v: Array, slip: Array | None = None, dt: float | None = None
    ) -> ContactForces:
        """The contact law at state ``(x, v)`` with slip offsets ``slip`` [m, rad] (rows;
        None: zero): forces, contact states and the offsets after the return mapping for a
        step of ``dt`` [s] (None: a static one)."""
        return self._contacts(x, v, slip, dt)

    def _object_gravity(self, x: Array) -> Array:
        """Generalized object gravity force (object axes at its origin) [N, N·m]; needs the
        kinematics of ``x`` to be current."""
        if self._gravity_map is None:
            return np.zeros(self.d)
        R = self._data.oMi[self._model.njoints - 1].rotation
        return np.asarray(self._gravity_map @ (R.T @ self._weight))

    @cached_property
    def _weight(self) -> Array:
        """The object's weight ``m g`` (world) [N]."""
        return np.asarray(self.grasp.scene.object.mass * GRAVITY)

    @cached_property
    def _gravity_map(self) -> Array | None:
        """``[I; [c]×]`` (rows of the object's dofs): the wrench at the object origin of a force
        at its centre of mass ``c`` (object axes); None without gravity."""
        o = self.grasp.scene.object
        if not o.gravity:
            return None
        G = np.vstack([np.eye(3), skew(o.com)])
        return G[PLANAR_DOFS] if self.d == 3 else G

    @cached_property
    def _scene_wrench(self) -> Array:
        """The scene's follower wrench on the object (object axes, its dofs) [N, N·m]."""
        w6 = self.grasp.scene.object.wrench
        return np.asarray(w6[PLANAR_DOFS] if self.d == 3 else w6)

    def generalized_force(
        self, x: Array, v: Array, tau: Array, wrench: Array | None = None
    ) -> tuple[Array, Array]:
        """``(Q, t)``: the generalized force of the module docstring and the contact rows;
        ``wrench``: an extra disturbance on the object (object axes, d components)."""

        Q, cf = self._generalized_force(x, v, tau, wrench)
        return Q, cf.t

    def _generalized_force(
        self,
        x: Array,
        v: Array,
        tau: Array,
        wrench: Array | None,
        slip: Array | None = None,
        dt: float | None = None,
    ) -> tuple[Array, ContactForces]:
        import pinocchio as pin

        rm = self.grasp.robot._model
        cf = self._contacts(x, v, slip, dt)
        g_r = pin.computeGeneralizedGravity(rm, self._robot_data, x[: rm.nq])
        Q = cf.generalized.copy()
        Q[: self.nv_r] += tau - g_r
        Q[self.nv_r :] += self._object_gravity(x) + self._scene_wrench
        if wrench is not None:
            Q[self.nv_r :] += wrench
        return Q, cf

    def mass_matrix(self, x: Array) -> Array:
        """``M(x)``: crba of the combined model, robot block ``I`` for ``inertia: identity``."""
        import pinocchio as pin

        M = np.array(pin.crba(self._model, self._data, x))
        M = (M + M.T) / 2
        if self.grasp.scene.robot.inertia == "identity":
            M[: self.nv_r, : self.nv_r] = np.eye(self.nv_r)
        return M

    def bias(self, x: Array, v: Array) -> Array:
        """``c(x, v) = C(x, v) v`` [N·m, N]: the Coriolis and centrifugal forces of
        :meth:`mass_matrix` (the combined model's gravity is zero; gravity is in ``Q``). With
        ``inertia: identity`` the robot's block is the constant ``I``, whose Christoffel terms
        vanish: its rows are zero (the URDF's links' terms there had put a constant mass
        matrix's robot in motion with energy from nowhere, 1 W on the planar pinch)."""
        import pinocchio as pin

        c = np.array(pin.rnea(self._model, self._data, x, v, np.zeros(self.nv)))
        if self.grasp.scene.robot.inertia == "identity":
            c[: self.nv_r] = 0.0
        return c

    def step_dynamics(
        self, x: Array, v: Array, tau: Array, wrench: Array | None = None
    ) -> tuple[Array, Array]:
        """``(v̇, t)``: accelerations ``M⁻¹ (Q − c)`` [rad/s², m/s²] and contact rows [N]."""

        acc, cf = self.step(x, v, tau, wrench)
        return acc, cf.t

    def step(
        self,
        x: Array,
        v: Array,
        tau: Array,
        wrench: Array | None = None,
        slip: Array | None = None,
        dt: float | None = None,
    ) -> tuple[Array, ContactForces]:
        """``(v̇, contact law)`` at state ``(x, v)`` with slip offsets ``slip``: what a
        simulation step of ``dt`` [s] needs (the new offsets are in the returned law)."""
        import pinocchio as pin

        Q, cf = self._generalized_force(x, v, tau, wrench, slip, dt)
        if self.grasp.scene.robot.inertia == "identity":  # the robot's inertia overridden
            return np.linalg.solve(self.mass_matrix(x), Q - self.bias(x, v)), cf
        # the articulated-body algorithm: M⁻¹ (Q − c) in one O(n) pass (the combined model's
        # gravity is zero; gravity is in Q)
        return np.asarray(pin.aba(self._model, self._data, x, v, Q)), cf

    def acceleration(self, x: Array, v: Array, tau: Array) -> Array:
        """``v̇ = M⁻¹ (Q − c)`` [rad/s², m/s²] at state ``(x, v)`` under torques ``tau``."""
        return self.step_dynamics(x, v, tau)[0]

    def integrate(self, x: Array, dx: Array) -> Array:
        """``x ⊕ dx`` on the combined configuration manifold."""
        import pinocchio as pin

        return np.asarray(pin.integrate(self._model, x, dx))

    def difference(self, x0: Array, x1: Array) -> Array:
        """``x1 ⊖ x0`` in the tangent space."""
        import pinocchio as pin

        return np.asarray(pin.difference(self._model, x0, x1))

    # ------------------------------------------------------------------------------------
    def geometric_stiffness(self) -> Array:
        """``K_geo`` ((nv_r + d) × (nv_r + d)) at the reference configuration (the module
        docstring's formula; :func:`geograsp.model.plant_kinematics.geometric_stiffness`)."""
        return geometric_stiffness(self)

    def linearize_fd(self, eps: float = 1e-6) -> Array:
        """Central finite-difference Jacobian of ``(x, v) ↦ (v, v̇)`` at the reference state
        with ``τ = τ_o``: the 2(nv) × 2(nv) state matrix in tangent coordinates."""
        return fd_state_matrix(self, eps)


@single_threaded
def build_plant(gm: GraspModel) -> Any:
    """The nonlinear plant of a grasp model (a fresh combined Pinocchio model): a
    :class:`GraspPlant`, or for coupled or passive joints the
    :class:`~geograsp.model.plant_coupled.CoupledPlant` over it."""
    import pinocchio as pin

    o = gm.scene.object
    om = pin.Model()
    planar = gm.scene.plane is not None
    joint = pin.JointModelPlanar() if planar else pin.JointModelFreeFlyer()
    jo = om.addJoint(0, joint, pin.SE3.Identity(), "geograsp_object")
    if o.inertia_override == "identity":
        inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3))
    else:
        inertia = pin.Inertia(o.mass, o.com, o.inertia)
    om.appendBodyToJoint(jo, inertia, pin.SE3.Identity())
    full = pin.appendModel(gm.robot._model, om, 0, pin.SE3.Identity())
    full.gravity = pin.Motion.Zero()
    jo = full.getJointId("geograsp_object")
    Ro, po = gm.object_rotation, gm.object_position
    if planar:
        theta = float(np.arctan2(Ro[1, 0], Ro[0, 0]))
        xo = np.array([po[0], po[1], np.cos(theta), np.sin(theta)])
    else:
        xo = np.asarray(pin.SE3ToXYZQUAT(pin.SE3(Ro, po)))
    x0 = np.concatenate([gm.q0, xo])
    rf, of, Rr0 = [], [], []
    dr = gm.robot._model.createData()
    pin.forwardKinematics(gm.robot._model, dr, gm.q0)
    for i, c in enumerate(gm.contacts):
        jr = full.getJointId(gm.robot._model.names[c.joint]) if c.joint > 0 else 0
        rf.append(
            full.addFrame(
                pin.Frame(
                    f"geograsp_c{i}_robot",
                    jr,
                    pin.SE3(np.eye(3), c.point_in_joint),
                    pin.FrameType.OP_FRAME,
                )
            )
        )
        of.append(
            full.addFrame(
                pin.Frame(
                    f"geograsp_c{i}_object",
                    jo,
                    pin.SE3(np.eye(3), Ro.T @ (c.point - po)),
                    pin.FrameType.OP_FRAME,
                )
            )
        )
        Rr0.append(np.array(dr.oMi[c.joint].rotation))
    data = full.createData()  # after every frame is added
    angular = tuple(bool(np.any(c.directions[:, 3:])) for c in gm.contacts)
    kin = contact_kinematics(full, gm, rf, jo, Rr0, angular)
    plant = GraspPlant(
        grasp=gm,
        _model=full,
        _data=data,
        _robot_data=gm.robot._model.createData(),
        D0=np.concatenate([c.directions for c in gm.contacts]),
        law=ContactLaw.of(gm.contacts, gm.t_o, gm.K, planar, gm.B),
        angular=angular,
        kin=kin,
        x0=x0,
        nv_r=gm.robot._model.nv,
        d=gm.d,
        robot_frames=tuple(rf),
        object_frames=tuple(of),
        R_r0=tuple(Rr0),
        R_o0=Ro.copy(),
        tau_o=gm.tau_o.copy(),
    )
    if gm.actuation is None:
        return plant
    from geograsp.model.plant_coupled import coupled_plant

    return coupled_plant(plant, gm.actuation)


__all__ = ["GraspPlant", "build_plant"]
