"""Scene files: a validated description of robot, configuration, object and contacts.

A scene is YAML (loaded with ``yaml.safe_load``: no object construction). Unknown keys are
errors that name the key and suggest the nearest valid one; every value is checked for type,
length and finiteness. See ``docs/scene.md`` for an annotated example.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from geograsp.errors import InputError, SceneError

CONTACT_MODELS: tuple[str, ...] = ("frictionless", "hard_finger", "soft_finger", "complete")
SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere", "capsule")
MAX_SCENE_BYTES = 1 << 20


def check_keys(
    data: Any,
    path: str,
    allowed: tuple[str, ...],
    error: type[InputError] = SceneError,
    root: str = "scene",
) -> dict[str, Any]:
    """``data`` as a mapping whose keys are all ``allowed``, else one ``error`` naming the
    dotted field (``root`` for the top level) and the nearest allowed key."""
    if not isinstance(data, dict):
        raise error(path or root, _short(data), "a mapping")
    for k in data:
        if not isinstance(k, str) or k not in allowed:
            near = difflib.get_close_matches(str(k), allowed, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise error(_join(path, str(k)), "an unknown key", f"one of {sorted(allowed)}{hint}")
    return data


class _Node:
    """A mapping read from YAML, with its dotted path for error messages."""

    def __init__(self, data: Any, path: str, allowed: tuple[str, ...]) -> None:
        self.data = check_keys(data, path, allowed)
        self.path = path

    def has(self, key: str) -> bool:
        return key in self.data and self.data[key] is not None

    def get(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def field(self, key: str) -> str:
        return _join(self.path, key)

    def node(self, key: str, allowed: tuple[str, ...]) -> _Node:
        return _Node(self.data.get(key), self.field(key), allowed)

    def number(
        self, key: str, default: float | None = None, positive: bool = False, nonneg: bool = False
    ) -> float:
        if key not in self.data:
            if default is None:
                raise SceneError(self.field(key), "nothing", "a number (required)")
            return default
        return _number(self.data[key], self.field(key), positive, nonneg)

    def string(
        self, key: str, choices: tuple[str, ...] | None = None, default: str | None = None
    ) -> str:
        if key not in self.data:
            if default is None:
                raise SceneError(self.field(key), "nothing", "a string (required)")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise SceneError(self.field(key), _short(v), "a string")
        if choices is not None and v not in choices:
            near = difflib.get_close_matches(v, choices, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SceneError(self.field(key), v, f"one of {list(choices)}{hint}")
        return v

    def vector(self, key: str, length: int) -> np.ndarray:
        return _vector(self.data.get(key), self.field(key), length)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _short(v: Any) -> Any:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _number(v: Any, fld: str, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(fld, _short(v), "a number")
    x = float(v)
    if not math.isfinite(x):
        raise SceneError(fld, v, "a finite number")
    if positive and x <= 0:
        raise SceneError(fld, v, "a positive number")
    if nonneg and x < 0:
        raise SceneError(fld, v, "a non-negative number")
    return x


def _vector(v: Any, fld: str, length: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)):
        raise SceneError(fld, _short(v), f"a list of {length} numbers")
    if len(v) != length:
        raise SceneError(fld, _short(v), f"a list of {length} numbers (got {len(v)})")
    return np.array([_number(x, f"{fld}[{i}]") for i, x in enumerate(v)])


def _matrix(v: Any, fld: str, n: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise SceneError(fld, _short(v), f"a {n}×{n} matrix (list of {n} rows)")
    return np.array([_vector(r, f"{fld}[{i}]", n) for i, r in enumerate(v)])


def _spd(M: np.ndarray, fld: str) -> np.ndarray:
    if np.linalg.norm(M - M.T) > 1e-9 * max(float(np.linalg.norm(M)), 1e-300):
        raise SceneError(fld, M.tolist(), "a symmetric matrix")
    ev = np.linalg.eigvalsh(M)
    if ev.min() <= 0:
        raise SceneError(
            fld, M.tolist(), f"a positive definite matrix (min eigenvalue {ev.min():.3g})"
        )
    return M


@dataclass(frozen=True)
class RobotSpec:
    """Where the robot comes from and its configuration.

    Attributes:
        urdf: absolute URDF path, or None when ``name`` is given.
        name: an example-robot-data robot name, or None.
        q0: joint name → value [rad or m] (unnamed joints take the neutral value).
        inertia: ``"model"`` (crba at q0) or ``"identity"`` (the paper's normalized case).
    """

    urdf: Path | None
    name: str | None
    q0: dict[str, float]
    inertia: str


@dataclass(frozen=True)
class ObjectSpec:
    """The grasped object: pose (world), inertia, shape, loads.

    Attributes:
        position: origin of the object frame in world [m].
        rotation: 3×3 rotation of the object frame in world.
        shape: primitive type (box, cylinder, sphere, capsule) or None.
        size: primitive dimensions [m]: box (x, y, z); cylinder/capsule (radius, length);
            sphere (radius,).
        mass: [kg]. ``com``: centre of mass in object axes [m]. ``inertia``: 3×3 at the com
            [kg·m²].
        inertia_override: ``"identity"`` for the paper's normalized Mo, else None.
        gravity: include gravity in the object's external wrench.
        wrench: extra external wrench on the object, object axes at the origin [N, N·m].
    """

    position: np.ndarray
    rotation: np.ndarray
    shape: str | None
    size: tuple[float, ...]
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    inertia_override: str | None
    gravity: bool
    wrench: np.ndarray


@dataclass(frozen=True)
class ContactSpec:
    """One contact placed by hand.

    Attributes:
        link: robot link (body) name.
        point: contact point [m] in ``frame`` coordinates, or None for the nearest point of the
            link's collision geometry to the object (found with coal).
        frame: ``world`` or ``link``: coordinates of ``point`` and ``normal``.
        normal: contact normal pointing from the link into the object, or None.
        axes: ``world`` for world-aligned contact axes (the paper's planar case), or None.
        model: contact model (rows: frictionless [fz]; hard finger [fx fy fz]; soft finger
            [fx fy fz mz]; complete [fx fy fz mx my mz]).
        stiffness: r×r SPD stiffness in contact axes [N/m, N·m/rad].
        damping: r×r damping [N·s/m] (β K when given as β).
        friction: Coulomb coefficient μ [-].
    """

    link: str
    point: np.ndarray | None
    frame: str
    normal: np.ndarray | None
    axes: str | None
    model: str
    stiffness: Any
    damping: Any
    friction: float


@dataclass(frozen=True)
class AutoContacts:
    """Contacts found from collision geometry: every robot geometry within ``threshold`` [m]
    of the object gets one contact at its witness point, normal from coal."""

    threshold: float
    model: str
    stiffness: Any
    damping: Any
    friction: float
    links: tuple[str, ...] | None


@dataclass(frozen=True)
class Scene:
    """A validated scene file."""

    path: Path | None
    text: str
    robot: RobotSpec
    plane: str | None
    object: ObjectSpec
    contacts: tuple[ContactSpec, ...]
    auto: AutoContacts | None
    squeeze: float
    point_tolerance: float = field(default=0.005)

    @property
    def d(self) -> int:
        """Object dofs: 3 in a plane, 6 in space."""
        return 3 if self.plane else 6


def _rotation(node: _Node) -> np.ndarray:
    if node.has("rpy") and node.has("quaternion"):
        raise SceneError(node.field("rpy"), "both rpy and quaternion", "only one of them")
    if node.has("quaternion"):
        q = node.vector("quaternion", 4)  # x y z w
        nq = np.linalg.norm(q)
        if nq < 1e-9:
            raise SceneError(
                node.field("quaternion"), q.tolist(), "a non-zero quaternion [x, y, z, w]"
            )
        x, y, z, w = q / nq
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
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
    pose = node.node("pose", ("position", "rpy", "quaternion")) if node.has("pose") else None
    position = pose.vector("position", 3) if pose and pose.has("position") else np.zeros(3)
    rotation = _rotation(pose) if pose else np.eye(3)
    shape: str | None = None
    size: tuple[float, ...] = ()
    if node.has("shape"):
        sh = node.node("shape", ("type", "size", "radius", "length"))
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
    elif shape is not None:
        inertia = _primitive_inertia(shape, size, mass)
    else:
        raise SceneError(
            node.field("inertia"), "nothing", "an inertia or a shape to derive it from"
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


def model_rows(model: str, planar: bool) -> int:
    """Number of force rows of a contact model (in space, or in a plane)."""
    if planar:
        return {"frictionless": 1, "hard_finger": 2, "soft_finger": 3, "complete": 3}[model]
    return {"frictionless": 1, "hard_finger": 3, "soft_finger": 4, "complete": 6}[model]


def _stiffness_value(v: Any, fld: str) -> Any:
    """Keep the raw stiffness (scalar, per-axis list or matrix); sized and checked later."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return _number(v, fld, positive=True)
    if isinstance(v, list) and v and not isinstance(v[0], list):
        vec = np.array([_number(x, f"{fld}[{i}]", positive=True) for i, x in enumerate(v)])
        return vec
    if isinstance(v, list) and v:
        return _matrix(v, fld, len(v))
    raise SceneError(fld, _short(v), "a positive number, a per-axis list or a matrix")


def _damping_value(v: Any, fld: str) -> Any:
    if v is None:
        return 0.0
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return _number(v, fld, nonneg=True)
    if isinstance(v, list) and v and isinstance(v[0], list):
        return _matrix(v, fld, len(v))
    raise SceneError(fld, _short(v), "β (B = β K, [s]) or a damping matrix")


def contact_matrices(
    stiffness: Any, damping: Any, rows: int, fld: str
) -> tuple[np.ndarray, np.ndarray]:
    """Sized stiffness K_i and damping B_i of one contact, checked (K SPD, im B = im K)."""
    if isinstance(stiffness, float):
        K = stiffness * np.eye(rows)
    elif stiffness.ndim == 1:
        if stiffness.size != rows:
            raise SceneError(f"{fld}.stiffness", stiffness.tolist(), f"{rows} per-axis values")
        K = np.diag(stiffness)
    else:
        if stiffness.shape != (rows, rows):
            raise SceneError(
                f"{fld}.stiffness", f"a {stiffness.shape} matrix", f"a {rows}×{rows} matrix"
            )
        K = _spd(stiffness, f"{fld}.stiffness")
    if isinstance(damping, float):
        B = damping * K
    else:
        if damping.shape != (rows, rows):
            raise SceneError(
                f"{fld}.damping", f"a {damping.shape} matrix", f"a {rows}×{rows} matrix"
            )
        B = damping
        if np.linalg.matrix_rank(B) != rows:
            raise SceneError(f"{fld}.damping", B.tolist(), "a matrix with im B = im K (full rank)")
    return K, B


def _contact(c: _Node, planar: bool) -> ContactSpec:
    link = c.string("link")
    frame = c.string("frame", ("world", "link"), "world")
    point = None
    pv = c.get("point")
    if pv is None or pv == "nearest":
        point = None
    else:
        point = c.vector("point", 3)
    normal = None
    axes = None
    if c.has("normal") and c.has("axes"):
        raise SceneError(c.field("axes"), c.get("axes"), "either normal or axes, not both")
    if c.has("normal"):
        normal = c.vector("normal", 3)
        if np.linalg.norm(normal) < 1e-9:
            raise SceneError(
                c.field("normal"), normal.tolist(), "a non-zero vector into the object"
            )
        normal = normal / np.linalg.norm(normal)
    elif c.has("axes"):
        axes = c.string("axes", ("world",))
    elif point is not None:
        raise SceneError(c.field("normal"), "nothing", "a normal into the object, or axes: world")
    model = c.string("model", CONTACT_MODELS, "hard_finger")
    if planar and axes is None and normal is not None and abs(normal[2]) > 1e-9:
        raise SceneError(
            c.field("normal"), normal.tolist(), "an in-plane normal (z = 0) for plane: xy"
        )
    if planar and axes == "world" and model == "frictionless":
        raise SceneError(c.field("model"), model, "a model with in-plane rows for axes: world")
    stiffness = _stiffness_value(c.get("stiffness", 1.0), c.field("stiffness"))
    damping = _damping_value(c.get("damping", 0.0), c.field("damping"))
    friction = c.number("friction", 0.5, nonneg=True)
    rows = model_rows(model, planar)
    contact_matrices(stiffness, damping, rows, c.path)
    return ContactSpec(
        link=link,
        point=point,
        frame=frame,
        normal=normal,
        axes=axes,
        model=model,
        stiffness=stiffness,
        damping=damping,
        friction=friction,
    )


def parse_scene(data: Any, path: Path | None = None, text: str = "") -> Scene:
    """Validate a scene given as parsed YAML (a mapping).

    Raises:
        SceneError: the first problem found, naming the field, the value and what was expected.
    """
    top = _Node(
        data,
        "",
        ("robot", "plane", "object", "contacts", "squeeze", "point_tolerance", "description"),
    )
    base = path.parent if path is not None else Path.cwd()
    rn = top.node("robot", ("urdf", "name", "q0", "inertia"))
    if rn.has("urdf") == rn.has("name"):
        raise SceneError(
            "robot", "both or neither of urdf and name", "exactly one of robot.urdf, robot.name"
        )
    urdf = None
    name = None
    if rn.has("urdf"):
        u = rn.string("urdf")
        urdf = (base / u).resolve()
    else:
        name = rn.string("name")
    q0: dict[str, float] = {}
    if rn.has("q0"):
        qn = rn.get("q0")
        if not isinstance(qn, dict):
            raise SceneError("robot.q0", _short(qn), "a mapping joint name → value")
        for k, v in qn.items():
            q0[str(k)] = _number(v, f"robot.q0.{k}")
    inertia = rn.string("inertia", ("model", "identity"), "model")
    plane = None
    if top.has("plane"):
        plane = top.string("plane", ("xy",))
    obj = _object(
        top.node(
            "object", ("pose", "mass", "density", "inertia", "com", "shape", "gravity", "wrench")
        )
    )
    contacts: list[ContactSpec] = []
    auto = None
    cv = top.get("contacts")
    keys = ("link", "point", "frame", "normal", "axes", "model", "stiffness", "damping", "friction")
    if isinstance(cv, dict):
        an = _Node(cv, "contacts", ("auto",)).node(
            "auto", ("threshold", "model", "stiffness", "damping", "friction", "links")
        )
        model = an.string("model", CONTACT_MODELS, "hard_finger")
        links = an.get("links")
        if links is not None and not (
            isinstance(links, list) and all(isinstance(x, str) for x in links)
        ):
            raise SceneError("contacts.auto.links", _short(links), "a list of link names")
        stiff = _stiffness_value(an.get("stiffness", 1.0), an.field("stiffness"))
        damp = _damping_value(an.get("damping", 0.0), an.field("damping"))
        contact_matrices(stiff, damp, model_rows(model, plane is not None), "contacts.auto")
        auto = AutoContacts(
            threshold=an.number("threshold", 0.01, positive=True),
            model=model,
            stiffness=stiff,
            damping=damp,
            friction=an.number("friction", 0.5, nonneg=True),
            links=tuple(links) if links else None,
        )
        if plane is not None:
            raise SceneError(
                "contacts.auto", "automatic contacts", "hand-placed contacts in plane: xy"
            )
    elif isinstance(cv, list) and cv:
        for i, c in enumerate(cv):
            contacts.append(_contact(_Node(c, f"contacts[{i}]", keys), plane is not None))
    else:
        raise SceneError("contacts", _short(cv), "a non-empty list of contacts or {auto: {...}}")
    squeeze = top.number("squeeze", 0.0, nonneg=True)
    tol = top.number("point_tolerance", 0.005, positive=True)
    return Scene(
        path=path,
        text=text,
        robot=RobotSpec(urdf=urdf, name=name, q0=q0, inertia=inertia),
        plane=plane,
        object=obj,
        contacts=tuple(contacts),
        auto=auto,
        squeeze=squeeze,
        point_tolerance=tol,
    )


def read_yaml_file(
    path: Path, fld: str, what: str, max_bytes: int, error: type[InputError] = SceneError
) -> tuple[str, Any]:
    """The text and the parsed YAML of a user's file, or one clear ``error`` naming ``fld``:
    missing, larger than ``max_bytes``, not UTF-8, or invalid YAML (with its line). Safe
    loading only (no Python objects)."""
    if not path.is_file():
        raise error(fld, str(path), f"an existing {what}")
    size = path.stat().st_size
    if size > max_bytes:
        raise error(fld, f"{path} ({size} bytes)", f"at most {max_bytes} bytes")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise error(fld, str(path), f"a readable UTF-8 file ({type(e).__name__})") from None
    try:
        return text, yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(fld, f"{path.name}: invalid YAML{where}", "a YAML mapping") from None


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Raises:
        SceneError: missing or unreadable file, YAML syntax error, or any invalid field.
    """
    p = Path(path)
    text, data = read_yaml_file(p, "scene", "scene file", MAX_SCENE_BYTES)
    return parse_scene(data, p.resolve(), text)


__all__ = [
    "CONTACT_MODELS",
    "AutoContacts",
    "ContactSpec",
    "ObjectSpec",
    "RobotSpec",
    "Scene",
    "check_keys",
    "contact_matrices",
    "load_scene",
    "model_rows",
    "parse_scene",
    "read_yaml_file",
]
