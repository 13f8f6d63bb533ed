"""Grasp generation: parameters drawn from numpy.random.default_rng([seed, grasp_id]) around the
base scene, and the closing rule that closes joints until their links touch the object."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import InputError, described
from geograsp.pipeline.batch.spec import BatchSpec, _check_closing_joints, _range

Array = np.ndarray


def _rpy_of_quaternion(q: Any) -> list[float]:
    """Roll, pitch, yaw [rad] of the quaternion ``[x, y, z, w]`` in the scene's convention
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    from geograsp.model.scene_object import quaternion_matrix

    R = quaternion_matrix(np.asarray(q, dtype=float))
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, float(R[2, 0]))))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return [roll, pitch, yaw]


def _draw(rng: np.random.Generator, lohi: tuple[float, float]) -> float:
    lo, hi = lohi
    return float(lo if hi == lo else rng.uniform(lo, hi))


def generate(spec: BatchSpec, grasp_id: int) -> tuple[dict[str, Any], dict[str, float | str]]:
    """Scene data (a mapping for :func:`geograsp.model.parse_scene`) and the generated
    parameters of grasp ``grasp_id``."""
    import pickle

    rng = np.random.default_rng([spec.seed, grasp_id])
    # a deep copy of the plain YAML data: a pickle round trip takes a third of copy.deepcopy
    data = pickle.loads(pickle.dumps(spec.base_data, pickle.HIGHEST_PROTOCOL))
    obj = data.setdefault("object", {})
    params: dict[str, float | str] = {"shape": spec.object["shape"]}
    shape = spec.object["shape"]
    defaults = obj.get("shape") or {}
    # a dimension the spec does not give is the base scene's (load_spec checked it has one)
    if shape == "box":
        size = [
            _draw(
                rng, _range(spec.object.get(f"size_{a}") or defaults["size"][i], f"object.size_{a}")
            )
            for i, a in enumerate("xyz")
        ]
        obj["shape"] = {"type": "box", "size": size}
        params.update(size_x=size[0], size_y=size[1], size_z=size[2])
    else:
        radius = _draw(
            rng, _range(spec.object.get("radius") or defaults["radius"], "object.radius")
        )
        params["radius"] = radius
        if shape == "cylinder":
            length = _draw(
                rng, _range(spec.object.get("length") or defaults["length"], "object.length")
            )
            obj["shape"] = {"type": "cylinder", "radius": radius, "length": length}
            params["length"] = length
        else:
            obj["shape"] = {"type": "sphere", "radius": radius}
    for key in ("mass", "density"):
        if key in spec.object:
            obj.pop("mass", None)
            obj.pop("density", None)
            obj[key] = _draw(rng, _range(spec.object[key], f"object.{key}"))
            params[key] = obj[key]
    pose = obj.setdefault("pose", {})
    # a base pose given by quaternion is the rpy rule's default centre, and is kept as it is
    # when no rule turns it (it was replaced by rpy [0, 0, 0]: the object turned silently)
    base = dict(pose)
    if "quaternion" in pose and "rpy" not in pose:
        base["rpy"] = _rpy_of_quaternion(pose["quaternion"])
    for key in ("position", "rpy"):
        rule = spec.pose.get(key)
        center = np.array(
            rule.get("center", base.get(key, [0.0, 0.0, 0.0]))
            if rule
            else base.get(key, [0.0, 0.0, 0.0]),
            dtype=float,
        )
        half = np.array(rule.get("half_width", [0.0, 0.0, 0.0]) if rule else [0.0] * 3, dtype=float)
        value = center + half * rng.uniform(-1.0, 1.0, 3)
        if key == "position" or rule or "quaternion" not in pose:
            pose[key] = value.tolist()
        for a, v in zip("xyz", value, strict=True):
            params[f"{'pos' if key == 'position' else 'rpy'}_{a}"] = float(v)
    if "quaternion" in pose and "rpy" in pose:
        pose.pop("quaternion")
    if spec.contacts is not None:
        data["contacts"] = spec.contacts
    if spec.contact_sets:  # drawn last: the object and pose draws stay those of older specs
        k = int(rng.integers(len(spec.contact_sets)))
        data["contacts"] = pickle.loads(pickle.dumps(spec.contact_sets[k], pickle.HIGHEST_PROTOCOL))
        params["contact_set"] = k
    return data, params


@dataclass(frozen=True)
class Closed:
    """What the closing rule did to a drawn grasp: the joint values it found (the followers'
    included) [rad, m] and the object's offset along ``closing.approach.direction`` [m] (None
    without an approach)."""

    angles: dict[str, float]
    approach: float | None


def _close_joints(data: dict[str, Any], spec: BatchSpec, path: Path | None) -> Closed:
    """With ``closing.approach``, first slide the object along its direction (world axes) from
    the drawn position until the approach link is ``penetration`` inside it (:func:`_approach`;
    every closing joint at its open value). Then close the ``closing.joints`` in order until
    their link touches the object: each starts at
    its open value and moves towards the base q0 value (and on, to the joint limit); Brent's
    method on ``distance + penetration = 0`` for the geometry carried by the joint. A link
    already deeper than ``penetration`` at the open value opens on, towards its other limit,
    until it touches (it stays open when even that limit leaves it inside). A mimic
    leader (when the scene honours mimic joints) carries its followers, ``q_f = k q + c``,
    and their geometries count. A joint whose own links never touch closes until anything it
    moves touches (its subtree: the Panda's elbow, whose forearm body never reaches the
    cylinder, stopped at its limit with the wrist 40–180 mm inside the object).

    Raises:
        SceneError: from :func:`_approach`: naming ``closing.approach`` (the link is not
            reached within the travel) or ``closing.approach.direction`` (a reversed one).
    """
    import pinocchio as pin
    from scipy.optimize import brentq

    from geograsp.model.coal_distance import DistanceQuery
    from geograsp.model.geometry import _set_q0, object_geometry
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene

    assert spec.closing is not None
    scene = parse_scene(data, path)
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    m = robot._model
    d = m.createData()
    q = _set_q0(robot, scene)
    pose = pin.SE3(scene.object.rotation, scene.object.position)
    dist = DistanceQuery(object_geometry(scene), pose)
    pen = float(spec.closing.get("penetration", 0.001))
    fk, oMi = pin.forwardKinematics, d.oMi
    angles: dict[str, float] = {}
    carried: dict[int, list[tuple[Any, Any, int]]] = {}  # joint → (geometry, placement, joint)
    for go in robot.geometries:
        carried.setdefault(go.joint, []).append((go.geometry, go.placement, go.joint))
    followers = _mimic_followers(robot, scene)
    _check_closing_joints(spec.closing["joints"], robot.joint_names, followers)
    led: dict[str, list[tuple[str, float, float]]] = {}  # leader → its (follower, k, c)
    for fn, (lead, k, c) in followers.items():
        led.setdefault(lead, []).append((fn, k, c))
    offset = None
    ap = spec.closing.get("approach")
    if ap is not None:
        for jname, open_value in spec.closing["joints"].items():  # every finger open
            q[m.joints[m.getJointId(jname)].idx_q] = open_value
            for fn, k, c in led.get(jname, []):
                q[m.joints[m.getJointId(fn)].idx_q] = k * open_value + c
        fk(m, d, q)
        link = [
            (g.geometry, oMi[g.joint] * g.placement)
            for g in robot.geometries
            if g.link == ap["link"]
        ]
        u = np.asarray(ap["direction"], dtype=float)
        offset = _approach(
            lambda s: min(dist(g, _shifted(M, -s * u)) for g, M in link) + pen, ap, pen
        )
        pose = pin.SE3(pose.rotation, pose.translation + offset * u)
        dist = DistanceQuery(object_geometry(scene), pose)
        data["object"]["pose"]["position"] = pose.translation.tolist()
        q = _set_q0(robot, scene)
    for jname, open_value in spec.closing["joints"].items():
        jid = m.getJointId(jname)
        j = m.joints[jid]
        mine = led.get(jname, [])
        moved = [(m.joints[m.getJointId(fn)].idx_q, k, c, fn) for fn, k, c in mine]
        geoms = list(carried.get(jid, []))  # the geometries carried by this joint's body
        for fn, _, _ in mine:  # and by the followers it moves
            geoms += carried.get(m.getJointId(fn), [])
        if not geoms or j.nq != 1:
            continue
        lo, hi = float(m.lowerPositionLimit[j.idx_q]), float(m.upperPositionLimit[j.idx_q])
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
            lo, hi = -math.pi, math.pi
        target = float(q[j.idx_q])  # the base scene's value
        start = float(open_value)
        far = hi if target >= start else lo
        iq = j.idx_q

        def f(
            a: float,
            iq: int = iq,
            geoms: list[tuple[Any, Any, int]] = geoms,
            moved: list[tuple[int, float, float, str]] = moved,
        ) -> float:
            q[iq] = a
            for fq, k, c, _ in moved:
                q[fq] = k * a + c
            fk(m, d, q)
            if len(geoms) == 1:  # the common case, without a generator (~100 calls a grasp)
                g, M, jj = geoms[0]
                return dist(g, oMi[jj] * M) + pen
            return min(dist(g, oMi[jj] * M) for g, M, jj in geoms) + pen

        f0, f1 = f(start), f(far)
        if f1 > 0 < f0:  # its own links never touch: anything it moves stops it
            tops = [jid, *(m.getJointId(fn) for fn, _, _ in mine)]
            geoms = [g for t in tops for jj in m.subtrees[t] for g in carried.get(jj, [])]
            f = functools.partial(f, geoms=geoms)
            f0, f1 = f(start), f(far)
        if f0 < 0:  # inside at the open value: open on, towards the other limit, until it
            # just touches (a sampled pose that buries a link is not a grasp of it)
            back = lo if far == hi else hi
            root = float(brentq(f, back, start, xtol=1e-5, maxiter=60)) if f(back) > 0 else start
        elif f0 == 0:  # touching
            root = start
        elif f1 > 0:  # never touches: leave it fully closed
            root = far
        else:
            # Brent's method on the bracket; 1e-5 rad moves a phalanx by well under the
            # penetration tolerance (≤ 1 µm at 0.1 m)
            root = float(brentq(f, start, far, xtol=1e-5, maxiter=60))
        angles[jname] = root
        q[iq] = root
        for fq, k, c, fn in moved:
            angles[fn] = q[fq] = k * root + c
    data.setdefault("robot", {}).setdefault("q0", {}).update(angles)
    return Closed(angles, offset)


def _shifted(M: Any, dp: Array) -> Any:
    """The SE3 ``M`` translated by ``dp`` (world) [m]."""
    import pinocchio as pin

    return pin.SE3(M.rotation, M.translation + dp)


def _approach(gap: Any, ap: dict[str, Any], pen: float) -> float:
    """The offset ``s`` [m] along the approach direction nearest the drawn pose at which
    ``gap(s)`` (the approach link's signed distance to the object moved by ``s``, plus the
    penetration) reaches zero: a link clear of the object at ``s = 0`` is met ahead, stepping
    forward a twentieth of the travel at a time up to ``+travel``; a link inside it is left
    behind, stepping back down to ``−travel``; then Brent's method on that step (to 1 µm).

    Raises:
        SceneError: naming ``closing.approach``: the link is not reached within the travel, or
            naming ``closing.approach.direction``: the link is inside the object and moving
            along the direction makes it shallower (the direction points away from the link).
    """
    from scipy.optimize import brentq

    from geograsp.errors import SceneError

    travel = float(ap["travel"])
    h = travel / 20
    g0 = gap(0.0)
    if g0 <= 0:
        dg = gap(min(h, 1e-3)) - g0
        if not dg < 0:
            raise SceneError(
                "closing.approach.direction",
                described(
                    f"{ap['direction']}, moving along which the object leaves link {ap['link']} "
                    "(inside it at the drawn pose)"
                ),
                "a direction along which the object moves onto the link",
            )
    step = h if g0 > 0 else -h
    a, ga = 0.0, g0
    while abs(a) < travel:
        b = max(-travel, min(travel, a + step))
        gb = gap(b)
        if (gb <= 0) != (ga <= 0):
            lo, hi = min(a, b), max(a, b)
            return float(brentq(gap, lo, hi, xtol=1e-6, maxiter=60))
        a, ga = b, gb
    where = "still inside the object" if g0 <= 0 else f"{ga - pen:.3g} m from the object"
    moved = "back against" if g0 <= 0 else "along"
    raise SceneError(
        "closing.approach",
        described(
            f"link {ap['link']} {where} after moving it {travel:.3g} m {moved} the direction"
        ),
        "a drawn pose within the travel of touching it (a larger travel?)",
    )


def _mimic_followers(robot: Any, scene: Any) -> dict[str, tuple[str, float, float]]:
    """``follower → (leader, k, c)`` of the robot's one-dof mimic joints (empty when the scene
    sets ``robot.actuation.mimic: false``)."""
    from geograsp.model.actuation import urdf_mimic

    if not scene.robot.actuation.mimic:
        return {}
    m = robot._model
    one = {m.names[j] for j in range(1, m.njoints) if m.joints[j].nq == 1}
    return {f: (lead, k, c) for f, lead, k, c in urdf_mimic(robot.urdf) if {f, lead} <= one}


def _check_generator(spec: BatchSpec) -> None:
    """What every generated grasp shares is checked once, before the batch: the scene structure
    (the first grasp's scene must parse: only sizes, masses and poses vary, and those were
    checked when the spec was read), the robot, and the closing rule's joints. A mistake there
    is one error up front instead of a failed row for every grasp.

    Raises:
        InputError: the scene's own error (naming its field), the robot's, or one naming
            ``closing.joints`` with the robot's joints.
    """
    from geograsp.model import parse_scene
    from geograsp.model.geometry import outside_limits
    from geograsp.model.robot import load_robot

    if spec.scenes:
        return
    data, _ = generate(spec, 0)
    # each alternative first (grasp 0 carries one of them: its mistake would be named
    # `contacts…`, a key the spec does not have)
    for i, contacts in enumerate(spec.contact_sets):
        try:
            parse_scene({**data, "contacts": contacts}, spec.base)
        except InputError as e:  # the scene's field, named as the spec's
            fld = e.field.removeprefix("contacts")
            raise InputError(f"contact_sets[{i}]{fld}", e.value, e.expected) from None
    scene = parse_scene(data, spec.base)
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    _check_closing_joints(
        (spec.closing or {}).get("joints", {}), robot.joint_names, _mimic_followers(robot, scene)
    )
    for jname, value in (spec.closing or {}).get("joints", {}).items():
        outside = outside_limits(robot, jname, float(value))  # each grasp would fail on it
        if outside is not None:
            raise InputError(f"closing.joints.{jname}", value, f"an open value {outside}")
    ap = (spec.closing or {}).get("approach")
    links = sorted({g.link for g in robot.geometries})
    if ap and ap["link"] not in links:
        raise InputError(
            "closing.approach.link",
            ap["link"],
            f"a link of the robot with collision geometry: {', '.join(links)}",
        )
