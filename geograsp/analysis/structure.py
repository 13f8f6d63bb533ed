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
    """Orthonormal bases of ``ker J``, ``ker Jᵀ``, ``ker G`` and ``ker Gᵀ`` from one full SVD of
    each matrix (the rank decision of ``ker M`` and ``ker Mᵀ`` is the same one: singular values
    ``≤ rtol·σ_max``)."""

    J: Array
    JT: Array
    G: Array
    GT: Array


def _both_kernels(M: Array, rtol: float) -> tuple[Array, Array]:
    rows, cols = M.shape
    if M.size == 0:
        return np.eye(cols), np.eye(rows)
    U, s, Vt = np.linalg.svd(M, full_matrices=True)
    r = int(np.sum(s > rtol * s[0])) if s[0] > 0 else 0
    return Vt[r:].T.copy(), U[:, r:].copy()


def kernels(J: Array, G: Array, rtol: float = ss.RTOL) -> Kernels:
    """The four kernels of a grasp (see :class:`Kernels`)."""
    kJ, kJT = _both_kernels(J, rtol)
    kG, kGT = _both_kernels(G, rtol)
    return Kernels(J=kJ, JT=kJT, G=kG, GT=kGT)


def classify(
    J: Array, G: Array, rtol: float = ss.RTOL, ker: Kernels | None = None
) -> Classification:
    """Dimensions of ``ker J``, ``ker Gᵀ``, ``ker G``, ``ker Jᵀ`` and ``ker Jᵀ ∩ ker G``
    (``ker``: the kernels when already computed)."""
    k = ker if ker is not None else kernels(J, G, rtol)
    return Classification(
        dim_ker_J=k.J.shape[1],
        dim_ker_GT=k.GT.shape[1],
        dim_ker_G=k.G.shape[1],
        dim_ker_JT=k.JT.shape[1],
        dim_ker_JT_cap_ker_G=ss.intersection(k.JT, k.G, rtol).shape[1],
    )


def internal_force_projector(G: Array, K: Array) -> Array:
    """``P_NG = I − K Gᵀ (G K Gᵀ)⁺ G``: projector onto ``ker G`` along ``im(K Gᵀ)``."""
    GKGt = G @ K @ G.T
    return np.eye(K.shape[0]) - K @ G.T @ np.linalg.pinv(GKGt, rcond=1e-12, hermitian=True) @ G


@dataclass(frozen=True)
class InternalForces:
    """Reachable internal forces ``R_ti = im(P_NG K J)`` and what a grasp cannot squeeze.

    Attributes:
        P_NG: t × t projector onto ker G along im(K Gᵀ).
        basis: t × k orthonormal basis of R_ti (force components in contact-frame axes).
        unreachable: orthonormal basis of the internal forces not reachable
            (the orthogonal complement of R_ti inside ker G).
        E_ti: t × n output matrix ``P_NG C_t`` (eq. 2), when built from a linear model.
    """

    P_NG: Array
    basis: Array
    unreachable: Array
    E_ti: Array | None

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
) -> InternalForces:
    """Reachable internal forces of eq. (2)–(3) (``ker_G``: a basis of ker G when known)."""
    P = internal_force_projector(G, K)
    basis = ss.orth(P @ K @ J, rtol) if J.size else np.zeros((K.shape[0], 0))
    kG = ker_G if ker_G is not None else ss.kernel(G, rtol)
    # ker G ∩ R_ti⊥ = {kG a : basisᵀ kG a = 0} (both bases orthonormal)
    unreachable = kG @ ss.kernel(basis.T @ kG, rtol) if kG.shape[1] and basis.shape[1] else kG
    E = P @ C_t if C_t is not None else None
    return InternalForces(P_NG=P, basis=basis, unreachable=unreachable, E_ti=E)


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
    """Rigid-body motions of eq. (4) and the rigid-body output ``E_uc`` of eq. (5).

    ``nv_offset`` (the robot's nv) sets the state layout for ``E_uc``; by default ``J``'s width.
    ``ker``: the grasp's kernels when already computed.
    """
    nv = J.shape[1]
    d = G.shape[0]
    Gr = ker.J if ker is not None else ss.kernel(J, rtol)
    Gi = ker.GT if ker is not None else ss.kernel(G.T, rtol)
    # im Γ_uc = (Gᵀ)⁻¹ im J, with ker Gᵀ removed; scale-relative threshold on [J  -Gᵀ]
    S = np.hstack([J, -G.T])
    Gam = ss.kernel(S, rtol)
    u_part = ss.orth(Gam[nv:], rtol) if Gam.shape[1] else np.zeros((d, 0))
    Guc = ss.intersection(u_part, ss.complement(Gi), rtol) if Gi.shape[1] else u_part
    if Guc.shape[1]:
        Gqc = np.linalg.lstsq(J, G.T @ Guc, rcond=None)[0]
    else:
        Gqc = np.zeros((nv, 0))
    nvo = nv if nv_offset is None else nv_offset
    n = 2 * (nvo + d)
    E = np.zeros((d, n))
    E[:, nvo : nvo + d] = Guc @ Guc.T
    return RigidBody(Gamma_r=Gr, Gamma_qc=Gqc, Gamma_uc=Guc, Gamma_i=Gi, E_uc=E)


@dataclass(frozen=True)
class Hypothesis:
    """A hypothesis of Theorem 1 with its numeric margin (H1) or residual (H2)."""

    holds: bool
    value: float
    tol: float


def hypothesis_h1(G: Array, tol: float = H_TOL) -> Hypothesis:
    """H1, ``ker Gᵀ = 0``: margin ``σ_d(G)/σ_1(G)`` must exceed ``tol``."""
    s = np.linalg.svd(G, compute_uv=False)
    d = G.shape[0]
    margin = float(s[d - 1] / s[0]) if s.size >= d and s[0] > 0 else 0.0
    return Hypothesis(holds=margin > tol, value=margin, tol=tol)


def hypothesis_h2(G: Array, K: Array, Mo: Array, Gamma_uc: Array, tol: float = H_TOL) -> Hypothesis:
    """H2, ``ker Γ_ucᵀ`` is ``Mo⁻¹ G K Gᵀ``-invariant: residual ``‖(I−P_N) L N‖/‖L‖ ≤ tol``."""
    L = np.linalg.solve(Mo, G @ K @ G.T)
    N = ss.complement(Gamma_uc) if Gamma_uc.shape[1] else np.eye(G.shape[0])
    if N.shape[1] == 0:
        return Hypothesis(True, 0.0, tol)
    LN = L @ N
    res = float(np.linalg.norm(LN - N @ (N.T @ LN), 2) / _nrm(L))
    return Hypothesis(holds=res <= tol, value=res, tol=tol)


def object_motion_output(lin: LinearModel, rb: RigidBody) -> Array:
    """``E_uc`` for the state layout of ``lin``."""
    E = np.zeros((lin.d, lin.n))
    E[:, lin.slices()["du"]] = rb.Gamma_uc @ rb.Gamma_uc.T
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
    "object_motion_output",
    "rigid_body",
]
