"""The keys of the scene and batch-spec formats, one tuple a mapping: what the readers accept
(:mod:`geograsp.model.scene`, :mod:`geograsp.pipeline.batch.spec`) and what the published JSON
Schemas (:mod:`geograsp.schema`) declare, checked equal by a test so the two cannot drift."""

from __future__ import annotations

SCENE_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "robot",
        "plane",
        "object",
        "contacts",
        "squeeze",
        "max_normal_force",
        "point_tolerance",
        "description",
        "sensors",
    ),
    "sensors": ("set", "noise"),
    "sensors.noise": (
        "joint_position",
        "joint_velocity",
        "force",
        "moment",
        "object_position",
        "object_rotation",
        "joint_acceleration",
        "object_acceleration",
        "object_angular_acceleration",
    ),
    "robot": ("urdf", "name", "q0", "inertia", "actuation"),
    "robot.actuation": ("mimic", "passive", "synergies"),
    "robot.actuation.passive{}": ("stiffness", "damping"),
    "robot.actuation.synergies": ("joints", "matrix", "csv"),
    "object": ("pose", "mass", "density", "inertia", "com", "shape", "gravity", "wrench"),
    "object.pose": ("position", "rpy", "quaternion"),
    "object.shape": ("type", "size", "radius", "length"),
    "contacts[]": (
        "link",
        "point",
        "frame",
        "normal",
        "axes",
        "model",
        "stiffness",
        "damping",
        "friction",
        "torsional_friction",
        "rolling_limit",
    ),
    "contacts": ("auto",),
    "contacts.auto": (
        "threshold",
        "touch_tolerance",
        "model",
        "stiffness",
        "damping",
        "friction",
        "torsional_friction",
        "rolling_limit",
        "links",
        "line_points",
        "flatness",
    ),
}
"""Scene keys by mapping: ``""`` the top level, ``contacts[]`` a hand-placed contact,
``contacts`` the ``{auto: ...}`` form, ``robot.actuation.passive{}`` one passive joint's entry."""

SPEC_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "scenes",
        "base",
        "count",
        "seed",
        "object",
        "pose",
        "closing",
        "contacts",
        "contact_sets",
        "description",
    ),
    "object": ("shape", "radius", "length", "size_x", "size_y", "size_z", "mass", "density"),
    "pose": ("position", "rpy"),
    "pose.position": ("center", "half_width"),
    "closing": ("joints", "penetration", "approach"),
    "closing.approach": ("link", "direction", "travel"),
}
"""Batch-spec keys by mapping (``pose.rpy`` has the keys of ``pose.position``)."""
