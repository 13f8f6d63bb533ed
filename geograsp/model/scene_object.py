"""The object of a scene: pose, primitive shape, mass or density, inertia and centre of mass."""

from __future__ import annotations

import math

import numpy as np

from geograsp.errors import SceneError, described
from geograsp.model.fields import SHAPES, _matrix, _Node, _short, _spd, _vector
from geograsp.model.keys import SCENE_KEYS
from geograsp.model.scene_types import ObjectSpec

Array = np.ndarray


def quaternion_matrix(q: Array) -> Array:
    """The rotation matrix of the quaternion ``q = [x, y, z, w]`` (normalized first)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotation(node: _Node) -> np.ndarray:
    if node.has("rpy") and node.has("quaternion"):
        raise SceneError(
            node.field("rpy"), described("both rpy and quaternion"), "only one of them"
        )
    if node.has("quaternion"):
        q = node.vector("quaternion", 4)  # x y z w
        nq = np.linalg.norm(q)
        if abs(nq - 1.0) > 1e-2:
            # rounded unit quaternions ([0, 0, 0.71, 0.71]: norm 1.004) are normalized; a norm of
            # 1.07 is a mistyped component, and normalizing it turned the object without a word
            raise SceneError(
                node.field("quaternion"),
                q.tolist(),
                f"a unit quaternion [x, y, z, w] (its norm is {nq:.4g}; within 1e-2 of 1 it is "
                "normalized)",
            )
        return quaternion_matrix(q)
    if node.has("rpy"):
        r, p, y = node.vector("rpy", 3)
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        return np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
    return np.eye(3)


def _primitive_inertia(shape: str, size: tuple[float, ...], mass: float) -> np.ndarray:
    if shape == "box":
        x, y, z = size
        return mass / 12 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
    if shape == "sphere":
        (r,) = size
        return 0.4 * mass * r * r * np.eye(3)
    r, h = size
    if shape == "cylinder":
        ixx = mass * (3 * r * r + h * h) / 12
        return np.diag([ixx, ixx, 0.5 * mass * r * r])
    # capsule: cylinder + two hemispheres, axis z
    vc, vs = math.pi * r * r * h, 4 / 3 * math.pi * r**3
    mc, ms = mass * vc / (vc + vs), mass * vs / (vc + vs)
    izz = mc * r * r / 2 + ms * 2 * r * r / 5
    ixx = mc * (3 * r * r + h * h) / 12 + ms * (2 * r * r / 5 + h * h / 4 + 3 * h * r / 8)
    return np.diag([ixx, ixx, izz])


def _volume(shape: str, size: tuple[float, ...]) -> float:
    if shape == "box":
        return float(np.prod(size))
    if shape == "sphere":
        return 4 / 3 * math.pi * size[0] ** 3
    r, h = size
    return math.pi * r * r * h + (4 / 3 * math.pi * r**3 if shape == "capsule" else 0.0)


_SHAPE_SIZES = {
    "box": ("size", 3),
    "sphere": ("radius", 1),
    "cylinder": ("radius", 2),
    "capsule": ("radius", 2),
}


def _object(node: _Node) -> ObjectSpec:
    pose = node.node("pose", SCENE_KEYS["object.pose"]) if node.has("pose") else None
    position = pose.vector("position", 3) if pose and pose.has("position") else np.zeros(3)
    rotation = _rotation(pose) if pose else np.eye(3)
    shape: str | None = None
    size: tuple[float, ...] = ()
    if node.has("shape"):
        sh = node.node("shape", SCENE_KEYS["object.shape"])
        shape = sh.string("type", SHAPES)
        if shape == "box":
            size = tuple(float(x) for x in sh.vector("size", 3))
        elif shape == "sphere":
            size = (sh.number("radius", positive=True),)
        else:
            size = (sh.number("radius", positive=True), sh.number("length", positive=True))
        for i, s in enumerate(size):
            if s <= 0:
                raise SceneError(sh.field(f"size[{i}]"), s, "a positive length [m]")
    if node.has("mass") and node.has("density"):
        raise SceneError(
            node.field("density"), node.get("density"), "either mass or density, not both"
        )
    if node.has("density"):
        if shape is None:
            raise SceneError(
                node.field("density"), node.get("density"), "a shape to go with density"
            )
        mass = node.number("density", positive=True) * _volume(shape, size)
    else:
        mass = node.number("mass", positive=True)
    com = node.vector("com", 3) if node.has("com") else np.zeros(3)
    override: str | None = None
    if node.has("inertia"):
        v = node.get("inertia")
        if isinstance(v, str):
            if v != "identity":
                raise SceneError(
                    node.field("inertia"), v, "'identity', a list of 3 or a 3×3 matrix"
                )
            override = "identity"
            inertia = np.eye(3)
        elif isinstance(v, list) and len(v) == 3 and not isinstance(v[0], list):
            inertia = np.diag(_vector(v, node.field("inertia"), 3))
        else:
            inertia = _matrix(v, node.field("inertia"), 3)
        if override is None:
            _spd(inertia, node.field("inertia"))
            # a rigid body's principal moments obey I₃ ≤ I₁ + I₂ (mass is not negative)
            i1, i2, i3 = np.linalg.eigvalsh(inertia)
            if i3 > (i1 + i2) * (1 + 1e-9):
                raise SceneError(
                    node.field("inertia"),
                    inertia.tolist(),
                    f"the inertia of a rigid body: principal moments with I3 ≤ I1 + I2 "
                    f"(got {i1:.4g}, {i2:.4g}, {i3:.4g} [kg·m²])",
                )
    elif shape is not None:
        inertia = _primitive_inertia(shape, size, mass)
    else:
        raise SceneError(
            node.field("inertia"), described("nothing"), "an inertia or a shape to derive it from"
        )
    gravity = node.get("gravity", True)
    if not isinstance(gravity, bool):
        raise SceneError(node.field("gravity"), _short(gravity), "true or false")
    wrench = node.vector("wrench", 6) if node.has("wrench") else np.zeros(6)
    return ObjectSpec(
        position=position,
        rotation=rotation,
        shape=shape,
        size=size,
        mass=mass,
        com=com,
        inertia=inertia,
        inertia_override=override,
        gravity=gravity,
        wrench=wrench,
    )
