"""``geograsp demo``: the paper's case end to end, from ``urdf/scenes/planar_squeeze.yaml``."""

from __future__ import annotations

from pathlib import Path

from geograsp.analysis.analyze import format_analysis
from geograsp.model import build_model, load_scene
from geograsp.pipeline.casestudy import format_case_study, run_case_study
from geograsp.pipeline.figures import comparison_figure
from geograsp.pipeline.run import format_run, run_scene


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
    """Analysis, both controllers on the linear and nonlinear plants, the decoupled one on a
    Kalman filter's estimate, figures and a Rerun recording (the runs side by side) under
    ``out``."""
    gm = build_model(load_scene(paper_scene()))
    lines = [format_case_study(run_case_study()), ""]
    runs = {}
    for plant, ref in (("linear", 1.0), ("nonlinear", 0.05)):
        for kind in ("decoupled", "baseline"):
            runs[kind, plant] = run_scene(gm, kind, plant, reference=ref, duration=15.0)
    lines.append(format_analysis(runs["decoupled", "linear"].analysis))
    for r in runs.values():
        lines += ["", format_run(r)]
    # without measuring the object (Remark 3): joint and contact-force sensors, a Kalman filter,
    # the object's position estimate 0.1 off at the start
    observed = run_scene(
        gm, "decoupled", "linear", duration=15.0, sensors="joints+forces", estimate_error=0.1
    )
    lines += ["", format_run(observed)]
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
        comparison_figure(
            [runs["decoupled", "linear"], observed],
            out / "paper_observer.png",
            "Paper case, linear: full state (left) vs a Kalman estimate (joints + forces, "
            "the object's position estimate 0.1 m off at the start)",
        ),
    ]
    from geograsp.pipeline.record import write_recording

    rrd = write_recording(
        record or out / "paper_demo.rrd",
        gm,
        runs["decoupled", "linear"].analysis,
        {
            "decoupled": runs["decoupled", "linear"],
            "baseline": runs["baseline", "linear"],
            "decoupled_nonlinear": runs["decoupled", "nonlinear"],
            "baseline_nonlinear": runs["baseline", "nonlinear"],
            "decoupled_observer": observed,
        },
    )
    lines += ["", "verdict:"]
    lines += [f"  {_verdict(kind, plant, r)}" for (kind, plant), r in runs.items()]
    lines += [f"  {_verdict('decoupled on joints+forces', 'linear', observed)}"]
    lines += [
        "",
        "figures: " + ", ".join(str(f) for f in figs),
        f"recording: {rrd} (open it with: geograsp view {rrd})",
    ]
    return "\n".join(lines)


def _verdict(kind: str, plant: str, run: object) -> str:
    """One line: did the squeeze arrive (within the 2 % settling band), and did the object stay
    still (max ‖e_uc‖ below 1e-9 m or rad)."""
    from geograsp.pipeline.run import Run

    assert isinstance(run, Run)
    m = run.simulation.metrics
    if m.diverged_at is not None:
        return f"{kind} on the {plant} plant: left the grasp at t = {m.diverged_at:.3g} s"
    reached = "reached" if m.tracking_error <= 0.02 else "not reached"
    whole = (  # all of the object's displacement, the contacts' deflection included
        f"whole displacement up to {m.object_translation_max:.2g} m and "
        f"{m.object_rotation_max:.2g} rad"
    )
    moved = (
        f"no rigid-body motion along Γ_uc (max ‖e_uc‖ = {m.e_uc_max:.1e}; {whole})"
        if m.e_uc_max < 1e-9
        else f"the object moves along Γ_uc (max ‖e_uc‖ = {m.e_uc_max:.2g}, metres and radians "
        f"in one norm; {whole})"
    )
    return (
        f"{kind} on the {plant} plant: squeeze of {run.reference:g} N {reached} (relative error "
        f"{m.tracking_error:.1e}); {moved}"
    )
