"""Time series of a run: configurations sampled for the 3-D view, internal-force and rigid-body
errors, torques and normal forces."""

from __future__ import annotations

from typing import Any

import numpy as np

from geograsp.model import GraspModel
from geograsp.pipeline.record.robot import _normal_rows
from geograsp.pipeline.record.text import RUN_COLORS
from geograsp.pipeline.run import Run

Array = np.ndarray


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
