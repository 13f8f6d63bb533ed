r"""The grasp model: contacts, J, G, K, B, Mh, Mo and the preload, built from a scene.

Frames and signs (see docs/conventions.md):

* Contact frame: z axis = contact normal from the link into the object; x, y tangents. A scene
  may give ``axes: world`` instead (the paper's planar case).
* The rows of contact ``i`` are directions ``D_i`` (r_i × 6) acting on a world-axes twist
  ``[v; ω]`` of the contact point (or on a world-axes wrench ``[f; m]``): hard finger
  ``[x; y; z]`` on v, soft finger adds ``z`` on ω, complete all six, frictionless ``z`` only.
  In a plane (``plane: xy``) only the contact axes that lie in the plane are kept, plus the
  moment about world z for soft/complete contacts.
* ``J_i = D_i J_p`` with ``J_p`` the 6 × nv ``LOCAL_WORLD_ALIGNED`` Jacobian of the link point;
  ``G_iᵀ = D_i Ad_i`` with ``Ad_i = [[R_o, −[p_i − o]× R_o], [0, R_o]]`` mapping the object twist
  (object axes, at the object origin) to the twist of the object point at ``p_i`` in world axes.
  So ``t_i`` is the force the link exerts on the object, and ``G t`` is the object wrench in
  object axes at its origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geograsp._arrays import block_diag
from geograsp.analysis.linear import GraspDimensions, LinearModel
from geograsp.errors import SceneError, described, expect
from geograsp.model.actuation import Actuation, coupled_inertia, follow, robot_actuation
from geograsp.model.auto import Gap, Spec, automatic_contacts
from geograsp.model.coal_distance import _distance
from geograsp.model.cones import Cones
from geograsp.model.geometry import (
    _SPATIAL_ROWS,
    GRAVITY,
    PLANAR_DOFS,
    Contact,
    _cross,
    _geom_placement,
    _link_frame,
    _link_geoms,
    _set_q0,
    check_point_on_bodies,
    frame_from_normal,
    object_geometry,
    row_directions,
    spatial_inertia,
)
from geograsp.model.preload import GraspForces, grasp_forces
from geograsp.model.robot import Robot, load_robot
from geograsp.model.scene import Scene, contact_matrices
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class GraspModel(GraspDimensions):
    """A grasp at its reference configuration: contacts and the matrices of the paper.

    Attributes:
        scene: the validated scene. robot: the parsed robot (private Pinocchio objects).
        q0: configuration (Pinocchio q order, length nq). contacts: in the order of ``t``.
        J (t × nv), G (d × t), K, B (t × t), Mh (nv × nv), Mo (d × d): see module docstring.
        w_ext: external wrench on the object (gravity + scene wrench), object axes [N, N·m].
        t_o: preload contact forces balancing ``w_ext`` inside the friction cones [N].
        tau_o: joint torques holding the preload, ``g(q0) + Jᵀ t_o`` [N·m].
        object_position, object_rotation: object frame in world.
        forces: the grasp-force verdict (force closure, friction margins) of ``t_o``.
        gaps: automatic contact candidates that do not touch the object (no force).
    """

    scene: Scene
    robot: Robot = field(repr=False)
    q0: Array
    contacts: tuple[Contact, ...]
    J: Array
    G: Array
    K: Array
    B: Array
    Mh: Array
    Mo: Array
    w_ext: Array
    t_o: Array
    tau_o: Array
    object_position: Array
    object_rotation: Array
    forces: GraspForces = field(repr=False)
    gaps: tuple[Gap, ...] = ()
    actuation: Actuation | None = None
    """How the joints are driven (None: one actuator a joint; :mod:`.actuation`)."""

    @single_threaded
    def linearize(self, geometric: bool = False) -> LinearModel:
        """Eq. (1) at q0. The paper neglects the variation of J, G and gravity under the
        preload; ``geometric=True`` adds it (``K_geo`` from the nonlinear plant's kinematic
        Hessians, see :mod:`geograsp.model.plant`), which makes A the exact Jacobian of the
        nonlinear dynamics."""
        expect(geometric, (bool, np.bool_), "geometric", "True or False")
        geometric = bool(geometric)
        K_geo = None
        if geometric:
            from geograsp.model.plant import build_plant

            K_geo = build_plant(self).geometric_stiffness()  # reduced by the actuation's T
        a = self.actuation
        pri, ell = self.robot.prismatic, self.forces.length
        rows = [c.rows for c in self.contacts]  # the repair's per-contact blocks
        if a is None:
            return LinearModel.from_matrices(
                self.J, self.G, self.K, self.B, self.Mh, self.Mo, K_geo, prismatic=pri,
                length=ell, contact_rows=rows,
            )  # fmt: skip
        T = a.T
        return LinearModel.from_matrices(
            self.J @ T, self.G, self.K, self.B, coupled_inertia(self.Mh, T), self.Mo, K_geo,
            K_q=a.joint_stiffness(), D_q=a.joint_damping(), B_in=a.input_matrix,
            prismatic=(np.abs(T[pri]) > 0).any(axis=0), length=ell,  # one kind of joint each
            contact_rows=rows,
        )  # fmt: skip

    def input_preload(self) -> Array:
        """What the inputs supply at the preload: ``τ_o`` [N·m] per joint, or with an actuation
        the actuators' generalized forces ``(Tᵀ τ_o)[:m]``."""
        a = self.actuation
        return self.tau_o if a is None else (a.T.T @ self.tau_o)[: a.actuators]

    def __repr__(self) -> str:  # the grasp; the fields hold the matrices
        name = self.scene.path.name if self.scene.path else "a scene without a file"
        return (
            f"GraspModel({name}: {len(self.contacts)} contacts, t {self.t} rows, {self.nv} "
            f"joint velocities, d {self.d}; format_model(gm) for the report)"
        )

    @property
    def planar(self) -> bool:
        """The grasp lies in a plane (``d = 3``)."""
        return self.d == 3

    def cones(self) -> Cones:
        """The friction limits of the contacts (:class:`geograsp.model.cones.Cones`)."""
        return Cones.of(self.contacts, self.planar)

    def moment_rows(self) -> Array:
        """t booleans: which contact-force rows are moments [N·m] (torsion, rolling)."""
        return np.concatenate([np.abs(c.directions[:, 3:]).sum(axis=1) > 0 for c in self.contacts])

    def row_weights(self) -> Array:
        """t weights making contact-force rows commensurate: 1 on forces, ``1/ℓ`` on moments
        (``ℓ`` [m] the grasp forces' stated length, ``forces.length``), so that
        ``‖diag(w) e‖`` [N] counts a moment as the force that makes it at ``ℓ``."""
        return np.where(self.moment_rows(), 1.0 / self.forces.length, 1.0)

    def inward(self) -> Array:
        """t rows of unit forces pushing every contact into the object (its normal, or towards
        the object origin for contacts with explicit axes) [N]."""
        rows = []
        for c in self.contacts:
            if c.normal_defined:
                f = c.rotation[:, 2]
            else:
                dvec = self.object_position - c.point
                f = dvec / max(float(np.linalg.norm(dvec)), 1e-12)
            rows.append(c.directions @ np.concatenate([f, np.zeros(3)]))
        return np.concatenate(rows)


@single_threaded
def build_model(scene: Scene) -> GraspModel:
    """Build the grasp model of a scene (robot loaded through the process cache).

    Raises:
        SceneError: unknown link/joint, contact point away from its link's geometry, an object
            without shape where one is needed, no contact found.
        RobotError: the robot cannot be loaded.
    """
    expect(scene, Scene, "scene", "a Scene (load_scene(path) or parse_scene(data))")
    import pinocchio as pin

    planar = scene.plane is not None
    # collision geometry is always needed: for nearest points, automatic contacts, and the check
    # that hand-placed points lie on their link
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    model = robot._model
    data = model.createData()
    act = robot_actuation(robot, scene.robot.actuation)
    q0 = follow(act, model, _set_q0(robot, scene), scene.robot.q0)
    pin.computeJointJacobians(model, data, q0)
    pin.updateFramePlacements(model, data)
    o = scene.object
    Ro, po = o.rotation, o.position
    oMo = pin.SE3(Ro, po)
    ogeom = object_geometry(scene)

    specs: list[Spec] = []
    gaps: list[Gap] = []
    if scene.auto is not None:
        specs, gaps = automatic_contacts(scene.auto, robot, data, ogeom, oMo)
    for i, c in enumerate(scene.contacts):
        fld = f"contacts[{i}]"
        fid = _link_frame(robot, c.link, f"{fld}.link")
        oMf = data.oMf[fid]
        dist: float | None = None
        if c.point is None:
            geoms = _link_geoms(robot, fid)
            if ogeom is None or not geoms:
                raise SceneError(
                    f"{fld}.point", "nearest", "a link with collision geometry and an object shape"
                )
            best = min(
                (
                    _distance(
                        robot.geometries[g].geometry,
                        _geom_placement(robot, data, g),
                        ogeom,
                        oMo,
                    )
                    for g in geoms
                ),
                key=lambda r: r[0],
            )
            dist, p, _, n = best
            if dist > scene.point_tolerance:  # a gap: the link does not touch the object
                raise SceneError(
                    f"{fld}.point",
                    described(f"nearest, with link '{c.link}' {dist:.4f} m from the object"),
                    f"a link within point_tolerance = {scene.point_tolerance} m of the object "
                    "(touching it or pressed in)",
                )
            if c.normal is None and not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 0.5):
                raise SceneError(
                    f"{fld}.point",
                    described("nearest, without a normal from coal"),
                    "a link that does not touch the object at a single point, or "
                    "an explicit normal",
                )
            if c.normal is None and planar and math.hypot(n[0], n[1]) < 0.5 * np.linalg.norm(n):
                raise SceneError(
                    f"{fld}.point",
                    described(f"nearest, with a normal {np.round(n, 3).tolist()} out of the plane"),
                    "a link that touches the object within the plane, or an explicit normal",
                )
            R = (
                frame_from_normal(n, planar)
                if c.normal is None
                else frame_from_normal(c.normal, planar)
            )
            normal_defined = True
        else:
            p = c.point if c.frame == "world" else oMf.act(c.point)
            if c.axes == "world":
                R = np.eye(3)
                normal_defined = False
            else:
                assert c.normal is not None
                nw = c.normal if c.frame == "world" else oMf.rotation @ c.normal
                R = frame_from_normal(nw, planar)
                normal_defined = True
            check_point_on_bodies(
                robot, data, fid, c.link, p, ogeom, oMo, scene.point_tolerance, fld,
                nw if normal_defined else None,
            )  # fmt: skip
        specs.append(
            (
                c.link,
                fid,
                np.asarray(p, dtype=float),
                R,
                normal_defined,
                c.model,
                c.stiffness,
                c.damping,
                c.friction,
                dist,
                fld,
                c.torsional_friction,
                c.rolling_limit,
            )
        )

    contacts, J, G, K, B = _assemble(model, data, specs, Ro, po, planar)
    dofs = PLANAR_DOFS if planar else list(range(6))
    Mh = (
        np.eye(model.nv)
        if scene.robot.inertia == "identity"
        else np.array(pin.crba(model, data, q0))
    )
    Mh = (Mh + Mh.T) / 2
    Mo6 = spatial_inertia(o.mass, o.com, o.inertia)
    Mo = np.eye(len(dofs)) if o.inertia_override == "identity" else Mo6[np.ix_(dofs, dofs)]
    w6 = o.wrench.copy()
    if o.gravity:
        f = Ro.T @ (o.mass * GRAVITY)
        w6 += np.concatenate([f, _cross(o.com, f)])
    w = w6[dofs]
    forces = grasp_forces(G, w, contacts, scene.squeeze, planar, scene.max_normal_force, po)
    t_o = forces.preload
    g = np.array(pin.computeGeneralizedGravity(model, data, q0))
    tau_o = g + J.T @ t_o
    return GraspModel(
        scene=scene,
        robot=robot,
        q0=q0,
        contacts=tuple(contacts),
        J=J,
        G=G,
        K=K,
        B=B,
        Mh=Mh,
        Mo=Mo,
        w_ext=w,
        t_o=t_o,
        tau_o=tau_o,
        object_position=po,
        object_rotation=Ro,
        forces=forces,
        gaps=tuple(gaps),
        actuation=None if act.identity else act,
    )


def _assemble(
    model: Any, data: Any, specs: list[Any], Ro: Array, po: Array, planar: bool
) -> tuple[tuple[Contact, ...], Array, Array, Array, Array]:
    r"""Contacts, J, G, K and B of the contact specs, all contacts at once (module docstring).

    The point Jacobians come from one ``LOCAL_WORLD_ALIGNED`` joint Jacobian per joint,
    shifted to each point: :math:`J_{p,v} = J_v + J_\omega \times (p - o_j)` column by column
    (``computeJointJacobians`` must have run on ``data``)."""
    import pinocchio as pin

    k = len(specs)
    P = np.array([sp[2] for sp in specs], dtype=float).reshape(k, 3)
    Rs = np.array([sp[3] for sp in specs], dtype=float).reshape(k, 3, 3)
    jids = [int(model.frames[sp[1]].parentJoint) for sp in specs]
    joints = list(dict.fromkeys(jids))
    which = np.array([joints.index(j) for j in jids], dtype=int)
    Jj = np.array([pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED) for j in joints])[
        which
    ]
    Oj = np.array([data.oMi[j].translation for j in joints])[which]
    Rj = np.array([data.oMi[j].rotation for j in joints])[which]
    r = P - Oj
    Jp = np.concatenate([Jj[:, :3] + np.cross(Jj[:, 3:], r[:, :, None], axis=1), Jj[:, 3:]], 1)
    Ad = np.zeros((k, 6, 6))
    Ad[:, :3, :3] = Ro
    Ad[:, :3, 3:] = np.cross(Ro[None], (P - po)[:, :, None], axis=1)  # −[p − o]× R_o
    Ad[:, 3:, 3:] = Ro
    models = [sp[5] for sp in specs]
    if planar:
        Ds = [row_directions(R, m, planar) for R, m in zip(Rs, models, strict=True)]
    else:
        RT = Rs.transpose(0, 2, 1)
        full = np.zeros((k, 6, 6))
        full[:, :3, :3] = RT
        full[:, 3:, 3:] = RT
        Ds = [full[i, _SPATIAL_ROWS[m]] for i, m in enumerate(models)]
    D = np.concatenate(Ds)
    ci = np.repeat(np.arange(k), [len(Di) for Di in Ds])
    J = np.einsum("ra,ran->rn", D, Jp[ci])
    G = np.einsum("ra,rab->rb", D, Ad[ci])[:, PLANAR_DOFS if planar else slice(None)].T
    P_j = np.einsum("kji,kj->ki", Rj, r)  # the points in their joint frames
    matrices: dict[tuple[int, int, int], tuple[Array, Array]] = {}
    contacts: list[Contact] = []
    for i, sp in enumerate(specs):
        link, _fid, _p, _R, normal_defined, cmodel, stiff, damp, mu, cdist, fld, mu_t, rho = sp
        rows = len(Ds[i])  # = model_rows(cmodel, planar): planar frames lie in the plane
        key = (id(stiff), id(damp), rows)  # automatic contacts share one stiffness
        if key not in matrices:
            Ki, Bi = contact_matrices(stiff, damp, rows, fld)
            Ki.setflags(write=False)  # shared between contacts: read-only, never aliased
            Bi.setflags(write=False)
            matrices[key] = Ki, Bi
        Ki, Bi = matrices[key]
        contacts.append(
            Contact(
                link=link,
                joint=jids[i],
                model=cmodel,
                rows=rows,
                point=P[i],
                rotation=Rs[i],
                point_in_joint=P_j[i],
                directions=Ds[i],
                K=Ki,
                B=Bi,
                friction=mu,
                normal_defined=normal_defined,
                distance=cdist,
                torsional_friction=mu_t,
                rolling_limit=rho,
            )
        )
    K = block_diag([c.K for c in contacts])
    B = block_diag([c.B for c in contacts])
    return tuple(contacts), J, G, K, B
