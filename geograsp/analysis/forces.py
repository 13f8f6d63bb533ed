"""Internal forces: the projector onto ker G along K, the reachable internal forces R_ti and the
output E_ti that tracks them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp._arrays import svd as _svd
from geograsp.analysis.ranks import UnitScales, _nrm, kernels

Array = np.ndarray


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
        return float(norm2(G @ self.basis) / _nrm(G))


def internal_forces(
    J: Array,
    G: Array,
    K: Array,
    C_t: Array | None = None,
    rtol: float = ss.RTOL,
    ker_G: Array | None = None,
    B: Array | None = None,
    J_reach: Array | None = None,
    metric: UnitScales | None = None,
) -> InternalForces:
    r"""Reachable internal forces of eq. (2)–(3) (``ker_G``: a basis of ker G when known;
    ``B``: the damping, for the rank of ``im E_ti`` when it is not proportional; ``J_reach``:
    the actuators' reach when some coordinates are passive,
    :attr:`~geograsp.analysis.linear.LinearModel.J_reach`, in place of ``J`` for R_ti).

    With ``N`` an orthonormal basis of ``ker G``, :math:`P_{NG} K J = N W N^T J` with
    :math:`W = (N^T K^{-1} N)^{-1}` invertible, so :math:`\mathcal{R}_{ti} = N W
    \operatorname{im}(N^T J)`: its dimension is ``rank(Nᵀ J)``, decided relative to
    ``‖J‖₂`` (never relative to the product itself, which is zero up to rounding when no
    internal force is reachable), and ``dim R_ti ≤ dim ker G`` by construction. With a
    ``metric`` (:class:`~geograsp.analysis.ranks.UnitScales`) the decisions are made on the
    scaled operators (``J̃ = diag(c) J diag(q)``, forces ``f̃ = f / c``, ``K̃ = diag(c)⁻¹ K
    diag(c)⁻¹``, ``B̃`` alike, the actuators' reach ``diag(c) J_reach diag(q_in)``), so that
    they do not depend on the units; the bases are mapped back, ``f = c ∘ f̃``."""
    t = K.shape[0]
    N = ker_G if ker_G is not None else kernels(J, G, rtol, metric).G
    g = N.shape[1]
    P = internal_force_projector(G, K, N)
    E = P @ C_t if C_t is not None else None
    if g == 0:
        none = np.zeros((t, 0))
        return InternalForces(P, none, N.copy(), E, None, none if C_t is not None else None)
    if metric is None:
        W = np.linalg.inv(N.T @ _spd_solve(K, N))  # (Nᵀ K⁻¹ N)⁻¹
        dec, R, out = _reach(N, W, J, G, K, B, J_reach, rtol, C_t is not None)
    else:
        c = metric.c
        Nw = np.linalg.qr(N / c[:, None])[0]
        Jw, Gw = metric.weigh(J, G)
        Kw = K / c[:, None] / c[None, :]
        Bw = None if B is None else B / c[:, None] / c[None, :]
        Ww = np.linalg.inv(Nw.T @ _spd_solve(Kw, Nw))
        Rw = None
        if J_reach is not None:
            q_in = np.ones(J_reach.shape[1]) if metric.q_in is None else metric.q_in
            Rw = c[:, None] * J_reach * q_in[None, :]
        dec, R, out = _reach(Nw, Ww, Jw, Gw, Kw, Bw, Rw, rtol, C_t is not None)
        R = np.linalg.qr(c[:, None] * R)[0]
        out = None if out is None else np.linalg.qr(c[:, None] * out)[0]
    Q = N.T @ R  # R_ti in the coordinates of ker G
    # ker G ∩ R_ti⊥ = {N a : (N Q)ᵀ N a = 0} = N · (im Q)⊥ in R^g
    Qc = np.linalg.qr(Q, mode="complete")[0][:, dec.rank :] if dec.rank else np.eye(g)
    return InternalForces(P, R, N @ Qc, E, dec, out)


def _reach(
    N: Array,
    W: Array,
    J: Array,
    G: Array,
    K: Array,
    B: Array | None,
    J_reach: Array | None,
    rtol: float,
    output: bool,
) -> tuple[ss.RankDecision, Array, Array | None]:
    """The rank decision of ``Nᵀ J`` (or ``Nᵀ J_reach``), an orthonormal basis of R_ti
    (``N W im(Nᵀ J)``) and, with ``output``, of ``im E_ti``."""
    nJ = _nrm(J) if J.size else 1.0
    NJ = N.T @ J / nJ
    if J_reach is None:
        NR = NJ
    else:
        nR = _nrm(J_reach) if J_reach.size else 1.0
        NR = N.T @ J_reach / nR
    U, s, _ = _svd(NR, full_matrices=True)
    dec = ss.decide_rank(s, 1.0, rtol, "Nᵀ J (the joints' reach into ker G)")
    Q, _ = np.linalg.qr(W @ U[:, : dec.rank])
    out = _output_basis(N, W, NJ, J, G, K, B, rtol) if output else None
    return dec, N @ Q, out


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
    U, s, _ = _svd(np.hstack(blocks), full_matrices=False)
    r = ss.decide_rank(s, 1.0, rtol, "E_ti (the internal-force output)").rank
    Q, _ = np.linalg.qr(W @ U[:, :r])
    return np.asarray(N @ Q)
