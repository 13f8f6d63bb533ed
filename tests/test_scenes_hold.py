"""The shipped scenes on the nonlinear plant: each holds its default squeeze, and where the object
keeps coordinated rigid-body motions (Γ_uc ≠ 0) the decoupled controller keeps that component far
below the baseline's (the README's table states the figures)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from geograsp.pipeline.run import run_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_every_shipped_scene_holds_its_default_run(scene: str) -> None:
    """``simulate SCENE --plant nonlinear`` (1 N, 10 s), both controllers: held, every contact's
    friction margin at least 10 % of μ f_n over the whole run (contacts without a cone, the
    paper's bonded springs, have none)."""
    for controller in ("decoupled", "baseline"):
        run = run_scene(ROOT / "urdf/scenes" / f"{scene}.yaml", controller, "nonlinear")
        m = run.simulation.metrics
        assert m.outcome == "held", (controller, m.first_loss)
        if math.isfinite(m.friction_margin_min_relative):
            assert m.friction_margin_min_relative >= 0.10, controller


def test_fingertip_grasp_baseline_moves_the_object_the_decoupling_does_not() -> None:
    """Palm and fingertips (Γ_uc ≠ 0, route vstar), 1 s of the default squeeze on the nonlinear
    plant: both hold, the baseline's e_uc is over 30× the decoupled one's (measured 65×), and the
    baseline turns the object more."""
    scene = ROOT / "urdf/scenes/allegro_fingertips.yaml"
    dec = run_scene(scene, "decoupled", "nonlinear", duration=1.0)
    base = run_scene(dec.model, "baseline", "nonlinear", duration=1.0)
    assert dec.analysis.rigid.dim_coordinated > 0 and dec.controller.route == "vstar"
    md, mb = dec.simulation.metrics, base.simulation.metrics
    assert md.outcome == mb.outcome == "held"
    assert mb.e_uc_max > 30 * md.e_uc_max
    assert mb.object_rotation_max > 1.5 * md.object_rotation_max
