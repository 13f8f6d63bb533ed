"""Writing a .rrd recording of one or more runs of a grasp (the entry point of the recording
stage)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.analysis.analyze import GraspAnalysis
from geograsp.model import GraspModel
from geograsp.pipeline._paths import remove_stale_temporaries, temporary_path
from geograsp.pipeline.record.blueprint import blueprint, camera
from geograsp.pipeline.record.contacts import force_scale, log_contacts, reference_force
from geograsp.pipeline.record.report import report, scene_text
from geograsp.pipeline.record.robot import (
    _frame_points,
    _has_visuals,
    _log_robot,
    _object_shape,
    _robot_name,
    _scene_size,
)
from geograsp.pipeline.record.series import (
    _configurations,
    _log_series,
    _sample_step,
    run_series,
)
from geograsp.pipeline.record.text import APP_ID, _sigterm_exits, ascii_text
from geograsp.pipeline.run import Run

Array = np.ndarray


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
    parameters: dict[str, Any] | None = None,
    scene_data: dict[str, Any] | None = None,
) -> Path:
    """Write one .rrd with the grasp, its analysis and the given runs (see module docstring).

    ``robot=False`` leaves the robot's meshes and static transforms out (a batch writes them
    once to ``robot.rrd``, for ``rerun --asset robot.rrd grasp_*.rrd``); its joints are still
    animated. Arrows are logged at most ``max_rate`` [Hz]; series at every simulation step.
    ``analysis_name``: the subtree of a recording without runs. ``title``: the recording's name
    in the viewer and the report's heading (default: the scene file's name). ``parameters``:
    a generated grasp's drawn parameters (a report table and a recording property);
    ``scene_data``: its generated scene, shown as the scene text when the scene has no file.
    """
    import rerun as rr

    from geograsp.errors import InputError, expect

    expect(gm, GraspModel, "gm", "a GraspModel (build_model)")
    expect(analysis, GraspAnalysis, "analysis", "a GraspAnalysis (analyze(gm.linearize()))")
    runs = dict(runs or {})
    for name, r in runs.items():
        expect(r, Run, f"runs[{name!r}]", "a Run (geograsp.pipeline.run.run_scene)")
    if Path(path).suffix != ".rrd":
        raise InputError("path", str(path), "a recording path ending in .rrd")
    names = list(runs) or [analysis_name]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rid = recording_id or f"grasp-{path.stem}"
    title = title or (gm.scene.path.name if gm.scene.path else rid)
    tmp = temporary_path(path)
    remove_stale_temporaries(path.parent, path.name)
    rec = rr.RecordingStream(APP_ID, recording_id=rid)
    keep = True  # rename the temporary when done, or when stopped by SIGTERM or Ctrl-C
    with _sigterm_exits():
        try:
            # collision geometry hidden only when the robot has visual meshes to show instead
            robot_names = [_robot_name(gm) if _has_visuals(gm) else ""] * len(names)
            # written under a temporary name and renamed once complete (footer included): a
            # SIGKILL leaves no partial file under the final name ("Missing RRD footer")
            size = _scene_size(gm)
            pts = _frame_points(gm)
            # runs side by side along y, a quarter of what the camera frames apart (3 × the
            # contacts' span + 0.3 m had left the demo's five planar runs a few tens of pixels)
            spacing = 1.25 * max(float(np.ptp(pts[:, 1])), size)
            offsets = [np.array([0.0, k * spacing, 0.0]) for k in range(len(names))]
            eye = camera(np.concatenate([pts + o for o in offsets]), row=len(offsets) > 1)
            series = {n: run_series(gm, r) for n, r in runs.items()}
            keys: dict[str, Sequence[str]] = {n: list(v) for n, v in series.items()}
            counts = {n: {k: len(c) for k, (_, c) in v.items()} for n, v in series.items()}
            bp = blueprint(names, robot_names, runs, keys, eye, counts)
            rec.save(str(tmp), default_blueprint=bp)
            rec.send_recording_name(ascii_text(title))
            if parameters:
                rec.send_property(
                    "grasp", rr.AnyValues(**{k: _plain(v) for k, v in parameters.items()})
                )
            rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            # pale and thin: at a hand's palm, bright axes read as a contact frame (labels there
            # only added to the contacts' crowd)
            rec.log(
                "/world/axes",
                rr.Arrows3D(
                    origins=np.zeros((3, 3)),
                    vectors=np.eye(3) * size / 2,
                    colors=[[200, 120, 120], [120, 190, 120], [120, 120, 210]],
                    radii=size * 0.004,
                ),
                static=True,
            )
            f_ref = reference_force(gm, [r.reference or 0.0 for r in runs.values()])
            rows = {n: r.simulation.contact_forces for n, r in runs.items()}
            scales = {n: force_scale(f_ref, rows.get(n, gm.t_o), size) for n in names}
            for k, name in enumerate(names):
                run = runs.get(name)
                _log_run(
                    rec,
                    gm,
                    analysis,
                    name,
                    run,
                    offsets[k],
                    robot,
                    size,
                    scales[name],
                    max_rate,
                )
            _log_series(rec, gm, runs, series)  # the per-run series the layout was sized by
            rec.log(
                "/report",
                rr.TextDocument(
                    ascii_text(report(title, analysis, runs, scales, parameters, gm)),
                    media_type=rr.MediaType.MARKDOWN,
                ),
                static=True,
            )
            rec.log(
                "/scene",
                rr.TextDocument(ascii_text(scene_text(gm, scene_data))),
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
        except Exception:  # failed (not stopped: SIGTERM's SystemExit and Ctrl-C keep it)
            keep = False  # a file already at ``path`` must not become a partial one
            raise
        finally:
            rec.disconnect()
            if tmp.exists():
                if keep:
                    os.replace(tmp, path)
                else:
                    tmp.unlink()
    return path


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
    vecs, labels, colors = gamma_arrows(analysis.rigid.Gamma_uc, gm.d, size)
    if len(vecs):
        rec.log(
            f"{base}/object/gamma_uc",
            rr.Arrows3D(origins=np.zeros_like(vecs), vectors=vecs, colors=colors, labels=labels),
            static=True,
        )
    t_rows = gm.t_o[None, :] if run is None else run.simulation.contact_forces
    # ``time`` is already sampled at max_rate: take the force rows at the same instants
    idx = np.arange(0, len(t_rows), _sample_step(run.simulation.time, max_rate)) if run else [0]
    log_contacts(rec, gm, analysis, base, name, time, q, t_rows[idx], scale, size)


GAMMA_TRANSLATION = (240, 200, 0)
GAMMA_ROTATION = (240, 120, 0)


def gamma_arrows(Guc: Array, d: int, size: float) -> tuple[Array, list[str], list[Any]]:
    """Arrows of the object's uncontrollable motions, one or two a column ``k`` of Γ_uc
    (``[v; ω]``, object axes): its translation ``v`` (yellow, ``Gamma_uc,k``) and its rotation
    axis ``ω`` scaled by the object's ``size`` [m] (orange, ``Gamma_uc,k axis``: the
    displacement of a point ``size`` from the axis), each as long as its share of the column's
    ``‖[v; ω size]‖``, the whole column 0.6 ``size``; a share below 5 % is not drawn (a
    rotation drawn as a full translation arrow had read as "the object can drop"). One label a
    column, on its translation where it has one (eight labels crowded the Panda's roll)."""
    k = Guc.shape[1]
    if not k:
        return np.zeros((0, 3)), [], []
    if d == 6:
        v, w = Guc[:3], Guc[3:]
    else:  # planar: (x, y, θ about z)
        v = np.vstack([Guc[:2], np.zeros((1, k))])
        w = np.vstack([np.zeros((2, k)), Guc[2:3]])
    total = np.sqrt(np.sum(v**2, axis=0) + size**2 * np.sum(w**2, axis=0))
    vecs, labels, colors = [], [], []
    for j in range(k):
        if not total[j] > 0:
            continue
        name = f"Gamma_uc,{j + 1}" if k > 1 else "Gamma_uc"
        labelled = False  # one label a column: on its translation, else on its axis
        for part, scale, label, color in (
            (v[:, j], 1.0, name, GAMMA_TRANSLATION),
            (w[:, j], size, f"{name} axis", GAMMA_ROTATION),
        ):
            share = scale * float(np.linalg.norm(part)) / total[j]
            if share >= 0.05:
                vecs.append(part / np.linalg.norm(part) * share * 0.6 * size)
                labels.append("" if labelled else label)
                colors.append(color)
                labelled = True
    return np.array(vecs).reshape(-1, 3), labels, colors


def _plain(v: Any) -> Any:
    """A parameter value as a plain Python number or string (for ``rr.AnyValues``)."""
    if isinstance(v, np.generic):
        return v.item()
    return v if isinstance(v, int | float | str | bool) else str(v)
