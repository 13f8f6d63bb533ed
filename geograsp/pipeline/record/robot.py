"""The robot and the object in a recording: URDF meshes through Rerun's importer (package:// paths
resolved), collision geometry, contact frames and forces."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.model import GraspModel
from geograsp.model.erd import erd_share_dir
from geograsp.pipeline.record.meshes import viewer_urdf

Array = np.ndarray


def _package_dirs(urdf: Path, package_dirs: Sequence[Path]) -> list[str]:
    """Where ``package://`` URIs of ``urdf`` resolve: the scene's package dirs,
    example-robot-data's share folder, the URDF's grandparent."""
    dirs = [str(p) for p in package_dirs]
    with contextlib.suppress(ImportError, OSError):
        dirs.append(str(erd_share_dir()))
    dirs.append(str(urdf.parent.parent))
    return list(dict.fromkeys(dirs))


@contextlib.contextmanager
def _package_path(dirs: Sequence[str]) -> Iterator[None]:
    """ROS_PACKAGE_PATH for Rerun's URDF importer (it resolves ``package://`` with it; without
    it the meshes are silently dropped). Restored afterwards."""
    old = os.environ.get("ROS_PACKAGE_PATH")
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(dirs)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROS_PACKAGE_PATH", None)
        else:
            os.environ["ROS_PACKAGE_PATH"] = old


def _object_shape(gm: GraspModel) -> Any:
    import rerun as rr

    o = gm.scene.object
    color = [[200, 140, 60, 160]]
    if o.shape == "box":
        return rr.Boxes3D(half_sizes=[np.array(o.size) / 2], colors=color, fill_mode="solid")
    if o.shape == "sphere":
        return rr.Ellipsoids3D(half_sizes=[[o.size[0]] * 3], colors=color, fill_mode="solid")
    if o.shape == "cylinder":
        return rr.Cylinders3D(
            lengths=[o.size[1]], radii=[o.size[0]], colors=color, fill_mode="solid"
        )
    if o.shape == "capsule":
        return rr.Capsules3D(lengths=[o.size[1]], radii=[o.size[0]], colors=color)
    return rr.Points3D([[0.0, 0.0, 0.0]], radii=0.01, colors=color)


def _scene_size(gm: GraspModel) -> float:
    pts = np.array([c.point for c in gm.contacts] + [gm.object_position])
    span = float(np.max(np.ptp(pts, axis=0)))
    return max(span, 0.05)


def _frame_points(gm: GraspModel) -> Array:
    """Points the camera frames [m, world]: the robot's joints at q0, the contacts and the
    object's box (its position ± half its largest size)."""
    import pinocchio as pin

    model = gm.robot._model
    data = model.createData()
    pin.forwardKinematics(model, data, gm.q0)
    joints = [np.array(data.oMi[j].translation) for j in range(model.njoints)]
    half = 0.5 * float(max(gm.scene.object.size, default=0.05))
    box = [gm.object_position + half * s for s in np.vstack([np.eye(3), -np.eye(3)])]
    return np.array(joints + [c.point for c in gm.contacts] + box)


def _has_visuals(gm: GraspModel) -> bool:
    import xml.etree.ElementTree as ET

    try:
        return ET.parse(gm.robot.urdf).getroot().find(".//visual") is not None
    except ET.ParseError:
        return False


def _robot_name(gm: GraspModel) -> str:
    import xml.etree.ElementTree as ET

    try:
        return str(ET.parse(gm.robot.urdf).getroot().get("name", "robot"))
    except ET.ParseError:
        return "robot"


def _log_robot(
    rec: Any,
    gm: GraspModel,
    name: str,
    base: str,
    time: Array,
    q: Array,
    meshes: bool = True,
    joints: bool = True,
) -> None:
    """The robot of subtree ``name``: meshes and static transforms (``meshes``), then the
    joint transforms over time. Without meshes the file relies on an asset file for them."""
    import rerun as rr

    urdf = Path(gm.robot.urdf)
    dirs = _package_dirs(urdf, gm.robot.package_dirs)
    with _package_path(dirs), tempfile.TemporaryDirectory(prefix="geograsp-meshes-") as tmp:
        # meshes the viewer cannot import (polygon COLLADA) handed over as GLB conversions
        src = viewer_urdf(urdf, dirs, Path(tmp))[0] if meshes else urdf
        tree = rr.urdf.UrdfTree.from_file_path(
            str(src), entity_path_prefix=f"robot_{name}", frame_prefix=f"{name}/"
        )
        if meshes:
            tree.log_urdf_to_recording(rec)
    root = tree.root_link().name
    rec.log(
        f"{base}/robot_root",
        rr.Transform3D(parent_frame=f"tf#{base}", child_frame=f"{name}/{root}"),
        static=True,
    )
    if not joints:
        return
    model = gm.robot._model
    tl = [rr.TimeColumn("sim_time", duration=time)]
    import warnings

    for j in tree.joints():
        if j.joint_type not in ("revolute", "continuous", "prismatic"):
            continue
        if not model.existJointName(j.name):
            continue
        jm = model.joints[model.getJointId(j.name)]
        if jm.nq == 1:
            vals = q[:, jm.idx_q]
        else:  # continuous joint as (cos, sin)
            vals = np.arctan2(q[:, jm.idx_q + 1], q[:, jm.idx_q])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # joint-limit clamping notices of the importer
            cols = j.compute_transform_columns(vals.tolist(), clamp=False)
        rec.send_columns(f"{base}/tf/{j.name}", indexes=tl, columns=cols)


def _normal_rows(gm: GraspModel) -> list[int]:
    """Index of each contact's normal-force row (for contacts with a defined normal)."""
    rows, k = [], 0
    for c in gm.contacts:
        if c.normal_defined:
            rows.append(k if c.model == "frictionless" else k + (1 if gm.scene.plane else 2))
        k += c.rows
    return rows
