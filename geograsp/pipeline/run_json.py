"""The JSON documents of ``geograsp simulate --json``: the controller and the run."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from geograsp._text import finite_or_none
from geograsp.analysis.synthesis import Controller

if TYPE_CHECKING:
    from geograsp.pipeline.run import Run


def controller_to_json(c: Controller) -> dict[str, Any]:
    """The ``controller`` document of ``geograsp simulate --json``."""
    dec = c.kind == "decoupled"
    return {
        "kind": c.kind,
        "route": c.route,
        "route_note": c.note,
        "F": c.F.tolist() if dec else None,
        "U": c.U.tolist() if dec and c.U is not None else None,
        "K_z": c.K_z.tolist(),
        "closed_loop_eigenvalues": [[float(z.real), float(z.imag)] for z in c.eigenvalues],
        "fixed_eigenvalues": [[float(z.real), float(z.imag)] for z in c.fixed],
        "spectral_abscissa": c.spectral_abscissa(),
        "invariance_residual": c.invariance_residual if dec else None,
        "rank_condition": c.rank_condition,
        "spectrum_error": c.spectrum_error,
        "gain_norm": float(np.linalg.norm(c.F, 2)),
    }


def tau_peak_unit(run: Run) -> str:
    """The unit of ``metrics.tau_peak``, the largest departure over the inputs: ``N·m`` at a
    revolute joint (or actuator), ``N`` at a prismatic one (the paper's case peaks at its
    prismatic finger)."""
    pri, k = run.controller.linear.prismatic, run.simulation.metrics.tau_peak_input
    return "N" if pri is not None and k is not None and k < pri.size and pri[k] else "N·m"


def run_to_json(run: Run) -> dict[str, Any]:
    """``geograsp simulate --json``."""
    m = run.simulation.metrics
    return {
        "scene": str(run.model.scene.path) if run.model.scene.path else None,
        "plant": run.simulation.plant,
        "controller": controller_to_json(run.controller),
        "reference": run.simulation.y_ref.tolist(),
        "squeeze": run.reference,
        "squeeze_mode": "value" if run.squeeze is None else "auto",
        "wrench": None if run.wrench is None else run.wrench.tolist(),
        "metrics": {
            "e_ti_final_norm": finite_or_none(m.e_ti_final_norm),
            "tracking_error": finite_or_none(m.tracking_error),
            "settling_time": finite_or_none(m.settling_time),
            "e_uc_max": finite_or_none(m.e_uc_max),
            "e_uc_final": finite_or_none(m.e_uc_final),
            "tau_peak": finite_or_none(m.tau_peak),
            "tau_peak_unit": tau_peak_unit(run),
            "diverged_at": m.diverged_at,
            "outcome": m.outcome,
            "first_loss": None
            if m.first_loss is None
            else {
                "contact": m.first_loss.contact,
                "link": m.first_loss.link,
                "time": m.first_loss.time,
                "state": m.first_loss.state,
            },
            "friction_margin_min": finite_or_none(m.friction_margin_min),
            "friction_margin_min_relative": finite_or_none(m.friction_margin_min_relative),
            "friction_margin_min_contact": m.friction_margin_min_contact,
            "friction_margin_min_time": m.friction_margin_min_time,
            "friction_margin_min_link": m.friction_margin_min_link,
            "friction_margin_final_relative": finite_or_none(m.friction_margin_final_relative),
            "object_translation_max": finite_or_none(m.object_translation_max),
            "object_rotation_max": finite_or_none(m.object_rotation_max),
            "estimation_error_max": _maybe(m.estimation_error_max),
            "estimation_error_final": _maybe(m.estimation_error_final),
            "estimation_rotation_error_max": _maybe(m.estimation_rotation_error_max),
            "estimation_joint_error_max": _maybe(m.estimation_joint_error_max),
        },
        "observer": None if run.observer is None else run.observer.to_json(),
    }


def _maybe(x: float | None) -> float | None:
    return None if x is None else finite_or_none(x)


__all__ = ["controller_to_json", "run_to_json"]
