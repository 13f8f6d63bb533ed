"""Contacts of a scene: contact models and their force rows, stiffness and damping blocks."""

from __future__ import annotations

from typing import Any

import numpy as np

from geograsp.errors import SceneError, described
from geograsp.model.fields import CONTACT_MODELS, _matrix, _Node, _number, _short, _spd
from geograsp.model.scene_types import ContactSpec

Array = np.ndarray


def _shape(M: np.ndarray) -> str:
    """``a 3×3 matrix`` (or the array's shape when it is not 2-D)."""
    return f"a {M.shape[0]}×{M.shape[1]} matrix" if M.ndim == 2 else f"an array of shape {M.shape}"


def model_rows(model: str, planar: bool) -> int:
    """Number of force rows of a contact model (in space, or in a plane)."""
    if planar:
        return {"frictionless": 1, "hard_finger": 2, "soft_finger": 3, "complete": 3}[model]
    return {"frictionless": 1, "hard_finger": 3, "soft_finger": 4, "complete": 6}[model]


TORSIONAL_FRICTION = 0.005
"""Default torsional friction ``μ_t`` [m]: the largest torsion about the normal is ``μ_t f_n``
(about ⅔ μ a for a circular patch of radius a: 0.005 m is a 1 cm patch at μ = 0.8)."""

ROLLING_LIMIT = 0.01
"""Default rolling limit ``ρ`` [m]: the largest rolling moment is ``ρ f_n`` (a flat patch tips
over its edge at ``a f_n``: the same 1 cm patch as :data:`TORSIONAL_FRICTION`)."""

TOUCH_TOLERANCE = 0.0005
LINE_POINTS = 2
"""Default points along an automatic line contact (its two end points)."""
FLATNESS = 1e-5
"""Default depth [m] within which an automatic contact counts as touching along a line or patch."""
"""Default signed distance [m] above which an automatic contact candidate does not touch: it is
reported as a gap and carries no force."""


def friction_coefficient(c: _Node, model: str) -> float:
    """The Coulomb coefficient μ of a contact: positive for models with friction rows."""
    mu = c.number("friction", 0.5)
    if mu < 0:  # the expectation the model has ('non-negative' had read as if 0 were fine)
        need = (
            "0 (or no friction key)" if model == "frictionless" else f"μ > 0 for a {model} contact"
        )
        raise SceneError(c.field("friction"), mu, need)
    if model == "frictionless" and c.has("friction") and mu > 0:  # it would be ignored
        raise SceneError(
            c.field("friction"),
            mu,
            "no friction for a frictionless contact (or a model with friction rows: "
            "hard_finger, soft_finger, complete)",
        )
    if mu == 0 and model != "frictionless":
        raise SceneError(
            c.field("friction"), mu, f"μ > 0 for a {model} contact (or model: frictionless)"
        )
    return mu


def _stiffness_value(v: Any, fld: str) -> Any:
    """Keep the raw stiffness (scalar, per-axis list or matrix); sized and checked later."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return _number(v, fld, positive=True)
    if isinstance(v, list) and v and not isinstance(v[0], list):
        vec = np.array([_number(x, f"{fld}[{i}]", positive=True) for i, x in enumerate(v)])
        return vec
    if isinstance(v, list) and v:
        return _matrix(v, fld, len(v))
    raise SceneError(fld, _short(v), "a positive number, a per-axis list or a matrix")


def _damping_value(v: Any, fld: str) -> Any:
    if v is None:
        return 0.0
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return _number(v, fld, nonneg=True)
    if isinstance(v, list) and v and isinstance(v[0], list):
        return _matrix(v, fld, len(v))
    raise SceneError(fld, _short(v), "β (B = β K, [s]) or a damping matrix")


def contact_matrices(
    stiffness: Any, damping: Any, rows: int, fld: str
) -> tuple[np.ndarray, np.ndarray]:
    """Sized stiffness K_i and damping B_i of one contact, checked (K symmetric positive definite, B
    symmetric positive semidefinite: β = 0 or an r×r matrix with undamped directions)."""
    if isinstance(stiffness, float):
        K = stiffness * np.eye(rows)
    elif stiffness.ndim == 1:
        if stiffness.size != rows:
            raise SceneError(f"{fld}.stiffness", stiffness.tolist(), f"{rows} per-axis values")
        K = np.diag(stiffness)
    else:
        if stiffness.shape != (rows, rows):
            raise SceneError(
                f"{fld}.stiffness",
                described(_shape(stiffness)),
                f"a {rows}×{rows} matrix",
            )
        K = _spd(stiffness, f"{fld}.stiffness")
    if isinstance(damping, float):
        B = damping * K
    else:
        if damping.shape != (rows, rows):
            raise SceneError(
                f"{fld}.damping", described(_shape(damping)), f"a {rows}×{rows} matrix"
            )
        # symmetric positive semidefinite: a dissipating contact (a negative eigenvalue puts
        # energy in; an asymmetric one had been taken as given); undamped directions are
        # allowed, as β = 0 allows them all
        B = _spd(damping, f"{fld}.damping", semi=True)
    return K, B


def _contact(c: _Node, planar: bool) -> ContactSpec:
    link = c.string("link")
    frame = c.string("frame", ("world", "link"), "world")
    point = None
    pv = c.get("point")
    if pv is None or pv == "nearest":
        point = None
    else:
        point = c.vector("point", 3)
    normal = None
    axes = None
    if c.has("normal") and c.has("axes"):
        raise SceneError(c.field("axes"), c.get("axes"), "either normal or axes, not both")
    if c.has("normal"):
        normal = c.vector("normal", 3)
        if np.linalg.norm(normal) < 1e-9:
            raise SceneError(
                c.field("normal"), normal.tolist(), "a non-zero vector into the object"
            )
        normal = normal / np.linalg.norm(normal)
    elif c.has("axes"):
        axes = c.string("axes", ("world",))
    elif point is not None:
        raise SceneError(
            c.field("normal"), described("nothing"), "a normal into the object, or axes: world"
        )
    model = c.string("model", CONTACT_MODELS, "hard_finger")
    if planar and axes is None and normal is not None and abs(normal[2]) > 1e-9:
        raise SceneError(
            c.field("normal"), normal.tolist(), "an in-plane normal (z = 0) for plane: xy"
        )
    if planar and axes == "world" and model == "frictionless":
        raise SceneError(c.field("model"), model, "a model with in-plane rows for axes: world")
    stiffness = _stiffness_value(c.get("stiffness", 1.0), c.field("stiffness"))
    damping = _damping_value(c.get("damping", 0.0), c.field("damping"))
    friction = friction_coefficient(c, model)
    torsional = c.number("torsional_friction", TORSIONAL_FRICTION, positive=True)
    rolling = c.number("rolling_limit", ROLLING_LIMIT, positive=True)
    # a limit of rows the model does not have would be ignored: a mistake, said as one
    # in a plane a contact's one moment row is about the plane's normal: a rolling moment
    # (no torsion about an in-plane contact normal)
    rolls = ("soft_finger", "complete") if planar else ("complete",)
    twists = () if planar else ("soft_finger", "complete")
    for key, models in (("torsional_friction", twists), ("rolling_limit", rolls)):
        if c.has(key) and model not in models:
            where = (
                f"it is for {' and '.join(models)} contacts"
                if models
                else "none has torsion in a plane"
            )
            raise SceneError(c.field(key), c.get(key), f"no {key} for a {model} contact ({where})")
    rows = model_rows(model, planar)
    contact_matrices(stiffness, damping, rows, c.path)
    return ContactSpec(
        link=link,
        point=point,
        frame=frame,
        normal=normal,
        axes=axes,
        model=model,
        stiffness=stiffness,
        damping=damping,
        friction=friction,
        torsional_friction=torsional,
        rolling_limit=rolling,
    )
