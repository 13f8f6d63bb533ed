"""Seeded fuzz of the hostile inputs of issue #20 (run by ``tests/fuzz_scenes.py N hostile`` in
a subprocess): a shipped scene or batch spec, one field or path replaced by a hostile value of a
drawn class, read the way the CLI reads it. Every example must be refused with one typed
:class:`GeograspError` of one line that names no secret (:data:`corpus.MARKER`), within 5 s;
a secret file as a scene-list entry is accepted by the spec and refused by its own row."""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from corpus import (
    MARKER,
    anchor_bomb,
    chain_urdf,
    deep,
    fifo,
    secret_files,
    symlink_loop,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geograsp.errors import GeograspError

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))
SPECS = sorted((ROOT / "urdf" / "batches").glob("*.yaml"))
LIMIT_S = 5.0

# hostile YAML values for a number field: (class, text); anchors go first in the file
EXPECT = {  # what each class's refusal says (refused for its own reason, not by chance)
    "400-digit": "digits",
    "deep-yaml": "nested deeper",
    "self-alias": "self-referencing",
    "anchor-bomb": "aliases",
    "denormal": "magnitude",
    "extreme": "magnitude",
    "path nul": "NUL byte",
    "path loop": "symlink loop",
    "path /dev/zero": "regular file",
    "path /dev/urandom": "regular file",
    "path fifo": "regular file",
    "robot nul": "NUL byte",
    "robot loop": "symlink loop",
    "robot /dev/zero": "existing URDF",
    "robot /dev/urandom": "existing URDF",
    "robot fifo": "existing URDF",
    "robot chain2000": "at most 500",
    "robot chain4001": "at most 500",
    "robot chain8000": "at most 500",
    "robot utf16": "UTF-8",
    "robot 49MB": "at most 4194304 bytes",
    "spec description": "self-referencing|a string",
    "spec seed": "seed|self-referencing",
}
VALUES: list[tuple[str, str]] = [
    ("400-digit", "9" * 400),
    ("400-digit", "-" + "7" * 401),
    ("deep-yaml", deep(100_000)),
    ("deep-yaml", "{a: " * 2_000 + "1" + "}" * 2_000),
    ("self-alias", "&s [1, *s]"),
    ("self-alias", "&m {a: *m}"),
    ("anchor-bomb", "ANCHORS*b8"),
    ("anchor-bomb", "ANCHORS*b9"),
    ("denormal", "5.0e-324"),
    ("denormal", "-2.2e-310"),
    ("extreme", "1.0e+300"),
    ("extreme", "1.0e-300"),
    ("wrong-type", "[[1, 2], {a: 3}]"),
    ("wrong-type", "'9 N'"),
]
SEEDS = [str(2**64), "9" * 400, "'x'", "[1]", "{a: 1}", "-1", "true", "1.5", "&s [*s]"]
PATHS = [
    "nul",
    "loop",
    "/dev/zero",
    "/dev/urandom",
    "fifo",
    *(
        f"secret:{k}"
        for k in ("plain", "passwd", "env", "yaml_value", "yaml_key", "json", "xml", "stl")
    ),
]


def _number_paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Key paths of the numbers in a YAML document."""
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else []
    out: list[tuple[Any, ...]] = []
    for k, v in items:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((*prefix, k))
        out += _number_paths(v, (*prefix, k))
    return out


def _with_value(data: Any, path: tuple[Any, ...], text: str) -> str:
    """``data`` as YAML with the value at ``path`` replaced by the YAML ``text``."""
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = "__HOSTILE__"
    body = yaml.safe_dump(data, sort_keys=False, width=10_000)
    lines = ""
    if text.startswith("ANCHORS"):
        levels = int(text[-1]) + 1
        lines, text = anchor_bomb(levels, 9)
    return lines + body.replace("'__HOSTILE__'", text).replace("__HOSTILE__", text)


def _hostile_path(d: Path, kind: str, secrets: dict[str, Path]) -> str:
    if kind == "nul":
        return str(d / "a\x00b.yaml")
    if kind == "loop":
        return str(symlink_loop(d, f"loop{len(os.listdir(d))}.yaml"))
    if kind == "fifo":
        return str(fifo(d, f"fifo{len(os.listdir(d))}"))
    if kind.startswith("secret:"):
        return str(secrets[kind.split(":")[1]])
    return kind


def _scene_data(p: Path) -> dict[str, Any]:
    data = yaml.safe_load(p.read_text())
    if "urdf" in data.get("robot", {}):
        data["robot"]["urdf"] = str((p.parent / data["robot"]["urdf"]).resolve())
    return data


def _spec_data(p: Path) -> dict[str, Any]:
    data = yaml.safe_load(p.read_text())
    data["base"] = str((p.parent / data["base"]).resolve())
    return data


def _urdf(d: Path, kind: str) -> Path:
    """Oversized or mis-encoded robots, each a file in ``d``."""
    u = d / f"{kind}.urdf"
    text = (ROOT / "urdf/planar_squeeze.urdf").read_text()
    if kind.startswith("chain"):
        u.write_text(chain_urdf(int(kind[5:]), "fixed" if int(kind[5:]) % 2 else "revolute"))
    elif kind == "utf16":
        dtd = '<!DOCTYPE r [<!ENTITY a "aaaa">]>'
        u.write_bytes(('<?xml version="1.0" encoding="UTF-16"?>' + dtd + text).encode("utf-16"))
    elif kind == "negative-box":
        u.write_text(text.replace('size="0.2 1.0 0.2"', 'size="-0.2 1.0 0.2"'))
    else:  # 49 MB
        with open(u, "wb") as fh:
            fh.truncate(49 << 20)
    return u


def run_hostile(n: int) -> dict[str, int]:
    """``n`` seeded examples; returns the count per class (raises on the first violation)."""
    from geograsp.model import build_model, load_scene
    from geograsp.pipeline.batch import load_spec
    from geograsp.pipeline.batch.generate import _check_generator

    def spec_and_prelude(f: Path) -> None:  # what the CLI checks before any grasp runs
        _check_generator(load_spec(f))

    seen: Counter[str] = Counter()
    tmp = Path(tempfile.mkdtemp(prefix="geograsp-hostile-"))
    secrets = secret_files(tmp / "outside")

    def refused(klass: str, read: Callable[[], object], accept: bool = False) -> None:
        t0 = time.perf_counter()
        try:
            read()
        except GeograspError as e:
            msg = str(e)
            assert "\n" not in msg, (klass, msg)
            assert MARKER not in msg, (klass, msg)
            assert re.search(EXPECT.get(klass, ""), msg), (klass, msg)
        else:
            assert accept, f"{klass}: accepted"
        assert time.perf_counter() - t0 < LIMIT_S, (klass, time.perf_counter() - t0)
        seen[klass] += 1

    @settings(
        max_examples=n,
        deadline=None,
        suppress_health_check=list(HealthCheck),
        database=None,
        derandomize=True,
    )
    @given(st.data())
    def one(data: st.DataObject) -> None:
        d = Path(tempfile.mkdtemp(dir=tmp))
        target = data.draw(st.sampled_from(["scene value", "scene path", "robot", "spec"]))
        if target == "scene value":
            scene = data.draw(st.sampled_from(SCENES))
            doc = _scene_data(scene)
            path = data.draw(st.sampled_from(_number_paths(doc)))
            klass, text = data.draw(st.sampled_from(VALUES))
            f = d / "s.yaml"
            f.write_text(_with_value(doc, path, text))
            refused(klass, lambda: build_model(load_scene(f)))
        elif target == "scene path":
            kind = data.draw(st.sampled_from(PATHS))
            p = _hostile_path(d, kind, secrets)
            refused(f"path {kind.split(':')[0]}", lambda: load_scene(p))
        elif target == "robot":
            doc = _scene_data(SCENES[-1])  # planar_squeeze: a URDF robot
            kinds = ["chain2000", "chain4001", "chain8000", "utf16", "negative-box", "49MB"]
            kind = data.draw(st.sampled_from(kinds + PATHS))
            p = str(_urdf(d, kind)) if kind in kinds else _hostile_path(d, kind, secrets)
            doc["robot"]["urdf"] = p
            f = d / "s.yaml"
            f.write_text(json.dumps(doc))
            refused(f"robot {kind.split(':')[0]}", lambda: build_model(load_scene(f)))
        else:
            doc = _spec_data(data.draw(st.sampled_from(SPECS)))
            what = data.draw(st.sampled_from(["seed", "base", "scenes", "description", "value"]))
            f = d / "spec.yaml"
            if what == "seed":
                body = _with_value(doc, ("seed",), data.draw(st.sampled_from(SEEDS)))
            elif what == "description":
                body = "description: &d [*d]\n" + yaml.safe_dump({**doc, "description": None})
                body = body.replace("description: null\n", "")
            elif what == "value":
                path = data.draw(st.sampled_from(_number_paths(doc)))
                body = _with_value(doc, path, data.draw(st.sampled_from(VALUES))[1])
            else:
                kind = data.draw(st.sampled_from(PATHS))
                p = _hostile_path(d, kind, secrets)
                if what == "scenes":
                    doc = {"scenes": [str(SCENES[-1]), p]}
                else:
                    doc["base"] = p
                body = json.dumps(doc)
                if what == "scenes" and kind.startswith("secret:"):
                    # the spec takes it; the entry's own row refuses it (naming no content)
                    f.write_text(body)
                    refused("scenes secret", lambda: load_spec(f), accept=True)
                    refused("scenes secret row", lambda: load_scene(p))
                    return
            f.write_text(body)
            refused(f"spec {what}", lambda: spec_and_prelude(f))

    one()
    return dict(sorted(seen.items()))
