r"""Simulation of a controller on the linear model (eq. 1) or on the nonlinear plant.

* Linear plant: the augmented closed loop ``[x; z]' = A_aug [x; z] + B_ref y_ref + B_w w`` is
  discretized exactly (zero-order hold, one block matrix exponential) and stepped.
* Nonlinear plant (:mod:`geograsp.model.plant`): the controller acts on the measured state
  deviation ``δx = [x ⊖ x_o, v]`` and contact forces, ``ż = y_ref − Y_W P_NG (t − t_o)``
  (``Y_W``: ``Controller.tracked``); torques ``τ = τ_o + F δx + K_z z``. Integration is
  linearly implicit Euler with the closed loop's exact Jacobian at the equilibrium (the
  geometric-stiffness linearization) frozen: ``Δ = dt (I − dt J)⁻¹ f``, stable on stiff contacts
  at 1 kHz, one dynamics evaluation per step.

Time series are sampled at every step: e_ti (t rows, [N]), its tracked coordinates ``y``,
e_uc (object rigid-body displacement, d), τ (joint torques, [N·m]), q (robot configuration),
u (object pose: position and quaternion [x y z w], or planar [x y cos sin]) and the contact
forces ``t`` [N].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from geograsp.analysis.observer import observer_loop
from geograsp.analysis.synthesis import Controller, augmented_loop
from geograsp.model.grasp import GraspModel
from geograsp.pipeline.estimation import Estimation, object_position_error, with_estimation
from geograsp.pipeline.metrics import (
    DIVERGED,
    OUTCOMES,
    FirstLoss,
    Metrics,
    _holding,
    _links,
    _metrics,
    _object_displacement,
)
from geograsp.pipeline.sim_inputs import check_run, checked_wrench, inward_rows, reference
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Simulation:
    """Time series and metrics of one run (arrays: one row per sample)."""

    plant: str
    controller: str
    time: Array
    y_ref: Array
    e_ti: Array = field(repr=False)
    y: Array = field(repr=False)
    e_uc: Array = field(repr=False)
    tau: Array = field(repr=False)
    q: Array = field(repr=False)
    u: Array = field(repr=False)
    contact_forces: Array = field(repr=False)
    metrics: Metrics
    contact_state: Array = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    """Per sample and contact: 0 stick, 1 slip, 2 separated."""
    friction_margin: Array = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    """Per sample and contact [N] (NaN for contacts without a normal)."""
    friction_margin_relative: Array = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    """Per sample and contact, the margin over μ f_n."""
    estimate: Array = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    """Per sample, the observer's estimate ``x̂`` of eq. (1)'s state (empty without one)."""
    estimation_error: Array = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    """Per sample, ``x − x̂`` (empty without an observer)."""
    object_displacement: Array = field(repr=False, default_factory=lambda: np.zeros((0, 2)))
    """Per sample, the object's whole displacement from its reference pose: translation [m]
    and rotation angle [rad] (the series of ``metrics.object_translation_max`` and
    ``object_rotation_max``)."""

    @property
    def e_ti_norm(self) -> Array:
        """``‖e_ti(t)‖`` [N]."""
        return np.asarray(np.linalg.norm(self.e_ti, axis=1))

    @property
    def e_uc_norm(self) -> Array:
        """``‖e_uc(t)‖``."""
        return np.asarray(np.linalg.norm(self.e_uc, axis=1))


@single_threaded
def simulate_linear(
    ctrl: Controller,
    gm: GraspModel,
    value: float | Array = 1.0,
    duration: float = 10.0,
    dt: float = 1e-3,
    wrench: Array | None = None,
    estimation: Estimation | None = None,
) -> Simulation:
    """Step of internal-force reference ``value`` [N] (and an optional constant object wrench
    ``wrench`` [N, N·m], object axes) on the linear model, exact ZOH at ``dt`` [s]; with
    ``estimation`` the controller acts on an observer's estimate (:mod:`..observer`), the loop
    ``[x; z; x̂]`` discretized the same way (the noise held over each step)."""
    check_run(ctrl, gm, duration, dt)
    lin = ctrl.linear
    y_ref = reference(ctrl, gm, value)
    n, r = lin.n, y_ref.size
    w = checked_wrench(wrench, lin.d)
    if estimation is None:
        A, Bref = ctrl.augmented()
        Bw = np.vstack([lin.B_w, np.zeros((r, lin.d))])
        Bv = np.zeros((A.shape[0], 0))
    else:
        loop = observer_loop(ctrl, estimation.observer)
        A, Bref, Bw, Bv = loop.A, loop.B_ref, loop.B_w, loop.B_v
    u_in = Bref @ y_ref + Bw @ w
    N, p = A.shape[0], Bv.shape[1]
    blk = np.zeros((N + 1 + p, N + 1 + p))
    blk[:N, :N] = A * dt
    blk[:N, N] = u_in * dt
    blk[:N, N + 1 :] = Bv * dt
    E = sla.expm(blk)
    Phi, gam, Gv = E[:N, :N], E[:N, N], E[:N, N + 1 :]
    steps = round(duration / dt)
    X = np.empty((steps + 1, N))
    xa = np.zeros(N)
    if estimation is not None:
        xa[n + r :] = -estimation.initial_error  # x(0) = 0, x̂(0) = −ε(0)
    X[0] = xa
    V = estimation.draws(steps) if estimation is not None else None
    for k in range(steps):
        xa = Phi @ xa + gam
        if V is not None:
            xa += Gv @ V[k]
        X[k + 1] = xa
    # as on the nonlinear plant: a configuration deviation beyond DIVERGED (or not finite) ends
    # the run there (a stable loop never gets there; an unstable baseline does)
    far = np.nonzero(~(np.abs(X[:, : lin.nv + lin.d]).max(axis=1) <= DIVERGED))[0]
    diverged_at = None
    if far.size:
        diverged_at, steps = far[0] * dt, far[0] - 1
        X = X[: steps + 1]
    x, z = X[:, :n], X[:, n : n + r]
    xh = X[:, n + r :] if estimation is not None else x
    from geograsp.analysis.structure import (
        grasp_rigid_body,
        internal_force_projector,
        object_motion_output,
    )

    rb = grasp_rigid_body(lin)
    E_uc = object_motion_output(lin, rb)
    P = internal_force_projector(lin.G, lin.K)
    t_rows = x @ lin.C_t.T
    e_ti = t_rows @ P.T
    y, Lw = x @ ctrl.T.T, ctrl.tracked_metric
    dtau = xh @ ctrl.F.T + z @ ctrl.K_z.T
    sl = lin.slices()
    time = np.arange(steps + 1) * dt
    du = x[:, sl["du"]]
    lin_part, ang_part = (du[:, :2], du[:, 2:]) if lin.d == 3 else (du[:, :3], du[:, 3:])
    disp = np.stack([np.linalg.norm(lin_part, axis=1), np.linalg.norm(ang_part, axis=1)], 1)
    ts_all = gm.t_o[None, :] + t_rows
    hold = _holding(gm, ts_all, None, disp)
    metrics = _metrics(time, y, y_ref, e_ti, x @ E_uc.T, dtau, diverged_at, hold, _links(gm), Lw)
    est, err = (xh, x - xh) if estimation is not None else (np.zeros((0, 0)),) * 2
    return Simulation(
        plant="linear",
        controller=ctrl.kind,
        time=time,
        y_ref=y_ref,
        e_ti=e_ti,
        y=y,
        e_uc=x @ E_uc.T,
        tau=gm.input_preload()[None, :] + dtau,
        q=x[:, sl["dq"]],
        u=x[:, sl["du"]],
        contact_forces=ts_all,
        metrics=with_estimation(metrics, err, lin),
        contact_state=hold.state,
        friction_margin=hold.margin,
        friction_margin_relative=hold.relative,
        estimate=est,
        estimation_error=err,
        object_displacement=disp,
    )


@single_threaded
def simulate_nonlinear(
    ctrl: Controller,
    gm: GraspModel,
    value: float | Array = 1.0,
    duration: float = 10.0,
    dt: float = 1e-3,
    wrench: Array | None = None,
    plant: Any = None,
    progress: bool = False,
    estimation: Estimation | None = None,
) -> Simulation:
    """The same controller on the nonlinear plant (see the module docstring); ``wrench``: a
    constant disturbance on the object from t = 0 (object axes, on top of the scene's).
    ``estimation``: the controller acts on an observer's estimate, the observer fed with the
    plant's measured joints, contact forces and object pose (as its sensor set has them), in the
    same linearly implicit step.

    A squeeze too large for the design at the equilibrium can drive the plant out of the grasp:
    once a configuration deviation passes :data:`DIVERGED` (or stops being finite) the run ends
    there, and ``metrics.diverged_at`` says when.

    The plant's contact arithmetic is compiled (numba): the first run after an install compiles
    it (8–11 s on a 2-core machine, cached on disk), and each later process loads it in about
    0.9 s."""
    from geograsp.analysis.structure import (
        grasp_rigid_body,
        internal_force_projector,
        object_motion_output,
    )
    from geograsp.model.plant import build_plant

    check_run(ctrl, gm, duration, dt)
    w = checked_wrench(wrench, gm.d)
    pl = plant if plant is not None else build_plant(gm)
    lin = ctrl.linear
    y_ref = reference(ctrl, gm, value)
    nv, r = pl.nv, y_ref.size
    # exact closed-loop Jacobian at the equilibrium: eq. (1) with geometric stiffness
    K_geo = pl.geometric_stiffness()

    lin_g = lin.with_geometric(K_geo)
    obs = estimation.observer if estimation is not None else None
    if obs is None:
        Jcl, _ = augmented_loop(lin_g.A, lin_g.B_tau, ctrl.F, ctrl.K_z, ctrl.T)
    else:
        Jcl = observer_loop(ctrl, obs, lin_g.A).A
    step_inv = dt * np.linalg.inv(np.eye(Jcl.shape[0]) - dt * Jcl)  # dt (I − dt J)⁻¹
    P = internal_force_projector(lin.G, lin.K)
    WtP = ctrl.tracked @ P
    rb = grasp_rigid_body(lin)
    E_uc = object_motion_output(lin, rb)
    steps = round(duration / dt)
    nq_r = gm.robot._model.nq
    xs = np.empty((steps + 1, pl.x0.size))
    dxs = np.empty((steps + 1, 2 * nv))
    zs = np.empty((steps + 1, r))
    ts = np.empty((steps + 1, gm.t))
    states = np.zeros((steps + 1, len(gm.contacts)), dtype=np.int8)
    slip: Array | None = None
    x, v, z = pl.x0.copy(), np.zeros(nv), np.zeros(r)
    diverged_at = None
    ticks: Any = range(steps + 1)
    if progress:
        from tqdm import tqdm

        # shown only once the run has taken a second (tqdm's delay), on stderr
        ticks = tqdm(ticks, desc="nonlinear plant", unit="step", delay=1.0, leave=False)
    FK = np.hstack([ctrl.F, ctrl.K_z])  # τ = τ_o + [F K_z] [dx; z]
    u_o = gm.input_preload()
    n = 2 * nv
    xz = np.zeros(n + r)  # [dx; z], or [x̂; z] with an observer
    z_ref = y_ref + WtP @ gm.t_o  # ż = y_ref − Y_W P (t − t_o) = z_ref − Y_W P t
    f = np.zeros(Jcl.shape[0])
    if estimation is not None:
        assert obs is not None
        xh = -estimation.initial_error.astype(float)  # x(0) on the equilibrium
        xhs = np.empty((steps + 1, n))
        V = estimation.draws(steps)
        Ao = lin.A + lin.B_tau @ ctrl.F - obs.L @ obs.sensors.C  # x̂' = Ao x̂ + B K_z z + L y
        BKz, Lo, Co = lin.B_tau @ ctrl.K_z, obs.L, obs.sensors.C
        fr = obs.sensors.force_rows
        by_forces = obs.sensors.measures_forces
    for k in ticks:
        dx = xz[:n] if estimation is None else np.empty(n)
        dx[:nv] = pl.difference(pl.x0, x)
        dx[nv:] = v
        if estimation is not None:
            xz[:n] = xh
        xz[n:] = z
        if not np.abs(dx[:nv]).max() <= DIVERGED or not np.isfinite(v).all():
            diverged_at, steps = k * dt, k - 1  # keep the samples up to the last good one
            break
        acc, cf = pl.step(x, v, u_o + FK @ xz, w, slip, dt)
        t = cf.t
        if cf.slip is not None:
            slip = cf.slip  # the return mapping moved the anchors of slipping contacts
        xs[k], dxs[k], zs[k], ts[k], states[k] = x, dx, z, t, cf.state
        if estimation is not None:
            xhs[k] = xh
        if k == steps:
            break
        f[:nv] = v
        f[nv:n] = acc
        f[n : n + r] = z_ref - WtP @ t
        if estimation is not None:
            y = Co @ dx  # the sensors: joints and object pose from the plant's state,
            if by_forces:
                y[fr] = t - gm.t_o  # contact forces from its contact law
            if V is not None:
                y += V[k]
            if by_forces:
                f[n : n + r] = y_ref - WtP @ y[fr]
            else:
                f[n : n + r] = y_ref - ctrl.T @ xh
            f[n + r :] = Ao @ xh + BKz @ z + Lo @ y
        d = step_inv @ f
        x = pl.integrate(x, d[:nv])
        v = v + d[nv:n]
        z = z + d[n : n + r]
        if estimation is not None:
            xh = xh + d[n + r :]
    xs, dxs, zs, ts = xs[: steps + 1], dxs[: steps + 1], zs[: steps + 1], ts[: steps + 1]
    states = states[: steps + 1]
    time = np.arange(steps + 1) * dt
    disp = _object_displacement(pl.x0[nq_r:], xs[:, nq_r:], gm.d == 3)
    hold = _holding(gm, ts, states, disp)
    e_ti = (ts - gm.t_o[None, :]) @ P.T
    y, Lw = e_ti @ ctrl.tracked.T, ctrl.tracked_metric
    xhat = xhs[: steps + 1] if estimation is not None else dxs
    dtau = xhat @ ctrl.F.T + zs @ ctrl.K_z.T
    e_uc = dxs @ E_uc.T
    metrics = _metrics(time, y, y_ref, e_ti, e_uc, dtau, diverged_at, hold, _links(gm), Lw)
    est, err = (xhat, dxs - xhat) if estimation is not None else (np.zeros((0, 0)),) * 2
    return Simulation(
        plant="nonlinear",
        controller=ctrl.kind,
        time=time,
        y_ref=y_ref,
        e_ti=e_ti,
        y=y,
        e_uc=e_uc,
        tau=gm.input_preload()[None, :] + dtau,
        q=xs[:, :nq_r],
        u=xs[:, nq_r:],
        contact_forces=ts,
        metrics=with_estimation(metrics, err, lin),
        contact_state=hold.state,
        friction_margin=hold.margin,
        friction_margin_relative=hold.relative,
        estimate=est,
        estimation_error=err,
        object_displacement=disp,
    )


__all__ = [
    "DIVERGED",
    "OUTCOMES",
    "Estimation",
    "FirstLoss",
    "Metrics",
    "Simulation",
    "inward_rows",
    "object_position_error",
    "reference",
    "simulate_linear",
    "simulate_nonlinear",
]
