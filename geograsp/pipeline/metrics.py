"""Figures of a simulation run: tracking, object leakage and displacement, and whether the grasp
held (contact states and friction margins along the run)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.model.grasp import GraspModel

Array = np.ndarray


OUTCOMES = ("held", "slipped", "separated", "diverged")
"""``metrics.outcome``: every contact stuck throughout; a contact slipped (first); a contact
separated (first); the plant left the grasp (see :data:`DIVERGED`)."""


@dataclass(frozen=True)
class FirstLoss:
    """Where the grasp first stopped being held: contact index, its link, time [s] and its
    state then (``slipped`` or ``separated``)."""

    contact: int
    link: str
    time: float
    state: str


@dataclass(frozen=True)
class Metrics:
    """Figures of a simulation.

    Attributes:
        e_ti_final_norm: ``‖e_ti(T)‖`` [N]. tracking_error: ``‖y(T) − y_ref‖ / ‖y_ref‖``,
            both measured as the internal forces ``W y`` in the compliance metric ``K⁻¹``
            (:attr:`~geograsp.analysis.controller.Controller.tracked_metric`; no unit).
        settling_time: last time ``‖y − y_ref‖ > 2 % ‖y_ref‖`` [s] (NaN if never settled).
        e_uc_max, e_uc_final: max and final ``‖e_uc‖`` (object leakage, [m, rad]).
        tau_peak: peak ``|τ − τ_o|`` over the inputs and time [N·m, or N where it peaks at a
            prismatic joint]; ``tau_peak_input``: the input where it peaks (None: no inputs).
        diverged_at: the time [s] the nonlinear plant left the grasp (a configuration
            deviation beyond :data:`DIVERGED`, or not finite), where the run was stopped; the
            other figures then describe the run up to that time. None: it did not.
        outcome: one of :data:`OUTCOMES`. first_loss: where it stopped being held (None:
            held). friction_margin_min [N], friction_margin_min_relative: the smallest friction
            margin over contacts and time (``μ f_n (1 − λ)``, and over ``μ f_n``; see
            :mod:`geograsp.model.cones`), with the contact, link and time of the smallest
            relative one (the smallest in newtons may be at another contact);
            friction_margin_final_relative: the smallest over contacts at the end of the run
            (what a squeeze held at rest keeps, which the minimum over time, including the
            start, cannot show). On the linear plant, whose contacts cannot let go, the
            outcome says where its forces leave the cones.
        object_translation_max [m], object_rotation_max [rad]: the object's largest
            displacement from its reference pose (all of it, not only the part along Γ_uc).
        estimation_error_max, estimation_error_final [m]: with an observer, the largest and the
            final error of the estimated object position; estimation_rotation_error_max [rad]
            of its orientation; estimation_joint_error_max [rad or m] of a joint (None: the
            controller measured the whole state).
    """

    e_ti_final_norm: float
    tracking_error: float
    settling_time: float
    e_uc_max: float
    e_uc_final: float
    tau_peak: float
    diverged_at: float | None = None
    outcome: str = "held"
    first_loss: FirstLoss | None = None
    friction_margin_min: float = float("nan")
    friction_margin_min_relative: float = float("nan")
    friction_margin_min_contact: int | None = None
    friction_margin_min_time: float | None = None
    friction_margin_min_link: str | None = None
    friction_margin_final_relative: float = float("nan")
    object_translation_max: float = 0.0
    object_rotation_max: float = 0.0
    tau_peak_input: int | None = None
    estimation_error_max: float | None = None
    estimation_error_final: float | None = None
    estimation_rotation_error_max: float | None = None
    estimation_joint_error_max: float | None = None

    @property
    def held(self) -> bool:
        """The grasp held: no contact slipped or separated and the run did not diverge."""
        return self.outcome == "held"


DIVERGED = np.pi
"""A configuration deviation [rad or m] past which the nonlinear run is no longer a grasp (half
a turn of a joint, or the object metres away) and is stopped as diverged."""


@dataclass(frozen=True)
class _Holding:
    """The contact series of a run (samples × contacts) and the object displacement."""

    state: Array
    margin: Array
    relative: Array
    translation: Array
    rotation: Array


def _holding(gm: GraspModel, ts: Array, state: Array | None, du: Array) -> _Holding:
    """Margins of the force samples ``ts``; ``state`` from the plant, or (linear plant) from
    where the forces leave the cones; ``du`` the object displacement (samples × 2: translation
    [m], rotation [rad])."""
    cones = gm.cones()
    margin, rel = cones.margins(ts)
    if state is None:
        state = np.zeros(margin.shape, dtype=np.int8)
        fn = cones.parts(ts)[0]
        sub = state[:, cones.contact]
        sub[margin[:, cones.contact] < 0] = 1
        sub[fn <= 0] = 2
        state[:, cones.contact] = sub
    return _Holding(state, margin, rel, du[:, 0], du[:, 1])


def _metrics(
    time: Array,
    y: Array,
    y_ref: Array,
    e_ti: Array,
    e_uc: Array,
    dtau: Array,
    diverged_at: float | None = None,
    hold: _Holding | None = None,
    links: tuple[str, ...] = (),
    weight: Array | None = None,
) -> Metrics:
    # ``weight`` L (r × r, LᵀL = WᵀK⁻¹W): errors measured as ‖W (y − y_ref)‖ in the compliance
    # metric, so that the relative error does not depend on the units of force and moment rows
    L = np.eye(y_ref.size) if weight is None else weight
    ref = float(np.linalg.norm(L @ y_ref)) or 1.0
    err = np.linalg.norm((y - y_ref[None, :]) @ L.T, axis=1) / ref
    out = np.nonzero(err > 0.02)[0]
    if out.size == 0:
        settle = 0.0
    elif out[-1] == len(time) - 1:
        settle = float("nan")
    else:
        settle = float(time[out[-1] + 1])
    nuc = np.linalg.norm(e_uc, axis=1)
    extra: dict[str, Any] = {}
    if hold is not None:
        lost = np.argwhere(hold.state != 0)  # (sample, contact), sample-major
        first = None
        if lost.size:
            k, i = (int(v) for v in lost[0])
            name = "slipped" if hold.state[k, i] == 1 else "separated"
            first = FirstLoss(i, links[i], float(time[k]), name)
        outcome = "diverged" if diverged_at is not None else (first.state if first else "held")
        rel = hold.relative
        extra = {"outcome": outcome, "first_loss": first}
        if np.isfinite(rel).any():
            # where the least is first reached (time, then contact order), to the rounding
            # of a relative margin: slipping contacts all sit at 0 ± 1e-16, and the most
            # negative rounding had named one of them at a late time
            least = float(np.nanmin(rel))
            near = np.nan_to_num(rel, nan=np.inf) <= least + 1e-12
            km, im = (int(v) for v in np.unravel_index(int(np.argmax(near)), rel.shape))
            extra.update(
                friction_margin_min=float(np.nanmin(hold.margin)),
                friction_margin_min_relative=least,
                friction_margin_min_contact=im,
                friction_margin_min_time=float(time[km]),
                friction_margin_min_link=links[im] if im < len(links) else None,
                friction_margin_final_relative=float(np.nanmin(rel[-1]))
                if np.isfinite(rel[-1]).any()
                else float("nan"),
            )
        extra.update(
            object_translation_max=float(np.max(hold.translation)),
            object_rotation_max=float(np.max(hold.rotation)),
        )
    return Metrics(
        e_ti_final_norm=float(np.linalg.norm(e_ti[-1])),
        tracking_error=float(err[-1]),
        settling_time=settle,
        e_uc_max=float(nuc.max()),
        e_uc_final=float(nuc[-1]),
        tau_peak=float(np.abs(dtau).max()),
        tau_peak_input=int(np.argmax(np.abs(dtau).max(axis=0))) if dtau.size else None,
        # k dt as the step count says it (3.312, not 3.3120000000000003)
        diverged_at=None if diverged_at is None else round(diverged_at, 9),
        **extra,
    )


def _links(gm: GraspModel) -> tuple[str, ...]:
    return tuple(c.link for c in gm.contacts)


def _object_displacement(xo0: Array, xo: Array, planar: bool) -> Array:
    """Translation [m] and rotation angle [rad] of object poses ``xo`` (samples × 7, or × 4 in
    a plane) from ``xo0``."""
    if planar:
        tr = np.linalg.norm(xo[:, :2] - xo0[:2], axis=1)
        ang = np.arctan2(xo[:, 3], xo[:, 2]) - np.arctan2(xo0[3], xo0[2])
        return np.stack([tr, np.abs((ang + np.pi) % (2 * np.pi) - np.pi)], 1)
    tr = np.linalg.norm(xo[:, :3] - xo0[:3], axis=1)
    dot = np.clip(np.abs(xo[:, 3:] @ xo0[3:]), 0.0, 1.0)
    return np.stack([tr, 2 * np.arccos(dot)], 1)
