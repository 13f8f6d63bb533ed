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

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.analysis.linear import GraspDimensions, LinearModel
from geograsp.errors import SceneError, SolverError
from geograsp.model.robot import Robot, load_robot
from geograsp.model.scene import Scene, contact_matrices
from geograsp.threads import single_threaded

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


def block_diag(blocks: list[Array]) -> Array:
    """Block-diagonal matrix of square or rectangular blocks (scipy's costs 10× more here)."""
    r = sum(b.shape[0] for b in blocks)
    c = sum(b.shape[1] for b in blocks)
    out = np.zeros((r, c))
    i = j = 0
    for b in blocks:
        out[i : i + b.shape[0], j : j + b.shape[1]] = b
        i += b.shape[0]
        j += b.shape[1]
    return out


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

    @single_threaded
    def linearize(self, geometric: bool = False) -> LinearModel:
        """Eq. (1) at q0. The paper neglects the variation of J, G and gravity under the
        preload; ``geometric=True`` adds it (``K_geo`` from the nonlinear plant's kinematic
        Hessians, see :mod:`geograsp.model.plant`), which makes A the exact Jacobian of the
        nonlinear dynamics."""
        K_geo = None
        if geometric:
            from geograsp.model.plant import build_plant

            K_geo = build_plant(self).geometric_stiffness()
        return LinearModel.from_matrices(self.J, self.G, self.K, self.B, self.Mh, self.Mo, K_geo)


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
        raise SceneError(fld, link, f"a link of the robot: {', '.join(robot.link_names)}")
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


def _point_distance(shape: Any, M: Any, p: Array) -> float:
    """Signed distance [m] from the point ``p`` (world) to a shape placed at ``M``: the distance
    of a 0.1 mm sphere at ``p`` plus its radius (only the distance is read, so witness-point
    degeneracies of a probe lying on a face do not matter)."""
    import coal
    import pinocchio as pin

    r = 1e-4
    probe = DistanceQuery(coal.Sphere(r), pin.SE3(np.eye(3), np.asarray(p, dtype=float)))
    try:
        return probe(shape, M) + r
    except SceneError:
        raise SceneError(
            "contacts.point",
            np.asarray(p).tolist(),
            "a point coal can measure against its link (non-finite distance)",
        ) from None


def _requests() -> list[Any]:
    """Coal distance requests: tolerances 1e-8 (accurate gradients, Pinocchio notes), then the
    default 1e-6 for the retry when the EPA fails on a deep penetration."""
    import coal

    out = []
    for tol in (1e-8, 1e-6):
        req = coal.DistanceRequest()
        req.gjk_tolerance = tol
        req.epa_tolerance = tol
        out.append(req)
    return out


def _witness(res: Any) -> tuple[float, Array, Array, Array] | None:
    """Distance, witness points and normal of a coal result, or None when not finite (coal's
    EPA can return −1.8e308 with infinite points). The normal comes from the points when coal
    gives none (``p2 − p1 = d n``, coal's convention)."""
    d = float(res.min_distance)
    W = np.array((res.getNearestPoint1(), res.getNearestPoint2(), res.normal))
    if not (abs(d) < 1e3 and np.isfinite(W[:2]).all()):
        return None
    p1, p2, n = W
    if not np.isfinite(n).all() and abs(d) > 1e-12:
        n = (p2 - p1) / d
    return d, p1, p2, n


def _no_distance(d: float) -> SceneError:
    return SceneError(
        "contacts",
        f"a coal distance query returning {d:.3g}",
        "a finite distance (the geometries interpenetrate too deeply?)",
    )


class DistanceQuery:
    """Signed distances [m] from robot geometries to one fixed shape, for many placements.

    Only the distance is read (no witness points), and coal's request/result objects are made
    once: about 2 µs a query against 15 µs through :func:`_distance`. The 1e-8 tolerances
    are retried at 1e-6 when coal's EPA fails (a non-finite result), as in :func:`_distance`.
    """

    def __init__(self, shape: Any, M: Any) -> None:
        import coal

        self.shape = shape
        self.T = coal.Transform3s(M.rotation, M.translation)
        self.requests = _requests()
        self.result = coal.DistanceResult()
        self._distance = coal.distance

    def __call__(self, geometry: Any, M: Any) -> float:
        """Signed distance from ``geometry`` placed at the SE3 ``M`` (world) to the shape.

        Raises:
            SceneError: coal could not compute the distance (non-finite result).
        """
        d = math.inf
        for req in self.requests:
            self.result.clear()
            # coal takes a Pinocchio SE3 as its transform (one conversion less a query)
            d = float(self._distance(geometry, M, self.shape, self.T, req, self.result))
            if abs(d) < 1e3:
                return d
        raise _no_distance(d)

    def witness(self) -> tuple[Array, Array, Array]:
        """Of the last query: the nearest points (on the geometry, on the shape; world) [m] and
        the unit normal from the first towards the second (coal's convention), as
        :func:`_distance` returns them (the normal from the points when coal gives none)."""
        w = _witness(self.result)
        if w is None:
            raise SceneError(
                "contacts", "a coal distance query without witness points", "finite points"
            )
        return w[1], w[2], w[3]


def _distance(shape1: Any, M1: Any, shape2: Any, M2: Any) -> tuple[float, Array, Array, Array]:
    """Signed distance, witness points (on shape 1, on shape 2) and normal (1 → 2) from coal.

    Tolerances 1e-8 give accurate gradients (Pinocchio notes); on deep penetrations coal's
    EPA can fail and return −1.8e308 with infinite points, so such a result is retried at the
    default 1e-6, and a result still not finite raises.

    Raises:
        SceneError: coal could not compute the distance (non-finite result).
    """
    import coal

    T1 = coal.Transform3s(M1.rotation, M1.translation)
    T2 = coal.Transform3s(M2.rotation, M2.translation)
    d = math.inf
    for req in _requests():
        res = coal.DistanceResult()
        coal.distance(shape1, T1, shape2, T2, req, res)
        w = _witness(res)
        if w is not None:
            return w
        d = float(res.min_distance)
    raise _no_distance(d)


@single_threaded
def build_model(scene: Scene) -> GraspModel:
    """Build the grasp model of a scene (robot loaded through the process cache).

    Raises:
        SceneError: unknown link/joint, contact point away from its link's geometry, an object
            without shape where one is needed, no contact found, infeasible preload.
        RobotError: the robot cannot be loaded.
    """
    import pinocchio as pin

    planar = scene.plane is not None
    # collision geometry is always needed: for nearest points, automatic contacts, and the check
    # that hand-placed points lie on their link
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    model = robot._model
    data = model.createData()
    q0 = _set_q0(robot, scene)
    pin.computeJointJacobians(model, data, q0)
    pin.updateFramePlacements(model, data)
    o = scene.object
    Ro, po = o.rotation, o.position
    oMo = pin.SE3(Ro, po)
    ogeom = object_geometry(scene)

    specs: list[tuple[str, int, Array, Array, bool, str, Any, Any, float, float | None, str]] = []
    if scene.auto is not None:
        a = scene.auto
        if ogeom is None:
            raise SceneError("object.shape", None, "a primitive shape for contacts: {auto: ...}")
        if not robot.geometries:
            raise SceneError(
                "contacts.auto", "a robot without collision geometry", "collision geometry"
            )
        allowed = set(a.links) if a.links else None
        if allowed:
            for ln in allowed:
                _link_frame(robot, ln, "contacts.auto.links")
        near = DistanceQuery(ogeom, oMo)
        found: list[tuple[Any, float, Array, Array]] = []  # geometry, distance, point, normal
        for go in robot.geometries:
            if allowed is not None and go.link not in allowed:
                continue
            dauto = near(go.geometry, data.oMi[go.joint] * go.placement)
            if dauto < a.threshold:
                p1, _p2, n = near.witness()  # of that same query
                found.append((go, dauto, p1, n))
        if found:
            N = np.array([f[3] for f in found])
            bad = ~(np.isfinite(N).all(axis=1) & (np.einsum("ki,ki->k", N, N) > 0.25))
            if bad.any():
                raise SceneError(
                    f"contacts.auto[{found[int(np.argmax(bad))][0].name}]",
                    "no contact normal from coal",
                    "a geometry that touches the object at a regular point",
                )
            for (go, dauto, p1, _), R in zip(found, frames_from_normals(N), strict=True):
                specs.append(
                    (
                        go.link,
                        go.frame,
                        p1,
                        R,
                        True,
                        a.model,
                        a.stiffness,
                        a.damping,
                        a.friction,
                        dauto,
                        f"contacts.auto[{go.name}]",
                    )
                )
        if not specs:
            raise SceneError(
                "contacts.auto.threshold",
                a.threshold,
                "a distance within which some robot geometry touches the object",
            )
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
            if c.normal is None and not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 0.5):
                raise SceneError(
                    f"{fld}.point",
                    "nearest, without a normal from coal",
                    "a link that does not touch the object at a single point, or "
                    "an explicit normal",
                )
            if c.normal is None and planar and math.hypot(n[0], n[1]) < 0.5 * np.linalg.norm(n):
                raise SceneError(
                    f"{fld}.point",
                    f"nearest, with a normal {np.round(n, 3).tolist()} out of the plane",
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
            geoms = _link_geoms(robot, fid)
            if geoms:
                dmin = min(
                    abs(
                        _point_distance(
                            robot.geometries[g].geometry,
                            _geom_placement(robot, data, g),
                            p,
                        )
                    )
                    for g in geoms
                )
                if dmin > scene.point_tolerance:
                    raise SceneError(
                        f"{fld}.point",
                        p.tolist(),
                        f"a point within {scene.point_tolerance} m of link "
                        f"'{c.link}' collision geometry (it is {dmin:.4f} m away)",
                    )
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
    t_o = preload(G, w, contacts, scene.squeeze, planar)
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
    for i, (link, _fid, _p, _R, normal_defined, cmodel, stiff, damp, mu, cdist, fld) in enumerate(
        specs
    ):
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
            )
        )
    K = block_diag([c.K for c in contacts])
    B = block_diag([c.B for c in contacts])
    return tuple(contacts), J, G, K, B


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


def preload(
    G: Array, w: Array, contacts: tuple[Contact, ...] | list[Contact], squeeze: float, planar: bool
) -> Array:
    r"""Preload ``t_o``: minimum-norm contact forces with :math:`G t_o + w = 0`, every defined
    normal force :math:`\ge` ``squeeze`` [N], inside the friction cones.

    A second-order-cone QP, :math:`\min \|t\|^2` with the balance as a zero cone, the normal
    bounds as a non-negative cone and one Lorentz cone :math:`(\mu f_z, f_x, f_y)` per
    contact with friction (two half-planes :math:`\mu f_n \pm f_t \ge 0` in a plane), solved
    with Clarabel directly (0.5 ms for 15 contacts; through cvxpy's canonicalization it took
    twenty times longer, which dominated building a grasp in a batch).

    Raises:
        SolverError: the balance cannot be met inside the cones (names the constraint).
    """
    t = G.shape[1]
    if squeeze == 0 and not np.any(w):
        return np.zeros(t)
    import clarabel

    # A x + s = b, s in the cones: the balance (zero cone), then per contact with a defined
    # normal −f_n + s = −squeeze (non-negative), then the friction rows: in a plane two
    # half-planes μ f_n ∓ f_t ≥ 0 (non-negative), in space the Lorentz cone (μ f_n, f_x, f_y)
    d = G.shape[0]
    normal: list[int] = []  # column of each bounded normal force
    planar_rows: list[tuple[int, int, float]] = []  # tangent column, normal column, μ
    cones_3d: list[tuple[int, int, float]] = []
    k = 0
    for c in contacts:
        if c.normal_defined:
            rn = k + (0 if c.model == "frictionless" else (1 if planar else 2))
            normal.append(rn)
            if c.model != "frictionless":
                (planar_rows if planar else cones_3d).append((k, rn, c.friction))
        k += c.rows
    n_nn = len(normal) + 2 * len(planar_rows)
    A = np.zeros((d + n_nn + 3 * len(cones_3d), t))
    b = np.zeros(A.shape[0])
    A[:d] = G
    b[:d] = -w
    i = d + np.arange(len(normal))
    A[i, normal] = -1.0
    b[i] = -squeeze
    for j, (kt, rn, mu) in enumerate(planar_rows):
        r0 = d + len(normal) + 2 * j
        A[r0, kt], A[r0 + 1, kt] = 1.0, -1.0
        A[r0, rn] = A[r0 + 1, rn] = -mu
    for j, (kt, rn, mu) in enumerate(cones_3d):
        r0 = d + n_nn + 3 * j
        A[r0, rn], A[r0 + 1, kt], A[r0 + 2, kt + 1] = -mu, -1.0, -1.0
    cones: list[Any] = [clarabel.ZeroConeT(d)]
    if n_nn:
        cones.append(clarabel.NonnegativeConeT(n_nn))
    cones += [clarabel.SecondOrderConeT(3) for _ in cones_3d]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(_identity2(t), np.zeros(t), _csc(A), b, cones, settings)
    sol = solver.solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        raise SolverError(
            f"preload: no contact forces balance the object wrench {np.round(w, 4).tolist()} "
            f"with normal forces ≥ {squeeze} N inside the friction cones ({sol.status})"
        )
    return np.asarray(sol.x, dtype=float)


@lru_cache(maxsize=16)
def _identity2(t: int) -> Any:
    """``2 I`` (t × t) in CSC form: the preload's quadratic cost (Clarabel copies it)."""
    import scipy.sparse as sp

    return sp.csc_matrix((np.full(t, 2.0), np.arange(t), np.arange(t + 1)), shape=(t, t))


def _csc(M: Array) -> Any:
    """``M`` as a scipy CSC matrix, built from its nonzeros column by column."""
    import scipy.sparse as sp

    nz = M.T != 0
    rows = np.nonzero(nz)[1]
    indptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))])
    return sp.csc_matrix((M.T[nz], rows, indptr), shape=M.shape)


def geometric_share(gm: GraspModel, K_geo: Array) -> float:
    """``‖K_geo‖_F / ‖Sᵀ K S‖_F``: the relative size of the terms the paper neglects."""
    S = np.hstack([gm.J, -gm.G.T])
    return float(np.linalg.norm(K_geo) / max(float(np.linalg.norm(S.T @ gm.K @ S)), 1e-300))


def model_to_json(gm: GraspModel, geometric: bool = False) -> dict[str, Any]:
    """The ``geograsp model --json`` document (``A`` with geometric terms when asked)."""
    from geograsp.model.plant import build_plant

    K_geo = build_plant(gm).geometric_stiffness()
    lin = LinearModel.from_matrices(
        gm.J, gm.G, gm.K, gm.B, gm.Mh, gm.Mo, K_geo if geometric else None
    )
    return {
        "geometric": geometric,
        "geometric_stiffness_relative": geometric_share(gm, K_geo),
        "scene": str(gm.scene.path) if gm.scene.path else None,
        "plane": gm.scene.plane,
        "nv": gm.nv,
        "d": gm.d,
        "t": gm.t,
        "urdf": str(Path(gm.robot.urdf).resolve()),
        "q0": gm.q0.tolist(),
        "object_pose": {
            "position": gm.object_position.tolist(),
            "rotation": gm.object_rotation.tolist(),
        },
        "J": gm.J.tolist(),
        "G": gm.G.tolist(),
        "K": gm.K.tolist(),
        "B": gm.B.tolist(),
        "Mh": gm.Mh.tolist(),
        "Mo": gm.Mo.tolist(),
        "A": lin.A.tolist(),
        "B_tau": lin.B_tau.tolist(),
        "B_w": lin.B_w.tolist(),
        "C_t": lin.C_t.tolist(),
        "t_o": gm.t_o.tolist(),
        "tau_o": gm.tau_o.tolist(),
        "w_ext": gm.w_ext.tolist(),
        "contacts": [
            {
                "link": c.link,
                "model": c.model,
                "point": c.point.tolist(),
                "rotation": c.rotation.tolist(),
                "rows": c.rows,
                "distance": c.distance,
            }
            for c in gm.contacts
        ],
    }


def format_model(gm: GraspModel) -> str:
    """A short readable summary of a grasp model."""
    lines = [
        f"scene {gm.scene.path.name if gm.scene.path else '(inline)'}: "
        f"robot {Path(gm.robot.urdf).name}, "
        f"nv = {gm.nv}, d = {gm.d}, t = {gm.t}, {len(gm.contacts)} contacts"
        + (f", plane {gm.scene.plane}" if gm.scene.plane else ""),
    ]
    for i, c in enumerate(gm.contacts):
        lines.append(
            f"  c{i}: {c.link:<24} {c.model:<13} rows {c.rows}  point "
            f"{np.array2string(c.point, precision=4)}  "
            f"normal {np.array2string(c.rotation[:, 2], precision=3)}"
        )
    lines.append(
        f"  ‖J‖ = {np.linalg.norm(J := gm.J, 2):.4g}, rank J = {np.linalg.matrix_rank(J)}, "
        f"rank G = {np.linalg.matrix_rank(gm.G)}, object mass {gm.scene.object.mass:.4g} kg"
    )
    lines.append(f"  preload t_o: max normal {np.max(np.abs(gm.t_o)) if gm.t_o.size else 0:.4g} N")
    return "\n".join(lines)


def dumps(doc: dict[str, Any]) -> str:
    """JSON text of a document (NaN-free, nested lists)."""
    return json.dumps(doc, allow_nan=False)


__all__ = [
    "Contact",
    "GraspModel",
    "build_model",
    "dumps",
    "format_model",
    "frame_from_normal",
    "frames_from_normals",
    "geometric_share",
    "model_to_json",
    "preload",
    "row_directions",
    "skew",
    "spatial_inertia",
]
