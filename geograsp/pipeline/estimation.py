"""How a simulation uses an observer (:mod:`geograsp.analysis.observer`): the initial
estimation error, the sensor noise, and the figures of the estimate along the run."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from geograsp.analysis.linear import LinearModel
from geograsp.analysis.observer import Observer
from geograsp.errors import InputError, described, expect
from geograsp.pipeline.metrics import Metrics

Array = np.ndarray


@dataclass(frozen=True)
class Estimation:
    """How a run uses an observer: the observer, the initial estimation error ``ε(0) = x(0) −
    x̂(0)`` (n, model units) and the sensor noise (``noise``: draw each channel's noise at
    every step, standard deviations of the sensor set, from ``numpy.random.default_rng(seed)``;
    held over the step)."""

    observer: Observer
    initial_error: Array
    noise: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        expect(self.observer, Observer, "observer", "an Observer (design_observer)")
        n = self.observer.L.shape[0]
        e = np.asarray(self.initial_error)
        if e.shape != (n,) or e.dtype.kind not in "biuf" or not np.isfinite(e).all():
            raise InputError(
                "initial_error", described(f"an array of shape {e.shape}"),
                f"{n} finite numbers, one a state (object_position_error(...) for the object's)",
            )  # fmt: skip
        object.__setattr__(self, "initial_error", e.astype(float))

    def draws(self, steps: int) -> Array | None:
        """The noise of every step (steps × p), or None without noise."""
        if not self.noise:
            return None
        rng = np.random.default_rng(self.seed)
        s = self.observer.sensors.sigma
        return rng.standard_normal((steps + 1, s.size)) * s[None, :]


def object_position_error(lin_d: int, nv: int, n: int, size: float) -> Array:
    """``ε(0)``: the object's position estimate off by ``size`` [m] along the diagonal of the
    object axes (``(1, 1, 1)/√3`` in space, ``(1, 1)/√2`` in a plane), the rest exact."""
    e = np.zeros(n)
    k = 2 if lin_d == 3 else 3
    e[nv : nv + k] = size / np.sqrt(k)
    return e


def with_estimation(m: Metrics, err: Array, lin: LinearModel) -> Metrics:
    """``m`` with the estimation figures of the error series ``err = x − x̂`` (samples × n; empty:
    no observer, ``m`` unchanged): the largest and final error of the object's estimated
    position [m], the largest of its orientation [rad] and of a joint [rad or m]."""
    if err.size == 0:
        return m
    sl = lin.slices()
    du = err[:, sl["du"]]
    k = 2 if lin.d == 3 else 3
    trans = np.linalg.norm(du[:, :k], axis=1)
    rot = np.linalg.norm(du[:, k:], axis=1)
    return dataclasses.replace(
        m,
        estimation_error_max=float(trans.max()),
        estimation_error_final=float(trans[-1]),
        estimation_rotation_error_max=float(rot.max()),
        estimation_joint_error_max=float(np.abs(err[:, sl["dq"]]).max()),
    )


__all__ = ["Estimation", "object_position_error", "with_estimation"]
