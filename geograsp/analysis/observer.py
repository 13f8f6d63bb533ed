r"""A state observer for the controllers when the robot does not measure the whole state (the
paper's Remark 3): a steady-state Kalman–Bucy filter, or a Luenberger observer with the
eigenvalues a user gives, and the closed loop it makes with a controller.

Observer :math:`\dot{\hat x} = A\hat x + B_\tau\tau' + L(y - C\hat x)`, controller
:math:`\tau' = F\hat x + K_z z` acting on the estimate. The integrators of the tracked internal
forces use the measured contact forces when the sensor set has them
(:math:`\dot z = y_{ref} - Y_W P_{NG}\,y_t`, as the full-state controller on the nonlinear
plant), else the estimate (:math:`\dot z = y_{ref} - T\hat x`). With the estimation error
:math:`\varepsilon = x - \hat x` the loop is block-triangular,

.. math::
    \dot x = (A + B_\tau F)x + B_\tau K_z z - B_\tau F\varepsilon,\qquad
    \dot\varepsilon = (A - LC)\varepsilon,

so its spectrum is the controller's and the observer's (separation principle), and with
:math:`\varepsilon(0) = 0` and no noise the run is the full-state run. An error
:math:`\varepsilon \ne 0` enters through :math:`B_\tau F`, not only through the decoupling
inputs :math:`B_\tau U`: this is how estimation leaks into the object's motion ``e_uc``.

Kalman design: measurement noise of standard deviation ``σ`` per channel and process noise of
unmodelled joint and object accelerations (:class:`~geograsp.analysis.sensors.NoiseLevels`),
both white and sampled at the control period (densities ``σ² dt``; ``dt`` cancels in the gain),
solved in the model's unit-free design coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp import subspace as ss
from geograsp.analysis.controller import Controller, check_stable_poles
from geograsp.analysis.forces import internal_force_projector
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.sensors import Detectability, Sensors, detectability, sensor_model
from geograsp.errors import InputError, SolverError, expect
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Observer:
    """An observer of a grasp from a sensor set.

    Attributes:
        sensors: the sensor set (output matrix, noise). kind: ``kalman`` or ``luenberger``.
        L: n × p gain (model units). eigenvalues: ``eig(A − L C)`` [1/s] (sorted).
        detectability: the unobservable subspace and the verdict.
        closed_loop: with a controller (:func:`with_controller`), the spectrum of the whole
            loop ``[x; z; x̂]`` (the controller's and the observer's), else empty.
    """

    sensors: Sensors
    kind: str
    L: Array
    eigenvalues: Array
    detectability: Detectability
    closed_loop: Array

    def spectrum_residual(self, lin: LinearModel) -> float:
        """How far ``eig(A − L C)`` is from :attr:`eigenvalues` (relative to ``‖A‖₂``)."""
        return ss.Estimator(self.L, self.eigenvalues, self.kind).spectrum_residual(
            lin.A, self.sensors.C
        )

    def to_json(self) -> dict[str, Any]:
        """The ``observer`` document of ``simulate --json``."""

        def pairs(ev: Array) -> list[list[float]]:
            return [[float(z.real), float(z.imag)] for z in ev]

        return {
            "sensors": self.sensors.name,
            "kind": self.kind,
            "detectable": self.detectability.detectable,
            "unobservable_dim": self.detectability.unobservable_dim,
            "eigenvalues": pairs(self.eigenvalues),
            "outputs": self.sensors.outputs,
            "closed_loop_eigenvalues": pairs(self.closed_loop),
            "noise": self.sensors.noise.to_json(),
        }


@single_threaded
def design_observer(
    lin: LinearModel,
    sensors: Sensors | str,
    poles: Array | None = None,
    det: Detectability | None = None,
) -> Observer:
    """The Kalman filter of ``lin`` from ``sensors`` (or, with ``poles``, the Luenberger
    observer with ``eig(A − L C) = poles``, n of them). ``sensors``: a sensor model
    (:func:`~geograsp.analysis.sensors.sensor_model`) or the name of a set, modelled on
    ``lin`` with the default noise; ``full`` is refused (a full-state controller needs none).

    Raises:
        SolverError: the grasp is not detectable from the sensors (the line names the
            unobservable eigenvalues and the object directions they move).
    """
    expect(lin, LinearModel, "lin", "a LinearModel (gm.linearize())")
    if isinstance(sensors, str):
        sensors = sensor_model(lin, sensors)
    expect(sensors, Sensors, "sensors", "a Sensors (sensor_model) or a sensor set's name")
    if sensors.name == "full":
        raise InputError(
            "sensors", "full", "a set other than full (a full-state controller needs no "
            "observer): joints, joints+forces or joints+object_pose",
        )  # fmt: skip
    dt = det if det is not None else detectability(lin, sensors)
    if not dt.detectable:
        obj = (
            f", moving the object along {dt.object_directions.shape[1]} direction(s)"
            if dt.object_directions.shape[1]
            else ""
        )
        raise SolverError(
            f"sensors {sensors.name}: the grasp is not detectable: {dt.unobservable_dim} "
            f"unobservable modes with eigenvalues {ss.format_eigs(dt.eigenvalues)} (not all "
            f"stable){obj}; measure more (joints+forces or joints+object_pose)"
        )
    dc = lin.design
    D, sig = dc.D, sensors.sigma
    Ch = (sensors.C / sig[:, None]) * D[None, :]
    if poles is None:
        nz = sensors.noise
        k = 2 if lin.d == 3 else 3
        acc = np.r_[
            np.full(lin.nv, nz.joint_acceleration),
            np.full(k, nz.object_acceleration),
            np.full(lin.d - k, nz.object_angular_acceleration),
        ]
        m = lin.nv + lin.d
        qd = np.r_[np.zeros(m), acc / D[m:]]  # accelerations enter the velocity rows
        est = ss.kalman(dc.A, Ch, qd**2, np.ones(Ch.shape[0]))  # diagonal densities
    else:
        check_stable_poles(
            np.asarray(poles, dtype=complex).ravel(), "observer poles", "a converging estimate"
        )
        est = ss.observer_place(dc.A, Ch, poles)
    L = (est.L * D[:, None]) / sig[None, :]
    return Observer(sensors, est.kind, L, est.eigenvalues, dt, np.zeros(0, complex))


@dataclass(frozen=True)
class ObserverLoop:
    """The closed loop of a controller on an observer, state ``[x; z; x̂]`` (n + r + n).

    Attributes:
        A: the loop matrix. B_ref: (n + r + n) × r, the reference. B_w: × d, an object wrench
            on the plant. B_v: × p, the sensor noise ``v`` (``y = C x + v``).
    """

    A: Array
    B_ref: Array
    B_w: Array
    B_v: Array


def observer_loop(ctrl: Controller, obs: Observer, A_plant: Array | None = None) -> ObserverLoop:
    """The loop of the module docstring; ``A_plant``: the plant's own ``A`` (e.g. with the
    geometric-stiffness terms), default the model's."""
    lin = ctrl.linear
    n, r, d = lin.n, ctrl.T.shape[0], lin.d
    A, B = lin.A, lin.B_tau
    C, L = obs.sensors.C, obs.L
    N = 2 * n + r
    M = np.zeros((N, N))
    M[:n, :n] = lin.A if A_plant is None else A_plant
    M[:n, n : n + r] = B @ ctrl.K_z
    M[:n, n + r :] = B @ ctrl.F
    Bv = np.zeros((N, C.shape[0]))
    if obs.sensors.measures_forces:
        WtP = ctrl.tracked @ internal_force_projector(lin.G, lin.K)
        M[n : n + r, :n] = -WtP @ C[obs.sensors.force_rows]
        Bv[n : n + r, obs.sensors.force_rows] = -WtP
    else:
        M[n : n + r, n + r :] = -ctrl.T
    M[n + r :, :n] = L @ C
    M[n + r :, n : n + r] = B @ ctrl.K_z
    M[n + r :, n + r :] = A + B @ ctrl.F - L @ C
    Bv[n + r :] = L
    B_ref = np.zeros((N, r))
    B_ref[n : n + r] = np.eye(r)
    B_w = np.zeros((N, d))
    B_w[:n] = lin.B_w
    return ObserverLoop(M, B_ref, B_w, Bv)


def with_controller(ctrl: Controller, obs: Observer) -> Observer:
    """``obs`` with :attr:`Observer.closed_loop`, the spectrum of the loop with ``ctrl``: the
    controller's and the observer's (the loop is block-triangular in ``[x; z; ε]``; tested
    against the eigenvalues of :func:`observer_loop`).

    Raises:
        SolverError: the loop is not stable (the observer was designed on another model)."""
    if obs.L.shape[0] != ctrl.linear.n:
        raise SolverError("observer and controller: designed on models of different sizes")
    ev = np.concatenate([ctrl.eigenvalues, obs.eigenvalues])
    ev = ev[np.lexsort((ev.imag, ev.real))]
    if not ss.is_stable(ev, ctrl.linear.norm_A):
        raise SolverError(
            f"controller on the {obs.sensors.name} observer: closed loop unstable "
            f"(spectral abscissa {float(ev.real.max()):.4g} s⁻¹)"
        )
    return Observer(obs.sensors, obs.kind, obs.L, obs.eigenvalues, obs.detectability, ev)


__all__ = ["Observer", "ObserverLoop", "design_observer", "observer_loop", "with_controller"]
