"""Robot loading with Pinocchio: a URDF file or an example-robot-data robot by name.

Only what is needed is parsed: the kinematic/inertial model always, the collision geometry when
asked (``example_robot_data.load`` also parses visual meshes: 0.7 s against 13 ms). Parsed robots
are cached per process, keyed by the resolved URDF path, its modification time and the flags.
The cached Pinocchio objects are never edited (no frames are added: contact Jacobians use
``getFrameJacobian(model, data, joint, placement, ...)``), which keeps Pinocchio's
"frame added after createData" memory corruption out of reach.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import RobotError, described
from geograsp.model.erd import erd_robot_names, erd_share_dir, resolve_erd

Array = np.ndarray


@dataclass(frozen=True)
class CollisionGeometry:
    """One collision geometry of a robot, read once from Pinocchio's GeometryModel (each
    ``geometryObjects[i]`` access builds a new Python wrapper: 3 µs, which adds up over the
    hundreds of distance queries of a batch grasp).

    Attributes:
        index: its index in the GeometryModel. name: its name. geometry: the coal shape.
        placement: its pose in its parent joint's frame (pin.SE3). joint: the parent joint id.
        frame: the parent frame id. link: the parent frame's (link's) name.
    """

    index: int
    name: str
    geometry: Any = field(repr=False)
    placement: Any = field(repr=False)
    joint: int
    frame: int
    link: str


@dataclass(frozen=True)
class Robot:
    """A parsed robot: Pinocchio model (and collision model), never modified after loading.

    Attributes:
        urdf: absolute URDF path.
        package_dirs: folders used to resolve ``package://`` URIs.
        model: a copy of the ``pinocchio.Model`` (the cached one stays private).
        collision: a copy of the collision ``pinocchio.GeometryModel``, or None.
        reference_q: the SRDF reference posture (Pinocchio q order), or None.
    """

    urdf: Path
    package_dirs: tuple[Path, ...]
    _model: Any = field(repr=False)
    _collision: Any = field(repr=False)
    reference_q: np.ndarray | None

    @property
    def model(self) -> Any:
        """A *copy* of the Pinocchio model. The cached model itself is never handed out: adding a
        frame to a model whose Data was already created corrupts memory (Pinocchio notes, §10),
        and this model is shared by every grasp of the process."""
        import pinocchio as pin

        return pin.Model(self._model)

    @property
    def collision(self) -> Any:
        """A copy of the collision geometry model (or None)."""
        return None if self._collision is None else self._collision.copy()

    @property
    def link_names(self) -> list[str]:
        """Body frame names (URDF links)."""
        return list(self._link_names)

    @property
    def joint_names(self) -> list[str]:
        """Joint names except the universe."""
        return list(self._joint_names)

    @cached_property
    def geometries(self) -> tuple[CollisionGeometry, ...]:
        """The collision geometries (empty without collision geometry)."""
        if self._collision is None:
            return ()
        frames = self._model.frames
        return tuple(
            CollisionGeometry(
                index=i,
                name=go.name,
                geometry=go.geometry,
                placement=go.placement,
                joint=int(go.parentJoint),
                frame=int(go.parentFrame),
                link=frames[go.parentFrame].name,
            )
            for i, go in enumerate(self._collision.geometryObjects)
        )

    @cached_property
    def _joint_names(self) -> tuple[str, ...]:
        return tuple(self._model.names)[1:]

    @cached_property
    def _link_names(self) -> tuple[str, ...]:
        import pinocchio as pin

        return tuple(f.name for f in self._model.frames if f.type == pin.FrameType.BODY)

    @cached_property
    def prismatic(self) -> Array:
        """nv booleans: the velocity coordinates that are lengths [m] (prismatic joints, and the
        translations of planar, free-flyer and translation joints); the others are angles."""
        m = self._model
        out = np.zeros(m.nv, dtype=bool)
        for j in m.joints[1:]:
            name = j.shortname().removeprefix("JointModel")
            if name.startswith(("Planar", "FreeFlyer")):
                out[j.idx_v : j.idx_v + (2 if name.startswith("Planar") else 3)] = True
            elif name.startswith(("Prismatic", "P", "Translation")):
                out[j.idx_v : j.idx_v + j.nv] = True
        out.setflags(write=False)
        return out

    @cached_property
    def joint_index(self) -> dict[str, tuple[int, int, int]]:
        """Joint name → (joint id, idx_q, nq), for the joints except the universe (do not
        modify: it is shared by every user of the cached robot)."""
        m = self._model
        return {
            name: (i, int(m.joints[i].idx_q), int(m.joints[i].nq))
            for i, name in enumerate(m.names)
            if i > 0
        }


class _Quiet:
    """Silence C++ output on stderr (urdfdom prints multi-line errors) while parsing."""

    def __enter__(self) -> _Quiet:
        sys.stderr.flush()
        self.saved = os.dup(2)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 2)
        return self

    def __exit__(self, *exc: object) -> None:
        os.dup2(self.saved, 2)
        os.close(self.saved)
        os.close(self.null)


@contextlib.contextmanager
def _no_ros_paths() -> Iterator[None]:
    """Without ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``: Pinocchio adds their folders to
    the package folders it resolves ``package://`` meshes in, which would load meshes from
    outside the folders :func:`check_urdf` allowed."""
    keys = ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")
    saved = {k: os.environ.pop(k) for k in keys if k in os.environ}
    try:
        yield
    finally:
        os.environ.update(saved)


@lru_cache(maxsize=32)
def _load_cached(
    urdf: str,
    mtime: float,
    pkgs: tuple[str, ...],
    collision: bool,
    srdf: str | None,
    posture: str | None,
) -> Robot:
    import pinocchio as pin

    from geograsp.model.urdf_check import check_urdf

    check_urdf(Path(urdf), [Path(p) for p in pkgs])
    try:
        with _Quiet(), _no_ros_paths():
            if collision:
                model, cmodel = pin.buildModelsFromUrdf(
                    urdf, package_dirs=list(pkgs), geometry_types=pin.GeometryType.COLLISION
                )
            else:
                model = pin.buildModelFromUrdf(urdf)
                cmodel = None
    except (ValueError, RuntimeError, OSError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise RobotError(
            "robot.urdf", urdf, f"a URDF Pinocchio can parse ({first[:160]})"
        ) from None
    ref = None
    if srdf is not None and posture:
        try:
            with _Quiet():
                pin.loadReferenceConfigurations(model, srdf, False)
            if posture in model.referenceConfigurations:
                ref = np.array(model.referenceConfigurations[posture])
        except (ValueError, RuntimeError):
            ref = None
    if cmodel is not None:
        import coal

        for go in cmodel.geometryObjects:
            if isinstance(go.geometry, coal.BVHModelBase):
                go.geometry = _convex_hull(go.geometry)
    return Robot(
        urdf=Path(urdf),
        package_dirs=tuple(Path(p) for p in pkgs),
        _model=model,
        _collision=cmodel,
        reference_q=ref,
    )


def _convex_hull(mesh: Any) -> Any:
    """A collision mesh (coal BVH model) as the ``coal.Convex`` of its convex hull.

    The pip build of coal has no qhull (``coal.WITH_QHULL`` is False), and its
    ``buildConvexRepresentation`` keeps every mesh vertex and triangle: coal's support search
    walks that surface's neighbours and stops at a local maximum where the mesh is not convex,
    so points inside a UR5 upper arm measured up to 0.44 m outside it (and a Solo12 pose
    symmetric left-right gave 1.9 and 8.2 mm). The hull comes from scipy's qhull instead; a mesh
    qhull cannot span (flat, or fewer than four points) keeps coal's representation."""
    import coal
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(mesh.vertices(), dtype=float).reshape(-1, 3)
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        mesh.buildConvexRepresentation(False)
        return mesh.convex
    keep = hull.vertices
    index = np.full(len(pts), -1)
    index[keep] = np.arange(len(keep))
    vertices = coal.StdVec_Vec3s()
    vertices.extend([pts[i].copy() for i in keep])
    triangles = coal.StdVec_Triangle()
    triangles.extend([coal.Triangle(*(int(k) for k in index[t])) for t in hull.simplices])
    return coal.Convex(vertices, triangles)


def load_robot(urdf: Path | None = None, name: str | None = None, collision: bool = False) -> Robot:
    """Load a robot from a URDF path or an example-robot-data name (cached per process).

    Collision meshes are replaced by their convex hulls (:func:`_convex_hull`: signed distances,
    ~30× faster than the meshes).

    Raises:
        RobotError: missing file, unknown name, or a URDF Pinocchio cannot parse.
    """
    srdf: Path | None = None
    posture: str | None = None
    if name is not None:
        urdf, srdf, posture = resolve_erd(name)
    if urdf is None:
        raise RobotError("robot", described("nothing"), "robot.urdf or robot.name")
    from geograsp.model.fields import resolved_path

    resolved_path(Path(urdf), "robot.urdf", "URDF file", RobotError)
    try:
        st = os.stat(urdf)
    except (OSError, ValueError):
        st = None
    if st is None or not stat.S_ISREG(st.st_mode):
        raise RobotError("robot.urdf", str(urdf), "an existing URDF file")
    resolved, pkgs = _resolved(str(urdf))
    return _load_cached(
        resolved, st.st_mtime, pkgs, collision, str(srdf) if srdf else None, posture
    )


@lru_cache(maxsize=256)
def _resolved(urdf: str) -> tuple[str, tuple[str, ...]]:
    """Absolute path and ``package://`` search folders of a URDF path (cached: resolving walks
    every path component, and a batch asks for the same robot twice per grasp; the file's
    modification time is still checked on every call)."""
    p = Path(urdf)
    pkgs = [str(p.parent), str(p.parent.parent)]
    with contextlib.suppress(ImportError, OSError):
        pkgs.append(str(erd_share_dir()))
    return str(p.resolve()), tuple(pkgs)


__all__ = [
    "CollisionGeometry",
    "Robot",
    "erd_robot_names",
    "erd_share_dir",
    "load_robot",
    "resolve_erd",
]
