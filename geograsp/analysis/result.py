"""The result of an analysis (GraspAnalysis) and the invariants it checks on itself before it is
returned."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geograsp.analysis.decoupling import VstarTest
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.repair import StiffnessRepair
from geograsp.analysis.structure import (
    Classification,
    Hypothesis,
    InternalForces,
    RigidBody,
)
from geograsp.errors import InputError, NumericalError, described, expect

Array = np.ndarray


@dataclass(frozen=True)
class SelfCheck:
    """One invariant a :class:`GraspAnalysis` verifies about itself: ``value ≤ tol`` (a
    residual) or, for an identity between dimensions, ``value`` 0 when it holds."""

    name: str
    value: float
    tol: float

    @property
    def ok(self) -> bool:
        """The check passed."""
        return bool(self.value <= self.tol)


CHECK_RTOL: float = 1e-7
"""Tolerance of the analysis' residual self-checks (relative residuals: ``‖G B‖/‖G‖``,
``‖J Γ_qc − Gᵀ Γ_uc‖/‖[J −Gᵀ]‖``, the V* friend's invariance residual); 100 times the rank
tolerance, which bounds what a correct basis can leave."""


@dataclass(frozen=True)
class GraspAnalysis:
    """Structure, internal forces, rigid-body motions, H1/H2, solvability, repair.

    ``damping`` is Theorem 1's third assumption, proportional damping ``B = βK``; ``checks``
    the invariants :func:`analyze` verified before returning (a failure is a
    :class:`~geograsp.errors.NumericalError`, never a silently wrong result)."""

    classification: Classification
    internal: InternalForces
    rigid: RigidBody
    E_uc: Array = field(repr=False)
    H1: Hypothesis
    H2: Hypothesis
    vstar: VstarTest = field(repr=False)
    repair: StiffnessRepair | None
    timings: dict[str, float]
    damping: Hypothesis = field(default_factory=lambda: Hypothesis(True, 0.0, 0.0))
    checks: tuple[SelfCheck, ...] = ()
    actuated: Hypothesis = field(default_factory=lambda: Hypothesis(True, 0.0, 0.0))
    """Every robot coordinate actuated, no joint springs (Theorem 1's setting; ``value``: the
    actuators, ``tol``: the robot coordinates)."""
    theorem1: Hypothesis = field(default_factory=lambda: Hypothesis(True, 0.0, 0.0))
    """Theorem 1's subspace is controlled invariant on the model's own ``A``
    (:func:`~geograsp.analysis.decoupling.theorem1_invariance`: tested on models with
    geometric-stiffness terms, which H2 does not see, where its other hypotheses hold)."""
    model_fingerprint: str = field(default="", repr=False, compare=False)
    """The :attr:`~geograsp.analysis.linear.LinearModel.fingerprint` of the model analysed
    ("" when unknown): a design is refused on another model (:meth:`require_model`)."""

    def __repr__(self) -> str:  # the verdicts; the fields hold the matrices
        c = self.classification
        kinds = ("redundant", "indeterminate", "graspable", "defective", "hyperstatic")
        classes = [k for k in kinds if getattr(c, k)]
        hyp = ", ".join(
            f"{k} {'holds' if getattr(self, k).holds else 'fails'}" for k in ("H1", "H2")
        )
        return (
            f"GraspAnalysis({' '.join(classes) or 'no structural class'}; dim R_ti "
            f"{self.internal.dim}, dim Γ_uc {self.rigid.dim_coordinated}; {hyp}; by H2 "
            f"{self.by_H2}, by V* {self.by_Vstar}; format_analysis(a) for the report)"
        )

    def of_model(self, lin: LinearModel) -> bool:
        """This is an analysis of ``lin`` (or of an unrecorded model)."""
        return self.model_fingerprint in ("", lin.fingerprint)

    def require_model(self, lin: LinearModel) -> GraspAnalysis:
        """This analysis when it is of ``lin``, else :class:`InputError` (a design on another
        model, e.g. the geometric linearization, failed deep inside, or silently held)."""
        if not self.of_model(lin):
            raise InputError(
                "analysis",
                described("an analysis of another linear model"),
                "analyze(lin) of the model the controller is designed on",
            )
        return self

    @property
    def by_H2(self) -> bool:
        """Decoupled control guaranteed by Theorem 1 (H1, H2, proportional damping and a fully
        actuated robot hold, and, with geometric-stiffness terms, its subspace is still
        controlled invariant: :attr:`theorem1`)."""
        return self.hypotheses_hold and self.theorem1.holds

    @property
    def hypotheses_hold(self) -> bool:
        """Theorem 1's hypotheses hold (H1, H2, proportional damping, full actuation)."""
        return self.H1.holds and self.H2.holds and self.damping.holds and self.actuated.holds

    @property
    def by_Vstar(self) -> bool:
        """Decoupled, stable control of every reachable internal force by the V* test."""
        return self.vstar.solvable and self.vstar.stable

    @property
    def solvable(self) -> bool:
        """Either route works."""
        return self.by_H2 or self.by_Vstar

    def check(self, lin: LinearModel) -> bool:
        """The analysis is of ``lin`` and its invariants hold on it again (:func:`self_checks`:
        the bases' residuals and orthonormality, the dimension identities), as
        :meth:`Controller.check` re-checks a design."""
        return self.of_model(lin) and all(c.ok for c in self_checks(lin, self))


def self_checks(
    lin: LinearModel, a: GraspAnalysis, tol: float = CHECK_RTOL
) -> tuple[SelfCheck, ...]:
    """The invariants of an analysis of ``lin`` (see :class:`SelfCheck`):

    * ``G B = 0`` for the internal-force basis and ``J Γ_qc = Gᵀ Γ_uc`` for the rigid-body one
      (relative residuals), orthonormal bases;
    * ``dim R_ti + dim unreachable = dim ker G``; ``dim Γ_uc ≤ rank J``; ``ker Jᵀ ∩ ker G`` no
      larger than either kernel; H1 ⇔ ``dim ker Gᵀ = 0``;
    * the V* friend keeps V* invariant (unless the V* verdict is withheld as ambiguous).
    """
    cl = a.classification
    rank_J = lin.nv - cl.dim_ker_J

    def ident(name: str, holds: bool) -> SelfCheck:
        return SelfCheck(name, 0.0 if holds else 1.0, 0.0)

    def orthonormal(M: Array) -> float:
        return float(np.max(np.abs(M.T @ M - np.eye(M.shape[1])))) if M.shape[1] else 0.0

    return (
        SelfCheck("internal forces: ‖G B‖/‖G‖", a.internal.residual(lin.G), tol),
        SelfCheck("internal forces: B orthonormal", orthonormal(a.internal.basis), tol),
        SelfCheck("rigid body: ‖J Γ_qc − Gᵀ Γ_uc‖/‖[J −Gᵀ]‖", a.rigid.residual(lin.J, lin.G), tol),
        SelfCheck("rigid body: Γ_uc orthonormal", orthonormal(a.rigid.Gamma_uc), tol),
        ident(
            "dim R_ti + dim unreachable = dim ker G",
            a.internal.dim + a.internal.unreachable.shape[1] == cl.dim_ker_G,
        ),
        ident("dim Γ_uc ≤ rank J", a.rigid.dim_coordinated <= rank_J),
        ident(
            "dim ker Jᵀ ∩ ker G ≤ min(dim ker Jᵀ, dim ker G)",
            0 <= cl.dim_ker_JT_cap_ker_G <= min(cl.dim_ker_JT, cl.dim_ker_G),
        ),
        ident("H1 ⇔ dim ker Gᵀ = 0", a.H1.holds == (cl.dim_ker_GT == 0)),
    ) + (
        # an ambiguous V* verdict claims no V* (neither solvable nor stable, and says why): the
        # subspace computed at a rank decision near its threshold need not be invariant to
        # 1e-7, and failing on it refused the whole analysis (a fuzzed Panda grasp: 5e-5)
        (SelfCheck("V* friend: invariance residual", a.vstar.friend.invariance_residual, tol),)
        if a.vstar.ambiguity is None
        else ()
    )


def _verified(a: GraspAnalysis) -> GraspAnalysis:
    """``a`` when every self-check passes, else a NumericalError naming the first failure."""
    for c in a.checks:
        if not c.ok:
            raise NumericalError(
                f"analysis self-check failed: {c.name} = {c.value:.3g} (tolerance {c.tol:g})"
            )
    return a


def checked_analysis(lin: object, analysis: object) -> GraspAnalysis | None:
    """What a design is handed: ``lin`` a :class:`LinearModel`, and ``analysis`` None (to be
    computed) or a :class:`GraspAnalysis` of that model (:meth:`GraspAnalysis.require_model`)."""
    expect(lin, LinearModel, "lin", "a LinearModel (gm.linearize())")
    if analysis is None:
        return None
    expect(analysis, GraspAnalysis, "analysis", "a GraspAnalysis (analyze(lin)) or None")
    assert isinstance(lin, LinearModel) and isinstance(analysis, GraspAnalysis)
    return analysis.require_model(lin)
