"""The grasp's rank decisions, made once (one SVD of J, one of G, the principal angles between im J
and im G^T), the five-way classification they give, and the rigid-body motions of eq. (4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp._arrays import svd as _svd

Array = np.ndarray


def _nrm(M: Array) -> float:
    """``‖M‖₂`` floored away from zero, for relative residuals."""
    return max(float(norm2(M)), 1e-300)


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
    U, s, Vt = _svd(M, full_matrices=True)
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
        _, ssh, Vsht = _svd(im_GT - im_J @ (im_J.T @ im_GT), full_matrices=True)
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
        return float(norm2(J @ self.Gamma_qc - G.T @ self.Gamma_uc) / _nrm(S))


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
