"""The published JSON Schemas (``geograsp schema scene|batch``) against the readers and the docs:
every mapping has exactly the keys its reader accepts, the defaults are the reader's, every
shipped file validates, and docs/scene.md and docs/batch.md name every key (so neither the
schema nor the docs can drift from the code)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel, ValidationError

from geograsp import schema as sc
from geograsp.model import parse_scene
from geograsp.model.keys import SCENE_KEYS, SPEC_KEYS
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]

SCENE_MODELS: dict[str, type[BaseModel]] = {
    "": sc.Scene,
    "robot": sc.Robot,
    "robot.actuation": sc.Actuation,
    "robot.actuation.passive{}": sc.PassiveJoint,
    "robot.actuation.synergies": sc.Synergies,
    "object": sc.ObjectSpec,
    "object.pose": sc.Pose,
    "object.shape": sc.Shape,
    "contacts[]": sc.Contact,
    "contacts": sc.Auto,
    "contacts.auto": sc.AutoContacts,
    "sensors": sc.Sensors,
    "sensors.noise": sc.SensorNoise,
}
SPEC_MODELS: dict[str, type[BaseModel]] = {
    "": sc.BatchSpec,
    "object": sc.GeneratedObject,
    "pose": sc.GeneratedPose,
    "pose.position": sc.Spread,
    "closing": sc.Closing,
    "closing.approach": sc.Approach,
}


@pytest.mark.parametrize(
    ("keys", "models"),
    [(SCENE_KEYS, SCENE_MODELS), (SPEC_KEYS, SPEC_MODELS)],
    ids=["scene", "spec"],
)
def test_every_mapping_has_the_readers_keys(
    keys: dict[str, tuple[str, ...]], models: dict[str, type[BaseModel]]
) -> None:
    assert set(keys) == set(models)
    for path, model in models.items():
        assert set(model.model_fields) == set(keys[path]), path
        assert model.model_config.get("extra") == "forbid", path


def test_defaults_are_the_readers() -> None:
    """A scene that leaves every optional key out: the reader's values are the schema's
    defaults (hand-placed and automatic contacts, top level)."""
    base = {
        "robot": {"urdf": "../planar_squeeze.urdf"},
        "object": {"mass": 1.0, "inertia": "identity"},
    }
    hand = parse_scene(
        {**base, "contacts": [{"link": "link1", "point": [0, 2, 0], "axes": "world"}]},
        ROOT / "urdf/scenes/x.yaml",
    )
    c, f = hand.contacts[0], sc.Contact.model_fields
    assert (c.frame, c.model) == (f["frame"].default, f["model"].default)
    assert c.friction == f["friction"].default
    assert c.torsional_friction == f["torsional_friction"].default
    assert c.stiffness == f["stiffness"].default
    top = sc.Scene.model_fields
    assert hand.squeeze == top["squeeze"].default
    assert hand.point_tolerance == top["point_tolerance"].default
    assert hand.max_normal_force is top["max_normal_force"].default
    assert hand.robot.inertia == sc.Robot.model_fields["inertia"].default
    assert hand.object.gravity == sc.ObjectSpec.model_fields["gravity"].default
    auto = parse_scene({**base, "contacts": {"auto": {}}}, ROOT / "urdf/scenes/x.yaml").auto
    assert auto is not None
    for k in ("threshold", "touch_tolerance", "model", "friction", "torsional_friction"):
        assert getattr(auto, k) == sc.AutoContacts.model_fields[k].default, k
    for k in ("line_points", "flatness", "stiffness"):
        assert getattr(auto, k) == sc.AutoContacts.model_fields[k].default, k


def test_shipped_files_validate() -> None:
    for p in sorted((ROOT / "urdf/scenes").glob("*.yaml")):
        sc.Scene.model_validate(yaml.safe_load(p.read_text()))
    for p in sorted((ROOT / "urdf/batches").glob("*.yaml")):
        sc.BatchSpec.model_validate(yaml.safe_load(p.read_text()))


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"squeeze": -1.0}, "squeeze"),
        ({"plane": "xz"}, "plane"),
        ({"contacts": {"auto": {"line_points": 0}}}, "line_points"),
        ({"contacts": {"auto": {"thresold": 0.01}}}, "thresold"),
        ({"robot": {"name": "x", "q0": {"a": "b"}}}, "q0"),
    ],
)
def test_schema_refuses_what_the_reader_refuses(change: dict[str, object], key: str) -> None:
    data = yaml.safe_load((ROOT / "urdf/scenes/panda_embrace_auto.yaml").read_text())
    data.update(change)
    with pytest.raises(ValidationError, match=key):
        sc.Scene.model_validate(data)
    with pytest.raises(Exception, match=key):
        parse_scene(data, ROOT / "urdf/scenes/panda_embrace_auto.yaml")


def test_cli_prints_the_schemas(capsys: pytest.CaptureFixture[str]) -> None:
    for name, model in (("scene", sc.Scene), ("batch", sc.BatchSpec)):
        assert main(["schema", name]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["$schema"].endswith("2020-12/schema")
        assert set(doc["properties"]) == set(model.model_fields)
    with pytest.raises(SystemExit) as e:
        main(["schema", "scenes"])
    assert e.value.code == 2


def _all_keys(models: dict[str, type[BaseModel]]) -> set[str]:
    return {k for m in models.values() for k in m.model_fields}


@pytest.mark.parametrize(
    ("doc", "models", "values"),
    [
        ("scene.md", SCENE_MODELS, {"theta", "d", "distal"}),  # joint names in examples
        ("batch.md", SPEC_MODELS, set()),  # and the scene's contact keys
    ],
)
def test_docs_name_every_key_and_no_other(
    doc: str, models: dict[str, type[BaseModel]], values: set[str]
) -> None:
    """Every key of the format appears in its doc (as ``key:`` in an example or as
    ``\\`key\\``` in the text), and every ``key:`` of the doc's YAML examples is a key of the
    format (or an example value named in this test)."""
    text = (ROOT / "docs" / doc).read_text()
    keys = _all_keys(models) | _all_keys(SCENE_MODELS)
    for k in _all_keys(models):
        assert re.search(rf"(\b{k}:|`{k}`)", text), f"{doc} does not name {k}"
    for block in re.findall(r"```yaml\n(.*?)```", text, re.S):
        for line in block.splitlines():
            # YAML, and commented-out YAML lines (``# name: ...``); not comments' prose
            commented = re.match(r"\s*#\s*(?=[a-z_][a-z_0-9]*:\s)", line)
            if commented:
                line = line[commented.end() :]
            elif line.lstrip().startswith("#"):
                continue
            code = re.split(r"\s#", line)[0]
            for k in re.findall(r"(?<![\w.])([a-z_][a-z_0-9]*):(?=\s|$)", code):
                assert k in keys or k in values, f"{doc}: '{k}:' is not a key of the format"


def test_the_analysis_path_does_not_import_pydantic() -> None:
    """``geograsp analyze`` loads neither pydantic nor the recording and batch stacks (a fresh
    interpreter, so the test's own imports do not count)."""
    import subprocess
    import sys

    code = (
        "import sys; from geograsp.pipeline.cli import main; "
        f"main(['analyze', {str(ROOT / 'urdf/scenes/planar_squeeze.yaml')!r}, '--json']); "
        "print([m for m in ('pydantic', 'rerun', 'dask', 'pyarrow', 'matplotlib') "
        "if m in sys.modules], file=sys.stderr)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr.strip().splitlines()[-1] == "[]"
