"""What a simulation is handed, checked: the controller and the grasp model it was designed for,
the duration and step, the reference (a squeeze along the default direction or an internal
force) and a disturbance wrench; one line naming the argument for each mistake."""

from __future__ import annotations

import numbers

import numpy as np

from geograsp.analysis.synthesis import Controller
from geograsp.errors import InputError, described, expect, positive_number
from geograsp.model.fields import MAGNITUDES, in_magnitude
from geograsp.model.grasp import GraspModel

Array = np.ndarray


def inward_rows(gm: GraspModel) -> Array:
    """t rows of unit forces pushing every contact into the object (:meth:`GraspModel.inward`)."""
    return gm.inward()


def reference(ctrl: Controller, gm: GraspModel, value: float | Array) -> Array:
    """``y_ref``: ``value`` [N] of internal force (moments counted over the stated length,
    :meth:`GraspModel.row_weights`) along the default squeeze direction
    (:func:`geograsp.analysis.controller.reference_direction`), or, for a t-vector ``value``,
    that internal force itself in the tracked coordinates (``Y value``: ``Wᵀ value`` in ``im W``;
    the optimal squeeze of :mod:`geograsp.analysis.squeeze`)."""
    from geograsp.analysis.synthesis import reference_direction

    if np.ndim(value):
        v = np.asarray(value)
        if v.shape != (ctrl.linear.t,) or not np.isrealobj(v) or not np.isfinite(v).all():
            raise InputError(
                "value", described(f"an array of shape {v.shape}"),
                f"a number [N] or an internal force: {ctrl.linear.t} finite contact-force rows",
            )  # fmt: skip
        return np.asarray(ctrl.tracked @ v.astype(float))
    if isinstance(value, np.ndarray):  # a 0-d array: its number
        value = value.item()
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not in_magnitude(float(value))
    ):
        raise InputError("value", value, f"an internal force [N] ({MAGNITUDES})")
    if not ctrl.W.shape[1] and float(value) != 0:
        raise InputError(
            "value",
            f"{float(value):g} N",
            "0 or auto: this grasp has no reachable internal force to squeeze (dim R_ti = 0)",
        )
    return float(value) * reference_direction(
        ctrl.linear, ctrl.W, gm.inward(), weights=gm.row_weights()
    )


def checked_wrench(wrench: Array | None, d: int) -> Array:
    if wrench is None:
        return np.zeros(d)
    w = np.asarray(wrench, dtype=float).ravel()
    if w.size != d or not all(in_magnitude(x) for x in w):
        raise InputError(
            "wrench", w.tolist(), f"{d} finite numbers (object axes, [N, N·m]), each {MAGNITUDES}"
        )
    return w


def check_run(ctrl: Controller, gm: GraspModel, duration: float, dt: float) -> None:
    """What a simulation is handed: a controller, the grasp model it was designed for, and a
    duration and step [s] that make at least one step and at most 5e6."""
    expect(ctrl, Controller, "ctrl", "a Controller (synthesize or baseline)")
    expect(gm, GraspModel, "gm", "the GraspModel the controller was designed for")
    lin = ctrl.linear
    if gm.t != lin.t or gm.d != lin.d or (gm.actuation is None and gm.nv != lin.nv):
        raise InputError(
            "gm", described(f"a grasp of {gm.t} contact rows and {gm.nv} joints"),
            f"the grasp the controller was designed for ({lin.t} rows, {lin.nv} coordinates)",
        )  # fmt: skip
    duration = positive_number(duration, "duration", "a positive number of seconds")
    dt = positive_number(dt, "dt", "a positive time step [s]")
    if dt > duration:  # the step is fixed (1 ms on the command line): the duration is too short
        raise InputError("duration", duration, f"at least one time step, dt = {dt:g} s")
    if duration / dt > 5e6:
        raise InputError("duration", duration, f"at most {5e6 * dt:g} s at dt = {dt:g} s")


__all__ = ["check_run", "checked_wrench", "inward_rows", "reference"]
