"""Automatic contacts along a line: the Panda's link 2 (a capsule: a cylinder with two end
spheres) lies along the cylinder it embraces, and becomes two contacts at the segment's ends,
each with half the stiffness, instead of one point chosen by coal's tie-break; the ends are
derived from the URDF's own collision cylinder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from geograsp.errors import SceneError
from geograsp.model import build_model, parse_scene

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "urdf/scenes/panda_embrace_auto.yaml"


def _model(**auto: Any) -> Any:
    data = yaml.safe_load(SCENE.read_text())
    data["contacts"]["auto"].update(auto)
    return build_model(parse_scene(data, SCENE))


def _link2_cylinder(gm: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, axis (world) and half length of link 2's collision cylinder, from the model."""
    import pinocchio as pin

    r = gm.robot
    m = r._model
    d = m.createData()
    pin.forwardKinematics(m, d, gm.q0)
    go = next(g for g in r.geometries if g.name == "panda_link2_0")
    M = d.oMi[go.joint] * go.placement
    return M.translation, M.rotation[:, 2], float(go.geometry.halfLength)


def test_a_line_contact_becomes_its_end_points() -> None:
    gm = _model()
    on2 = [c for c in gm.contacts if c.link == "panda_link2"]
    assert len(on2) == 2  # not three (the cylinder's tie-break point and the two end spheres)
    centre, axis, half = _link2_cylinder(gm)
    ends = sorted((c.point - centre) @ axis for c in on2)
    np.testing.assert_allclose(ends, [-half, half], atol=1e-6)
    # each end carries half the candidate's stiffness: together the line's translational
    # stiffness is the candidate's
    K = [gm.K[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] for i, c in enumerate(gm.contacts)]
    i2 = [i for i, c in enumerate(gm.contacts) if c.link == "panda_link2"]
    other = next(i for i, c in enumerate(gm.contacts) if c.link == "panda_link7")
    for i in i2:
        np.testing.assert_allclose(K[i], K[other] / 2, rtol=1e-12)
    # no two contacts of a link at one place
    for a in gm.contacts:
        for b in gm.contacts:
            if a is not b and a.link == b.link:
                assert np.linalg.norm(a.point - b.point) >= 1e-3


def test_line_points_along_the_line_and_one_point_as_before() -> None:
    gm3 = _model(line_points=3)
    pts = [c.point for c in gm3.contacts if c.link == "panda_link2"]
    assert len(pts) == 3
    np.testing.assert_allclose(pts[1], 0.5 * (pts[0] + pts[2]), atol=1e-12)
    gm1 = _model(line_points=1, flatness=0.0)
    assert len(gm1.contacts) > len(_model().contacts)  # coal's points, end spheres doubled


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("line_points", 0, "contacts.auto.line_points: got 0, expected a whole number"),
        ("line_points", 2.5, "contacts.auto.line_points: got 2.5, expected a whole number"),
        ("flatness", -1e-3, "contacts.auto.flatness: got -0.001"),
    ],
)
def test_bad_line_keys_are_one_line(key: str, value: object, message: str) -> None:
    with pytest.raises(SceneError) as e:
        _model(**{key: value})
    assert str(e.value).startswith(message) and "\n" not in str(e.value)
