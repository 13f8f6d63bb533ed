r"""Structural analysis of a grasp: classes, internal forces, rigid-body motions, H1/H2.

All functions take the grasp matrices (``J`` t × nv, ``G`` d × t, ``K`` t × t, ``Mo`` d × d) and
return orthonormal bases; rank decisions follow :mod:`geograsp.subspace` (one SVD, tolerance
relative to the operand's largest singular value).

* Reachable internal forces (paper eq. 2–3): :math:`\mathcal{R}_{ti} = \operatorname{im}
  (P_{NG} K J)`, :math:`P_{NG} = I - K G^T (G K G^T)^{+} G` (the projector onto
  :math:`\ker G` along :math:`\operatorname{im}(K G^T)`), :math:`E_{ti} = P_{NG} C_t`.
* Rigid-body motions (eq. 4): :math:`\Gamma = \ker[J\ -G^T]`; the object part of the coordinated
  motions is :math:`\operatorname{im}\Gamma_{uc} = (G^T)^{-1}(\operatorname{im}J) \ominus
  \ker G^T`, the complement taken in the kinetic-energy metric ``Mo`` (Euclidean for
  ``Mo = I``, the paper's), which does not depend on the basis of :math:`\Gamma` nor on the
  units; :math:`E_{uc}` (eq. 5) is the projector onto it acting on :math:`\delta u`.
* H1: :math:`\ker G^T = 0`; margin ``σ_d(G)/σ_1(G)``.
* H2: :math:`\ker\Gamma_{uc}^T` is :math:`M_o^{-1} G K G^T`-invariant; residual
  :math:`\|(I-P_N) L N\|_2/\|L\|_2` with ``N`` an orthonormal basis of :math:`\ker\Gamma_{uc}^T`.


The names are defined in ``ranks`` (rank decisions, classes, rigid-body motions), ``forces``
(internal forces) and ``hypotheses`` (H1, H2, damping, E_uc) and importable from here."""

from __future__ import annotations

from geograsp.analysis.forces import InternalForces, internal_force_projector, internal_forces
from geograsp.analysis.hypotheses import (
    Hypothesis,
    grasp_rigid_body,
    hypothesis_h1,
    hypothesis_h2,
    object_metric_complement,
    object_motion_output,
    proportional_damping,
)
from geograsp.analysis.ranks import (
    H_TOL,
    Classification,
    Kernels,
    RigidBody,
    UnitScales,
    classify,
    kernels,
    rigid_body,
)

__all__ = [
    "H_TOL",
    "Classification",
    "Hypothesis",
    "InternalForces",
    "Kernels",
    "RigidBody",
    "UnitScales",
    "classify",
    "grasp_rigid_body",
    "hypothesis_h1",
    "hypothesis_h2",
    "internal_force_projector",
    "internal_forces",
    "kernels",
    "object_metric_complement",
    "object_motion_output",
    "proportional_damping",
    "rigid_body",
]
