"""Automatic contacts: every robot collision geometry near the object is a candidate at its
coal witness point; candidates that do not touch are gaps (no force)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.errors import SceneError
from geograsp.model.geometry import DistanceQuery, _link_frame, frames_from_normals
from geograsp.model.robot import Robot
from geograsp.model.scene_types import AutoContacts

Array = np.ndarray

Spec = tuple[str, int, Array, Array, bool, str, Any, Any, float, float | None, str, float]
"""A contact before assembly: link, frame id, point [m], frame (columns x y z), normal defined,
model, stiffness, damping, μ, coal distance [m] or None, scene field, μ_t [m]."""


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
            "contacts.auto", "a robot without collision geometry", "collision geometry"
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
                "no contact normal from coal",
                "a geometry that touches the object at a regular point",
            )
        for (go, dauto, p1, _), R in zip(found, frames_from_normals(N), strict=True):
            if dauto > a.touch_tolerance:  # near, but not touching: no force
                gaps.append(Gap(go.link, go.name, float(dauto)))
                continue
            specs.append(
                (
                    go.link,
                    go.frame,
                    p1,
                    R,
                    True,
                    a.model,
                    a.stiffness,
                    a.damping,
                    a.friction,
                    dauto,
                    f"contacts.auto[{go.name}]",
                    a.torsional_friction,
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
