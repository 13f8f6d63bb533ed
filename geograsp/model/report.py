"""The model as the `geograsp model` command reports it: JSON document and text."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from geograsp._text import finite_or_none, percent
from geograsp.analysis.linear import LinearModel
from geograsp.model.grasp import GraspModel

Array = np.ndarray


def geometric_share(lin: LinearModel) -> float:
    """``‖K_geo‖_F / ‖Sᵀ K S‖_F`` of a model linearized with the geometric terms: the relative
    size of the terms the paper neglects."""
    S = lin.S
    return float(np.linalg.norm(lin.K_geo) / max(float(np.linalg.norm(S.T @ lin.K @ S)), 1e-300))


def model_to_json(gm: GraspModel, geometric: bool = False) -> dict[str, Any]:
    """The ``geograsp model --json`` document (``A`` with geometric terms when asked; with an
    actuation, eq. (1) in the model coordinates and ``B_tau`` with one column an actuator)."""
    from geograsp.model.actuation import identity_actuation

    lin_g = gm.linearize(geometric=True)
    lin = lin_g if geometric else lin_g.with_geometric(None)
    names = list(gm.robot.joint_names)
    act = gm.actuation or identity_actuation(
        names if len(names) == gm.nv else [f"q{i}" for i in range(gm.nv)]
    )
    return {
        "geometric": geometric,
        "geometric_stiffness_relative": geometric_share(lin_g),
        "actuation": act.to_json(),
        "scene": str(gm.scene.path) if gm.scene.path else None,
        "plane": gm.scene.plane,
        "nv": gm.nv,
        "d": gm.d,
        "t": gm.t,
        "urdf": str(Path(gm.robot.urdf).resolve()),
        "q0": gm.q0.tolist(),
        "object_pose": {
            "position": gm.object_position.tolist(),
            "rotation": gm.object_rotation.tolist(),
        },
        "J": gm.J.tolist(),
        "G": gm.G.tolist(),
        "K": gm.K.tolist(),
        "B": gm.B.tolist(),
        "Mh": gm.Mh.tolist(),
        "Mo": gm.Mo.tolist(),
        "A": lin.A.tolist(),
        "B_tau": lin.B_tau.tolist(),
        "B_w": lin.B_w.tolist(),
        "C_t": lin.C_t.tolist(),
        "t_o": gm.t_o.tolist(),
        "tau_o": gm.tau_o.tolist(),
        "w_ext": gm.w_ext.tolist(),
        "contacts": [
            {
                "link": c.link,
                "model": c.model,
                "point": c.point.tolist(),
                "rotation": c.rotation.tolist(),
                "rows": c.rows,
                "distance": c.distance,
                "friction": c.friction,
                "torsional_friction": c.torsional_friction,
                "rolling_limit": c.rolling_limit,
            }
            for c in gm.contacts
        ],
        "gaps": [{"link": g.link, "geometry": g.geometry, "distance": g.distance} for g in gm.gaps],
        "grasp_forces": grasp_forces_to_json(gm),
    }


def grasp_forces_to_json(gm: GraspModel) -> dict[str, Any]:
    """The ``grasp_forces`` document (``model --json`` and ``analyze --json``): the verdict,
    the smallest relative friction margin and the preload per contact (force rows)."""
    f = gm.forces
    k = np.cumsum([0] + [c.rows for c in gm.contacts])
    return {
        "force_closure": f.force_closure,
        "reason": f.reason,
        "margin_relative": finite_or_none(f.margin_relative_min),
        "margins_relative": [finite_or_none(x) for x in f.margin_relative],
        "margins": [finite_or_none(x) for x in f.margin],
        "preload": [f.preload[k[i] : k[i + 1]].tolist() for i in range(len(gm.contacts))],
        "normal_force_bounds": [f.f_min, f.f_max],
        "moment_length": f.length,
    }


def format_model(gm: GraspModel) -> str:
    """A short readable summary of a grasp model."""
    lines = [
        f"scene {gm.scene.path.name if gm.scene.path else '(inline)'}: "
        f"robot {Path(gm.robot.urdf).name}, "
        f"nv = {gm.nv}, d = {gm.d}, t = {gm.t}, {len(gm.contacts)} contacts"
        + (f", plane {gm.scene.plane}" if gm.scene.plane else ""),
    ]

    def vec(v: Array, digits: int) -> str:  # fixed point, rounding-level entries as 0
        return (
            "[" + " ".join(f"{x + 0.0:{digits + 4}.{digits}f}" for x in np.round(v, digits)) + "]"
        )

    w = len(f"c{len(gm.contacts) - 1}:")
    for i, c in enumerate(gm.contacts):
        lines.append(
            f"  {f'c{i}:':<{w}} {c.link:<24} {c.model:<13} rows {c.rows}  point "
            f"{vec(c.point, 4)} m  normal {vec(c.rotation[:, 2], 3)}"
        )
    lines.append(
        f"  ‖J‖ = {np.linalg.norm(J := gm.J, 2):.4g}, rank J = {np.linalg.matrix_rank(J)}, "
        f"rank G = {np.linalg.matrix_rank(gm.G)}, object mass {gm.scene.object.mass:.4g} kg"
    )
    fn = gm.cones().parts(gm.t_o)[0] if gm.t_o.size else np.zeros(0)
    lines.append(
        f"  preload t_o: normal forces {fn.min():.4g} to {fn.max():.4g} N"
        if fn.size
        else f"  preload t_o: largest component {np.max(np.abs(gm.t_o), initial=0.0):.4g} N "
        "(no contact has a normal: world-axis rows)"
    )
    if gm.actuation is not None:
        lines.append("  " + gm.actuation.summary())
    lines.append("  " + format_grasp_forces(gm))
    for g in gm.gaps:
        lines.append(
            f"  gap: {g.link} ({g.geometry}) is {g.distance * 1e3:.3g} mm from the object: "
            "no contact, no force"
        )
    return "\n".join(lines)


def format_grasp_forces(gm: GraspModel) -> str:
    """One line: the grasp-force verdict."""
    f = gm.forces
    if not f.force_closure:
        return f"grasp forces: NO force closure: {f.reason}"
    if not np.isfinite(f.margin_relative_min):
        return "grasp forces: balanced (no friction-limited contacts)"
    return (
        f"grasp forces: force closure, smallest friction margin "
        f"{percent(f.margin_relative_min)} of μ f_n "
        f"(normal forces in [{f.f_min:.4g}, {f.f_max:.4g}] N)"
    )


def dumps(doc: dict[str, Any]) -> str:
    """JSON text of a document (NaN-free, nested lists)."""
    return json.dumps(doc, allow_nan=False)
