"""JSON Schemas of the scene and batch-spec formats, for editors and for checking files before
a run: ``geograsp schema scene`` / ``geograsp schema batch`` print them.

The models here are typed descriptions of the formats (pydantic v2): keys, types, defaults,
bounds and units. The readers (:func:`geograsp.model.parse_scene`,
:func:`geograsp.pipeline.batch.load_spec`) stay the one place files are validated, with their
one-line messages (field path, value, expectation, "did you mean") and the untrusted-input
limits; a test checks that every mapping here has exactly the keys its reader accepts
(:mod:`geograsp.model.keys`), that every shipped scene and spec validates against the models,
and that ``docs/scene.md`` and ``docs/batch.md`` name every key. pydantic is imported only by
this module (the ``schema`` command and the tests), not on the analysis path.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Matrix = list[list[float]]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Range = Positive | Annotated[list[Positive], Field(min_length=2, max_length=2)]
ContactModel = Literal["frictionless", "hard_finger", "soft_finger", "complete"]
Stiffness = Positive | list[Positive] | Matrix
Damping = NonNegative | Matrix


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PassiveJoint(_Strict):
    """A joint no actuator drives."""

    stiffness: Positive = Field(description="[N·m/rad or N/m]")
    damping: NonNegative = Field(0.0, description="[N·m·s/rad or N·s/m]")


class Synergies(_Strict):
    """Joints coupled to actuators: δq = S δz (rows: ``joints``, columns: actuators)."""

    joints: list[str] = Field(min_length=1, description="the rows of S")
    matrix: Matrix | None = Field(None, description="S, joints × actuators")
    csv: str | None = Field(None, description="S from a CSV file, relative to the scene")


class Actuation(_Strict):
    """How the joints are driven (default: one actuator a joint, URDF mimic joints coupled)."""

    mimic: bool = Field(True, description="honour the URDF's <mimic> joints")
    passive: dict[str, PassiveJoint] | None = Field(None, description="joint → its spring")
    synergies: Synergies | None = None


class Robot(_Strict):
    """The robot: exactly one of ``urdf`` and ``name``."""

    urdf: str | None = Field(None, description="URDF path, relative to the scene file")
    name: str | None = Field(None, description="an example-robot-data robot name")
    q0: dict[str, float] = Field(
        default_factory=dict,
        description="joint name → value [rad, m]; others: the SRDF reference posture, else "
        "Pinocchio's neutral",
    )
    inertia: Literal["model", "identity"] = Field(
        "model", description="identity: Mh = I (the paper's normalized case)"
    )
    actuation: Actuation | None = None


class Pose(_Strict):
    """A pose in the world."""

    position: Vec3 | None = Field(None, description="[m]")
    rpy: Vec3 | None = Field(None, description="roll, pitch, yaw [rad]")
    quaternion: Vec4 | None = Field(None, description="[x, y, z, w] (instead of rpy)")


class Shape(_Strict):
    """The object's primitive shape (axis z for cylinders and capsules)."""

    type: Literal["box", "cylinder", "sphere", "capsule"]
    size: Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = Field(
        None, description="box edge lengths [m]"
    )
    radius: Positive | None = Field(None, description="[m] (cylinder, capsule, sphere)")
    length: Positive | None = Field(None, description="[m] (cylinder, capsule)")


class ObjectSpec(_Strict):
    """The grasped object: mass or density, and an inertia or a shape to derive it from."""

    pose: Pose | None = None
    mass: Positive | None = Field(None, description="[kg]")
    density: Positive | None = Field(None, description="[kg/m³], with a shape")
    inertia: Literal["identity"] | Vec3 | Matrix | None = Field(
        None, description="3 values, a 3×3 matrix at the com [kg·m²], or identity"
    )
    com: Vec3 | None = Field(None, description="centre of mass, object axes [m]")
    shape: Shape | None = None
    gravity: bool = Field(True, description="include gravity in the object's wrench")
    wrench: Vec6 | None = Field(None, description="extra wrench, object axes [N, N·m]")


class Contact(_Strict):
    """A hand-placed contact."""

    link: str = Field(description="robot link")
    point: Vec3 | Literal["nearest"] = Field(
        "nearest",
        description="[m], or nearest: the point of the link's collision geometry nearest to "
        "the object (coal)",
    )
    frame: Literal["world", "link"] = Field("world", description="coordinates of point and normal")
    normal: Vec3 | None = Field(None, description="from the link into the object")
    axes: Literal["world"] | None = Field(None, description="world-aligned contact axes")
    model: ContactModel = "hard_finger"
    stiffness: Stiffness = Field(1.0, description="scalar, per-axis list or SPD matrix [N/m]")
    damping: Damping = Field(0.0, description="β of B = β K [s], or a matrix")
    friction: NonNegative = Field(0.5, description="Coulomb μ (> 0 unless frictionless)")
    torsional_friction: Positive = Field(
        0.005, description="μ_t [m]: torsion limit μ_t f_n (soft finger, complete)"
    )
    rolling_limit: Positive = Field(
        0.01, description="ρ [m]: rolling-moment limit ρ f_n (complete; soft finger in a plane)"
    )


class AutoContacts(_Strict):
    """Contacts found from collision geometry."""

    threshold: Positive = Field(0.01, description="search distance [m]")
    touch_tolerance: NonNegative = Field(
        0.0005, description="a candidate farther than this [m] is a gap (no force)"
    )
    model: ContactModel = "hard_finger"
    stiffness: Stiffness = Field(1.0, description="per candidate, shared among its points [N/m]")
    damping: Damping = Field(0.0, description="β of B = β K [s], or a matrix")
    friction: NonNegative = Field(0.5, description="Coulomb μ (> 0 unless frictionless)")
    torsional_friction: Positive = Field(0.005, description="μ_t [m]")
    rolling_limit: Positive = Field(0.01, description="ρ [m]")
    links: list[str] | None = Field(None, description="only these links' geometry")
    line_points: Annotated[int, Field(ge=1, le=16)] = Field(
        2, description="points along a line contact, end to end"
    )
    flatness: NonNegative = Field(
        1e-5, description="depth [m] within which a region touches along a line or patch"
    )


class Auto(_Strict):
    """``contacts: {auto: {...}}``."""

    auto: AutoContacts


class SensorNoise(_Strict):
    """Standard deviations of the sensor channels and the filter's process noise."""

    joint_position: Positive = Field(1e-4, description="[rad or m] per joint")
    joint_velocity: Positive = Field(1e-2, description="[rad/s or m/s] per joint")
    force: Positive = Field(0.05, description="[N] per contact-force row")
    moment: Positive = Field(1e-3, description="[N·m] per contact-moment row")
    object_position: Positive = Field(1e-3, description="[m] per coordinate")
    object_rotation: Positive = Field(1e-2, description="[rad] per coordinate")
    joint_acceleration: Positive = Field(
        1.0, description="unmodelled joint accelerations [rad/s² or m/s²] (process noise)"
    )
    object_acceleration: Positive = Field(1e-1, description="unmodelled [m/s²] (process noise)")
    object_angular_acceleration: Positive = Field(
        1.0, description="unmodelled [rad/s²] (process noise)"
    )


SensorSet = Literal["full", "joints", "joints+forces", "joints+object_pose"]


class Sensors(_Strict):
    """What the robot measures: the controllers then act on an observer's estimate."""

    set: SensorSet = Field("full", description="full | joints | joints+forces | joints+object_pose")
    noise: SensorNoise | None = None


class Scene(_Strict):
    """A geograsp scene file."""

    description: str | None = None
    robot: Robot
    plane: Literal["xy"] | None = Field(None, description="planar analysis (x, y, θ)")
    object: ObjectSpec
    contacts: list[Contact] | Auto
    squeeze: NonNegative = Field(0.0, description="minimum normal preload per contact [N]")
    max_normal_force: Positive | None = Field(
        None, description="largest normal preload [N] (default 4 max(squeeze, ‖f_ext‖))"
    )
    point_tolerance: Positive = Field(
        0.005,
        description="how far a given point may be from its link and from the object's surface, "
        "and a nearest link from the object [m]",
    )
    sensors: SensorSet | Sensors = Field(
        "full", description="the default sensor set of simulate (a name or {set, noise})"
    )


class GeneratedObject(_Strict):
    """Object rules of a generator: a number is fixed, [low, high] sampled uniformly."""

    shape: Literal["box", "cylinder", "sphere"] | None = None
    radius: Range | None = Field(None, description="[m]")
    length: Range | None = Field(None, description="[m]")
    size_x: Range | None = Field(None, description="[m]")
    size_y: Range | None = Field(None, description="[m]")
    size_z: Range | None = Field(None, description="[m]")
    mass: Range | None = Field(None, description="[kg]")
    density: Range | None = Field(None, description="[kg/m³]")


class Spread(_Strict):
    """Centre ± half-width, uniform per axis (world)."""

    center: Vec3 | None = None
    half_width: Vec3 | None = None


class GeneratedPose(_Strict):
    """Pose rules of a generator."""

    position: Spread | None = Field(None, description="[m]")
    rpy: Spread | None = Field(None, description="[rad]")


class Approach(_Strict):
    """The object slides along a direction until a link touches it (before the joints close)."""

    link: str = Field(description="the link the object moves onto (with collision geometry)")
    direction: Vec3 = Field(description="world axes, normalized; the object moves along it")
    travel: Positive = Field(0.1, description="[m] searched either side of the drawn position")


class Closing(_Strict):
    """The closing rule: each joint closes from its open value until its link touches."""

    joints: dict[str, float] = Field(description="joint → open value [rad, m], in order")
    penetration: NonNegative = Field(0.001, description="[m] inside the object")
    approach: Approach | None = None


class BatchSpec(_Strict):
    """A batch spec: a list of scene files, or a generator around a base scene."""

    description: str | None = None
    scenes: list[str] | None = Field(None, description="scene files, relative to the spec")
    base: str | None = Field(None, description="the generator's base scene")
    count: Annotated[int, Field(ge=1, le=10_000_000)] | None = Field(
        None, description="grasps of a generator"
    )
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = Field(
        0, description="grasp i draws from numpy.random.default_rng([seed, i])"
    )
    object: GeneratedObject | None = None
    pose: GeneratedPose | None = None
    closing: Closing | None = None
    contacts: list[Contact] | Auto | None = Field(None, description="replace the base's")
    contact_sets: list[list[Contact] | Auto] | None = Field(
        None, description="alternatives, one drawn per grasp"
    )


MODELS: dict[str, type[BaseModel]] = {"scene": Scene, "batch": BatchSpec}
"""The published schemas by name (``geograsp schema NAME``)."""


def json_schema(name: str) -> dict[str, Any]:
    """The JSON Schema of format ``name`` (``scene`` or ``batch``)."""
    schema = MODELS[name].model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema


def dumps(name: str) -> str:
    """:func:`json_schema` as indented JSON text."""
    return json.dumps(json_schema(name), indent=2, ensure_ascii=False)


__all__ = ["MODELS", "BatchSpec", "Scene", "dumps", "json_schema"]
