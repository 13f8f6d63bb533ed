"""Geometry and contact frames: world constants, contact frames from normals, the row directions of
the contact models and the object as a coal shape (signed distances between collision
geometries: :mod:`geograsp.model.coal_distance`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from geograsp.errors import SceneError
from geograsp.model.coal_distance import DistanceQuery
from geograsp.model.robot import Robot
from geograsp.model.scene import Scene

Array = np.ndarray


GRAVITY = np.array([0.0, 0.0, -9.81])


PLANAR_DOFS = [0, 1, 5]


def skew(p: Array) -> Array:
    """``[p]×``: the 3 × 3 matrix with ``[p]× v = p × v``."""
    return np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])


def frame_from_normal(n: Array, planar: bool = False) -> Array:
    """Rotation (columns x, y, z) whose z axis is the unit normal ``n``.

    In a plane the normal is first projected onto it (a coal normal carries rounding out of
    the plane) and the y axis is world z, so x and z lie exactly in the plane.
    """
    return frames_from_normals(np.asarray(n, dtype=float)[None], planar)[0]


def frames_from_normals(N: Array, planar: bool = False) -> Array:
    """:func:`frame_from_normal` of each row of ``N`` (k × 3): k × 3 × 3 rotations. The x axis
    is ``e × n`` normalized, with ``e`` the world x axis (world y when ``|n_x| ≥ 0.9``); in a
    plane it is ``z_world × n``."""
    if planar:
        N = N * (1.0, 1.0, 0.0)
    N = N / np.sqrt(np.einsum("ki,ki->k", N, N))[:, None]
    R = np.empty((N.shape[0], 3, 3))
    R[:, :, 2] = N
    if planar:
        R[:, :, 1] = (0.0, 0.0, 1.0)
        R[:, :, 0] = np.cross(R[:, :, 1], N)
        return R
    E = np.zeros_like(N)
    far = np.abs(N[:, 0]) < 0.9
    E[far, 0] = 1.0
    E[~far, 1] = 1.0
    X = np.cross(E, N)
    X /= np.sqrt(np.einsum("ki,ki->k", X, X))[:, None]
    R[:, :, 0] = X
    R[:, :, 1] = np.cross(N, X)
    return R


def _cross(a: Array, b: Array) -> Array:
    """``a × b`` for 3-vectors (numpy's ``cross`` costs ten times more on one pair)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


# the rows of each spatial contact model among the six of [Rᵀ v; Rᵀ ω] (forces along the contact
# axes, then torques about them)
_SPATIAL_ROWS = {
    "frictionless": (2,),
    "hard_finger": (0, 1, 2),
    "soft_finger": (0, 1, 2, 5),
    "complete": (0, 1, 2, 3, 4, 5),
}


def row_directions(R: Array, model: str, planar: bool) -> Array:
    """``D_i`` (r × 6): the rows of a contact model as directions on a world twist/wrench."""
    rows: list[Array] = []
    z6 = np.zeros(3)
    if planar:
        inplane = [k for k in range(3) if abs(R[2, k]) < 1e-9]
        if model == "frictionless":
            if 2 not in inplane:
                raise SceneError("contacts.normal", R[:, 2].tolist(), "an in-plane normal")
            lin = [2]
        else:
            lin = inplane
        rows = [np.concatenate([R[:, k], z6]) for k in lin]
        if model in ("soft_finger", "complete"):
            rows.append(np.array([0, 0, 0, 0, 0, 1.0]))
        return np.array(rows)
    full = np.zeros((6, 6))
    full[:3, :3] = full[3:, 3:] = R.T
    return full[list(_SPATIAL_ROWS[model])]


@dataclass(frozen=True)
class Contact:
    """One contact of the grasp.

    Attributes:
        link: robot link name. joint: Pinocchio parent joint id.
        model: contact model. rows: number of force rows.
        point: contact point in world [m]. rotation: contact frame in world (columns x, y, z).
        point_in_joint: the point in the parent joint's frame [m].
        directions: ``D_i`` (rows × 6), see the module docstring.
        K, B: stiffness [N/m] and damping [N·s/m] in contact rows.
        friction: Coulomb coefficient μ. normal_defined: False for ``axes: world`` contacts.
        distance: signed distance found by coal for automatic contacts [m], else None.
        torsional_friction: ``μ_t`` [m]: the largest torsion about the normal is ``μ_t f_n``
            (soft-finger and complete contacts in space; see docs/conventions.md).
        rolling_limit: ``ρ`` [m]: the largest rolling moment (about an axis normal to the
            contact normal) is ``ρ f_n`` (complete contacts, and soft-finger ones in a plane).
    """

    link: str
    joint: int
    model: str
    rows: int
    point: Array
    rotation: Array
    point_in_joint: Array
    directions: Array
    K: Array
    B: Array
    friction: float
    normal_defined: bool
    distance: float | None = None
    torsional_friction: float = 0.0
    rolling_limit: float = 0.0

    @property
    def unilateral(self) -> bool:
        """A contact that can slip and separate: one with a normal (``axes: world`` contacts
        stay the paper's bonded bilateral springs)."""
        return self.normal_defined

    @cached_property
    def roles(self) -> ContactRoles:
        """Which of the contact's rows is the normal force, the tangential forces and the
        torsion about the normal (indices into its ``rows``; computed once: the friction
        limits, the contact law and the reports all ask)."""
        return contact_roles(self.directions, self.rotation[:, 2], self.normal_defined)


@dataclass(frozen=True)
class ContactRoles:
    """Row roles of one contact: ``normal`` (index or None), ``tangents`` (indices of the
    friction-limited force rows), ``torsion`` (index of the moment about the normal, or None)
    and ``rolling`` (the moments about axes normal to it: a complete contact's two in space, the
    moment about world z of a soft-finger or complete contact in a plane)."""

    normal: int | None
    tangents: tuple[int, ...]
    torsion: int | None
    rolling: tuple[int, ...] = ()


def contact_roles(D: Array, n: Array, normal_defined: bool) -> ContactRoles:
    """:class:`ContactRoles` from the row directions ``D`` (r × 6) and the unit normal ``n``."""
    if not normal_defined:
        return ContactRoles(None, (), None)
    normal = torsion = None
    tangents: list[int] = []
    rolling: list[int] = []
    for j, row in enumerate(D):
        lin, ang = row[:3], row[3:]
        if not np.any(ang):
            if abs(float(lin @ n)) > 0.5:
                normal = j
            else:
                tangents.append(j)
        elif not np.any(lin):
            if abs(float(ang @ n)) > 0.5:
                torsion = j
            else:
                rolling.append(j)
    return ContactRoles(normal, tuple(tangents), torsion, tuple(rolling))


def outside_limits(robot: Robot, joint: str, value: float) -> str | None:
    """``"within the joint's limits [lo, hi]"`` when ``value`` of the one-coordinate ``joint`` is
    outside its URDF position limits (by more than 1e-9 of their range), else None (also for
    joints without limits)."""
    model = robot._model
    _, iq, nq = robot.joint_index[joint]
    if nq != 1:
        return None
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    slack = 1e-9 * max(hi - lo, 1.0) if np.isfinite(hi - lo) else 0.0
    if lo < hi and not lo - slack <= value <= hi + slack:
        return f"within the joint's limits [{lo:g}, {hi:g}]"
    return None


def _set_q0(robot: Robot, scene: Scene) -> Array:
    import pinocchio as pin

    model = robot._model
    q = np.array(pin.neutral(model)) if robot.reference_q is None else robot.reference_q.copy()
    index = robot.joint_index
    for jname, val in scene.robot.q0.items():
        if jname not in index:
            raise SceneError(
                f"robot.q0.{jname}", jname, f"a joint of the robot: {', '.join(robot.joint_names)}"
            )
        jid, iq, nq = index[jname]
        if nq == 1:
            outside = outside_limits(robot, jname, val)
            if outside is not None:  # the robot cannot be there
                raise SceneError(f"robot.q0.{jname}", val, f"a value {outside}")
            q[iq] = val
        elif nq == 2 and model.joints[jid].nv == 1:
            q[iq : iq + 2] = [np.cos(val), np.sin(val)]
        else:
            raise SceneError(f"robot.q0.{jname}", val, "a joint with one coordinate")
    return q


def _link_frame(robot: Robot, link: str, fld: str) -> int:
    import pinocchio as pin

    model = robot._model
    if (
        not model.existFrame(link)
        or model.frames[model.getFrameId(link)].type != pin.FrameType.BODY
    ):
        import difflib

        near = difflib.get_close_matches(link, list(robot.link_names), n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else ""
        raise SceneError(fld, link, f"a link of the robot{hint}: {', '.join(robot.link_names)}")
    return int(model.getFrameId(link))


def object_geometry(scene: Scene) -> Any:
    """The object primitive as a coal shape (centred at the object origin, axis z)."""
    import coal

    o = scene.object
    if o.shape == "box":
        return coal.Box(*o.size)
    if o.shape == "cylinder":
        return coal.Cylinder(o.size[0], o.size[1])
    if o.shape == "sphere":
        return coal.Sphere(o.size[0])
    if o.shape == "capsule":
        return coal.Capsule(o.size[0], o.size[1])
    return None


def _link_geoms(robot: Robot, frame_id: int) -> list[int]:
    if robot._collision is None:
        return []
    return [g.index for g in robot.geometries if g.frame == frame_id]


def _geom_placement(robot: Robot, data: Any, gid: int) -> Any:
    g = robot.geometries[gid]
    return data.oMi[g.joint] * g.placement


def _point_distance(
    shape: Any, M: Any, p: Array, fld: str = "contacts.point", what: str = "its link"
) -> float:
    """Signed distance [m] from the point ``p`` (world) to a shape placed at ``M``: the distance
    of a 0.1 mm sphere at ``p`` plus its radius (only the distance is read, so witness-point
    degeneracies of a probe lying on a face do not matter); ``fld`` and ``what`` name the
    point and the shape when coal cannot measure it."""
    import coal
    import pinocchio as pin

    r = 1e-4
    probe = DistanceQuery(coal.Sphere(r), pin.SE3(np.eye(3), np.asarray(p, dtype=float)))
    try:
        return probe(shape, M) + r
    except SceneError:
        raise SceneError(
            fld,
            np.round(np.asarray(p, dtype=float), 6).tolist(),
            f"a point coal can measure against {what} (non-finite distance: deep inside it?)",
        ) from None


def spatial_inertia(mass: float, com: Array, I_c: Array) -> Array:
    """6 × 6 spatial inertia at the object origin in object axes, for twists ``[v; ω]``:
    ``[[m I, −m [c]×], [m [c]×, I_c − m [c]×²]]`` [kg, kg·m, kg·m²]."""
    S = skew(com)
    M = np.empty((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[:3, 3:] = -mass * S
    M[3:, :3] = mass * S
    M[3:, 3:] = I_c - mass * S @ S
    return M


def check_point_on_bodies(
    robot: Robot,
    data: Any,
    fid: int,
    link: str,
    p: Array,
    ogeom: Any,
    oMo: Any,
    tol: float,
    fld: str,
    normal: Array | None = None,
) -> None:
    """A hand-placed contact point ``p`` (world) [m] touches both bodies: within ``tol`` [m] of
    the collision geometry of ``link`` (frame ``fid``) and, when the object has a shape ``ogeom``
    (placement ``oMo``), of the object's surface. A point off the object (a wrong frame, the
    object moved, millimetres on a metre robot) was analysed as if it held the object. A given
    ``normal`` (world, unit; from the link into the object) must point into it: less than 90°
    from the surface's inward direction (minus the signed distance's gradient at ``p``, by
    central differences; at an edge or a corner that is a blend of the faces', which a face's
    normal still meets); one pointing out had been preloaded into tension.

    Raises:
        SceneError: naming ``{fld}.point`` (the point and how far it is) or ``{fld}.normal``.
    """
    geoms = _link_geoms(robot, fid)
    if geoms:
        dmin = min(
            abs(
                _point_distance(
                    robot.geometries[g].geometry, _geom_placement(robot, data, g), p, f"{fld}.point"
                )
            )
            for g in geoms
        )
        if dmin > tol:
            raise SceneError(
                f"{fld}.point",
                np.round(p, 6).tolist(),
                f"a point within {tol} m of link '{link}' collision geometry "
                f"(it is {dmin:.4f} m away)",
            )
    if ogeom is not None:
        dobj = _point_distance(ogeom, oMo, p, f"{fld}.point", "the object's surface")
        if abs(dobj) > tol:
            where = f"{dobj:.4f} m away" if dobj > 0 else f"{-dobj:.4f} m inside the object"
            raise SceneError(
                f"{fld}.point",
                np.round(p, 6).tolist(),
                f"a point within point_tolerance = {tol} m of the object's surface (it is "
                f"{where}; a contact pressed in deeper needs a larger point_tolerance)",
            )
        if normal is not None:
            h = max(1e-6, 1e-3 * tol)
            grad = np.array(
                [
                    _point_distance(ogeom, oMo, p + h * e, f"{fld}.point", "the object's surface")
                    - _point_distance(ogeom, oMo, p - h * e, f"{fld}.point", "the object's surface")
                    for e in np.eye(3)
                ]
            )
            out = float(np.linalg.norm(grad))
            if out > 0 and float(normal @ grad) >= 0.0:
                raise SceneError(
                    f"{fld}.normal",
                    np.round(normal, 6).tolist(),
                    "a normal from the link into the object (this one does not point into it: the "
                    f"surface's outward direction there is {np.round(grad / out, 3).tolist()})",
                )
