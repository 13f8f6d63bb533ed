r"""What the robot measures: sensor sets as output matrices on eq. (1)'s state, with a noise level
per channel, and the grasp's detectability from them (the paper's Remark 3).

State :math:`x = [\delta q,\ \delta u,\ \dot q,\ \dot u]` (:class:`LinearModel`). The sensor sets:

* ``full``: the whole state (``C = I``): today's controllers, no observer;
* ``joints``: joint encoders, positions and velocities ``[δq; q̇]`` (what a robot driver reports);
* ``joints+forces``: plus every contact-force row ``t − t_o = C_t x`` (force/torque or tactile
  sensors at the contacts);
* ``joints+object_pose``: plus the object pose ``δu`` (vision or motion capture).

The unobservable subspace is the largest A-invariant subspace in ``ker C``
(:func:`geograsp.subspace.observability`), computed in the model's unit-free design
coordinates (:class:`~geograsp.analysis.linear.DesignCoordinates`) with ``C``'s rows divided by
their noise levels, so the verdict does not depend on the units the grasp is written in.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from geograsp import subspace as ss
from geograsp.analysis.linear import LinearModel
from geograsp.errors import InputError, described

Array = np.ndarray

SENSOR_SETS = ("full", "joints", "joints+forces", "joints+object_pose")
"""The names ``--sensors`` and the scene's ``sensors`` key accept."""


@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of the sensor channels, sampled at every control step, and of the
    process disturbances the Kalman filter assumes (white, sampled at the same rate).

    Attributes:
        joint_position [rad or m], joint_velocity [rad/s or m/s]: per joint (encoders).
        force [N], moment [N·m]: per contact-force row (soft-finger torsion rows are moments).
        object_position [m], object_rotation [rad]: per object pose coordinate.
        joint_acceleration [rad/s² or m/s²]: per joint, the unmodelled joint accelerations
            (friction, torque ripple, model error over the joint's inertia): stated as an
            acceleration so that the filter's bandwidth does not grow as a finger's inertia
            shrinks.
        object_acceleration [m/s²], object_angular_acceleration [rad/s²]: the same for the
            object (unmodelled wrenches over its inertia).
    """

    joint_position: float = 1e-4
    joint_velocity: float = 1e-2
    force: float = 0.05
    moment: float = 1e-3
    object_position: float = 1e-3
    object_rotation: float = 1e-2
    joint_acceleration: float = 1.0
    object_acceleration: float = 0.1
    object_angular_acceleration: float = 1.0

    @classmethod
    def of(cls, values: dict[str, Any] | None, field: str = "sensors.noise") -> NoiseLevels:
        """Noise levels from a mapping (missing keys keep their defaults); each a positive
        finite number."""
        if values is None:
            return cls()
        names = [f.name for f in fields(cls)]
        out: dict[str, float] = {}
        for k, v in values.items():
            if k not in names:
                raise InputError(field, str(k), f"one of {', '.join(names)}")
            try:
                x = float(v)
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{field}.{k}", v, "a positive number") from None
            if not (np.isfinite(x) and x > 0):
                raise InputError(f"{field}.{k}", v, "a positive finite number")
            out[str(k)] = x
        return cls(**out)

    def to_json(self) -> dict[str, float]:
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class Sensors:
    """A sensor set on eq. (1)'s state.

    Attributes:
        name: one of :data:`SENSOR_SETS`. C: p × n output matrix (``y = C x``, model units).
        sigma: p noise standard deviations (units of each row). channels: p names.
        force_rows: the rows of ``y`` that are the contact forces ``t − t_o`` (empty when the
            set has no force sensors). noise: the levels ``sigma`` came from.
    """

    name: str
    C: Array
    sigma: Array
    channels: tuple[str, ...]
    force_rows: slice
    noise: NoiseLevels

    @property
    def outputs(self) -> int:
        """Number of measured channels ``p``."""
        return int(self.C.shape[0])

    @property
    def measures_forces(self) -> bool:
        """The set measures the contact forces (the integrators then use the measurement)."""
        return self.force_rows.stop > self.force_rows.start


def _moment_rows(t: int, moment_rows: Array | None) -> Array:
    if moment_rows is None:
        return np.zeros(t, dtype=bool)
    m = np.asarray(moment_rows, dtype=bool).ravel()
    if m.size != t:
        raise InputError(
            "moment_rows", described(f"{m.size} entries"), f"{t} (one per contact-force row)"
        )
    return m


def sensor_model(
    lin: LinearModel,
    name: str,
    noise: NoiseLevels | None = None,
    moment_rows: Array | None = None,
) -> Sensors:
    """The output matrix and noise of sensor set ``name`` (see the module docstring).

    ``moment_rows``: which contact-force rows are moments [N·m] (soft-finger torsion), for
    their noise level; default none."""
    if name not in SENSOR_SETS:
        raise InputError("sensors", name, " | ".join(SENSOR_SETS))
    nz = noise if noise is not None else NoiseLevels()
    nv, d, n, t = lin.nv, lin.d, lin.n, lin.t
    sl = lin.slices()
    eye = np.eye(n)
    blocks: list[Array] = []
    sig: list[Array] = []
    names: list[str] = []
    if name == "full":
        return Sensors(name, eye, np.ones(n), tuple(f"x{i}" for i in range(n)), slice(0, 0), nz)
    blocks += [eye[sl["dq"]], eye[sl["qdot"]]]
    sig += [np.full(nv, nz.joint_position), np.full(nv, nz.joint_velocity)]
    names += [f"q{i}" for i in range(nv)] + [f"qdot{i}" for i in range(nv)]
    start = 2 * nv
    forces = slice(0, 0)
    if name == "joints+forces":
        mom = _moment_rows(t, moment_rows)
        blocks.append(lin.C_t)
        sig.append(np.where(mom, nz.moment, nz.force))
        names += [f"t{i}" for i in range(t)]
        forces = slice(start, start + t)
    elif name == "joints+object_pose":
        k = 2 if d == 3 else 3  # translation coordinates first, then rotation
        blocks.append(eye[sl["du"]])
        sig.append(np.r_[np.full(k, nz.object_position), np.full(d - k, nz.object_rotation)])
        names += [f"u{i}" for i in range(d)]
    C = np.vstack(blocks)
    C.setflags(write=False)
    s = np.concatenate(sig)
    s.setflags(write=False)
    return Sensors(name, C, s, tuple(names), forces, nz)


@dataclass(frozen=True)
class Detectability:
    """Detectability of the grasp from a sensor set.

    Attributes:
        sensors: the set's name. outputs: measured channels.
        unobservable_dim: ``dim`` of the unobservable subspace (0: observable).
        eigenvalues: its eigenvalues [1/s] (they stay in every observer's error dynamics).
        detectable: every one stable with a margin: an observer whose error decays exists.
        object_directions: d × k orthonormal basis (object axes) of the object pose and
            velocity coordinates the unobservable subspace moves (k = 0: the object is seen).
        N: n × dim basis of the unobservable subspace (model coordinates, columns normalized).
        residual: ``‖C N‖`` with ``C``'s rows normalized, and how far ``N`` is from
            A-invariant (both 0 up to round-off; :meth:`check`).
    """

    sensors: str
    outputs: int
    unobservable_dim: int
    eigenvalues: Array
    detectable: bool
    object_directions: Array
    N: Array
    residual: float

    def check(self, tol: float = 1e-8) -> bool:
        """The unobservable basis is invisible to the sensors and A-invariant."""
        return self.residual <= tol

    def to_json(self) -> dict[str, Any]:
        return {
            "sensors": self.sensors,
            "outputs": self.outputs,
            "detectable": self.detectable,
            "unobservable_dim": self.unobservable_dim,
            "unobservable_eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "object_directions": self.object_directions.T.tolist(),
            "residual": self.residual,
        }

    def summary(self) -> str:
        if self.unobservable_dim == 0:
            return f"sensors {self.sensors} ({self.outputs} channels): the state is observable"
        verdict = "detectable" if self.detectable else "NOT detectable"
        obj = (
            f"; {'it moves' if self.unobservable_dim == 1 else 'they move'} the object along "
            f"{self.object_directions.shape[1]} direction(s)"
            if self.object_directions.shape[1]
            else "; the object is seen"
        )
        return (
            f"sensors {self.sensors} ({self.outputs} channels): {verdict}, "
            f"{self.unobservable_dim} unobservable modes (eigenvalues "
            f"{ss.format_eigs(self.eigenvalues)}){obj}"
        )


def detectability(lin: LinearModel, sensors: Sensors) -> Detectability:
    """The unobservable subspace of ``(A, C)``, its eigenvalues and the object directions in it
    (computed in design coordinates, rows of ``C`` over their noise levels)."""
    dc = lin.design
    observable = Detectability(
        sensors.name, sensors.outputs, 0, np.zeros(0, complex), True, np.zeros((lin.d, 0)),
        np.zeros((lin.n, 0)), 0.0,
    )  # fmt: skip
    if sensors.name == "full":
        return observable
    Ch = (sensors.C / sensors.sigma[:, None]) * dc.D[None, :]
    obs = ss.observability(dc.A, Ch)
    if obs.dim == 0:  # nothing unseen, nothing to check
        return observable
    N = obs.N * dc.D[:, None]
    N = N / np.linalg.norm(N, axis=0)[None, :]
    sl = lin.slices()
    obj = np.hstack([N[sl["du"]], N[sl["udot"]]])
    keep = np.linalg.norm(obj, axis=0) > 1e-9
    dirs = obj[:, :0]
    if keep.any():
        dirs = ss.orth(obj[:, keep] / np.linalg.norm(obj[:, keep], axis=0))
    Cn = Ch / np.linalg.norm(Ch, axis=1)[:, None]
    resid = max(
        float(np.linalg.norm(Cn @ obs.N)),
        obs.invariance_residual(dc.A),
    )
    return Detectability(
        sensors.name,
        sensors.outputs,
        obs.dim,
        obs.eigenvalues,
        obs.detectable,
        dirs,
        N,
        resid,
    )


__all__ = [
    "SENSOR_SETS",
    "Detectability",
    "NoiseLevels",
    "Sensors",
    "detectability",
    "sensor_model",
]
