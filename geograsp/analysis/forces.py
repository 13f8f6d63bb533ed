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
    ker_G_scaled: Array | None = None,
) -> InternalForces:
    r"""Reachable internal forces of eq. (2)–(3) (``ker_G``: a basis of ker G when known;
    ``ker_G_scaled``: with a ``metric``, the basis of ker G̃ it was found as (no round trip
    through ``ker_G``); ``B``: the damping, for the rank of ``im E_ti`` when it is not
    proportional; ``J_reach``:
    the actuators' reach when some coordinates are passive,
    :attr:`~geograsp.analysis.linear.LinearModel.J_reach`, in place of ``J`` for R_ti).

    With ``N`` an orthonormal basis of ``ker G``, :math:`P_{NG} K J = N W N^T J` with
    :math:`W = (N^T K^{-1} N)^{-1}` invertible, so :math:`\mathcal{R}_{ti} = N W
    \operatorname{im}(N^T J)`: its dimension is ``rank(Nᵀ J)``, decided relative to
    ``‖J‖₂`` (never relative to the product itself, which is zero up to rounding when no
    internal force is reachable), and ``dim R_ti ≤ dim ker G`` by construction. With a
    ``metric`` (:class:`~geograsp.analysis.ranks.UnitScales`) the decisions are made on the
    scaled operators (``J̃ = diag(c) J diag(q)``, forces ``f̃ = f / c``, the actuators'
    reach ``diag(c) J_reach diag(q_in)``; see :class:`_Scaled`), so that they do not depend on
    the units; the bases are formed in the model's coordinates."""
    t = K.shape[0]
    N = ker_G if ker_G is not None else kernels(J, G, rtol, metric).G
    g = N.shape[1]
    P = internal_force_projector(G, K, N)
    E = P @ C_t if C_t is not None else None
    if g == 0:
        none = np.zeros((t, 0))
        return InternalForces(P, none, N.copy(), E, None, none if C_t is not None else None)
    W = np.linalg.inv(N.T @ _spd_solve(K, N))  # (Nᵀ K⁻¹ N)⁻¹
    sc = _Scaled.of(N, J, G, metric, ker_G_scaled)
    Jd, Gd = sc.m.weigh(J, G)
    NJ = sc.N.T @ Jd / (_nrm(Jd) if J.size else 1.0)
    NR = NJ
    if J_reach is not None:
        Rd = sc.m.reach(J_reach)
        NR = sc.N.T @ Rd / (_nrm(Rd) if Rd.size else 1.0)
    U, s, _ = _svd(NR, full_matrices=True)
    dec = ss.decide_rank(s, 1.0, rtol, "Nᵀ J (the joints' reach into ker G)")
    Q, _ = np.linalg.qr(W @ sc.up @ U[:, : dec.rank])
    out = _output_basis(N, W, NJ, Jd, Gd, K, B, rtol, sc) if C_t is not None else None
    # ker G ∩ R_ti⊥ = {N a : (N Q)ᵀ N a = 0} = N · (im Q)⊥ in R^g
    Qc = np.linalg.qr(Q, mode="complete")[0][:, dec.rank :] if dec.rank else np.eye(g)
    return InternalForces(P, N @ Q, N @ Qc, E, dec, out)


@dataclass(frozen=True)
class _Scaled:
    """Where the rank decisions of :func:`internal_forces` are made: ``N`` an orthonormal basis
    of ker G̃ in scaled forces ``f / c`` (``N_model / c = N R``), ``up = Rᵀ`` mapping an image
    of ``Nᵀ X̃`` back to one of ``N_modelᵀ X``, and the scalings ``m``
    (:class:`~geograsp.analysis.ranks.UnitScales`; none without a metric). The bases
    themselves are formed in the model's coordinates (``W`` there): in scaled ones a fuzzed
    grasp's ``K̃`` had a condition number of 1e12 and its R_ti basis lost six digits."""

    N: Array
    up: Array
    m: UnitScales

    @staticmethod
    def of(
        N: Array, J: Array, G: Array, metric: UnitScales | None, Nd: Array | None = None
    ) -> _Scaled:
        if metric is None:
            unit = UnitScales.unit(J.shape[0], J.shape[1], G.shape[0])
            return _Scaled(N, np.eye(N.shape[1]), unit)
        if Nd is None:
            Nd, R = np.linalg.qr(N / metric.c[:, None])
        else:  # N / c lies in im Nd: its coordinates there
            R = Nd.T @ (N / metric.c[:, None])
        return _Scaled(Nd, R.T, metric)


def _output_basis(
    N: Array,
    W: Array,
    NJ: Array,
    Jd: Array,
    Gd: Array,
    K: Array,
    B: Array | None,
    rtol: float,
    sc: _Scaled,
) -> Array:
    r""":math:`\operatorname{im}E_{ti} = N W \operatorname{im}[N^TJ,\ N^T K^{-1}B J,\
    N^T K^{-1}B G^T]` (``P_NG K Gᵀ = 0``), each block divided by the norms of its operands
    (``‖J‖``; ``‖K⁻¹B‖ ‖J‖``; ``‖K⁻¹B‖ ‖G‖``), so the rank decision mixes no units and a
    block that is zero up to rounding (``K⁻¹B = β I`` makes the last one ``β NᵀGᵀ ≈ 0``) stays
    zero; decided on the scaled operators of ``sc`` (``K̃⁻¹B̃ = diag(c) K⁻¹B diag(c)⁻¹``,
    ``G̃ᵀ = diag(c) Gᵀ diag(o)⁻¹``; ``Jd``, ``Gd`` the scaled ``J``, ``G``). Without ``B`` (or with
    ``B = β K``) it is ``R_ti``."""
    blocks = [NJ]
    if B is not None and np.any(B):
        c = sc.m.c
        KiB = c[:, None] * _spd_solve(K, B) / c[None, :]
        beta = float(np.trace(KiB)) / KiB.shape[0]
        if np.linalg.norm(KiB - beta * np.eye(KiB.shape[0])) > 1e-12 * np.linalg.norm(KiB):
            sKB = _nrm(KiB)
            blocks.append(sc.N.T @ KiB @ Jd / (sKB * _nrm(Jd)))
            blocks.append(sc.N.T @ KiB @ Gd.T / (sKB * _nrm(Gd)))
    U, s, _ = _svd(np.hstack(blocks), full_matrices=False)
    r = ss.decide_rank(s, 1.0, rtol, "E_ti (the internal-force output)").rank
    Q, _ = np.linalg.qr(W @ sc.up @ U[:, :r])
    return np.asarray(N @ Q)
