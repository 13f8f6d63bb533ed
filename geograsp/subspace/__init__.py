r"""Basile–Marro / Wonham subspace algebra on numpy arrays.

This module knows nothing about grasps. A *subspace* of :math:`\mathbb{R}^n` is represented by a
basis matrix: an ``n × k`` array whose columns span it. Every function accepts any basis
(orthonormal or not) and returns an orthonormal one; the zero subspace is ``n × 0`` (never a zero
column). Input matrices are passed as themselves (``B`` is the input matrix, not its image).

Rank decisions
--------------
Every rank decision is one SVD whose threshold is ``rtol`` times the scale of the operand that
the decision is about: ``σ_max`` for a lone matrix, ``‖A‖₂`` when a subspace is mapped by ``A``
(so the threshold does not shrink with the image of a nearly annihilated subspace). Before an
iterative algorithm runs, ``A`` is divided by ``‖A‖₂`` and ``B`` is replaced by an orthonormal
basis of its image, which leaves every controlled/conditioned invariant unchanged and makes the
thresholds independent of units. The default :data:`RTOL` is ``1e-9``; each function takes
``rtol`` to override it.

Stability decisions use a margin: an eigenvalue is *stable* when ``Re λ < -margin`` with
``margin = stab_rtol · ‖A‖₂`` (default :data:`STAB_RTOL` ``= 1e-8``), so a double zero computed
as ``-2e-31`` is not taken as stable.

Main objects (notation of Basile & Marro, *Controlled and Conditioned Invariants in Linear
System Theory*, 1992):

* ``reachable_subspace(A, B)`` :math:`= \langle A \mid \operatorname{im} B\rangle`;
* ``max_controlled_invariant(A, B, K)`` :math:`= \mathcal{V}^*`, the largest
  :math:`\mathcal{V} \subseteq \mathcal{K}` with :math:`A\mathcal{V} \subseteq \mathcal{V} +
  \operatorname{im}B`;
* ``min_conditioned_invariant(A, C, D)`` :math:`= \mathcal{S}^*`, the smallest
  :math:`\mathcal{S} \supseteq \operatorname{im}D` with :math:`A(\mathcal{S}\cap\mathcal{C})
  \subseteq \mathcal{S}`;
* ``controllability_subspace(A, B, V)`` :math:`= \mathcal{R}_\mathcal{V} = \mathcal{V} \cap
  \mathcal{S}^*(A, \mathcal{V}, \operatorname{im}B)`;
* ``friend(A, B, V)``: a feedback ``F`` with :math:`(A+BF)\mathcal{V}\subseteq\mathcal{V}` that
  assigns eigenvalues on :math:`\mathcal{R}_\mathcal{V}` and on the assignable part of
  :math:`\mathcal{X}/\mathcal{V}`.

Modules (each name is re-exported here; import from ``geograsp.subspace``):

* ``rank``: rank decisions (:func:`decide_rank`, :func:`rank_audit`), :func:`orth`,
  :func:`kernel`, input checks;
* ``algebra``: balancing, bases, complements, sums, intersections, images, projectors;
* ``invariants``: reachable subspaces, V*, S*, R_V, input selection;
* ``schur`` and ``placement``: eigenvalue assignment (:func:`place`);
* ``care`` and ``riccati``: Riccati equations (doubling, Schur) and :func:`lqr`;
* ``friends``: :func:`friend` and :class:`Friend`;
* ``zeros``: invariant zeros, stabilizability, disturbance decoupling;
* ``observers``: the unobservable subspace, detectability, Kalman and Luenberger observers.
"""

from __future__ import annotations

from geograsp.subspace.algebra import (
    basis,
    canonical_basis,
    complement,
    contains,
    image,
    intersection,
    invariance_residual,
    inverse_image,
    projector,
    subspace_distance,
    subspace_sum,
)
from geograsp.subspace.care import Closed
from geograsp.subspace.friends import (
    Friend,
    controllability_subspace,
    friend,
)
from geograsp.subspace.invariants import (
    controlled_invariance_residual,
    input_selection,
    is_controlled_invariant,
    max_controlled_invariant,
    max_invariant,
    min_conditioned_invariant,
    reachable_subspace,
)
from geograsp.subspace.observers import (
    Estimator,
    Observability,
    kalman,
    observability,
    observer_place,
)
from geograsp.subspace.placement import (
    PLACE_FAIL,
    PLACE_RTOL,
    butterworth,
    place,
    spectrum_error,
)
from geograsp.subspace.rank import (
    RANK_BAND,
    RTOL,
    STAB_RTOL,
    WEAK_INPUT_RTOL,
    RankAudit,
    RankDecision,
    decide_rank,
    format_eigs,
    kernel,
    orth,
    rank_audit,
)
from geograsp.subspace.riccati import (
    LQR_GAIN_BUDGET,
    LQR_MARGINS,
    Regulator,
    lqr,
    lqr_gain,
    time_scale,
)
from geograsp.subspace.zeros import (
    DecouplingTest,
    disturbance_decoupling,
    external_fixed_eigenvalues,
    internal_eigenvalues,
    invariant_zeros,
    is_externally_stabilizable,
    is_internally_stabilizable,
    is_stable,
    max_stabilizable_controlled_invariant,
    unmovable_unstable,
    unstable,
)

__all__ = [
    "LQR_GAIN_BUDGET",
    "LQR_MARGINS",
    "PLACE_FAIL",
    "PLACE_RTOL",
    "RANK_BAND",
    "RTOL",
    "STAB_RTOL",
    "WEAK_INPUT_RTOL",
    "Closed",
    "DecouplingTest",
    "Estimator",
    "Friend",
    "Observability",
    "RankAudit",
    "RankDecision",
    "Regulator",
    "basis",
    "butterworth",
    "canonical_basis",
    "complement",
    "contains",
    "controllability_subspace",
    "controlled_invariance_residual",
    "decide_rank",
    "disturbance_decoupling",
    "external_fixed_eigenvalues",
    "format_eigs",
    "friend",
    "image",
    "input_selection",
    "internal_eigenvalues",
    "intersection",
    "invariance_residual",
    "invariant_zeros",
    "inverse_image",
    "is_controlled_invariant",
    "is_externally_stabilizable",
    "is_internally_stabilizable",
    "is_stable",
    "kalman",
    "kernel",
    "lqr",
    "lqr_gain",
    "max_controlled_invariant",
    "max_invariant",
    "max_stabilizable_controlled_invariant",
    "min_conditioned_invariant",
    "observability",
    "observer_place",
    "orth",
    "place",
    "projector",
    "rank_audit",
    "reachable_subspace",
    "spectrum_error",
    "subspace_distance",
    "subspace_sum",
    "time_scale",
    "unmovable_unstable",
    "unstable",
]
