"""The hypotheses of Theorem 1: H1 (ker G^T = 0), H2 in the kinetic-energy metric, proportional
damping; and the rigid-body output E_uc."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.ranks import (
    H_TOL,
    Kernels,
    RigidBody,
    UnitScales,
    _nrm,
    kernels,
    rigid_body,
)

Array = np.ndarray


@dataclass(frozen=True)
class Hypothesis:
    """A hypothesis of Theorem 1 and the number it was decided on; what ``value`` and ``tol``
    are depends on the hypothesis:

    - ``H1`` (``ker Gᵀ = 0``): ``value`` the margin ``σ_d(G̃)/σ_1(G̃)``, holds when the rank
      decision at ``tol`` (the analysis' ``rtol``) finds no kernel (a margin: larger is safer;
      ``G̃`` has moment rows over the grasp's length, so the margin is unit-free);
    - ``H2`` and ``damping`` (proportional damping ``B = βK``) and ``theorem1`` (its subspace
      controlled invariant): ``value`` a relative residual, holds when ``value ≤ tol``;
    - ``actuated``: ``value`` the actuators, ``tol`` the robot coordinates (holds when every
      coordinate has its own actuator and no spring or damper of its own).
    """

    holds: bool
    value: float
    tol: float


def hypothesis_h1(G: Array, tol: float = ss.RTOL, ker: Kernels | None = None) -> Hypothesis:
    """H1, ``ker Gᵀ = 0``: margin ``σ_d(G)/σ_1(G)`` of the ``G`` the rank was decided on (with
    the analysis' kernels, ``G̃`` in one unit, :class:`~geograsp.analysis.ranks.UnitScales`:
    the margin is then the same in every unit system); it holds exactly when that rank
    decision (threshold ``tol·σ_1``, the analysis' ``rtol``) finds ``ker Gᵀ = 0``, so H1 and
    the classification's ``dim ker Gᵀ`` never disagree."""
    if ker is None:
        ker = kernels(np.zeros((G.shape[1], 0)), G, tol)
    s = ker.sigma_G
    d = G.shape[0]
    margin = float(s[d - 1] / s[0]) if s.size >= d and s[0] > 0 else 0.0
    return Hypothesis(holds=ker.GT.shape[1] == 0, value=margin, tol=tol)


def _object_metric(Mo: Array) -> Array:
    """``C`` with ``Mo = C Cᵀ`` (Cholesky): ``ũ = Cᵀ u`` are object-motion coordinates in which
    the kinetic-energy metric is Euclidean. A change of units ``u' = D u`` (D diagonal) gives
    ``C' = D⁻¹ C`` up to one common factor, so ``ũ`` does not depend on the units."""
    return np.linalg.cholesky(0.5 * (Mo + Mo.T))


def object_metric_complement(Mo: Array, Gamma: Array) -> Array:
    """Basis of the ``Mo``-orthogonal complement of ``im Γ`` (object motions doing no
    kinetic-energy work against it): ``{u : Γᵀ Mo u = 0}``; for ``Mo = I`` the paper's
    ``ker Γᵀ``. Unlike the Euclidean complement it is the same subspace in every unit system
    (metres and radians are not mixed by a metric that has no physical meaning)."""
    d = Mo.shape[0]
    if Gamma.shape[1] == 0:
        return np.eye(d)
    C = _object_metric(Mo)
    Nt = ss.complement(C.T @ Gamma)  # Euclidean complement in ũ = Cᵀ u
    return np.asarray(np.linalg.solve(C.T, Nt))


def hypothesis_h2(G: Array, K: Array, Mo: Array, Gamma_uc: Array, tol: float = H_TOL) -> Hypothesis:
    r"""H2: the complement of the coordinated object motions is ``L = Mo⁻¹ G K Gᵀ``-invariant.

    The paper writes it ``ker Γ_ucᵀ`` (its case study has ``Mo = I``); the complement is taken
    in the kinetic-energy metric (:func:`object_metric_complement`), so that the hypothesis,
    and its residual, are the same in every unit system. In ``ũ = Cᵀ u`` (``Mo = C Cᵀ``) the map
    is ``L̃ = C⁻¹ G K Gᵀ C⁻ᵀ`` (symmetric) and the complement ``Ñ`` Euclidean; the residual is
    ``‖(I − P_Ñ) L̃ Ñ‖₂ / ‖L̃‖₂ ≤ tol``. (With ``L̃`` symmetric, H2 also says ``im Γ_uc`` is
    L-invariant.)"""
    C = _object_metric(Mo)
    Lt = np.linalg.solve(C, np.linalg.solve(C, G @ K @ G.T).T).T  # C⁻¹ GKGᵀ C⁻ᵀ
    Lt = 0.5 * (Lt + Lt.T)
    N = ss.complement(C.T @ Gamma_uc) if Gamma_uc.shape[1] else np.eye(G.shape[0])
    if N.shape[1] == 0:
        return Hypothesis(True, 0.0, tol)
    LN = Lt @ N
    res = float(norm2(LN - N @ (N.T @ LN)) / _nrm(Lt))
    return Hypothesis(holds=res <= tol, value=res, tol=tol)


def proportional_damping(
    K: Array, B: Array, tol: float = H_TOL, c: Array | None = None
) -> Hypothesis:
    """Theorem 1's damping assumption ``B = β K`` with one ``β`` for the whole grasp: residual
    ``‖B − βK‖_F / ‖B‖_F ≤ tol`` with the best ``β = ⟨B, K⟩ / ⟨K, K⟩`` (0 for ``B = 0``).
    Per-contact ratios that differ break the section-7 construction (its subspace is then not
    controlled invariant); the V* route does not need the assumption.

    ``c``: the contact rows' unit scales (:class:`~geograsp.analysis.ranks.UnitScales`, ``ℓ``
    [m] on moment rows): the residual is then measured on ``diag(c)⁻¹ K diag(c)⁻¹`` and the
    same of ``B``, the same in every unit system. As they are, torsion entries [N·m/rad]
    weigh 1e-6 of force entries [N/m] in millimetres: a soft-finger hug whose torsion damping
    alone was not proportional held the hypothesis in millimetres (2e-8) and failed it in
    metres (1e-2)."""
    if c is not None:
        w = 1.0 / np.outer(c, c)
        K, B = K * w, B * w
    nb = float(np.linalg.norm(B))
    if nb == 0.0:
        return Hypothesis(True, 0.0, tol)
    beta = float(np.vdot(B, K) / max(float(np.vdot(K, K)), 1e-300))
    res = float(np.linalg.norm(B - beta * K) / nb)
    return Hypothesis(holds=res <= tol, value=res, tol=tol)


def grasp_rigid_body(
    lin: LinearModel, rtol: float = ss.RTOL, ker: Kernels | None = None
) -> RigidBody:
    """The rigid-body motions of ``lin`` as :func:`~geograsp.analysis.analyze.analyze` decides
    them (it calls this with its kernels ``ker``): ranks in the grasp's unit scales
    (:class:`~geograsp.analysis.ranks.UnitScales`) and the object part ``Mo``-orthogonal to
    ``ker Gᵀ``, so the same in every unit system (the simulations measure ``e_uc`` with it)."""
    if ker is None:
        metric = UnitScales.of(lin.J, lin.G, lin.prismatic, lin.B_in, lin.length)
        ker = kernels(lin.J, lin.G, rtol, metric)
    return rigid_body(lin.J, lin.G, rtol=rtol, ker=ker, Mo=lin.Mo)


def object_motion_output(lin: LinearModel, rb: RigidBody) -> Array:
    """``E_uc`` for the state layout of ``lin``: the object displacement's component along
    ``Γ_uc``, projected along its kinetic-energy complement,
    ``Γ (Γᵀ Mo Γ)⁻¹ Γᵀ Mo`` (the paper's ``Γ Γᵀ`` for ``Mo = I``), so that ``ker E_uc`` is the
    same subspace in every unit system."""
    E = np.zeros((lin.d, lin.n))
    Gm = rb.Gamma_uc
    if Gm.shape[1]:
        MG = lin.Mo @ Gm
        E[:, lin.slices()["du"]] = Gm @ np.linalg.solve(Gm.T @ MG, MG.T)
    return E
