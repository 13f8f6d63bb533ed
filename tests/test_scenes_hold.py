"""The shipped scenes on the nonlinear plant: each holds its default squeeze with the decoupled
controller, and with the baseline too except on the arm scene built to show what the baseline
does (`panda_soft_roll`, where it rolls the object out of the arm); where the object keeps
coordinated rigid-body motions (Γ_uc ≠ 0) the decoupled controller keeps that component far
below the baseline's (the README's table states the figures)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from geograsp.pipeline.run import format_run, run_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))
BASELINE_LOSES = {"panda_soft_roll"}
"""Scenes whose default baseline run is meant to lose the object (issue #16's demonstration)."""


@pytest.mark.slow
@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_every_shipped_scene_holds_its_default_run(scene: str) -> None:
    """``simulate SCENE --plant nonlinear`` (1 N, 10 s), both controllers: held, every contact's
    friction margin at least 10 % of μ f_n over the whole run (contacts without a cone, the
    paper's bonded springs, have none); on the scenes of :data:`BASELINE_LOSES` the baseline
    run must not hold."""
    for controller in ("decoupled", "baseline"):
        run = run_scene(ROOT / "urdf/scenes" / f"{scene}.yaml", controller, "nonlinear")
        m = run.simulation.metrics
        if controller == "baseline" and scene in BASELINE_LOSES:
            assert m.outcome != "held", "the baseline held the object it should lose"
            continue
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


def test_arm_grasp_baseline_rolls_the_object_out_the_decoupling_holds_it() -> None:
    """The Panda's soft roll (three arm contacts, Γ_uc ≠ 0, route vstar), 1.5 s of the default
    squeeze on the nonlinear plant. The decoupled run holds with every friction margin above
    10 % (measured 36 %) and turns the roll less than 3° (measured 1.0°, the contacts deforming
    under the squeeze). The baseline rolls it along Γ_uc until a contact slips (measured at
    0.48 s): before that it has turned it over 5× the decoupled run's largest turn (measured
    25°, 24×) with an e_uc over 10× the decoupled run's largest (measured 0.42 against 0.014)."""
    scene = ROOT / "urdf/scenes/panda_soft_roll.yaml"
    dec = run_scene(scene, "decoupled", "nonlinear", duration=1.5)
    base = run_scene(dec.model, "baseline", "nonlinear", duration=1.5)
    assert dec.analysis.rigid.dim_coordinated > 0 and dec.controller.route == "vstar"
    md, mb = dec.simulation.metrics, base.simulation.metrics
    assert md.outcome == "held" and md.friction_margin_min_relative >= 0.10
    assert md.object_rotation_max < math.radians(3.0)
    assert mb.outcome != "held" and mb.first_loss is not None
    s = base.simulation
    k = int(np.searchsorted(s.time, mb.first_loss.time)) + 1  # up to the first slip
    assert s.object_displacement[:k, 1].max() > 5 * md.object_rotation_max
    assert np.linalg.norm(s.e_uc[:k], axis=1).max() > 10 * md.e_uc_max


def test_the_margin_at_the_end_and_where_the_smallest_was() -> None:
    """The optimal squeeze on the Allegro grasp (``--reference auto``, nonlinear, 1 s): the
    smallest margin over the run is at the start (the preload's), the one at the end is the
    squeeze's, at least the minimum and near what ``analyze`` predicts at rest; the report names
    the link of the smallest, the contact's own."""
    run = run_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml", "decoupled", "nonlinear",
                    reference="auto", duration=1.0)  # fmt: skip
    m = run.simulation.metrics
    assert m.friction_margin_final_relative >= m.friction_margin_min_relative
    assert run.squeeze is not None
    assert abs(m.friction_margin_final_relative - run.squeeze.margin_relative) < 0.05
    assert m.friction_margin_min_contact is not None
    assert m.friction_margin_min_link == run.model.contacts[m.friction_margin_min_contact].link
    first = format_run(run).splitlines()[0]
    assert f"at {m.friction_margin_min_link}" in first and "smallest in newtons" in first
