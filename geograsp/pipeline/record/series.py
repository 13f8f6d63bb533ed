"""Time series of a run: configurations sampled for the 3-D view, internal-force and rigid-body
errors, torques and normal forces."""

from __future__ import annotations

from typing import Any

import numpy as np

from geograsp.model import GraspModel
from geograsp.pipeline.record.robot import _normal_rows
from geograsp.pipeline.record.text import OTHER_COLOR, RUN_COLORS, ascii_text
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


def contact_names(gm: GraspModel) -> list[str]:
    """``c<i> <link>`` of every contact (ASCII)."""
    return [ascii_text(f"c{i} {c.link}") for i, c in enumerate(gm.contacts)]


def joint_names(gm: GraspModel) -> list[str]:
    """One name a column of τ: the joint's (``name[k]`` for joints with several), or with an
    actuation (coupled or passive joints) the actuator's (a leader joint, ``synergy<k>``)."""
    if gm.actuation is not None:
        return [ascii_text(n) for n in gm.actuation.names[: gm.actuation.actuators]]
    m = gm.robot._model
    out: list[str] = []
    for j in range(1, m.njoints):
        nv = m.joints[j].nv
        out += [m.names[j]] if nv == 1 else [f"{m.names[j]}[{k}]" for k in range(nv)]
    return [ascii_text(n) for n in out]


def run_series(gm: GraspModel, run: Run) -> dict[str, tuple[Array, list[str]]]:
    """A run's per-run series: key -> (T × k values, column names). Normal forces [N] and
    friction margins [N] for contacts with a normal, joint torques [N·m], contact states
    (0 stick, 1 slip, 2 separated), object translation [m] and rotation [rad], and with an
    observer the object's position deviation [m], true and estimated."""
    s = run.simulation
    names = contact_names(gm)
    normal = [i for i, c in enumerate(gm.contacts) if c.normal_defined]
    out: dict[str, tuple[Array, list[str]]] = {
        "normal_forces": (s.contact_forces[:, _normal_rows(gm)], [names[i] for i in normal]),
        "tau": (s.tau, joint_names(gm)),
    }
    if s.friction_margin.shape[1:] == (len(names),):
        out["friction_margin"] = (s.friction_margin[:, normal], [names[i] for i in normal])
    if s.contact_state.shape[1:] == (len(names),) and normal:  # bonded springs: no states
        out["contact_state"] = (s.contact_state.astype(float), names)
    out["e_ti"] = (s.y, [f"y{k}" for k in range(s.y.shape[1])])
    if s.estimate.size:  # an observer: the object's position, as it was and as it was estimated
        nv = s.estimate.shape[1] // 2 - gm.d
        k = 2 if gm.d == 3 else 3
        est = s.estimate[:, nv : nv + k]
        true = est + s.estimation_error[:, nv : nv + k]
        axes = "xyz"[:k]
        out["object_estimate"] = (
            np.hstack([true, est]),
            [f"true {a}" for a in axes] + [f"estimated {a}" for a in axes],
        )
    return {k: v for k, v in out.items() if v[0].ndim == 2 and v[0].shape[1]}


PALETTE = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
    (174, 199, 232),
    (255, 187, 120),
)
"""Line colours of the per-run plots (matplotlib's tab10 and two of tab20's light ones)."""


def line_color(name: str, column: int) -> tuple[int, int, int]:
    """The colour of a per-run plot's line: a contact's (``c<i> …``) by its index, so that a
    contact has one colour in every plot (the viewer's own choice had given one contact
    three), else the column's."""
    import re

    m = re.match(r"c(\d+) ", name)
    return PALETTE[(int(m.group(1)) if m else column) % len(PALETTE)]


SHARED = {
    "e_ti_norm": "e_ti_norm",
    "e_uc_norm": "e_uc_norm",
    "object_translation": "object translation [m]",
    "object_rotation": "object rotation [rad]",
}
"""The series with one column a run (``/series/<key>``)."""


def _shared_values(s: Any, key: str) -> Array:
    if key in ("e_ti_norm", "e_uc_norm"):
        return np.asarray(getattr(s, key))
    d = s.object_displacement
    col = 0 if key == "object_translation" else 1
    return d[:, col] if d.shape[0] == len(s.time) else np.zeros(len(s.time))


def _log_losses(rec: Any, runs: dict[str, Run]) -> None:
    """A marker on the ‖e_uc‖ and ‖e_ti‖ plots where each run first stopped being held
    (``/series/<key>/first_loss_<run>``, one point at the first slip or separation, named
    after its contact and state)."""
    import rerun as rr

    for n, r in runs.items():
        s, m = r.simulation, r.simulation.metrics
        loss = m.first_loss
        if loss is None or m.outcome == "held":
            continue
        k = int(np.searchsorted(s.time, loss.time))
        k = min(k, len(s.time) - 1)
        name = ascii_text(f"{n}: c{loss.contact} {loss.link} {loss.state}")
        for key in ("e_uc_norm", "e_ti_norm"):
            path = f"/series/{key}/first_loss_{n}"
            rec.log(
                path,
                rr.SeriesPoints(
                    names=name,
                    colors=RUN_COLORS.get(n, OTHER_COLOR),
                    markers="cross",
                    marker_sizes=6.0,
                ),
                static=True,
            )
            value = float(np.asarray(getattr(s, key))[k])
            rec.set_time("sim_time", duration=float(s.time[k]))
            rec.log(path, rr.Scalars(value if np.isfinite(value) else 0.0))
    rec.reset_time()


def _log_series(
    rec: Any,
    gm: GraspModel,
    runs: dict[str, Run],
    series: dict[str, dict[str, tuple[Array, list[str]]]] | None = None,
) -> None:
    """``/series/<key>`` (one named column a run, see :data:`SHARED`) and
    ``/series/<run>/<key>`` (see :func:`run_series`; ``series``: each run's, when the caller
    has them), timeline ``sim_time``."""
    import rerun as rr

    if not runs:
        return
    names = list(runs)
    sims = [runs[n].simulation for n in names]
    time = sims[0].time
    same = all(s.time.shape == time.shape and np.allclose(s.time, time) for s in sims)
    tl = [rr.TimeColumn("sim_time", duration=time)]
    colors = [RUN_COLORS.get(n, OTHER_COLOR) for n in names]
    for key in SHARED:
        if same:
            rec.log(f"/series/{key}", rr.SeriesLines(names=names, colors=colors), static=True)
            vals = np.column_stack([_shared_values(s, key) for s in sims])
            rec.send_columns(f"/series/{key}", indexes=tl, columns=rr.Scalars.columns(scalars=vals))
        else:
            for n, s, col in zip(names, sims, colors, strict=True):
                rec.log(f"/series/{key}/{n}", rr.SeriesLines(names=n, colors=col), static=True)
                rec.send_columns(
                    f"/series/{key}/{n}",
                    indexes=[rr.TimeColumn("sim_time", duration=s.time)],
                    columns=rr.Scalars.columns(scalars=_shared_values(s, key)),
                )
    _log_losses(rec, runs)
    for n, s in zip(names, sims, strict=True):
        t_n = [rr.TimeColumn("sim_time", duration=s.time)]
        own = series[n] if series is not None else run_series(gm, runs[n])
        for key, (vals, cols) in own.items():
            rec.log(
                f"/series/{n}/{key}",
                rr.SeriesLines(names=cols, colors=[line_color(c, k) for k, c in enumerate(cols)]),
                static=True,
            )
            rec.send_columns(
                f"/series/{n}/{key}", indexes=t_n, columns=rr.Scalars.columns(scalars=vals)
            )
