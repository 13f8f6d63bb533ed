"""Scene files: a validated description of robot, configuration, object and contacts.

A scene is YAML (a safe loader: no object construction). Unknown keys are errors that name
the key and suggest the nearest valid one, a key given twice is an error naming both lines;
every value is checked for type, length and finiteness. See ``docs/scene.md`` for an
annotated example.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import SceneError, described, kind_of, warn
from geograsp.model.actuation import ActuationSpec
from geograsp.model.fields import (
    CONTACT_MODELS,
    MAX_SCENE_BYTES,
    MAX_YAML_DEPTH,
    SHAPES,
    _Node,
    _number,
    _short,
    check_keys,
    read_yaml_file,
    resolved_path,
)
from geograsp.model.keys import SCENE_KEYS
from geograsp.model.scene_actuation import parse_actuation
from geograsp.model.scene_contacts import (
    FLATNESS,
    LINE_POINTS,
    ROLLING_LIMIT,
    TORSIONAL_FRICTION,
    TOUCH_TOLERANCE,
    _contact,
    _damping_value,
    _stiffness_value,
    contact_matrices,
    friction_coefficient,
    model_rows,
)
from geograsp.model.scene_object import _object
from geograsp.model.scene_types import AutoContacts, ContactSpec, ObjectSpec, RobotSpec, Scene

Array = np.ndarray


def parse_scene(data: Any, path: Path | None = None, text: str = "") -> Scene:
    """Validate a scene given as parsed YAML (a mapping).

    A mapping built in Python may hold numpy numbers and arrays and paths where a YAML file
    has numbers, lists and strings; they are taken as those.

    Raises:
        SceneError: the first problem found, naming the field, the value and what was expected.
    """
    data = _plain(data)
    top = _Node(data, "", SCENE_KEYS[""], path.name if path is not None else "")
    if top.has("description"):
        top.string("description")  # free text, but text: a list or mapping is a mistake
    base = path.parent if path is not None else Path.cwd()
    rn = top.node("robot", SCENE_KEYS["robot"])
    if rn.has("urdf") == rn.has("name"):
        raise SceneError(
            "robot",
            described("both or neither of urdf and name"),
            "exactly one of robot.urdf, robot.name",
        )
    urdf = None
    name = None
    if rn.has("urdf"):
        u = rn.string("urdf")
        urdf = resolved_path(base / u, "robot.urdf", "URDF file")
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
    actuation = parse_actuation(rn, base) if rn.has("actuation") else ActuationSpec()
    plane = None
    if top.has("plane"):
        plane = top.string("plane", ("xy",))
    obj = _object(top.node("object", SCENE_KEYS["object"]))
    contacts: list[ContactSpec] = []
    auto = None
    cv = top.get("contacts")
    keys = SCENE_KEYS["contacts[]"]
    if isinstance(cv, dict):
        an = _Node(cv, "contacts", SCENE_KEYS["contacts"]).node("auto", SCENE_KEYS["contacts.auto"])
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
            friction=friction_coefficient(an, model),
            torsional_friction=an.number("torsional_friction", TORSIONAL_FRICTION, positive=True),
            rolling_limit=an.number("rolling_limit", ROLLING_LIMIT, positive=True),
            touch_tolerance=an.number("touch_tolerance", TOUCH_TOLERANCE, nonneg=True),
            links=tuple(links) if links else None,
            line_points=_line_points(an.get("line_points", LINE_POINTS), an.field("line_points")),
            flatness=an.number("flatness", FLATNESS, nonneg=True),
        )
        if plane is not None:
            raise SceneError(
                "contacts.auto",
                described("automatic contacts"),
                "hand-placed contacts in plane: xy",
            )
    elif isinstance(cv, list) and cv:
        for i, c in enumerate(cv):
            spec = _contact(_Node(c, f"contacts[{i}]", keys), plane is not None)
            for j, other in enumerate(contacts):  # the same contact twice counts it twice
                if _same_place(spec, other):
                    where = "its nearest point" if spec.point is None else "the same point"
                    warn(
                        f"contacts[{i}]: {spec.link} at {where} again (contacts[{j}]): the "
                        "model counts the contact twice (stiffness and friction limit doubled)"
                    )
            contacts.append(spec)
    else:
        raise SceneError("contacts", _short(cv), "a non-empty list of contacts or {auto: {...}}")
    squeeze = top.number("squeeze", 0.0, nonneg=True)
    max_normal = (
        top.number("max_normal_force", 0.0, positive=True) if top.has("max_normal_force") else None
    )
    if max_normal is not None and max_normal < squeeze:
        raise SceneError(
            "max_normal_force", max_normal, f"a force no smaller than squeeze ({squeeze} N)"
        )
    tol = top.number("point_tolerance", 0.005, positive=True)
    sensors, noise = _sensors(top)
    return Scene(
        path=path,
        text=text,
        robot=RobotSpec(urdf=urdf, name=name, q0=q0, inertia=inertia, actuation=actuation),
        plane=plane,
        object=obj,
        contacts=tuple(contacts),
        auto=auto,
        squeeze=squeeze,
        point_tolerance=tol,
        max_normal_force=max_normal,
        sensors=sensors,
        sensor_noise=noise,
    )


def _sensors(top: _Node) -> tuple[str, tuple[tuple[str, float], ...]]:
    """``sensors``: a set name, or ``{set: NAME, noise: {channel: σ}}``."""
    from geograsp.analysis.sensors import SENSOR_SETS, NoiseLevels

    if not top.has("sensors"):
        return "full", ()
    v = top.get("sensors")
    if isinstance(v, str):
        node_set, noise = v, None
    elif isinstance(v, dict):
        sn = top.node("sensors", SCENE_KEYS["sensors"])
        node_set = sn.string("set", SENSOR_SETS, "full")
        noise = sn.get("noise")
        if noise is not None and not isinstance(noise, dict):
            raise SceneError("sensors.noise", _short(noise), "a mapping channel → σ")
        if noise is not None:
            check_keys(noise, "sensors.noise", SCENE_KEYS["sensors.noise"])
    else:
        raise SceneError("sensors", _short(v), f"one of {', '.join(SENSOR_SETS)} or a mapping")
    if node_set not in SENSOR_SETS:
        raise SceneError("sensors", node_set, " | ".join(SENSOR_SETS))
    levels = NoiseLevels.of(noise)
    given = tuple((str(k), float(getattr(levels, str(k)))) for k in (noise or {}))
    return node_set, given


def _line_points(v: Any, fld: str) -> int:
    """``contacts.auto.line_points``: a whole number from 1 to 16."""
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 16:
        shown = v if isinstance(v, (int, float)) else _short(v)
        raise SceneError(fld, shown, "a whole number of points from 1 to 16")
    return v


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Raises:
        SceneError: missing or unreadable file, YAML syntax error, or any invalid field.
    """
    if not isinstance(path, str | Path):
        what = kind_of(path)
        raise SceneError("path", what, "a scene file's path (parse_scene takes a mapping)")
    p = Path(path)
    text, data = read_yaml_file(p, "scene", "scene file", MAX_SCENE_BYTES)
    if isinstance(data, dict) and "robot" not in data and ("base" in data or "scenes" in data):
        raise SceneError(  # 'base: got an unknown key' did not say what the file is
            "scene",
            described(f"a batch spec ({p.name} has {'base' if 'base' in data else 'scenes'}:)"),
            "a scene file (robot:, object:, contacts:); run a spec with geograsp batch",
        )
    return parse_scene(data, resolved_path(p, "scene", "scene file"), text)


def _same_place(a: ContactSpec, b: ContactSpec) -> bool:
    """Two hand-placed contacts at one place: the same link and frame, and both at the nearest
    point or at points within a micrometre."""
    if a.link != b.link or a.frame != b.frame or (a.point is None) != (b.point is None):
        return False
    return a.point is None or b.point is None or float(np.linalg.norm(a.point - b.point)) < 1e-6


__all__ = [  # parse_scene and load_scene, and the names importable from here before the split
    "CONTACT_MODELS",
    "MAX_SCENE_BYTES",
    "SHAPES",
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


def _plain(value: Any, depth: int = 0) -> Any:
    """``value`` with numpy scalars and arrays and path objects as YAML's own numbers, lists
    and strings (deeper than a scene can be, left as it is for the checks to refuse)."""
    import os

    if depth > MAX_YAML_DEPTH:
        return value
    if isinstance(value, dict):
        return {k: _plain(v, depth + 1) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v, depth + 1) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), depth + 1)
    if isinstance(value, np.generic):
        return value.item()
    return os.fspath(value) if isinstance(value, os.PathLike) else value
