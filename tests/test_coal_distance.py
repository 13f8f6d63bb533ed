"""coal's distances as geograsp reads them: a failed EPA's impossible depth is retried, a real
deep overlap is kept (module geograsp.model.coal_distance)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from geograsp.model.coal_distance import DistanceQuery, _distance, deepest, widths

coal = pytest.importorskip("coal")


def test_widths_of_primitives_by_hand() -> None:
    assert widths(coal.Sphere(0.1)) == pytest.approx((0.2, 0.2))
    assert widths(coal.Box(0.1, 0.2, 0.4)) == pytest.approx((0.1, math.sqrt(0.21)))
    assert widths(coal.Cylinder(0.09, 0.12)) == pytest.approx((0.12, 2 * math.hypot(0.09, 0.06)))
    assert widths(coal.Capsule(0.05, 0.3)) == pytest.approx((0.1, 0.4))


@pytest.mark.parametrize("offset", [0.0, 0.1, 0.3])
def test_a_real_deep_overlap_is_within_the_bound_and_kept(offset: float) -> None:
    """A 1 cm plate inside a 0.5 m ball, centred and off-centre: coal's depth (the ball's
    radius minus the offset plus the half-thickness, by hand) is kept, within the bound that
    the centred case reaches."""
    plate, ball = coal.Box(0.2, 0.2, 0.01), coal.Sphere(0.5)
    M = pin.SE3(np.eye(3), np.array([0.0, 0.0, offset]))
    d, p1, p2, n = _distance(plate, M, ball, pin.SE3.Identity())
    assert d == pytest.approx(-(0.5 - offset + 0.005), abs=1e-6)
    np.testing.assert_allclose(p2 - p1, d * n, atol=1e-6)  # coal's convention, kept
    assert abs(float(np.linalg.norm(n)) - 1.0) < 1e-9
    assert -d <= deepest(widths(plate), widths(ball))
    assert DistanceQuery(ball, pin.SE3.Identity())(plate, M) == pytest.approx(d, abs=1e-6)


def test_an_impossible_depth_is_retried() -> None:
    """coal's EPA answered -237 mm for a link cylinder (r 9 cm, length 12 cm) in the arm
    family's object (r 6.9 cm; grasp 70 of urdf/batches/arm_cylinders) at tolerance 1e-8,
    more than two such cylinders can overlap (177 mm by the width bound); at 1e-6 and swapped
    it answered -20.5 mm. Replayed on a stand-in for coal that answers so: the query retries
    and keeps the possible answer, and raises when no answer is possible."""
    link, obj = coal.Cylinder(0.09, 0.12), coal.Cylinder(0.068939674153629, 0.30343027287808993)
    assert deepest(widths(link), widths(obj)) == pytest.approx(0.179, abs=1e-3)
    q = DistanceQuery(obj, pin.SE3.Identity())
    calls: list[tuple[float, bool]] = []

    def stand_in(g1, M1, g2, M2, req, res):  # type: ignore[no-untyped-def]
        swapped = g1 is obj
        calls.append((req.gjk_tolerance, swapped))
        return -0.0205 if swapped else -0.237

    q._distance = stand_in
    assert q(link, pin.SE3.Identity()) == -0.0205
    assert calls == [(1e-8, False), (1e-6, False), (1e-6, True)]
    q._distance = lambda *a: -0.237
    with pytest.raises(Exception, match="a finite distance"):
        q(link, pin.SE3.Identity())
    # a geometry of unknown width (no bound): a failed EPA's -1.79e308 is still no answer
    unknown = object()
    q._distance = lambda g1, *a: -0.01 if g1 is obj else -1.79e308  # coal: about -DBL_MAX
    assert q(unknown, pin.SE3.Identity()) == -0.01


def test_no_arm_family_contact_is_deeper_than_its_shapes_allow() -> None:
    """The contacts of the arm family's first grasps and of grasp 70 (where the EPA failed in a
    fresh process) are all within the width bound of a link cylinder and the object."""
    import importlib
    from pathlib import Path

    from geograsp.model import build_model, parse_scene
    from geograsp.pipeline.batch import load_spec

    gen = importlib.import_module("geograsp.pipeline.batch.generate")
    spec = load_spec(Path(__file__).resolve().parents[1] / "urdf/batches/arm_cylinders.yaml")
    for gid in (0, 1, 70):
        data, _ = gen.generate(spec, gid)
        gen._close_joints(data, spec, spec.base)
        gm = build_model(parse_scene(data, spec.base))
        assert min(c.distance for c in gm.contacts) > -0.18, gid


def test_a_concave_mesh_link_is_measured_as_its_convex_hull() -> None:
    """The UR5's collision meshes (concave links): points just inside each link's convex hull
    are inside (signed distance ≤ 0, its depth the nearest hull facet's, from the hull's plane
    equations by scipy), and points 1 cm outside a facet are 1 cm away to 1e-6. coal's own
    convex representation of the raw mesh (every vertex and triangle; the pip coal has no
    qhull) had put such inside points up to 0.44 m outside the upper arm."""
    from scipy.spatial import ConvexHull

    from geograsp.model.robot import load_robot

    cm = load_robot(name="ur5", collision=True).collision
    sphere, request = coal.Sphere(1e-9), coal.DistanceRequest()

    def measured(shape: object, p: np.ndarray) -> float:
        """coal's signed distance from the point ``p`` to ``shape`` at the origin [m]."""
        at = coal.Transform3s(np.eye(3), p)
        return float(
            coal.distance(shape, coal.Transform3s(), sphere, at, request, coal.DistanceResult())
        )

    checked = 0
    for go in cm.geometryObjects:
        if not isinstance(go.geometry, coal.Convex):
            continue
        pts = np.asarray(go.geometry.points(), dtype=float)
        hull = ConvexHull(pts)
        centre = pts.mean(axis=0)
        rng = np.random.default_rng(0)
        for i in rng.choice(len(pts), size=min(40, len(pts)), replace=False):
            inside = pts[i] + 0.02 * (centre - pts[i])
            depth = -float(np.max(hull.equations[:, :3] @ inside + hull.equations[:, 3]))
            d = measured(go.geometry, inside)
            assert d <= 1e-9 and d == pytest.approx(-depth, abs=1e-6)
        for eq, simplex in zip(hull.equations[:10], hull.simplices[:10], strict=True):
            face = pts[simplex].mean(axis=0)  # a facet's centroid, 1 cm out along its normal
            assert measured(go.geometry, face + 0.01 * eq[:3]) == pytest.approx(0.01, abs=1e-6)
        checked += 1
    assert checked >= 5  # the UR5's links are meshes
