r"""Automatic contacts: every robot collision geometry near the object is a candidate at its
coal witness point; candidates that do not touch are gaps (no force).

A candidate that touches along a line or a patch (a cylindrical link lying along a cylinder, a
box face on a box) would be one point chosen by coal's tie-break. Its contact region is probed
instead: the geometry is tilted by ``ε = 0.05`` rad about its witness point ``p`` both ways
around two axes of the tangent plane, and each tilted query's witness, taken back to the
untilted link, is a point of the region when its own distance is within ``flatness`` of the
deepest. Regions longer than :data:`MIN_EXTENT` become points: a line (second principal
extent under a fifth of the first) ``line_points`` points evenly from end to end, a patch its
extreme points along both principal directions. The candidate's stiffness (and a damping
matrix) is divided among its points, so the region's translational stiffness stays the
candidate's while it now resists rotation about the tangent axes, as a line or patch contact
does. Every point keeps the candidate's normal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp._arrays import svd as _svd
from geograsp.errors import SceneError, described
from geograsp.model.coal_distance import DistanceQuery
from geograsp.model.geometry import _link_frame, frames_from_normals
from geograsp.model.robot import Robot
from geograsp.model.scene_types import AutoContacts

MIN_EXTENT = 0.001
"""Length [m] above which a touching region is a line or patch rather than a point."""
TILT = 0.05
"""Tilt [rad] of the probes of a contact region."""

Array = np.ndarray

Spec = tuple[str, int, Array, Array, bool, str, Any, Any, float, float | None, str, float, float]
"""A contact before assembly: link, frame id, point [m], frame (columns x y z), normal defined,
model, stiffness, damping, μ, coal distance [m] or None, scene field, μ_t [m], ρ [m]."""


@dataclass(frozen=True)
class Gap:
    """An automatic contact candidate that does not touch the object: within the search
    threshold but farther than the touch tolerance; it carries no force and is not a contact.

    Attributes:
        link: robot link. geometry: its collision geometry. distance: signed distance [m].
    """

    link: str
    geometry: str
    distance: float


def automatic_contacts(
    a: AutoContacts, robot: Robot, data: Any, ogeom: Any, oMo: Any
) -> tuple[list[Spec], list[Gap]]:
    """Contact specs and gaps of ``contacts: {auto: ...}`` (kinematics of ``data`` current).

    Raises:
        SceneError: no object shape, no robot geometry, no contact normal, nothing touches.
    """
    specs: list[Spec] = []
    gaps: list[Gap] = []
    if ogeom is None:
        raise SceneError("object.shape", None, "a primitive shape for contacts: {auto: ...}")
    if not robot.geometries:
        raise SceneError(
            "contacts.auto", described("a robot without collision geometry"), "collision geometry"
        )
    allowed = set(a.links) if a.links else None
    if allowed:
        for ln in allowed:
            _link_frame(robot, ln, "contacts.auto.links")
    near = DistanceQuery(ogeom, oMo)
    found: list[tuple[Any, float, Array, Array]] = []  # geometry, distance, point, normal
    for go in robot.geometries:
        if allowed is not None and go.link not in allowed:
            continue
        dauto = near(go.geometry, data.oMi[go.joint] * go.placement)
        if dauto < a.threshold:
            p1, _p2, n = near.witness()  # of that same query
            found.append((go, dauto, p1, n))
    if found:
        N = np.array([f[3] for f in found])
        bad = ~(np.isfinite(N).all(axis=1) & (np.einsum("ki,ki->k", N, N) > 0.25))
        if bad.any():
            raise SceneError(
                f"contacts.auto[{found[int(np.argmax(bad))][0].name}]",
                described("no contact normal from coal"),
                "a geometry that touches the object at a regular point",
            )
        regions: list[tuple[Any, float, Array, list[Array]]] = []
        for (go, dauto, p1, _n), R in zip(found, frames_from_normals(N), strict=True):
            if dauto > a.touch_tolerance:  # near, but not touching: no force
                gaps.append(Gap(go.link, go.name, float(dauto)))
                continue
            M = data.oMi[go.joint] * go.placement
            regions.append((go, dauto, R, contact_region(near, go.geometry, M, p1, R, dauto, a)))
        # one contact where two geometries of a link touch at one place (a capsule's cylinder
        # and its end spheres): the larger region first, a point within MIN_EXTENT of one kept
        # on the same link is the same contact
        kept: dict[str, list[Array]] = {}
        keep: dict[int, list[Array]] = {}
        for i in sorted(range(len(regions)), key=lambda i: -len(regions[i][3])):
            go, pts = regions[i][0], regions[i][3]
            mine = kept.setdefault(go.link, [])
            keep[i] = [p for p in pts if all(np.linalg.norm(p - q) >= MIN_EXTENT for q in mine)]
            mine.extend(keep[i])
        shared: dict[int, tuple[Any, Any]] = {}  # points → (stiffness, damping) each
        for i, (go, dauto, R, _) in enumerate(regions):  # in the robot's geometry order
            pts = keep[i]
            k = len(pts)
            if k and k not in shared:
                shared[k] = (a.stiffness / k, a.damping / k if np.ndim(a.damping) else a.damping)
            for j, p in enumerate(pts):
                stiff, damp = shared[k]
                specs.append(
                    (
                        go.link,
                        go.frame,
                        p,
                        R,
                        True,
                        a.model,
                        stiff,
                        damp,
                        a.friction,
                        dauto,
                        f"contacts.auto[{go.name}]" + (f"#{j}" if k > 1 else ""),
                        a.torsional_friction,
                        a.rolling_limit,
                    )
                )
    if not specs:
        raise SceneError(
            "contacts.auto.threshold",
            a.threshold,
            "a distance within which some robot geometry touches the object"
            + (
                f" (the nearest is {min(g.distance for g in gaps) * 1e3:.3g} mm away, "
                f"beyond touch_tolerance {a.touch_tolerance * 1e3:.3g} mm)"
                if gaps
                else ""
            ),
        )
    return specs, gaps


def contact_region(
    near: DistanceQuery, geometry: Any, M: Any, p: Array, R: Array, depth: float, a: AutoContacts
) -> list[Array]:
    """The contact points of a touching candidate (module docstring): ``[p]`` for a point
    contact, else the points along its line or at the extremes of its patch [m, world].
    ``M``: the geometry's placement; ``R``: the contact frame (z the normal); ``depth``: its
    signed distance [m]."""
    import coal
    import pinocchio as pin

    if a.line_points == 1 and a.flatness == 0:
        return [p]
    dot = coal.Sphere(1e-9)
    found = [p]
    for th in np.arange(4) * (np.pi / 2):  # ± two tangent axes: both ends of any line
        u = np.cos(th) * R[:, 0] + np.sin(th) * R[:, 1]
        Rt = pin.exp3(TILT * u)
        T = pin.SE3(Rt, p - Rt @ p)
        near(geometry, T * M)
        back = Rt.T @ (near.witness()[0] - T.translation)  # the same point of the link, untilted
        if near(dot, pin.SE3(np.eye(3), back)) <= depth + a.flatness:
            found.append(back)
    P = np.array(found)
    tang = (P - p) @ R[:, :2]
    span = tang.max(axis=0) - tang.min(axis=0)
    if float(np.hypot(*span)) < MIN_EXTENT:
        return [p]
    c = tang - tang.mean(axis=0)
    _, sv, Vt = _svd(c, full_matrices=False)
    along = c @ Vt[0]
    if len(sv) < 2 or sv[1] < 0.2 * sv[0]:  # a line: line_points from end to end
        lo, hi = P[int(np.argmin(along))], P[int(np.argmax(along))]
        if a.line_points == 1:
            return [p]
        return [lo + (hi - lo) * s for s in np.linspace(0.0, 1.0, a.line_points)]
    across = c @ Vt[1]
    idx = dict.fromkeys(
        int(i) for i in (np.argmin(along), np.argmax(along), np.argmin(across), np.argmax(across))
    )
    return [P[i] for i in idx]
