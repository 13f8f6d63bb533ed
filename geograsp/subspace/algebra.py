"""Subspace algebra on basis matrices: balancing, bases, complements, sums, intersections, images
and inverse images, containment, projectors and distances.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from geograsp.errors import InputError
from geograsp.subspace.rank import (
    RTOL,
    _as_matrix,
    _column_normalized,
    _kernel_abs,
    _kernel_rel,
    _norm2,
    _orth_abs,
    _orth_rel,
)

Array = np.ndarray


def _balance(A: Array) -> Array:
    """Diagonal state scaling ``D`` (powers of two, exact) making ``D⁻¹ A D`` balanced.

    Subspace algorithms are coordinate-free (sums, intersections, images, inverse images), so
    they run on the balanced, normalized matrix and their results are mapped back by ``D``. This
    is what makes a stiff mechanical system (stiffness 1e5 N/m, masses 0.05 kg, ``‖A‖`` ≈ 1e7
    with unit blocks) give the same dimensions as its normalized version.
    """
    if A.size == 0:
        return np.ones(A.shape[0])
    # LAPACK gebal (scaling only) directly: scipy's matrix_balance wrapper doubles its cost
    gebal = sla.lapack.get_lapack_funcs("gebal", (A,))
    _, _, _, scale, info = gebal(A, scale=1, permute=0)
    if info != 0:
        return np.ones(A.shape[0])
    D = np.asarray(scale, dtype=float)
    D[~(np.isfinite(D) & (D > 0))] = 1.0  # never a zero or non-finite scale
    return D


class _Balanced:
    """``A`` in balanced, normalized coordinates ``x = D x'``: ``a = D⁻¹ A D / ‖D⁻¹ A D‖``.

    Subspaces and matrices handed to an algorithm are mapped *before* any rank decision is made
    on them (a state-unit change ``x ↦ T x`` is then undone by ``D`` up to powers of two), and
    results are mapped back by a QR factorization, which decides no rank: ``D`` is invertible."""

    def __init__(self, A: Array) -> None:
        self.D = _balance(A)
        self.unit = bool(np.all(self.D == 1.0))
        Ab = A * (1.0 / self.D)[:, None] * self.D[None, :]
        self.norm = _norm2(Ab) or 1.0
        self.a = Ab / self.norm

    def sub_in(self, V: Array, rtol: float) -> Array:
        """Orthonormal basis of the subspace ``D⁻¹ im V`` (``V`` any spanning set, in the
        original coordinates): mapped, columns normalized, then one rank decision."""
        if V.shape[1] == 0:
            return V
        if _is_whole(V):  # D⁻¹ keeps a nonsingular diagonal one: no rank to decide
            return np.eye(V.shape[0])
        if self.unit and _is_orthonormal(V):
            return V
        return _span(V / self.D[:, None], rtol)

    def mat_in(self, B: Array) -> Array:
        """Input matrix ``D⁻¹ B``."""
        return B / self.D[:, None]

    def kernel_in(self, C: Array, rtol: float) -> Array:
        """Orthonormal basis, in balanced coordinates, of ``ker C`` for an output matrix ``C``
        (rows: outputs, in any units): ``ker(C D)`` with the rows of ``C D`` normalized, so the
        rank decision depends neither on state nor on output units."""
        n = C.shape[1]
        if C.shape[0] == 0:
            return np.eye(n)
        c = C * self.D[None, :]
        r = np.linalg.norm(c, axis=1)
        c = c[r > 0] / r[r > 0, None]
        return _kernel_rel(c, rtol) if c.shape[0] else np.eye(n)

    def sub_out(self, V: Array, rtol: float) -> Array:
        """Orthonormal basis of ``D im V`` in the original coordinates (``V`` orthonormal):
        a QR factorization, no rank decision (``D V`` has full column rank)."""
        n, k = V.shape
        if k == 0 or k == n:
            return np.eye(n) if k else V
        if self.unit:
            return V if _is_orthonormal(V) else _span(V, rtol)
        return _qr_basis(V * self.D[:, None], np.argsort(-self.D, kind="stable"))


def _qr_basis(M: Array, order: Array | None = None) -> Array:
    """Orthonormal basis of ``im M`` for an ``M`` of full column rank (thin QR).

    ``order``: the rows by decreasing scale; Householder QR of rows so sorted is row-wise
    backward stable (Cox & Higham 1998), so a basis of ``D V`` with ``D`` spread over decades
    keeps the relative accuracy of its small rows, and mapping it back by ``D⁻¹`` (the next
    call's balancing) gives ``V`` again to rounding."""
    if order is None:
        Q, _ = np.linalg.qr(M)
        return np.asarray(Q)
    Q, _ = np.linalg.qr(M[order])
    out = np.empty_like(Q)
    out[order] = Q
    return out


def _span(V: Array, rtol: float) -> Array:
    """Orthonormal basis of the span of the columns of ``V``: columns normalized first (their
    lengths, i.e. units, do not change the span), then one SVD with threshold ``rtol·σ_max``."""
    return _orth_rel(_column_normalized(V)[0], rtol)


def _input_basis(B: Array, rtol: float) -> Array:
    """Orthonormal basis of ``im B`` for an input matrix: columns normalized first, so an input
    in other units (a column scaled by 1e-10) keeps its direction (:func:`_span`)."""
    if B.shape[1] == 0:
        return np.zeros((B.shape[0], 0))
    return _span(B, rtol)


_ORTHONORMAL_TOL = 1e-13


def _is_whole(v: Array) -> bool:
    """``V`` is a nonsingular diagonal matrix (the identity, typically): a basis of the whole
    space, known without a rank decision (an SVD of the identity cost 0.3 ms at n = 52 on every
    V* test of a grasp with no coordinated rigid-body motion)."""
    n, k = v.shape
    if n != k or n == 0:
        return False
    d = np.diagonal(v)
    return bool(np.all(d != 0) and np.count_nonzero(v) == n)


def _is_orthonormal(v: Array) -> bool:
    """``‖VᵀV − I‖_max ≤ 1e-13``: already an orthonormal basis (one k×k product to check,
    against an SVD to rebuild it)."""
    k = v.shape[1]
    if k == 0 or k > v.shape[0]:
        return k == 0
    g = v.T @ v
    g[np.diag_indices(k)] -= 1.0
    return bool(np.max(np.abs(g)) <= _ORTHONORMAL_TOL)


def _basis(V: object, name: str, n: int | None = None, rtol: float = RTOL) -> Array:
    """Orthonormal basis of the subspace spanned by the columns of ``V`` (``V`` itself when its
    columns are orthonormal already, as every basis this module returns is; else columns
    normalized and one SVD, :func:`_span`)."""
    v = _as_matrix(V, name, rows=n)
    return v if _is_orthonormal(v) else _span(v, rtol)


def basis(V: object, rtol: float = RTOL) -> Array:
    """Orthonormal basis of the span of ``V``: ``V`` itself when its columns are orthonormal
    already (``‖VᵀV − I‖_max ≤ 1e-13``), else rebuilt by one SVD of the column-normalized
    ``V`` (the span does not depend on the columns' lengths)."""
    return _basis(V, "V", rtol=rtol)


def invariance_residual(M: Array, V: Array, scale: float) -> float:
    """``‖(I − P_V) M V‖₂ / scale`` (``V`` orthonormalized by :func:`basis`; ``scale`` 0 reads
    as 1): how far ``im V`` is from ``M``-invariant, 0 for the zero subspace and the whole
    space (invariant under every map)."""
    if V.shape[1] in (0, V.shape[0]):
        return 0.0
    v = basis(V)
    MV = M @ v
    return float(_norm2(MV - v @ (v.T @ MV)) / (scale or 1.0))


def canonical_basis(V: object, rtol: float = RTOL) -> Array:
    """The orthonormal basis of ``im V`` nearest the coordinate axes, a function of the subspace
    alone: Gram–Schmidt of the columns of ``P_V = V Vᵀ`` in the order a column-pivoted QR picks
    them (the identity for the whole space).

    Designs that weight coordinates (LQR with balancing) on a subspace use it, so that the gain
    does not depend on which basis of the subspace a caller happened to pass in."""
    v = _basis(V, "V", rtol=rtol)
    n, k = v.shape
    if k == n:
        return np.eye(n)
    if k == 0:
        return v
    Q, Rr, _ = sla.qr(v @ v.T, pivoting=True, mode="economic")
    sgn = np.where(np.diag(Rr)[:k] < 0, -1.0, 1.0)
    return np.asarray(Q[:, :k] * sgn[None, :])


def complement(V: object, n: int | None = None, rtol: float = RTOL) -> Array:
    """Orthonormal basis of the orthogonal complement ``V^⊥`` in ``R^n`` (``n`` = rows of V)."""
    v = _basis(V, "V", n, rtol)
    nn = v.shape[0]
    if v.shape[1] == 0:
        return np.eye(nn)
    Q, _ = np.linalg.qr(v, mode="complete")
    return Q[:, v.shape[1] :].copy()


def subspace_sum(V: object, W: object, rtol: float = RTOL) -> Array:
    """Orthonormal basis of ``V + W``."""
    v = _basis(V, "V", rtol=rtol)
    w = _basis(W, "W", v.shape[0], rtol)
    return _orth_abs(np.hstack([v, w]), rtol)


def intersection(V: object, W: object, rtol: float = RTOL) -> Array:
    r"""Orthonormal basis of ``V ∩ W`` :math:`= (V^\perp + W^\perp)^\perp`."""
    v = _basis(V, "V", rtol=rtol)
    w = _basis(W, "W", v.shape[0], rtol)
    return _intersect(v, w, rtol)


def _intersect(v: Array, w: Array, rtol: float) -> Array:
    n = v.shape[0]
    if v.shape[1] == 0 or w.shape[1] == 0:
        return np.zeros((n, 0))
    if v.shape[1] == n:
        return w.copy()
    if w.shape[1] == n:
        return v.copy()
    # x = v a with (I − P_w) v a = 0: the singular values of (I − P_w) v are those of w⊥ᵀ v
    # (the sines of the principal angles), without building w⊥
    a = _kernel_abs(_off(w, v), rtol)
    x = v @ a  # orthonormal: v and a are
    return x if _is_orthonormal(x) else _orth_abs(x, rtol)


def _off(w: Array, x: Array) -> Array:
    """``(I − P_w) x`` for an orthonormal ``w``: the part of ``x`` off ``im w``."""
    return x - w @ (w.T @ x)


def image(A: object, V: object, rtol: float = RTOL) -> Array:
    """Orthonormal basis of ``A V``; threshold ``rtol·‖A‖₂`` (V orthonormalized first)."""
    a = _as_matrix(A, "A")
    v = _basis(V, "V", a.shape[1], rtol)
    return _orth_abs(a @ v, rtol * _norm2(a))


def inverse_image(A: object, W: object, rtol: float = RTOL) -> Array:
    r"""Orthonormal basis of :math:`A^{-1}W = \{x : Ax \in W\}` (``ker(W^⊥ᵀ A)``)."""
    a = _as_matrix(A, "A")
    w = _basis(W, "W", a.shape[0], rtol)
    return _inverse_image(a, w, rtol, _norm2(a))


def _inverse_image(a: Array, w: Array, rtol: float, scale: float) -> Array:
    if w.shape[1] == a.shape[0]:
        return np.eye(a.shape[1])
    return _kernel_abs(_off(w, a), rtol * scale)  # ‖(I − P_w) a x‖ = ‖w⊥ᵀ a x‖


def contains(V: object, W: object, rtol: float = 1e-7) -> bool:
    """True when ``W ⊆ V``: ``‖(I − P_V) W‖₂ ≤ rtol`` with both bases orthonormal."""
    v = _basis(V, "V")
    w = _basis(W, "W", v.shape[0])
    if w.shape[1] == 0:
        return True
    return bool(_norm2(w - v @ (v.T @ w)) <= rtol)


def projector(V: object) -> Array:
    """Orthogonal projector ``P_V = V Vᵀ`` onto ``im V`` (V orthonormalized first)."""
    v = _basis(V, "V")
    return v @ v.T


def subspace_distance(V: object, W: object) -> float:
    """Gap ``‖P_V − P_W‖₂`` between two subspaces of the same space (0: equal; 1: far)."""
    v = _basis(V, "V")
    w = _basis(W, "W", v.shape[0])
    return _norm2(v @ v.T - w @ w.T)


def _matrix_dim_check(A: Array, B: Array) -> None:
    if B.shape[0] != A.shape[0]:
        raise InputError("B.shape", B.shape, f"{A.shape[0]} rows to match A")
