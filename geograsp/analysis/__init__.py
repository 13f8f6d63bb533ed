"""Analysis stage: linearized model, structure, internal forces, rigid-body motions, H1/H2,
decoupling subspaces, repair, the squeeze, synthesis and observers.

:func:`analyze` is here, the function (imported with the package, so that its module, which
has the same name, never takes its place as the package's attribute). Besides the names below,
the design's are here, loaded on first use: :func:`synthesize`, :func:`baseline` and
:class:`Controller`; :class:`GraspAnalysis`, :func:`format_analysis` and
:func:`analysis_to_json`; :func:`grasp_squeeze`; :func:`sensor_model`, :func:`detectability`,
:func:`design_observer` and :func:`with_controller`."""

from typing import TYPE_CHECKING

from geograsp._lazy import lazy_names

# (first: the from-import binds the package's ``analyze`` to the function after the import of
# its module had bound it to the module, and later imports of the module leave it so)
from geograsp.analysis.analyze import analyze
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

_LAZY = {  # module: the names it hands out here
    "geograsp.analysis.synthesis": ("synthesize", "baseline", "Controller"),
    "geograsp.analysis.result": ("GraspAnalysis",),
    "geograsp.analysis.report": ("format_analysis", "analysis_to_json"),
    "geograsp.analysis.squeeze": ("grasp_squeeze",),
    "geograsp.analysis.sensors": ("sensor_model", "detectability"),
    "geograsp.analysis.observer": ("design_observer", "with_controller"),
}

if TYPE_CHECKING:
    from geograsp.analysis.observer import design_observer, with_controller
    from geograsp.analysis.report import analysis_to_json, format_analysis
    from geograsp.analysis.result import GraspAnalysis
    from geograsp.analysis.sensors import detectability, sensor_model
    from geograsp.analysis.squeeze import grasp_squeeze
    from geograsp.analysis.synthesis import Controller, baseline, synthesize


__getattr__ = lazy_names(__name__, _LAZY)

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
    "analyze",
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
