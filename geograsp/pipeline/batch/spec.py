"""Batch specs: the YAML format (a list of scenes, or a generator around a base scene), read and
checked before any grasp runs."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import InputError, described
from geograsp.model.keys import SPEC_KEYS
from geograsp.pipeline.seeds import seed_value

Array = np.ndarray


MAX_SPEC_BYTES = 1 << 20


MAX_COUNT = 10_000_000


def simulated_plant(simulate: bool | str) -> str | None:
    """The plant a batch's ``simulate`` names: ``True`` is ``linear``, a name itself, and
    ``False`` or ``None`` none."""
    return "linear" if simulate is True else simulate or None


@dataclass(frozen=True)
class BatchSpec:
    """A validated batch spec: scene files, or a generator (base scene and sampling rules)."""

    path: Path | None
    scenes: tuple[Path, ...]
    base: Path | None
    base_data: dict[str, Any] = field(repr=False)
    count: int
    seed: int
    object: dict[str, Any]
    pose: dict[str, Any]
    closing: dict[str, Any] | None
    contacts: Any
    contact_sets: tuple[Any, ...] = ()
    """Alternatives for the base scene's ``contacts``; grasp ``i`` draws one (its row's
    ``contact_set``). Empty: ``contacts`` (or the base scene's own) for every grasp."""

    def __len__(self) -> int:
        return len(self.scenes) if self.scenes else self.count

    @property
    def shares_robot(self) -> bool:
        """Whether every grasp has the same robot: a generator's grasps share its base scene's,
        a list of scene files may name a different robot in each. Recordings of a batch that
        shares its robot keep it once in ``robot.rrd``; the others carry their own."""
        return not self.scenes

    def run_fingerprint(self, simulate: bool | str = False) -> str:
        """:attr:`fingerprint` with what a run adds to the rows: ``--simulate`` adds the plant's
        columns and, for ``nonlinear``, designs on the model with geometric stiffness, which
        changes analysis columns too (spectral abscissa, at times the route). Without it the
        fingerprint is the spec's, so tables of earlier versions still resume."""
        plant = simulated_plant(simulate)
        return self.fingerprint if plant is None else f"{self.fingerprint}+simulate:{plant}"

    @cached_property
    def fingerprint(self) -> str:
        """A hash of everything that decides the rows (16 hex digits): the scene files' bytes,
        or the base scene's data, the object, pose, closing and contact rules and the seed.
        Key order counts (the closing joints close in the order given), so reordering the
        spec's keys reads as another batch: refused, never mixed.
        ``count`` is left out, so a generator batch can be extended by raising its count and
        resumed into the same table; geograsp's version is left out too. A table and its parts
        carry it (schema metadata ``geograsp.spec``), and resuming refuses a table written
        for another fingerprint instead of mixing two batches' rows."""
        import hashlib
        import json

        h = hashlib.sha256()
        if self.scenes:
            from geograsp.model.fields import MAX_SCENE_BYTES

            for sc in self.scenes:
                # only a regular file within the scene size limit is read (a scene-list entry
                # /dev/zero was read whole: 3 GB in 3 s); any other fails its own row, and its
                # name stands in
                try:
                    regular = sc.is_file() and sc.stat().st_size <= MAX_SCENE_BYTES
                    with sc.open("rb") if regular else open(os.devnull, "rb") as fh:
                        data = fh.read(MAX_SCENE_BYTES + 1) if regular else b""
                except (OSError, ValueError):
                    regular, data = False, b""
                h.update(hashlib.sha256(data).digest() if regular else str(sc).encode())
        else:
            rules = {
                "base": self.base_data,
                "object": self.object,
                "pose": self.pose,
                "closing": self.closing,
                "contacts": self.contacts,
                "seed": self.seed,
            }
            if self.contact_sets:  # only when used: older specs keep their fingerprint
                rules["contact_sets"] = list(self.contact_sets)
            # in the spec's own key order: the closing joints close in that order (sorting
            # them would give two different batches one fingerprint)
            h.update(json.dumps(rules, default=str).encode())
        return h.hexdigest()[:16]


def _range(v: Any, fld: str) -> tuple[float, float]:
    from geograsp.model.fields import _number

    if isinstance(v, (int, float)) and not isinstance(v, bool):
        x = _number(v, fld)
        return x, x
    if not isinstance(v, list) or len(v) != 2:
        raise InputError(fld, v, "a number or a range [low, high]")
    lo, hi = _number(v[0], f"{fld}[0]"), _number(v[1], f"{fld}[1]")
    if hi < lo:
        raise InputError(fld, v, "a range [low, high] with low ≤ high")
    return lo, hi


def _check_keys(d: Any, fld: str, allowed: tuple[str, ...], source: str = "") -> dict[str, Any]:
    from geograsp.model.scene import check_keys

    return check_keys(d, fld, allowed, InputError, "spec", source)


def load_spec(path: str | Path) -> BatchSpec:
    """Read and validate a batch spec (see the module docstring).

    Raises:
        InputError: missing file, invalid YAML, unknown keys, bad ranges or counts.
    """
    from geograsp.model.fields import resolved_path
    from geograsp.model.scene import MAX_SCENE_BYTES, read_yaml_file

    p = Path(path)
    _, data = read_yaml_file(p, "spec", "batch spec file", MAX_SPEC_BYTES, InputError)
    if isinstance(data, dict) and "robot" in data and not ("base" in data or "scenes" in data):
        raise InputError(  # 'robot: got an unknown key' did not say what the file is
            "spec",
            described(f"a scene file ({p.name} has robot:)"),
            "a batch spec (base: SCENE, count: N, … or scenes: [...]); run one scene with "
            "geograsp analyze or simulate",
        )
    d = _check_keys(data, "", SPEC_KEYS[""], p.name)
    if d.get("description") is not None and not isinstance(d["description"], str):
        from geograsp.model.fields import _short

        raise InputError("description", _short(d["description"]), "a string")
    p = resolved_path(p, "spec", "batch spec file", InputError)
    base_dir = p.parent
    if "scenes" in d:
        if "base" in d:
            raise InputError(
                "scenes",
                described("both scenes and base"),
                "either a list of scenes or a generator",
            )
        for k in ("count", "object", "pose", "closing", "contacts", "contact_sets"):
            if k in d:  # a scene list runs its files as they are: these would be ignored
                raise InputError(
                    k,
                    described("a generator key beside scenes: [...]"),
                    "no generator keys with a scene list (they belong with base: …, count: …)",
                )
        sc = d["scenes"]
        if not isinstance(sc, list) or not sc or not all(isinstance(x, str) for x in sc):
            raise InputError("scenes", sc, "a non-empty list of scene file paths")
        paths = tuple(
            resolved_path(base_dir / x, f"scenes[{i}]", "scene file", InputError)
            for i, x in enumerate(sc)
        )
        for i, sp in enumerate(paths):  # a device or FIFO is never a scene (nor read)
            if sp.exists() and not sp.is_file():
                raise InputError(f"scenes[{i}]", str(sp), "a scene file (a regular file)")
            if not sp.exists():  # a typo in a path is a mistake of the spec, not a grasp's
                raise InputError(f"scenes[{i}]", str(sp), "an existing scene file")
        return BatchSpec(
            p.resolve(),
            paths,
            None,
            {},
            len(sc),
            seed_value(d.get("seed", 0)),
            {},
            {},
            None,
            None,
        )
    if "base" not in d or not isinstance(d["base"], str):
        raise InputError("base", d.get("base"), "a base scene file (or scenes: [...])")
    base = resolved_path(base_dir / d["base"], "base", "scene file", InputError)
    # the base scene gets the scene file's checks (size, encoding, YAML) under this field
    _, base_data = read_yaml_file(base, "base", "scene file", MAX_SCENE_BYTES, InputError)
    from geograsp.model.keys import SCENE_KEYS
    from geograsp.model.scene import check_keys

    check_keys(base_data, "", SCENE_KEYS[""], InputError, "base", base.name)
    # what the generator reads of the base before its scene is checked must be mappings
    obj_base = base_data.get("object", {})
    for fld, v in (
        ("object", obj_base),
        ("object.shape", obj_base.get("shape") if isinstance(obj_base, dict) else None),
        ("object.pose", obj_base.get("pose") if isinstance(obj_base, dict) else None),
    ):
        if v is not None and not isinstance(v, dict):
            raise InputError(
                f"base: {fld}", described(f"a {type(v).__name__} in {base.name}"), "a mapping"
            )
    pose_base = obj_base.get("pose") if isinstance(obj_base, dict) else None
    for key in ("position", "rpy"):  # the generator adds its draws to these
        if isinstance(pose_base, dict) and pose_base.get(key) is not None:
            from geograsp.model.fields import _vector

            _vector(pose_base[key], f"base: object.pose.{key}", 3)
    count = d.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or not 0 < count <= MAX_COUNT:
        raise InputError("count", count, f"a whole number from 1 to {MAX_COUNT}")
    seed = seed_value(d.get("seed", 0))
    obj = _check_keys(d.get("object", {}), "object", SPEC_KEYS["object"])
    shape = obj.get("shape", (base_data.get("object", {}).get("shape") or {}).get("type"))
    if shape not in ("box", "cylinder", "sphere"):
        raise InputError("object.shape", shape, "box, cylinder or sphere")
    for k, v in obj.items():
        if k != "shape":
            lo, _ = _range(v, f"object.{k}")
            if lo <= 0:
                raise InputError(f"object.{k}", v, "positive values")
    _check_dimensions(obj, shape, base_data.get("object", {}).get("shape") or {})
    pose = _check_keys(d.get("pose", {}), "pose", SPEC_KEYS["pose"])
    for k, v in pose.items():
        _check_keys(v, f"pose.{k}", SPEC_KEYS["pose.position"])
        for kk in ("center", "half_width"):
            if kk in v:
                from geograsp.model.fields import _vector

                vec = _vector(v[kk], f"pose.{k}.{kk}", 3)
                if kk == "half_width" and np.any(vec < 0):
                    raise InputError(f"pose.{k}.{kk}", v[kk], "3 numbers ≥ 0")
    closing = d.get("closing")
    if closing is not None:
        closing = _check_keys(closing, "closing", SPEC_KEYS["closing"])
        js = closing.get("joints")
        if not isinstance(js, dict) or not js:
            raise InputError("closing.joints", js, "a mapping joint name → open value [rad, m]")
        from geograsp.model.fields import _number

        for k, v in js.items():
            _number(v, f"closing.joints.{k}")
        if "penetration" in closing:
            _number(closing["penetration"], "closing.penetration", nonneg=True)
        if closing.get("approach") is not None:
            closing = {**closing, "approach": _approach(closing["approach"])}
        else:
            closing = {k: v for k, v in closing.items() if k != "approach"}
    sets = d.get("contact_sets")
    if sets is not None:
        if "contacts" in d:
            raise InputError(
                "contact_sets",
                described("both contacts and contact_sets"),
                "one of them (or neither)",
            )
        if not isinstance(sets, list) or not sets:
            raise InputError("contact_sets", sets, "a non-empty list of contact specs")
        for i, c in enumerate(sets):
            if not isinstance(c, (list, dict)) or not c:
                raise InputError(
                    f"contact_sets[{i}]",
                    c,
                    "a scene's contacts: a list of contacts or {auto: {...}}",
                )
    return BatchSpec(
        p.resolve(),
        (),
        base,
        base_data,
        count,
        seed,
        {**obj, "shape": shape},
        pose,
        closing,
        d.get("contacts"),
        tuple(sets or ()),
    )


DIMENSIONS = {
    "box": ("size_x", "size_y", "size_z"),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}
"""The generated object's dimension keys for each shape [m]."""


def _check_dimensions(obj: dict[str, Any], shape: str, base_shape: dict[str, Any]) -> None:
    """Every dimension key of ``object`` belongs to ``shape``, and every dimension of ``shape``
    is given or comes from the base scene's object of the same shape (a box's ``size``, a
    cylinder's or sphere's ``radius`` and ``length``): a ``radius`` beside ``shape: box`` was
    ignored and every box drawn 0.1 m on a side, a default no document gave."""
    dims = DIMENSIONS[shape]
    for k in obj:
        if k not in (*dims, "shape", "mass", "density"):
            raise InputError(
                f"object.{k}",
                described(f"a dimension of another shape than a {shape}"),
                f"the dimensions of a {shape}: {', '.join(dims)}",
            )
    base_type = base_shape.get("type")
    for k in dims:
        if k not in obj and base_type != shape:
            raise InputError(
                f"object.{k}",
                described("nothing"),
                f"a length [m] or a [low, high] range: the base scene's object is "
                f"{'a ' + str(base_type) if base_type else 'not given'}, so a {shape}'s {k} "
                f"has no default",
            )


def _approach(a: Any) -> dict[str, Any]:
    """``closing.approach`` checked: a link name, a non-zero direction (normalized; world axes)
    and a positive travel [m] (default :data:`APPROACH_TRAVEL`)."""
    from geograsp.model.fields import _number, _vector

    a = _check_keys(a, "closing.approach", SPEC_KEYS["closing.approach"])
    link = a.get("link")
    if not isinstance(link, str) or not link:
        raise InputError("closing.approach.link", link, "the name of a link of the robot")
    if "direction" not in a:
        raise InputError("closing.approach.direction", described("nothing"), "a list of 3 numbers")
    u = _vector(a["direction"], "closing.approach.direction", 3)
    n = float(np.linalg.norm(u))
    if not n > 0 or not np.isfinite(n):
        raise InputError("closing.approach.direction", a["direction"], "a non-zero direction")
    travel = _number(a.get("travel", APPROACH_TRAVEL), "closing.approach.travel", positive=True)
    return {"link": link, "direction": (u / n).tolist(), "travel": travel}


APPROACH_TRAVEL = 0.1
"""How far [m] the approach searches on either side of the drawn position, by default."""


def _check_closing_joints(
    joints: Iterable[str],
    names: list[str],
    followers: dict[str, tuple[str, float, float]] | None = None,
) -> None:
    """Every closing joint is one of the robot's ``names`` and no mimic follower (its leader
    closes it).

    Raises:
        InputError: naming ``closing.joints``, the joint and the robot's joints (or the leader).
    """
    for joint in joints:
        if joint not in names:
            raise InputError("closing.joints", joint, f"a joint of the robot: {', '.join(names)}")
        if followers and joint in followers:
            lead = followers[joint][0]
            raise InputError(
                "closing.joints",
                joint,
                f"a joint that is not a mimic follower (it follows {lead}: close {lead})",
            )
