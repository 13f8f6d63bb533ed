"""``geograsp demo``: the paper's case end to end, from ``urdf/scenes/planar_squeeze.yaml``."""

from __future__ import annotations

from pathlib import Path

from geograsp.analysis.analyze import format_analysis
from geograsp.model import build_model, load_scene
from geograsp.pipeline.casestudy import format_case_study, run_case_study
from geograsp.pipeline.run import comparison_figure, format_run, run_scene


def paper_scene() -> Path:
    """The shipped scene of the paper's case study."""
    here = Path(__file__).resolve()
    for base in (here.parents[2], Path.cwd()):
        p = base / "urdf" / "scenes" / "planar_squeeze.yaml"
        if p.is_file():
            return p
    from geograsp.errors import InputError

    raise InputError(
        "scene",
        "urdf/scenes/planar_squeeze.yaml",
        "the shipped paper scene (run from the project folder)",
    )


def run_demo(out: Path, record: Path | None = None) -> str:
    """Analysis, both controllers on the linear and nonlinear plants, figures and a Rerun
    recording (decoupled and baseline side by side) under ``out``."""
    gm = build_model(load_scene(paper_scene()))
    lines = [format_case_study(run_case_study()), ""]
    runs = {}
    for plant, ref in (("linear", 1.0), ("nonlinear", 0.05)):
        for kind in ("decoupled", "baseline"):
            runs[kind, plant] = run_scene(gm, kind, plant, reference=ref, duration=15.0)
    lines.append(format_analysis(runs["decoupled", "linear"].analysis))
    for r in runs.values():
        lines += ["", format_run(r)]
    figs = [
        comparison_figure(
            [runs["decoupled", "linear"], runs["baseline", "linear"]],
            out / "paper_linear.png",
            "Paper case, unit squeeze, linear model: decoupled (left) vs baseline",
        ),
        comparison_figure(
            [runs["decoupled", "nonlinear"], runs["baseline", "nonlinear"]],
            out / "paper_nonlinear.png",
            "Paper case, 0.05 N squeeze, nonlinear plant: decoupled vs baseline",
        ),
    ]
    from geograsp.pipeline.record import write_recording

    rrd = write_recording(
        record or out / "paper_demo.rrd",
        gm,
        runs["decoupled", "linear"].analysis,
        {"decoupled": runs["decoupled", "linear"], "baseline": runs["baseline", "linear"]},
    )
    lines += [
        "",
        "figures: " + ", ".join(str(f) for f in figs),
        f"recording: {rrd} (open it with: geograsp view {rrd})",
    ]
    return "\n".join(lines)


__all__ = ["paper_scene", "run_demo"]
