"""Contacts in a recording, moving with their links: points, contact frames, force arrows (and
their internal-force part) and the reachable internal-force directions, logged at every
animation step.

The positions are the contact points carried by their link's placement along the run (the
robot's forward kinematics at the recorded configurations: drawing, not physics); the force
rows turn with the link as on the nonlinear plant (:mod:`geograsp.model.plant`), except for
``axes: world`` contacts, whose rows stay in world axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.analysis.analyze import GraspAnalysis
from geograsp.model import GraspModel
from geograsp.pipeline.record.text import OTHER_COLOR, RUN_COLORS, ascii_text

Array = np.ndarray

FORCE_SCALE_RANGE = 10.0
"""A run's arrow scale stays within this factor of the file's reference scale (from the
preload and the squeeze), so a run whose forces blew up neither hides the others' arrows nor
draws its own a hundred scenes long."""


@dataclass(frozen=True)
class ContactPoses:
    """Contacts along a run's animation steps (T samples, nc contacts).

    Attributes:
        points: world positions (T × nc × 3) [m]. rotations: the contact frames in world
            (T × nc × 3 × 3, columns x, y, z = normal). turn: per sample and contact, the
            rotation taking reference world axes to the current ones (T × nc × 3 × 3; the
            identity for ``axes: world`` contacts).
    """

    points: Array
    rotations: Array
    turn: Array


def contact_poses(gm: GraspModel, q: Array) -> ContactPoses:
    """The contacts at the robot configurations ``q`` (T × nq), each fixed in its link."""
    import pinocchio as pin

    model = gm.robot._model
    data = model.createData()
    joints = sorted({c.joint for c in gm.contacts})
    col = np.array([joints.index(c.joint) for c in gm.contacts], dtype=int)
    H = np.empty((len(q) + 1, len(joints), 4, 4))  # row 0: q0; one placement a joint a step
    for k, qk in enumerate([gm.q0, *q]):
        pin.forwardKinematics(model, data, qk)
        for a, j in enumerate(joints):
            H[k, a] = data.oMi[j].homogeneous
    Hc = H[:, col]  # (T + 1, nc, 4, 4)
    R, o = Hc[1:, :, :3, :3], Hc[1:, :, :3, 3]
    local = np.array([c.point_in_joint for c in gm.contacts])
    pts = (R @ local[None, :, :, None])[..., 0] + o
    turn = R @ np.swapaxes(Hc[0, :, :3, :3], -1, -2)[None]  # R(q) R(q0)ᵀ
    world = np.array([not c.normal_defined for c in gm.contacts])
    turn[:, world] = np.eye(3)
    rot = turn @ np.array([c.rotation for c in gm.contacts])[None]
    return ContactPoses(pts, rot, turn)


def world_forces(gm: GraspModel, t_rows: Array) -> Array:
    """(T, nc, 3) force vectors ``D_iᵀ t_i`` (linear part, reference world axes) of (T, t)
    rows."""
    out = np.zeros((t_rows.shape[0], len(gm.contacts), 3))
    k = 0
    for i, c in enumerate(gm.contacts):
        out[:, i] = t_rows[:, k : k + c.rows] @ c.directions[:, :3]
        k += c.rows
    return out


LABEL_LINKS = 6
"""Contact labels name their link up to this many contacts, beyond which they are ``c<i>``."""


def reference_force(gm: GraspModel, squeezes: list[float]) -> float:
    """The file's reference force [N]: the largest preload row or squeeze asked for, 1 N (the
    default squeeze) when there are none (a zero preload had set 1e-6 N: 5e6 m a newton)."""
    f = [float(np.max(np.abs(gm.t_o), initial=0.0))] + [abs(s) for s in squeezes]
    top = max(f)
    return top if top > 0 and np.isfinite(top) else 1.0


def force_scale(f_ref: float, t_rows: Array, size: float) -> float:
    """Arrow length per newton [m/N] of one run: its 99th-percentile force row drawn a quarter
    of the scene ``size`` [m] long, within :data:`FORCE_SCALE_RANGE` of the reference scale
    (a quarter of the scene for ``f_ref`` [N])."""
    finite = np.abs(t_rows[np.isfinite(t_rows)])
    f = float(np.percentile(finite, 99)) if finite.size else f_ref
    f = min(max(f, f_ref / FORCE_SCALE_RANGE), f_ref * FORCE_SCALE_RANGE)
    return 0.25 * size / f


def _columns(
    rec: Any, path: str, time: Array, archetype: Any, lengths: list[int], **f: Any
) -> None:
    import rerun as rr

    cols = archetype.columns(**f).partition(lengths)
    rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=time)], columns=cols)


def log_contacts(
    rec: Any,
    gm: GraspModel,
    analysis: GraspAnalysis,
    base: str,
    run_name: str,
    time: Array,
    q: Array,
    t_rows: Array,
    scale: float,
    size: float,
) -> None:
    """``{base}/contacts/points|frames|force|internal`` and ``{base}/internal_forces/dir_<k>``
    at the animation samples ``time`` [s] (configurations ``q``, contact force rows
    ``t_rows`` [N] at the same samples), arrows ``scale`` [m/N] long."""
    import rerun as rr

    poses = contact_poses(gm, q)
    nc, T = len(gm.contacts), len(time)
    flat = poses.points.reshape(-1, 3)
    every = [nc] * T
    rec.log(
        f"{base}/contacts/points",
        rr.Points3D.from_fields(
            radii=size * 0.02,
            # the link's name only up to LABEL_LINKS contacts: twelve long labels on a hand
            # covered each other (the run tab's plot lines name every contact's link)
            labels=[
                ascii_text(f"c{i} {c.link}" if nc <= LABEL_LINKS else f"c{i}")
                for i, c in enumerate(gm.contacts)
            ],
            colors=[RUN_COLORS.get(run_name, OTHER_COLOR)],
        ),
        static=True,
    )
    _columns(rec, f"{base}/contacts/points", time, rr.Points3D, every, positions=flat)
    axes = np.swapaxes(poses.rotations, -1, -2).reshape(-1, 3) * size * 0.08  # rows: x, y, z
    rec.log(
        f"{base}/contacts/frames",
        rr.Arrows3D.from_fields(colors=[[255, 0, 0], [0, 200, 0], [0, 0, 255]] * nc),
        static=True,
    )
    _columns(
        rec,
        f"{base}/contacts/frames",
        time,
        rr.Arrows3D,
        [3 * nc] * T,
        origins=np.repeat(flat, 3, axis=0),
        vectors=axes,
    )
    P = analysis.internal.P_NG
    turned = [
        ("contacts/force", world_forces(gm, t_rows), scale, [40, 120, 255]),
        ("contacts/internal", world_forces(gm, t_rows @ P.T), scale, [220, 0, 220]),
    ]
    W = analysis.internal.basis
    for k in range(min(3, W.shape[1])):
        d = np.repeat(world_forces(gm, W[:, k][None, :]), T, axis=0)
        turned.append((f"internal_forces/dir_{k}", d, size * 0.3, [0, 200, 220]))
    # forces on the object end at its contact point (tail outside): drawn from the point they
    # ran into the object, hidden by its shape
    for ent, vec, s, col in turned:
        v = ((poses.turn @ vec[..., None])[..., 0] * s).reshape(-1, 3)
        rec.log(f"{base}/{ent}", rr.Arrows3D.from_fields(colors=[col]), static=True)
        _columns(rec, f"{base}/{ent}", time, rr.Arrows3D, every, origins=flat - v, vectors=v)
