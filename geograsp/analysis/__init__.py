"""Analysis stage: linearized model, structure, internal forces, rigid-body motions, H1/H2,
decoupling subspaces (and, in later modules, repair and synthesis)."""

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

__all__ = [
    "Classification",
    "Hypothesis",
    "InternalForces",
    "LinearModel",
    "RigidBody",
    "VstarTest",
    "classify",
    "hypothesis_h1",
    "hypothesis_h2",
    "internal_forces",
    "rigid_body",
    "theorem1_subspace",
    "vstar_test",
]
