r"""Structural analysis of a grasp: classes, internal forces, rigid-body motions, H1/H2.

All functions take the grasp matrices (``J`` t × nv, ``G`` d × t, ``K`` t × t, ``Mo`` d × d) and
return orthonormal bases; rank decisions follow :mod:`geograsp.subspace` (one SVD, tolerance
relative to the operand's largest singular value).

* Reachable internal forces (paper eq. 2–3): :math:`\mathcal{R}_{ti} = \operatorname{im}
  (P_{NG} K J)`, :math:`P_{NG} = I - K G^T (G K G^T)^{+} G` (the projector onto
  :math:`\ker G` along :math:`\operatorname{im}(K G^T)`), :math:`E_{ti} = P_{NG} C_t`.
* Rigid-body motions (eq. 4): :math:`\Gamma = \ker[J\ -G^T]`; the object part of the coordinated
  motions is :math:`\operatorname{im}\Gamma_{uc} = (G^T)^{-1}(\operatorname{im}J) \ominus
  \ker G^T`, which does not depend on the basis of :math:`\Gamma`; :math:`E_{uc}` (eq. 5) is
  the orthogonal projector onto it acting on :math:`\delta u`.
* H1: :math:`\ker G^T = 0`; margin ``σ_d(G)/σ_1(G)``.
* H2: :math:`\ker\Gamma_{uc}^T` is :math:`M_o^{-1} G K G^T`-invariant; residual
  :math:`\|(I-P_N) L N\|_2/\|L\|_2` with ``N`` an orthonormal basis of :math:`\ker\Gamma_{uc}^T`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from geograsp import subspace as ss
from geograsp.analysis.linear import LinearModel

Array = np.ndarray


def _nrm(M: Array) -> float:
    """``‖M‖₂`` floored away from zero, for relative residuals."""
    return max(float(np.linalg.norm(M, 2)), 1e-300)


H_TOL: float = 1e-7
"""Default tolerance on the H1 margin and the H2 residual (relative quantities)."""


@dataclass(frozen=True)
class Classification:
    """The five structural classes of a grasp (Prattichizzo–Bicchi) with their dimensions."""

    dim_ker_J: int
    dim_ker_GT: int
    dim_ker_G: int
    dim_ker_JT: int
    dim_ker_JT_cap_ker_G: int

    @property
    def redundant(self) -> bool:
        """``ker J ≠ 0``: joint motions that move no contact point."""
        return self.dim_ker_J > 0

    @property
    def indeterminate(self) -> bool:
        """``ker Gᵀ ≠ 0``: object motions that move no contact point."""
        return self.dim_ker_GT > 0

    @property
    def graspable(self) -> bool:
        """``ker G ≠ 0``: internal (self-balanced) contact forces exist."""
        return self.dim_ker_G > 0

    @property
    def defective(self) -> bool:
        """``ker Jᵀ ≠ 0``: contact forces that no joint torque can command."""
        return self.dim_ker_JT > 0

    @property
    def hyperstatic(self) -> bool:
        """``ker Jᵀ ∩ ker G ≠ 0``: internal forces that the joints cannot control."""
        return self.dim_ker_JT_cap_ker_G > 0


@dataclass(frozen=True)
class Kernels:
    """The grasp's rank decisions, made once: one full SVD of ``J`` and one of ``G``, and the
    principal angles between ``im J`` and ``im Gᵀ``. Every dimension and basis of the analysis
    is derived from these, so one grasp has one rank per operator (the classification, H1, the
    internal forces and the rigid-body motions cannot disagree).

    Attributes:
        J, JT, G, GT: orthonormal bases of ``ker J``, ``ker Jᵀ``, ``ker G``, ``ker Gᵀ``.
        im_J: t × rank J orthonormal basis of ``im J``; ``row_J`` (nv × rank J) and
            ``sigma_J`` the rest of J's SVD (``J⁺ = row_J diag(1/σ) im_Jᵀ``).
        im_GT: t × rank G orthonormal basis of ``im Gᵀ`` (G's right singular vectors).
        im_G: d × rank G left singular vectors of G; ``sigma_G`` its singular values (all).
        rank_J, rank_G: the two rank decisions (threshold ``rtol·σ_max``).
        shared: the decision on the sines of the principal angles between ``im J`` and
            ``im Gᵀ`` (threshold ``rtol``; the sines are scale-free): its rank is
            ``rank G − dim(im J ∩ im Gᵀ)``.
        shared_basis: rank G × c orthonormal coordinates, in ``im_GT``, of ``im J ∩ im Gᵀ``.
    """

    J: Array
    JT: Array
    G: Array
    GT: Array
    im_J: Array
    row_J: Array
    sigma_J: Array
    im_GT: Array
    im_G: Array
    sigma_G: Array
    rank_J: ss.RankDecision
    rank_G: ss.RankDecision
    shared: ss.RankDecision
    shared_basis: Array

    @property
    def dim_shared(self) -> int:
        """``dim(im J ∩ im Gᵀ)``: the coordinated rigid-body motions."""
        return int(self.shared_basis.shape[1])


def _svd_decided(M: Array, rtol: float, name: str) -> tuple[Array, Array, Array, ss.RankDecision]:
    rows, cols = M.shape
    if M.size == 0:
        return np.eye(rows), np.zeros(0), np.eye(cols), ss.decide_rank(np.zeros(0), 0.0, rtol, name)
    U, s, Vt = np.linalg.svd(M, full_matrices=True)
    return U, s, Vt, ss.decide_rank(s, float(s[0]), rtol, name)


def kernels(J: Array, G: Array, rtol: float = ss.RTOL) -> Kernels:
    """The grasp's rank decisions and the bases derived from them (see :class:`Kernels`).

    Raises:
        NumericalError: a rank of J or G, or the dimension of ``im J ∩ im Gᵀ``, is ambiguous at
            this conditioning (:func:`geograsp.subspace.decide_rank`).
    """
    UJ, sJ, VJt, dJ = _svd_decided(J, rtol, "J")
    UG, sG, VGt, dG = _svd_decided(G, rtol, "G")
    rJ, rG = dJ.rank, dG.rank
    im_J, im_GT = UJ[:, :rJ], VGt[:rG].T
    t = J.shape[0]
    if rG and rJ < t:
        # sines of the principal angles between im Gᵀ and im J: σ((I − P_J) V_G)
        _, ssh, Vsht = np.linalg.svd(im_GT - im_J @ (im_J.T @ im_GT), full_matrices=True)
        shared = ss.decide_rank(ssh, 1.0, rtol, "(I − P_J) Gᵀ (the angles between im J and im Gᵀ)")
        shared_basis = Vsht[shared.rank :].T.copy()
    else:
        # im J is the whole force space (or im Gᵀ = 0): im J ∩ im Gᵀ = im Gᵀ
        shared = ss.RankDecision("(I − P_J) Gᵀ", 0, rtol, 1.0, float("inf"), 0.0)
        shared_basis = np.eye(rG)
    return Kernels(
        J=VJt[rJ:].T.copy(),
        JT=UJ[:, rJ:].copy(),
        G=VGt[rG:].T.copy(),
        GT=UG[:, rG:].copy(),
        im_J=im_J.copy(),
        row_J=VJt[:rJ].T.copy(),
        sigma_J=sJ,
        im_GT=im_GT.copy(),
        im_G=UG[:, :rG].copy(),
        sigma_G=sG,
        rank_J=dJ,
        rank_G=dG,
        shared=shared,
        shared_basis=shared_basis,
    )


def classify(
    J: Array, G: Array, rtol: float = ss.RTOL, ker: Kernels | None = None
) -> Classification:
    """Dimensions of ``ker J``, ``ker Gᵀ``, ``ker G``, ``ker Jᵀ`` and ``ker Jᵀ ∩ ker G``
    (``ker``: the kernels when already computed).

    ``ker Jᵀ ∩ ker G = (im J + im Gᵀ)^⊥``, so its dimension is ``t − rank J − rank G +
    dim(im J ∩ im Gᵀ)``: the same three decisions as the rest of the analysis."""
    k = ker if ker is not None else kernels(J, G, rtol)
    t = J.shape[0]
    return Classification(
        dim_ker_J=k.J.shape[1],
        dim_ker_GT=k.GT.shape[1],
        dim_ker_G=k.G.shape[1],
        dim_ker_JT=k.JT.shape[1],
        dim_ker_JT_cap_ker_G=t - k.rank_J.rank - k.rank_G.rank + k.dim_shared,
    )


def internal_force_projector(G: Array, K: Array, ker_G: Array | None = None) -> Array:
    """``P_NG = I − K Gᵀ (G K Gᵀ)⁺ G``: projector onto ``ker G`` along ``im(K Gᵀ)``.

    Computed as ``N (Nᵀ K⁻¹ N)⁻¹ Nᵀ K⁻¹`` with ``N`` an orthonormal basis of ``ker G`` (the same
    projector: it fixes ``N`` and annihilates ``K Gᵀ``), so it uses the grasp's one rank
    decision of G instead of a second one inside a pseudo-inverse; 0 when ``ker G = 0``."""
    N = ker_G if ker_G is not None else kernels(np.zeros((K.shape[0], 0)), G).G
    t = K.shape[0]
    if N.shape[1] == 0:
        return np.zeros((t, t))
    KiN = _spd_solve(K, N)  # K⁻¹ N
    W = np.linalg.inv(N.T @ KiN)  # (Nᵀ K⁻¹ N)⁻¹, SPD
    return np.asarray(N @ (W @ KiN.T))  # Nᵀ K⁻¹ = (K⁻¹ N)ᵀ, K symmetric


def _spd_solve(K: Array, X: Array) -> Array:
    """``K⁻¹ X`` for a symmetric positive definite ``K`` (Cholesky; LU when it is not SPD)."""
    try:
        c = sla.cho_factor(K, check_finite=False)
        return np.asarray(sla.cho_solve(c, X, check_finite=False))
    except np.linalg.LinAlgError:
        return np.asarray(np.linalg.solve(K, X))


@dataclass(frozen=True)
class InternalForces:
    """Reachable internal forces ``R_ti = im(P_NG K J)`` and what a grasp cannot squeeze.

    Attributes:
        P_NG: t × t projector onto ker G along im(K Gᵀ).
        basis: t × k orthonormal basis of R_ti (force components in contact-frame axes).
        unreachable: orthonormal basis of the internal forces not reachable
            (the orthogonal complement of R_ti inside ker G).
        E_ti: t × n output matrix ``P_NG C_t`` (eq. 2), when built from a linear model.
        rank: the rank decision of ``Nᵀ J`` (``N`` a basis of ker G) that sets ``dim R_ti``.
        output_basis: t × k orthonormal basis of ``im E_ti`` (``= R_ti`` under proportional
            damping; larger when ``B ≠ βK``), decided block by block (see
            :func:`internal_forces`); None without ``C_t``.
    """

    P_NG: Array
    basis: Array
    unreachable: Array
    E_ti: Array | None
    rank: ss.RankDecision | None = None
    output_basis: Array | None = None

    @property
    def dim(self) -> int:
        """``dim R_ti``."""
        return int(self.basis.shape[1])

    def residual(self, G: Array) -> float:
        """``‖G · basis‖₂ / ‖G‖₂``: how far the basis is from being internal (≈ 0)."""
        return float(np.linalg.norm(G @ self.basis, 2) / _nrm(G))


def internal_forces(
    J: Array,
    G: Array,
    K: Array,
    C_t: Array | None = None,
    rtol: float = ss.RTOL,
    ker_G: Array | None = None,
    B: Array | None = None,
) -> InternalForces:
    r"""Reachable internal forces of eq. (2)–(3) (``ker_G``: a basis of ker G when known;
    ``B``: the damping, for the rank of ``im E_ti`` when it is not proportional).

    With ``N`` an orthonormal basis of ``ker G``, :math:`P_{NG} K J = N W N^T J` with
    :math:`W = (N^T K^{-1} N)^{-1}` invertible, so :math:`\mathcal{R}_{ti} = N W
    \operatorname{im}(N^T J)`: its dimension is ``rank(Nᵀ J)``, decided relative to
    ``‖J‖₂`` (never relative to the product itself, which is zero up to rounding when no
    internal force is reachable), and ``dim R_ti ≤ dim ker G`` by construction."""
    t = K.shape[0]
    N = ker_G if ker_G is not None else kernels(J, G, rtol).G
    g = N.shape[1]
    P = internal_force_projector(G, K, N)
    E = P @ C_t if C_t is not None else None
    if g == 0:
        none = np.zeros((t, 0))
        return InternalForces(P, none, N.copy(), E, None, none if C_t is not None else None)
    KiN = _spd_solve(K, N)
    W = np.linalg.inv(N.T @ KiN)  # (Nᵀ K⁻¹ N)⁻¹
    nJ = _nrm(J) if J.size else 1.0
    NJ = N.T @ J / nJ
    U, s, _ = np.linalg.svd(NJ, full_matrices=True)
    dec = ss.decide_rank(s, 1.0, rtol, "Nᵀ J (the joints' reach into ker G)")
    Q, _ = np.linalg.qr(W @ U[:, : dec.rank])
    # ker G ∩ R_ti⊥ = {N a : (N Q)ᵀ N a = 0} = N · (im Q)⊥ in R^g
    Qc = np.linalg.qr(Q, mode="complete")[0][:, dec.rank :] if dec.rank else np.eye(g)
    out = _output_basis(N, W, NJ, J, G, K, B, rtol) if C_t is not None else None
    return InternalForces(P, N @ Q, N @ Qc, E, dec, out)


def _output_basis(
    N: Array, W: Array, NJ: Array, J: Array, G: Array, K: Array, B: Array | None, rtol: float
) -> Array:
    r""":math:`\operatorname{im}E_{ti} = N W \operatorname{im}[N^TJ,\ N^T K^{-1}B J,\
    N^T K^{-1}B G^T]` (``P_NG K Gᵀ = 0``), each block divided by the norms of its operands
    (``‖J‖``; ``‖K⁻¹B‖ ‖J‖``; ``‖K⁻¹B‖ ‖G‖``), so the rank decision mixes no units and a
    block that is zero up to rounding (``K⁻¹B = β I`` makes the last one ``β NᵀGᵀ ≈ 0``) stays
    zero. Without ``B`` (or with ``B = β K``) it is ``R_ti``."""
    blocks = [NJ]
    if B is not None and np.any(B):
        KiB = _spd_solve(K, B)
        beta = float(np.trace(KiB)) / KiB.shape[0]
        if np.linalg.norm(KiB - beta * np.eye(KiB.shape[0])) > 1e-12 * np.linalg.norm(KiB):
            sKB = _nrm(KiB)
            blocks.append(N.T @ KiB @ J / (sKB * _nrm(J)))
            blocks.append(N.T @ KiB @ G.T / (sKB * _nrm(G)))
    U, s, _ = np.linalg.svd(np.hstack(blocks), full_matrices=False)
    r = ss.decide_rank(s, 1.0, rtol, "E_ti (the internal-force output)").rank
    Q, _ = np.linalg.qr(W @ U[:, :r])
    return np.asarray(N @ Q)


@dataclass(frozen=True)
class RigidBody:
    """Rigid-body motions ``Γ = ker [J  −Gᵀ]`` split as in eq. (4).

    Attributes:
        Gamma_r: nv × r basis of ker J (redundant joint motions).
        Gamma_qc: nv × k joint part of the coordinated motions (``J Γ_qc = Gᵀ Γ_uc``).
        Gamma_uc: d × k orthonormal basis of the object part of the coordinated motions.
        Gamma_i: d × i basis of ker Gᵀ (indeterminate object motions).
        E_uc: d × n output matrix of eq. (5), ``Γ_uc^P [0 I 0 0]``, when a state size is known.
    """

    Gamma_r: Array
    Gamma_qc: Array
    Gamma_uc: Array
    Gamma_i: Array
    E_uc: Array | None

    @property
    def dim_coordinated(self) -> int:
        """``dim im Γ_uc``."""
        return int(self.Gamma_uc.shape[1])

    def residual(self, J: Array, G: Array) -> float:
        """``‖J Γ_qc − Gᵀ Γ_uc‖₂`` relative to ``‖[J −Gᵀ]‖₂`` (≈ 0)."""
        if self.Gamma_uc.shape[1] == 0:
            return 0.0
        S = np.hstack([J, -G.T])
        return float(np.linalg.norm(J @ self.Gamma_qc - G.T @ self.Gamma_uc, 2) / _nrm(S))


def rigid_body(
    J: Array,
    G: Array,
    nv_offset: int | None = None,
    rtol: float = ss.RTOL,
    ker: Kernels | None = None,
) -> RigidBody:
    r"""Rigid-body motions of eq. (4) and the rigid-body output ``E_uc`` of eq. (5).

    The object part of the coordinated motions is :math:`\operatorname{im}\Gamma_{uc} =
    \{\delta u \in \operatorname{im} G : G^T\delta u \in \operatorname{im} J\}`: with
    :math:`G = U_G \Sigma V_G^T` (rank part) and ``b`` a basis of the vectors of ``im Gᵀ`` that
    lie in ``im J`` (principal angles with zero sine, :class:`Kernels`),
    :math:`\Gamma_{uc} = \operatorname{orth}(U_G \Sigma^{-1} b)` and
    :math:`\Gamma_{qc} = J^+ G^T \Gamma_{uc}`. So ``dim Γ_uc = dim(im J ∩ im Gᵀ) ≤ rank J`` and
    ``dim Γ = dim ker J + dim ker Gᵀ + dim Γ_uc`` hold by construction.

    ``nv_offset`` (the robot's nv) sets the state layout for ``E_uc``; by default ``J``'s width.
    ``ker``: the grasp's kernels when already computed.
    """
    k = ker if ker is not None else kernels(J, G, rtol)
    nv = J.shape[1]
    d = G.shape[0]
    c = k.dim_shared
    if c:
        rG = k.rank_G.rank
        Guc, _ = np.linalg.qr(k.im_G @ (k.shared_basis / k.sigma_G[:rG, None]))
        # J⁺ Gᵀ Γ_uc through J's own decided rank (lstsq would decide it again)
        rJ = k.rank_J.rank
        Gqc = k.row_J @ ((k.im_J.T @ (G.T @ Guc)) / k.sigma_J[:rJ, None])
    else:
        Guc, Gqc = np.zeros((d, 0)), np.zeros((nv, 0))
    nvo = nv if nv_offset is None else nv_offset
    n = 2 * (nvo + d)
    E = np.zeros((d, n))
    E[:, nvo : nvo + d] = Guc @ Guc.T
    return RigidBody(Gamma_r=k.J, Gamma_qc=Gqc, Gamma_uc=Guc, Gamma_i=k.GT, E_uc=E)


@dataclass(frozen=True)
class Hypothesis:
    """A hypothesis of Theorem 1 with its numeric margin (H1) or residual (H2)."""

    holds: bool
    value: float
    tol: float


def hypothesis_h1(G: Array, tol: float = ss.RTOL, ker: Kernels | None = None) -> Hypothesis:
    """H1, ``ker Gᵀ = 0``: margin ``σ_d(G)/σ_1(G)``; it holds exactly when the grasp's rank
    decision of G (threshold ``tol·σ_1``, the analysis' ``rtol``) finds ``ker Gᵀ = 0``, so H1
    and the classification's ``dim ker Gᵀ`` never disagree."""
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
    res = float(np.linalg.norm(LN - N @ (N.T @ LN), 2) / _nrm(Lt))
    return Hypothesis(holds=res <= tol, value=res, tol=tol)


def proportional_damping(K: Array, B: Array, tol: float = H_TOL) -> Hypothesis:
    """Theorem 1's damping assumption ``B = β K`` with one ``β`` for the whole grasp: residual
    ``‖B − βK‖_F / ‖B‖_F ≤ tol`` with the best ``β = ⟨B, K⟩ / ⟨K, K⟩`` (0 for ``B = 0``).
    Per-contact ratios that differ break the section-7 construction (its subspace is then not
    controlled invariant); the V* route does not need the assumption."""
    nb = float(np.linalg.norm(B))
    if nb == 0.0:
        return Hypothesis(True, 0.0, tol)
    beta = float(np.vdot(B, K) / max(float(np.vdot(K, K)), 1e-300))
    res = float(np.linalg.norm(B - beta * K) / nb)
    return Hypothesis(holds=res <= tol, value=res, tol=tol)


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


__all__ = [
    "H_TOL",
    "Classification",
    "Hypothesis",
    "InternalForces",
    "Kernels",
    "RigidBody",
    "classify",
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
