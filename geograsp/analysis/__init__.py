"""Analysis stage: linearized model, structure, internal forces, rigid-body motions, H1/H2,
decoupling subspaces, repair, the squeeze, synthesis and observers.

Besides the names below, the design's are here, loaded on first use: :func:`synthesize`,
:func:`baseline` and :class:`Controller`; :class:`GraspAnalysis`, :func:`format_analysis` and
:func:`analysis_to_json` (:func:`geograsp.analysis.analyze.analyze` itself is in its module,
which has the same name); :func:`grasp_squeeze`; :func:`sensor_model`, :func:`detectability`,
:func:`design_observer` and :func:`with_controller`."""

import importlib
from typing import TYPE_CHECKING, Any

from geograsp.analysis.decoupling import VstarTest, theorem1_subspace, vstar_test
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.structure import (
    Classification,
    Hypothesis,
    InternalForces,
    RigidBody,
    classify,
    hypothesis_h1,
    hypothesis_h2,
    internal_forces,
    rigid_body,
)

_LAZY = {
    "synthesize": "geograsp.analysis.synthesis",
    "baseline": "geograsp.analysis.synthesis",
    "Controller": "geograsp.analysis.synthesis",
    "GraspAnalysis": "geograsp.analysis.result",
    "format_analysis": "geograsp.analysis.report",
    "analysis_to_json": "geograsp.analysis.report",
    "grasp_squeeze": "geograsp.analysis.squeeze",
    "sensor_model": "geograsp.analysis.sensors",
    "detectability": "geograsp.analysis.sensors",
    "design_observer": "geograsp.analysis.observer",
    "with_controller": "geograsp.analysis.observer",
}

if TYPE_CHECKING:
    from geograsp.analysis.observer import design_observer, with_controller
    from geograsp.analysis.report import analysis_to_json, format_analysis
    from geograsp.analysis.result import GraspAnalysis
    from geograsp.analysis.sensors import detectability, sensor_model
    from geograsp.analysis.squeeze import grasp_squeeze
    from geograsp.analysis.synthesis import Controller, baseline, synthesize


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'geograsp.analysis' has no attribute {name!r}")


__all__ = [
    "Classification",
    "Controller",
    "GraspAnalysis",
    "Hypothesis",
    "InternalForces",
    "LinearModel",
    "RigidBody",
    "VstarTest",
    "analysis_to_json",
    "baseline",
    "classify",
    "design_observer",
    "detectability",
    "format_analysis",
    "grasp_squeeze",
    "hypothesis_h1",
    "hypothesis_h2",
    "internal_forces",
    "rigid_body",
    "sensor_model",
    "synthesize",
    "theorem1_subspace",
    "vstar_test",
    "with_controller",
]
