"""The validated scene: robot, object, contacts (listed or automatic), as frozen dataclasses."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.model.actuation import ActuationSpec

Array = np.ndarray


@dataclass(frozen=True)
class RobotSpec:
    """Where the robot comes from and its configuration.

    Attributes:
        urdf: absolute URDF path, or None when ``name`` is given.
        name: an example-robot-data robot name, or None.
        q0: joint name → value [rad or m] (unnamed joints take the neutral value).
        inertia: ``"model"`` (crba at q0) or ``"identity"`` (the paper's normalized case).
        actuation: ``robot.actuation`` (:mod:`geograsp.model.actuation`).
    """

    urdf: Path | None
    name: str | None
    q0: dict[str, float]
    inertia: str
    actuation: ActuationSpec = field(default_factory=ActuationSpec)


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
        torsional_friction: μ_t [m], the largest torsion about the normal over the normal
            force (soft-finger and complete contacts in space).
        rolling_limit: ρ [m], the largest rolling moment over the normal force (complete
            contacts; soft-finger ones in a plane).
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
    torsional_friction: float = 0.005
    rolling_limit: float = 0.01


@dataclass(frozen=True)
class AutoContacts:
    """Contacts found from collision geometry: every robot geometry within ``threshold`` [m]
    of the object is a candidate at its witness point, normal from coal; a candidate whose
    signed distance is above ``touch_tolerance`` [m] does not touch (a gap, no force). A
    candidate that touches along a line (within ``flatness`` [m] of its deepest point over
    more than 1 mm) becomes ``line_points`` points from end to end, one along a patch its
    extreme points; the candidate's stiffness is shared among them."""

    threshold: float
    model: str
    stiffness: Any
    damping: Any
    friction: float
    links: tuple[str, ...] | None
    torsional_friction: float = 0.005
    rolling_limit: float = 0.01
    touch_tolerance: float = 0.0005
    line_points: int = 2
    flatness: float = 1e-5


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
    max_normal_force: float | None = None
    """Upper bound on every normal force of the preload [N]; None: 4 max(squeeze, ‖f_ext‖)."""
    sensors: str = "full"
    """The controllers' default sensor set (:data:`geograsp.analysis.sensors.SENSOR_SETS`)."""
    sensor_noise: tuple[tuple[str, float], ...] = ()
    """Noise levels given in the scene (``sensors.noise``), the others default."""

    @property
    def d(self) -> int:
        """Object dofs: 3 in a plane, 6 in space."""
        return 3 if self.plane else 6
