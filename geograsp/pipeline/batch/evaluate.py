"""One grasp, one row: the single-grasp path (model, analysis, synthesis, optional simulation and
recording) with its stage timings, and chunks of grasps as parts."""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geograsp._text import finite_or_none
from geograsp.errors import GeograspError
from geograsp.pipeline.batch.generate import _close_joints, generate
from geograsp.pipeline.batch.spec import BatchSpec, simulated_plant
from geograsp.pipeline.batch.store import _ipc_bytes, _table

Array = np.ndarray


STAGES = ("model", "analysis", "synthesis", "simulation", "record")


def evaluate(
    spec: BatchSpec, grasp_id: int, simulate: bool | str = False, record_dir: str | None = None
) -> dict[str, Any]:
    """One row of the results table (never raises for a grasp's own failure). ``simulate``:
    False, ``"linear"`` (or True) or ``"nonlinear"``: a 2 s unit squeeze on that plant (the
    nonlinear one designed on the model with geometric stiffness, as ``simulate`` does)."""
    from geograsp.analysis.analyze import analyze
    from geograsp.analysis.squeeze import grasp_squeeze
    from geograsp.analysis.synthesis import synthesize
    from geograsp.model import build_model, load_scene, parse_scene

    row: dict[str, Any] = {
        "grasp_id": int(grasp_id),
        "seed": int(spec.seed),
        "status": "ok",
        "error": None,
    }
    times = dict.fromkeys(STAGES, 0.0)
    stage = "model"
    try:
        t0 = time.perf_counter()
        data: dict[str, Any] | None = None
        drawn: dict[str, Any] = {}
        if spec.scenes:
            scene = load_scene(spec.scenes[grasp_id])
            row["scene"] = str(spec.scenes[grasp_id])
        else:
            data, params = generate(spec, grasp_id)
            drawn.update(params)
            if spec.closing is not None:
                closed = _close_joints(data, spec, spec.base)
                if closed.approach is not None:
                    drawn["approach_offset"] = closed.approach
                for k, v in closed.angles.items():
                    drawn[f"q_{k}"] = v
            row.update(drawn)
            scene = parse_scene(data, spec.base)
        gm = build_model(scene)
        plant = simulated_plant(simulate)
        lin = gm.linearize(geometric=plant == "nonlinear")
        times["model"] = time.perf_counter() - t0
        row["n_contacts"] = len(gm.contacts)
        # how deep the robot's geometry reaches into the object at the grasp's pose (coal's
        # distances of the contacts found from geometry): the model takes the pose as its
        # equilibrium whatever the overlap, so a user can filter on it
        found = [c.distance for c in gm.contacts if c.distance is not None]
        row["penetration_max"] = max(0.0, -min(found)) if found else None
        stage = "analysis"
        t0 = time.perf_counter()
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes, repair=True)
        sq = grasp_squeeze(gm, lin, a, polish=False)  # its columns: the margins only
        times["analysis"] = time.perf_counter() - t0
        cl = a.classification
        f = gm.forces
        row.update(
            force_closure=f.force_closure,
            grasp_margin_relative=finite_or_none(f.margin_relative_min),
            squeeze_margin_relative=finite_or_none(sq.margin_relative),
            squeeze_max_along_reference=finite_or_none(sq.max_along_reference),
        )
        row.update(
            dim_ker_J=cl.dim_ker_J,
            dim_ker_JT=cl.dim_ker_JT,
            dim_ker_G=cl.dim_ker_G,
            dim_ker_GT=cl.dim_ker_GT,
            dim_internal_forces=a.internal.dim,
            dim_coordinated=a.rigid.dim_coordinated,
            defective=cl.defective,
            hyperstatic=cl.hyperstatic,
            H1=a.H1.holds,
            H2=a.H2.holds,
            H2_residual=a.H2.value,
            decoupling_solvable=a.solvable,
            decoupling_by_H2=a.by_H2,
            decoupling_by_Vstar=a.by_Vstar,
            stiffness_repair_change=(
                a.repair.relative_change
                if a.repair is not None and a.repair.K is not None
                else None
            ),
            stiffness_repair_status=a.repair.status if a.repair is not None else None,
        )
        stage = "synthesis"
        t0 = time.perf_counter()
        ctrl = synthesize(lin, a, allow_repair=True, sizes=sizes)
        times["synthesis"] = time.perf_counter() - t0
        row.update(
            route=ctrl.route,
            spectral_abscissa=ctrl.spectral_abscissa(),
            invariance_residual=ctrl.invariance_residual,
        )
        run = None
        if plant is not None:
            stage = "simulation"
            from geograsp.pipeline.run import Run
            from geograsp.pipeline.simulate import simulate_linear, simulate_nonlinear

            t0 = time.perf_counter()
            run_plant = simulate_linear if plant == "linear" else simulate_nonlinear
            sim = run_plant(ctrl, gm, 1.0, 2.0, 1e-3)
            times["simulation"] = time.perf_counter() - t0
            m = sim.metrics
            row.update(
                plant=plant,
                outcome=m.outcome,
                friction_margin_min_relative=finite_or_none(m.friction_margin_min_relative),
                object_translation_max=finite_or_none(m.object_translation_max),
                object_rotation_max=finite_or_none(m.object_rotation_max),
                e_ti_final_norm=m.e_ti_final_norm,
                tracking_error=m.tracking_error,
                settling_time=None if math.isnan(m.settling_time) else m.settling_time,
                e_uc_max=m.e_uc_max,
                e_uc_final=m.e_uc_final,
                tau_peak=m.tau_peak,
            )
            run = Run(gm, a, ctrl, sim, reference=1.0)
        if record_dir is not None:
            stage = "record"
            from geograsp.pipeline.record import write_recording

            t0 = time.perf_counter()
            write_recording(
                Path(record_dir) / f"grasp_{grasp_id:06d}.rrd",
                gm,
                a,
                {"grasp": run} if run is not None else None,
                robot=not spec.shares_robot,
                recording_id=f"grasp-{grasp_id:06d}",
                analysis_name="grasp",
                title=f"grasp {grasp_id} of {spec.path.name if spec.path else 'batch'}",
                parameters=drawn or None,
                scene_data=data,
            )
            times["record"] = time.perf_counter() - t0
    except GeograspError as e:
        row["status"] = "failed"
        row["error"] = f"{stage}: {e}"
    except Exception as e:  # a bug: record it, keep going
        row["status"] = "failed"
        tb = traceback.extract_tb(e.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        row["error"] = f"{stage}: internal error {type(e).__name__}: {str(e)[:160]}{where}"
    for k, v in times.items():
        row[f"t_{k}"] = v
    return row


def run_chunk(
    spec: BatchSpec, ids: list[int], simulate: bool | str, record_dir: str | None
) -> list[dict[str, Any]]:
    """Evaluate a chunk of grasps: their rows, in order (:func:`run_part` encodes them for the
    trip to the parent).

    BLAS runs single-threaded here: on these small matrices OpenBLAS threads cost three times
    the work on one core, and workers already use every core."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return [evaluate(spec, i, simulate, record_dir) for i in ids]


@dataclass(frozen=True)
class Part:
    """A finished chunk as it travels from a worker to the parent: the Arrow IPC bytes of its
    rows, encoded by the worker, so the parent (which shares the cores with the workers) only
    writes bytes to disk."""

    first_id: int
    """The chunk's first grasp id (its part's file name)."""
    n_rows: int
    data: bytes
    """An Arrow IPC file of the chunk's rows."""


def run_part(spec: BatchSpec, ids: list[int], simulate: bool | str, record_dir: str | None) -> Part:
    """:func:`run_chunk`, encoded as a :class:`Part` (the task every execution path runs)."""
    rows = run_chunk(spec, ids, simulate, record_dir)
    table = _table(rows, spec.run_fingerprint(simulate))
    return Part(first_id=int(rows[0]["grasp_id"]), n_rows=len(rows), data=_ipc_bytes(table))


def _warm() -> None:
    """Before forking the workers: import what every grasp needs, so that each worker inherits
    it instead of paying for it (imports are ~0.3 s a process, a tenth of a 400-grasp batch).
    A generator's robot is in the robot cache already: :func:`_check_generator` loaded it."""
    import importlib

    for module in ("clarabel", "scipy.optimize", "geograsp.analysis.synthesis", "pyarrow"):
        importlib.import_module(module)


def _write_robot_asset(spec: BatchSpec, record_dir: Path) -> None:
    """The robot once, for ``rerun --asset robot.rrd grasp_*.rrd`` (a batch whose grasps share
    it: :attr:`BatchSpec.shares_robot`)."""
    from geograsp.model import build_model, parse_scene

    try:
        gm = build_model(parse_scene(spec.base_data, spec.base))
    except GeograspError:
        return
    import rerun as rr

    from geograsp.pipeline.record.robot import _log_robot
    from geograsp.pipeline.record.text import _sigterm_exits

    rec = rr.RecordingStream("geograsp", recording_id="robot-asset")
    with _sigterm_exits():
        try:
            rec.save(str(record_dir / "robot.rrd"))
            _log_robot(
                rec, gm, "grasp", "/world/grasp", np.zeros(1), gm.q0[None, :], joints=False
            )  # each grasp file animates its own joints
        finally:
            rec.disconnect()
