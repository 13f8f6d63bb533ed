"""The markdown report of a recording (``/report``): a verdict table a run first, then the
analysis, each run's summary, the generated grasp's parameters and how things are drawn."""

from __future__ import annotations

import json
import math
from typing import Any

from geograsp.analysis.analyze import GraspAnalysis, format_analysis
from geograsp.model import GraspModel
from geograsp.pipeline.record.text import OTHER_COLOR, RUN_COLORS
from geograsp.pipeline.run import E_UC_ZERO, Run, format_run

SETTLED = 0.02
"""The squeeze counts as reached when ``‖y(T) − y_ref‖ / ‖y_ref‖`` (``Metrics.tracking_error``,
in the compliance metric) is within this band (the settling band of
:mod:`geograsp.pipeline.metrics`)."""


def _colour_name(rgb: list[int]) -> str:
    names: dict[tuple[int, ...], str] = {
        (120, 120, 120): "grey",
        (40, 160, 80): "green",
        (220, 80, 40): "orange",
        (20, 100, 200): "blue",
        (200, 60, 200): "purple",
        (80, 80, 200): "indigo",
    }
    return names.get(tuple(rgb), "rgb({}, {}, {})".format(*rgb))


def verdict_row(name: str, run: Run) -> list[str]:
    """Run, colour, plant, outcome, squeeze reached, max ‖e_uc‖, object displacement, route,
    reference: the cells of one run's verdict (the colour second: the half-width panel cuts
    the last columns, and with more than three runs the plots' legends are hidden)."""
    s, m = run.simulation, run.simulation.metrics
    if m.diverged_at is not None:
        reached = f"no (diverged at {m.diverged_at:.3g} s)"
    else:
        ok = math.isfinite(m.tracking_error) and m.tracking_error <= SETTLED
        reached = f"{'yes' if ok else 'no'} (error {m.tracking_error:.1e})"
    if not run.analysis.rigid.Gamma_uc.shape[1]:
        euc = "none to measure (Gamma_uc = 0)"  # as the run's report says
    elif m.e_uc_max < E_UC_ZERO:
        euc = f"{m.e_uc_max:.1e} (numerically zero, < {E_UC_ZERO:g})"
    else:
        euc = f"{m.e_uc_max:.3g}"
    ref = "-" if run.reference is None else f"{run.reference:+.3g} N"
    if run.squeeze is not None:
        ref += " (auto)"
    return [
        name,
        _colour_name(RUN_COLORS.get(name, OTHER_COLOR)),
        s.plant,
        m.outcome,
        reached,
        euc,
        f"{m.object_translation_max:.3g} m, {m.object_rotation_max:.3g} rad",
        run.controller.route,
        ref,
    ]


def verdict_table(runs: dict[str, Run]) -> list[str]:
    """The verdict table's markdown lines (none without runs)."""
    if not runs:
        return []
    head = [
        "run",
        "colour",
        "plant",
        "outcome",
        "squeeze reached",
        "max e_uc norm [m, rad]",
        "object displacement (max)",
        "route",
        "reference",
    ]
    rows = [head, ["---"] * len(head)] + [verdict_row(n, r) for n, r in runs.items()]
    return ["| " + " | ".join(r) + " |" for r in rows]


def report(
    title: str,
    analysis: GraspAnalysis,
    runs: dict[str, Run],
    scales: dict[str, float],
    parameters: dict[str, Any] | None = None,
    gm: GraspModel | None = None,
) -> str:
    """The report (markdown; the caller transliterates it to ASCII). With the grasp model
    ``gm`` the analysis opens with the grasp-force line of ``analyze`` (force closure and the
    preload's friction margins) and the generated grasp's joint angles get their units."""
    lines = [f"# geograsp: {title}", ""]
    if runs:
        lines += ["## Verdict", "", *verdict_table(runs), ""]
        lines += [
            "outcome: held (every contact stuck), slipped, separated (the first contact that "
            "did), diverged (the run left the grasp and stopped). squeeze reached: the final "
            f"internal force within {SETTLED:.0%} of the reference. colour: the run's contact "
            "points and plot lines.",
            "",
        ]
    if parameters:
        lines += ["## Generated grasp", "", "| parameter | value | unit |", "| --- | --- | --- |"]
        lengths = set() if gm is None else _prismatic_joints(gm)
        lines += [f"| {k} | {_value(v)} | {_unit(k, lengths)} |" for k, v in parameters.items()]
        lines += [""]
    text = format_analysis(analysis)
    if gm is not None:
        from geograsp.model.report import format_grasp_forces

        text = format_grasp_forces(gm) + "\n" + text
    lines += ["## Analysis", "", "```", text, "```", ""]
    for name, r in runs.items():
        lines += [f"## {name}", "", "```", format_run(r), "```", ""]
    lines += [
        "## Drawing",
        "",
        "- contact points (run colour), contact frames (x red, y green, z = normal blue), all "
        "moving with their links",
        "- force arrows on the object, each ending at its contact point (contact force blue, "
        "internal part magenta), one scale a run: "
        + ", ".join(f"{n} {s:.3g} m per N" for n, s in scales.items()),
        "- Gamma_uc: the coordinated rigid-body object motions, per column its translation "
        "(yellow) and its rotation axis (orange), each as long as its share of the motion",
        "- reachable internal-force directions: up to three basis vectors (cyan)",
    ]
    return "\n".join(lines)


def _prismatic_joints(gm: GraspModel) -> set[str]:
    """The names of the robot's joints whose coordinates are lengths."""
    robot = gm.robot
    joints = robot._model.joints
    return {
        name
        for name, (jid, _, _) in robot.joint_index.items()
        if joints[jid].nv and robot.prismatic[joints[jid].idx_v]
    }


def _unit(key: str, lengths: set[str] | None = None) -> str:
    """The unit of a generated grasp's parameter (``docs/batch.md``'s columns); ``lengths``:
    the joints whose coordinate is a length (None: unknown)."""
    if key in ("radius", "length", "approach_offset") or key.startswith(("size_", "pos_")):
        return "m"
    if key.startswith("rpy_"):
        return "rad"
    if key.startswith("q_"):
        if lengths is None:
            return "rad (m for a prismatic joint)"
        return "m" if key.removeprefix("q_") in lengths else "rad"
    return {"mass": "kg", "density": "kg/m³"}.get(key, "")


def _value(v: Any) -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return f"{f:.6g}"


def scene_text(gm: GraspModel, data: dict[str, Any] | None) -> str:
    """The scene as text: the file's, else the generated scene's (YAML), else a note."""
    if gm.scene.text:
        return gm.scene.text
    if data is not None:
        import yaml

        plain = json.loads(json.dumps(data, default=lambda o: getattr(o, "tolist", str)(o)))
        return "# generated scene\n" + yaml.safe_dump(plain, sort_keys=False)
    return "(no scene text)"
