"""Rerun recordings (.rrd) of an analysis and of simulations, for offline review.

This module orchestrates; it computes nothing the other stages do not already give. One
``rr.RecordingStream`` per file (never the global recording), finalized on normal exit, on an
exception and on SIGTERM (a handler turns SIGTERM into ``SystemExit`` while a file is written).

Entity layout (documented in docs/recordings.md):

* ``/`` view coordinates (right-handed, z up); ``/world/axes`` world axes.
* ``/world/<run>``: one subtree per run (``analysis``, ``decoupled``, ``baseline``), side by side
  along world y; ``robot_<run>/…`` the robot from Rerun's URDF importer (meshes as Asset3D,
  joints animated on ``/world/<run>/tf/<joint>``), attached to ``/world/<run>``.
* ``/world/<run>/object``: the object pose over time, with ``shape`` and ``gamma_uc`` (the
  rigid-body motion direction Γ_uc, translational part) below it.
* ``/world/<run>/contacts/points``; ``…/contacts/force`` and ``…/contacts/internal`` arrows of
  the contact forces and their internal-force part ``P_NG t`` (one scale for the file, stated
  in the report); ``…/internal_forces/dir_<k>`` the reachable internal-force directions.
* ``/series/e_ti_norm``, ``/series/e_uc_norm`` (one column per run, named), and per run
  ``/series/<run>/e_ti`` (tracked coordinates), ``/series/<run>/tau`` (joint torques) and
  ``/series/<run>/normal_forces``; timeline ``sim_time``.
* ``/report`` (markdown), ``/scene`` (the scene file), ``/matrices/J``, ``/matrices/G``,
  ``/matrices/F/<run>`` (tensors). The blueprint is stored in the file.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from geograsp.analysis.analyze import GraspAnalysis, format_analysis
from geograsp.model import GraspModel
from geograsp.model.erd import erd_share_dir
from geograsp.pipeline.run import Run, format_run

Array = np.ndarray
APP_ID = "geograsp"
RUN_COLORS = {"analysis": [120, 120, 120], "decoupled": [40, 160, 80], "baseline": [220, 80, 40]}


_ASCII = {
    "ᵀ": "^T",
    "⁻¹": "^-1",
    "⁺": "^+",
    "‖": "||",
    "Γ": "Gamma",
    "γ": "gamma",
    "τ": "tau",
    "β": "beta",
    "μ": "mu",
    "ω": "omega",
    "λ": "lambda",
    "∩": " cap ",
    "⊆": " in ",
    "≥": ">=",
    "≤": "<=",
    "≠": "!=",
    "×": "x",
    "·": "*",
    "−": "-",
    "±": "+/-",
    "→": "->",
    "⊕": "(+)",
    "⊖": "(-)",
    "∈": " in ",
    "≈": "~",
    "°": " deg",
    "…": "...",
    "–": "-",
    "—": "-",
    "²": "^2",
    "³": "^3",
    "⁴": "^4",
    "⁶": "^6",
    "₀": "0",
    "₁": "1",
    "₂": "2",
    "ₒ": "o",
    "ᵢ": "i",
    "⊥": "perp",
    "√": "sqrt",
    "∗": "*",
    "⋆": "*",
    "Σ": "Sum",
    "∂": "d",
    "ε": "eps",
    "✓": "ok",
    "’": "'",
    "“": '"',
    "”": '"',
}


def ascii_text(text: str) -> str:
    """Text the viewer's fonts can draw: the headless 0.41 viewer panics on glyphs its bundled
    monospace font lacks (seen with 'ᵀ'), so recordings carry an ASCII transliteration."""
    for k, v in _ASCII.items():
        text = text.replace(k, v)
    return text.encode("ascii", "replace").decode("ascii")


@contextlib.contextmanager
def _sigterm_exits() -> Iterator[None]:
    """While writing, SIGTERM raises SystemExit(143) so that ``finally`` writes the footer."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(143)

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextlib.contextmanager
def _package_path(urdf: Path, package_dirs: Sequence[Path]) -> Iterator[None]:
    """ROS_PACKAGE_PATH for Rerun's URDF importer (it resolves ``package://`` with it; without
    it the meshes are silently dropped). Restored afterwards."""
    dirs = [str(p) for p in package_dirs]
    with contextlib.suppress(ImportError, OSError):
        dirs.append(str(erd_share_dir()))
    dirs.append(str(urdf.parent.parent))
    old = os.environ.get("ROS_PACKAGE_PATH")
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(dict.fromkeys(dirs))
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROS_PACKAGE_PATH", None)
        else:
            os.environ["ROS_PACKAGE_PATH"] = old


def blueprint(runs: Sequence[str], robot_names: Sequence[str]) -> Any:
    """3D view (collision geometry hidden), the two norms over time, and report/scene/tensors."""
    import rerun.blueprint as rrb

    hidden = {
        f"/robot_{r}/{n}/collision_geometries": rrb.EntityBehavior(visible=False)
        for r, n in zip(runs, robot_names, strict=True)
        if n
    }
    series = [
        rrb.TimeSeriesView(name="‖e_ti‖ internal force [N]", origin="/series/e_ti_norm"),
        rrb.TimeSeriesView(
            name="‖e_uc‖ object rigid-body displacement", origin="/series/e_uc_norm"
        ),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="grasp", origin="/", overrides=hidden),  # type: ignore[arg-type]
            rrb.Vertical(
                *series,
                rrb.Tabs(
                    rrb.TextDocumentView(name="report", origin="/report"),
                    rrb.TextDocumentView(name="scene", origin="/scene"),
                    rrb.TensorView(name="J", origin="/matrices/J"),
                    rrb.TensorView(name="G", origin="/matrices/G"),
                ),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
    )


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


def _world_forces(gm: GraspModel, t_rows: Array) -> Array:
    """(T, nc, 3) world force vectors ``D_iᵀ t_i`` (linear part) from (T, t) rows."""
    out = np.zeros((t_rows.shape[0], len(gm.contacts), 3))
    k = 0
    for i, c in enumerate(gm.contacts):
        out[:, i] = t_rows[:, k : k + c.rows] @ c.directions[:, :3]
        k += c.rows
    return out


def _scene_size(gm: GraspModel) -> float:
    pts = np.array([c.point for c in gm.contacts] + [gm.object_position])
    span = float(np.max(np.ptp(pts, axis=0)))
    return max(span, 0.05)


def _sample_step(time: Array, max_rate: float) -> int:
    """Sample stride so that 3D data is logged at most ``max_rate`` [Hz]."""
    if len(time) < 2:
        return 1
    return max(1, round(1.0 / (max_rate * max(float(time[1] - time[0]), 1e-12))))


def _configurations(
    gm: GraspModel, run: Run | None, max_rate: float
) -> tuple[Array, Array, Array, Array]:
    """(time, q (T, nq), object positions (T, 3), object quaternions xyzw (T, 4)), sampled at
    most ``max_rate`` [Hz] (the 3D animation; series keep every step)."""
    import pinocchio as pin

    from geograsp.model.plant import build_plant

    if run is None:
        R = gm.object_rotation
        q = pin.Quaternion(R).coeffs()
        return (np.zeros(1), gm.q0[None, :], gm.object_position[None, :], np.array([q]))
    s = run.simulation
    idx = np.arange(0, len(s.time), _sample_step(s.time, max_rate))
    nq_r = gm.robot._model.nq
    if s.plant == "nonlinear":
        xs = np.hstack([s.q[idx], s.u[idx]])
    else:  # the linear plant stores tangent deviations: x_o ⊕ δx
        plant = build_plant(gm)
        dq = np.hstack([s.q[idx], s.u[idx]])
        xs = np.array([plant.integrate(plant.x0, d) for d in dq])
    q = xs[:, :nq_r]
    xo = xs[:, nq_r:]
    if gm.scene.plane:
        pos = np.column_stack([xo[:, 0], xo[:, 1], np.full(len(xo), gm.object_position[2])])
        th = np.arctan2(xo[:, 3], xo[:, 2])
        quat = np.column_stack(
            [np.zeros_like(th), np.zeros_like(th), np.sin(th / 2), np.cos(th / 2)]
        )
    else:
        pos, quat = xo[:, :3], xo[:, 3:7]
    return s.time[idx], q, pos, quat


def _report(
    title: str, gm: GraspModel, analysis: GraspAnalysis, runs: dict[str, Run], scale: float
) -> str:
    lines = [
        f"# geograsp: {title}",
        "",
        "## Analysis",
        "",
        "```",
        format_analysis(analysis),
        "```",
        "",
    ]
    for name, r in runs.items():
        lines += [f"## {name}", "", "```", format_run(r), "```", ""]
    lines += [
        "## Drawing",
        "",
        f"- force arrows: {scale:.3g} m per N (contact force blue, internal part magenta)",
        "- Γ_uc: the coordinated rigid-body object motion, translational part (yellow)",
        "- reachable internal-force directions: up to three basis vectors (cyan)",
    ]
    return "\n".join(lines)


def write_recording(
    path: Path,
    gm: GraspModel,
    analysis: GraspAnalysis,
    runs: dict[str, Run] | None = None,
    robot: bool = True,
    recording_id: str | None = None,
    max_rate: float = 100.0,
    analysis_name: str = "analysis",
    title: str | None = None,
) -> Path:
    """Write one .rrd with the grasp, its analysis and the given runs (see module docstring).

    ``robot=False`` leaves the robot's meshes and static transforms out (a batch writes them
    once to ``robot.rrd``, for ``rerun --asset robot.rrd grasp_*.rrd``); its joints are still
    animated. Arrows are logged at most ``max_rate`` [Hz]; series at every simulation step.
    ``analysis_name``: the subtree of a recording without runs. ``title``: the recording's name
    in the viewer and the report's heading (default: the scene file's name).
    """
    import rerun as rr

    runs = dict(runs or {})
    names = list(runs) or [analysis_name]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rid = recording_id or f"grasp-{path.stem}"
    title = title or (gm.scene.path.name if gm.scene.path else rid)
    rec = rr.RecordingStream(APP_ID, recording_id=rid)
    with _sigterm_exits():
        try:
            # collision geometry hidden only when the robot has visual meshes to show instead
            robot_names = [_robot_name(gm) if _has_visuals(gm) else ""] * len(names)
            rec.save(str(path), default_blueprint=blueprint(names, robot_names))
            rec.send_recording_name(ascii_text(title))
            rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            size = _scene_size(gm)
            rec.log(
                "/world/axes",
                rr.Arrows3D(
                    origins=np.zeros((3, 3)),
                    vectors=np.eye(3) * size / 2,
                    colors=[[255, 0, 0], [0, 200, 0], [0, 0, 255]],
                ),
                static=True,
            )
            spacing = 3.0 * size + 0.3
            scale = _force_scale(gm, runs, size)
            for k, name in enumerate(names):
                run = runs.get(name)
                _log_run(
                    rec,
                    gm,
                    analysis,
                    name,
                    run,
                    np.array([0.0, k * spacing, 0.0]),
                    robot,
                    size,
                    scale,
                    max_rate,
                )
            _log_series(rec, gm, runs)
            rec.log(
                "/report",
                rr.TextDocument(
                    ascii_text(_report(title, gm, analysis, runs, scale)),
                    media_type=rr.MediaType.MARKDOWN,
                ),
                static=True,
            )
            rec.log(
                "/scene",
                rr.TextDocument(ascii_text(gm.scene.text or "(no scene text)")),
                static=True,
            )
            rec.log("/matrices/J", rr.Tensor(gm.J, dim_names=["force_row", "joint"]), static=True)
            rec.log("/matrices/G", rr.Tensor(gm.G, dim_names=["wrench", "force_row"]), static=True)
            for name, r in runs.items():
                rec.log(
                    f"/matrices/F/{name}",
                    rr.Tensor(r.controller.F, dim_names=["joint", "state"]),
                    static=True,
                )
        finally:
            rec.disconnect()
    return path


def _force_scale(gm: GraspModel, runs: dict[str, Run], size: float) -> float:
    """Arrow length per newton [m/N], one for the whole file: the largest force (preload or
    simulated) is drawn a quarter of the scene size long."""
    fmax = max(
        [float(np.max(np.abs(gm.t_o), initial=0.0))]
        + [float(np.max(np.abs(r.simulation.contact_forces))) for r in runs.values()]
    )
    return 0.25 * size / max(fmax, 1e-9)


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


def _log_run(
    rec: Any,
    gm: GraspModel,
    analysis: GraspAnalysis,
    name: str,
    run: Run | None,
    offset: Array,
    robot: bool,
    size: float,
    scale: float,
    max_rate: float,
) -> None:
    import rerun as rr

    base = f"/world/{name}"
    rec.log(base, rr.Transform3D(translation=offset), static=True)
    time, q, pos, quat = _configurations(gm, run, max_rate)
    tl = [rr.TimeColumn("sim_time", duration=time)]
    _log_robot(rec, gm, name, base, time, q, meshes=robot)
    # object pose over time, shape and Γ_uc below it
    rec.send_columns(
        f"{base}/object",
        indexes=tl,
        columns=rr.Transform3D.columns(translation=pos, quaternion=quat),
    )
    rec.log(f"{base}/object/shape", _object_shape(gm), static=True)
    Guc = analysis.rigid.Gamma_uc
    if Guc.shape[1]:
        lin = Guc[:3] if gm.d == 6 else np.vstack([Guc[:2], np.zeros((1, Guc.shape[1]))])
        vecs = (lin / np.maximum(np.linalg.norm(lin, axis=0), 1e-12)).T * size * 0.6
        rec.log(
            f"{base}/object/gamma_uc",
            rr.Arrows3D(
                origins=np.zeros_like(vecs),
                vectors=vecs,
                colors=[[240, 200, 0]],
                labels=["Gamma_uc"] * len(vecs),
            ),
            static=True,
        )
    pts = np.array([c.point for c in gm.contacts])
    rec.log(
        f"{base}/contacts/points",
        rr.Points3D(
            pts,
            radii=size * 0.02,
            labels=[ascii_text(f"c{i} {c.link}") for i, c in enumerate(gm.contacts)],
            colors=[RUN_COLORS.get(name, [80, 80, 200])],
        ),
        static=True,
    )
    rec.log(
        f"{base}/contacts/frames",
        rr.Arrows3D(
            origins=np.repeat(pts, 3, axis=0),
            vectors=np.concatenate([c.rotation.T * size * 0.08 for c in gm.contacts]),
            colors=[[255, 0, 0], [0, 200, 0], [0, 0, 255]] * len(gm.contacts),
        ),
        static=True,
    )
    P = analysis.internal.P_NG
    W = analysis.internal.basis
    for k in range(min(3, W.shape[1])):
        dirs = _world_forces(gm, W[:, k][None, :])[0]
        rec.log(
            f"{base}/internal_forces/dir_{k}",
            rr.Arrows3D(origins=pts, vectors=dirs * size * 0.3, colors=[[0, 200, 220]]),
            static=True,
        )
    t_rows = gm.t_o[None, :] if run is None else run.simulation.contact_forces
    # ``time`` is already sampled at max_rate: take the force rows at the same instants
    idx = np.arange(0, len(t_rows), _sample_step(run.simulation.time, max_rate)) if run else [0]
    fw = _world_forces(gm, t_rows[idx])
    fi = _world_forces(gm, t_rows[idx] @ P.T)
    nc = len(gm.contacts)
    lengths = [nc] * len(idx)
    for ent, vec, col in (("force", fw, [40, 120, 255]), ("internal", fi, [220, 0, 220])):
        origins = np.tile(pts, (len(idx), 1))
        cols = rr.Arrows3D.columns(origins=origins, vectors=vec.reshape(-1, 3) * scale).partition(
            lengths
        )
        rec.log(
            f"{base}/contacts/{ent}",
            rr.Arrows3D.from_fields(colors=[col]),
            static=True,
        )
        rec.send_columns(
            f"{base}/contacts/{ent}",
            indexes=[rr.TimeColumn("sim_time", duration=time)],
            columns=cols,
        )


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
    with _package_path(urdf, gm.robot.package_dirs):
        tree = rr.urdf.UrdfTree.from_file_path(
            str(urdf), entity_path_prefix=f"robot_{name}", frame_prefix=f"{name}/"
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


def _log_series(rec: Any, gm: GraspModel, runs: dict[str, Run]) -> None:
    import rerun as rr

    if not runs:
        return
    names = list(runs)
    sims = [runs[n].simulation for n in names]
    time = sims[0].time
    same = all(s.time.shape == time.shape and np.allclose(s.time, time) for s in sims)
    tl = [rr.TimeColumn("sim_time", duration=time)]
    for key, attr in (("e_ti_norm", "e_ti_norm"), ("e_uc_norm", "e_uc_norm")):
        if same:
            rec.log(
                f"/series/{key}",
                rr.SeriesLines(
                    names=names, colors=[RUN_COLORS.get(n, [80, 80, 200]) for n in names]
                ),
                static=True,
            )
            vals = np.column_stack([getattr(s, attr) for s in sims])
            rec.send_columns(f"/series/{key}", indexes=tl, columns=rr.Scalars.columns(scalars=vals))
        else:
            for n, s in zip(names, sims, strict=True):
                rec.send_columns(
                    f"/series/{key}/{n}",
                    indexes=[rr.TimeColumn("sim_time", duration=s.time)],
                    columns=rr.Scalars.columns(scalars=getattr(s, attr)),
                )
    for n, s in zip(names, sims, strict=True):
        t_n = [rr.TimeColumn("sim_time", duration=s.time)]
        for key, vals in (
            ("e_ti", s.y),
            ("tau", s.tau),
            ("normal_forces", s.contact_forces[:, _normal_rows(gm)]),
        ):
            if vals.shape[1]:
                rec.send_columns(
                    f"/series/{n}/{key}", indexes=t_n, columns=rr.Scalars.columns(scalars=vals)
                )


def _normal_rows(gm: GraspModel) -> list[int]:
    """Index of each contact's normal-force row (for contacts with a defined normal)."""
    rows, k = [], 0
    for c in gm.contacts:
        if c.normal_defined:
            rows.append(k if c.model == "frictionless" else k + (1 if gm.scene.plane else 2))
        k += c.rows
    return rows


def view_command(paths: Sequence[str]) -> list[str]:
    """The viewer command line for ``paths``: the real Rerun binary (so it exits with us), and
    for batch recordings (``grasp_*.rrd`` next to the batch's ``robot.rrd``) ``--asset
    robot.rrd``, which puts the robot the grasp files leave out back into every one of them."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).parent / "rerun"
    given = {Path(p).resolve() for p in paths}
    assets: list[str] = []
    for p in map(Path, paths):
        robot = p.with_name("robot.rrd")
        if (
            p.name.startswith("grasp_")
            and robot.is_file()
            and robot.resolve() not in given
            and str(robot) not in assets
        ):
            assets.append(str(robot))
    return [str(binary), *(a for r in assets for a in ("--asset", r)), *paths]


def view(paths: Sequence[str]) -> int:
    """Open the Rerun viewer on recordings (see :func:`view_command`)."""
    import subprocess

    return subprocess.call(
        view_command(paths), stdin=subprocess.DEVNULL if not sys.stdin.isatty() else None
    )


__all__ = ["blueprint", "view", "view_command", "write_recording"]
