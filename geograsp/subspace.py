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
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.linalg as sla

from geograsp.errors import GeograspWarning, InputError, NumericalError, SolverError
from geograsp.threads import single_threaded

Array = np.ndarray

RTOL: float = 1e-9
"""Default relative tolerance of rank decisions."""

STAB_RTOL: float = 1e-8
"""Default relative stability margin: stable means ``Re λ < -STAB_RTOL·‖A‖₂``."""

RANK_BAND: float = 1e3
"""Width of the band above a rank threshold ``τ`` in which a singular value makes the rank
*ambiguous* (:func:`decide_rank`): ``τ < σ < RANK_BAND·τ``."""


@dataclass(frozen=True)
class RankDecision:
    """One rank decision: the singular values of an operator against ``threshold = rtol·scale``.

    Attributes:
        operator: what was ranked (for messages). rank: the number of singular values above the
            threshold. threshold: the absolute threshold. scale: the operand scale it is relative
            to (``σ_max`` of the operands the matrix was computed from, not of the matrix
            itself when that can vanish). kept: the smallest singular value kept (``inf`` when
            none). dropped: the largest one dropped (0 when none).
    """

    operator: str
    rank: int
    threshold: float
    scale: float
    kept: float
    dropped: float

    @property
    def gap(self) -> float:
        """``kept / threshold``: how far the smallest kept singular value is above the threshold
        (≥ :data:`RANK_BAND` for every decision that was returned)."""
        return self.kept / self.threshold if self.threshold > 0 else float("inf")


def decide_rank(
    s: Array, scale: float, rtol: float = RTOL, operator: str = "M", band: float = RANK_BAND
) -> RankDecision:
    """Rank from singular values ``s`` (descending): those ``> rtol·scale`` count.

    Raises:
        NumericalError: *ambiguous rank*, a singular value within the band
            ``(rtol·scale, band·rtol·scale)``: the data is too ill-conditioned to decide, and
            the message names it and its neighbour instead of guessing.
    """
    s = np.asarray(s, dtype=float)
    tau = rtol * scale
    r = int(np.sum(s > tau)) if scale > 0 else 0
    if scale > 0 and r and s[r - 1] < band * tau:
        nxt = f"σ_{r + 1} = {s[r]:.3g}" if r < s.size else "no smaller one"
        raise NumericalError(
            f"ambiguous rank of {operator}: σ_{r} = {s[r - 1]:.3g} lies in the tolerance band "
            f"({tau:.3g}, {band * tau:.3g}) = ({rtol:g}, {band * rtol:g}) × {scale:.3g} "
            f"({nxt}); the rank cannot be decided at this conditioning"
        )
    kept = float(s[r - 1]) if r else float("inf")
    dropped = float(s[r]) if r < s.size else 0.0
    return RankDecision(operator, r, tau, scale, kept, dropped)


# ----------------------------------------------------------------------------------------------
# validation helpers


def _as_matrix(M: object, name: str, rows: int | None = None, cols: int | None = None) -> Array:
    """Return ``M`` as a finite 2-D float array, checking its shape."""
    a = np.asarray(M, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1) if rows is None or a.shape[0] == rows else a.reshape(1, -1)
    if a.ndim != 2:
        raise InputError(name, f"array of shape {a.shape}", "a 2-D matrix")
    if rows is not None and a.shape[0] != rows:
        raise InputError(f"{name}.shape", a.shape, f"{rows} rows")
    if cols is not None and a.shape[1] != cols:
        raise InputError(f"{name}.shape", a.shape, f"{cols} columns")
    if not np.all(np.isfinite(a)):
        raise InputError(name, "a matrix with NaN or inf entries", "finite entries")
    return a


def _square(A: object, name: str = "A") -> Array:
    a = _as_matrix(A, name)
    if a.shape[0] != a.shape[1]:
        raise InputError(f"{name}.shape", a.shape, "a square matrix")
    return a


def _norm2(A: Array) -> float:
    return float(np.linalg.norm(A, 2)) if A.size else 0.0


def _normalized(A: Array) -> Array:
    s = _norm2(A)
    return A / s if s > 0 else A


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
    return np.asarray(scale, dtype=float)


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


def _column_normalized(M: Array) -> tuple[Array, Array]:
    """``(M diag(1/c), c)`` with ``c`` the column norms (1 for a zero column)."""
    c = np.linalg.norm(M, axis=0) if M.size else np.ones(M.shape[1])
    c = np.where(c > 0, c, 1.0)
    return M / c[None, :], c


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


WEAK_INPUT_RTOL: float = 1e-6
"""Nearly dependent inputs: when the column-normalized input matrix has
``σ_min/σ_max < WEAK_INPUT_RTOL`` (but above the rank tolerance) a feedback along the weak
direction needs gains ``~ 1/σ_min`` times larger; :func:`friend` and :func:`place` warn
(:class:`~geograsp.errors.GeograspWarning`) and keep the direction (no regularization)."""


def _warn_weak_inputs(s: Array, r: int, where: str) -> None:
    """Warn when the kept singular values of a column-normalized input matrix spread beyond
    :data:`WEAK_INPUT_RTOL`."""
    if r > 1 and s[r - 1] < WEAK_INPUT_RTOL * s[0]:
        warnings.warn(
            f"{where}: inputs nearly dependent (σ_min/σ_max = {s[r - 1] / s[0]:.2g} of the "
            f"column-normalized B): gains along the weak direction grow as "
            f"{s[0] / s[r - 1]:.2g} times",
            GeograspWarning,
            stacklevel=3,
        )


# ----------------------------------------------------------------------------------------------
# building blocks


@dataclass
class RankAudit:
    """The closest call among the rank decisions made inside :func:`rank_audit`: ``decades``
    is the smallest ``|log₁₀(σ/τ)|`` of a singular value ``σ`` against its threshold ``τ``
    (``inf`` when no decision was made). A decision within :data:`RANK_BAND` of its threshold
    may flip under rounding (another BLAS thread count) or a tolerance a decade away."""

    decades: float = float("inf")

    @property
    def close(self) -> bool:
        """A decision fell within :data:`RANK_BAND` of its threshold (either side)."""
        return self.decades < float(np.log10(RANK_BAND))


_AUDIT: ContextVar[RankAudit | None] = ContextVar("geograsp_rank_audit", default=None)


@contextmanager
def rank_audit() -> Iterator[RankAudit]:
    """Record how close the iterative algorithms' rank decisions come to their thresholds
    (V*, S*, R_V, friends): ``with rank_audit() as audit: ...; audit.close``."""
    audit = RankAudit()
    token = _AUDIT.set(audit)
    try:
        yield audit
    finally:
        _AUDIT.reset(token)


def _audit(s: Array, atol: float) -> None:
    audit = _AUDIT.get()
    if audit is not None and atol > 0:
        pos = s[s > 0]
        if pos.size:
            audit.decades = min(audit.decades, float(np.min(np.abs(np.log10(pos / atol)))))


def _orth_abs(M: Array, atol: float) -> Array:
    """Orthonormal basis of ``im M`` keeping singular values above the absolute ``atol``."""
    n = M.shape[0]
    if M.shape[1] == 0 or n == 0:
        return np.zeros((n, 0))
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    _audit(s, atol)
    r = int(np.sum(s > atol))
    return U[:, :r].copy()


def _kernel_abs(M: Array, atol: float) -> Array:
    """Orthonormal basis of ``ker M`` with singular values ``≤ atol`` taken as zero."""
    n = M.shape[1]
    if M.shape[0] == 0 or n == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    _audit(s, atol)
    r = int(np.sum(s > atol))
    return Vt[r:].T.copy()


def _orth_rel(a: Array, rtol: float) -> Array:
    """Orthonormal basis of ``im a`` from one SVD, threshold ``rtol·σ_max(a)``."""
    if a.size == 0:
        return np.zeros((a.shape[0], 0))
    U, s, _ = np.linalg.svd(a, full_matrices=False)
    r = int(np.sum(s > rtol * s[0])) if s[0] > 0 else 0
    return U[:, :r].copy()


def orth(A: object, rtol: float = RTOL) -> Array:
    """Orthonormal basis of ``im A``; singular values ``≤ rtol·σ_max(A)`` count as zero."""
    return _orth_rel(_as_matrix(A, "A"), rtol)


def kernel(A: object, rtol: float = RTOL) -> Array:
    """Orthonormal basis of ``ker A``; singular values ``≤ rtol·σ_max(A)`` count as zero."""
    return _kernel_rel(_as_matrix(A, "A"), rtol)


def _kernel_rel(a: Array, rtol: float) -> Array:
    n = a.shape[1]
    if a.shape[0] == 0 or n == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(a, full_matrices=True)
    r = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    return Vt[r:].T.copy()


_ORTHONORMAL_TOL = 1e-13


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


# ----------------------------------------------------------------------------------------------
# invariants


@single_threaded
def reachable_subspace(A: object, B: object, rtol: float = RTOL) -> Array:
    r"""Reachable subspace :math:`\langle A \mid \operatorname{im} B\rangle`, the smallest
    A-invariant subspace containing ``im B`` (iteration ``W ← im B + A W``)."""
    A_ = _square(A)
    bal = _Balanced(A_)
    b = _as_matrix(B, "B", rows=A_.shape[0])
    return bal.sub_out(_reachable(bal.a, _input_basis(bal.mat_in(b), rtol), rtol), rtol)


def _reachable(a: Array, b: Array, rtol: float) -> Array:
    """Block Krylov iteration on orthonormal ``b`` (``‖a‖₂ = 1``): only the directions added in
    the last step are mapped by ``a``; what they add beyond the current basis (projected out
    twice, for orthogonality to rounding) is kept when its singular values exceed ``rtol``.
    One SVD of ``n × (new directions)`` a step instead of one of the whole growing basis."""
    n = a.shape[0]
    w = b
    new = b
    while new.shape[1] and w.shape[1] < n:
        x = a @ new
        x -= w @ (w.T @ x)
        x -= w @ (w.T @ x)
        new = _orth_abs(x, rtol)
        w = np.hstack([w, new])
    return w


def max_invariant(A: object, K: object, rtol: float = RTOL) -> Array:
    """Largest A-invariant subspace contained in ``im K``."""
    a = _square(A)
    return max_controlled_invariant(a, np.zeros((a.shape[0], 0)), K, rtol)


@single_threaded
def max_controlled_invariant(A: object, B: object, K: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{V}^*(A, \operatorname{im}B, \mathcal{K})`: the largest
    :math:`(A,\operatorname{im}B)`-controlled invariant contained in :math:`\mathcal{K}`.

    Algorithm (Basile–Marro 4.1-2): :math:`\mathcal{V}_0 = \mathcal{K}`,
    :math:`\mathcal{V}_{i+1} = \mathcal{K} \cap A^{-1}(\mathcal{V}_i + \operatorname{im}B)`, which
    decreases until its dimension stops changing (at most ``n`` steps).
    """
    A_ = _square(A)
    n = A_.shape[0]
    B_ = _as_matrix(B, "B", rows=n)
    K_ = _as_matrix(K, "K", rows=n)
    bal = _Balanced(A_)
    k = bal.sub_in(K_, rtol)
    if k.shape[1] == n:
        return np.eye(n)  # the whole space is invariant
    b = _input_basis(bal.mat_in(B_), rtol)
    return bal.sub_out(_vstar(bal.a, b, k, rtol), rtol)


def _vstar(a: Array, b: Array, k: Array, rtol: float) -> Array:
    v = k
    while True:
        pre = _inverse_image(a, _orth_abs(np.hstack([v, b]), rtol), rtol, 1.0)
        v_new = _intersect(k, pre, rtol)
        if v_new.shape[1] == v.shape[1]:
            return v_new
        v = v_new


@single_threaded
def min_conditioned_invariant(A: object, C: object, D: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{S}^*(A, \mathcal{C}, \operatorname{im}D)`: the smallest
    :math:`(A, \mathcal{C})`-conditioned invariant containing ``im D``.

    ``C`` is a basis of the conditioning subspace (e.g. the kernel of an output matrix).
    Algorithm (Basile–Marro 4.1-1): :math:`\mathcal{S}_0 = \operatorname{im}D`,
    :math:`\mathcal{S}_{i+1} = \operatorname{im}D + A(\mathcal{S}_i \cap \mathcal{C})`.
    """
    A_ = _square(A)
    n = A_.shape[0]
    bal = _Balanced(A_)
    c = bal.sub_in(_as_matrix(C, "C", rows=n), rtol)
    d = bal.sub_in(_as_matrix(D, "D", rows=n), rtol)
    return bal.sub_out(_sstar(bal.a, c, d, rtol), rtol)


def _sstar(a: Array, c: Array, d: Array, rtol: float) -> Array:
    s = d
    while True:
        s_new = _orth_abs(np.hstack([d, a @ _intersect(s, c, rtol)]), rtol)
        if s_new.shape[1] == s.shape[1]:
            return s_new
        s = s_new


def is_controlled_invariant(A: object, B: object, V: object, rtol: float = 1e-7) -> bool:
    """True when ``A V ⊆ V + im B`` (checked with the normalized ``A``)."""
    a = _normalized(_square(A))
    n = a.shape[0]
    b = orth(_as_matrix(B, "B", rows=n))
    v = _basis(V, "V", n)
    return contains(subspace_sum(v, b), a @ v, rtol) if v.shape[1] else True


@single_threaded
def controllability_subspace(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{R}_\mathcal{V}`: the reachable subspace on a controlled invariant
    :math:`\mathcal{V}`, computed as :math:`\mathcal{V} \cap \mathcal{S}^*(A, \mathcal{V},
    \operatorname{im}B)` (Basile–Marro Th. 4.1-6). Equals
    :math:`\langle A+BF \mid \operatorname{im}B \cap \mathcal{V}\rangle` for every friend F.

    Raises:
        InputError: if ``V`` is not an ``(A, im B)``-controlled invariant.
    """
    A_ = _square(A)
    n = A_.shape[0]
    bal = _Balanced(A_)
    b = _input_basis(bal.mat_in(_as_matrix(B, "B", rows=n)), rtol)
    v = bal.sub_in(_as_matrix(V, "V", rows=n), rtol)
    _require_controlled_invariant(bal.a, b, v)
    return bal.sub_out(_rv(bal.a, b, v, rtol), rtol)


def _rv(a: Array, b: Array, v: Array, rtol: float) -> Array:
    if v.shape[1] == a.shape[0]:  # R_X: the reachable subspace
        return _reachable(a, b, rtol) if b.shape[1] else v[:, :0]
    return _intersect(v, _sstar(a, v, b, rtol), rtol)


def _require_controlled_invariant(a: Array, b: Array, v: Array, tol: float = 1e-7) -> None:
    if v.shape[1] == 0:
        return
    vb = _orth_abs(np.hstack([v, b]), RTOL)
    av = a @ v
    res = _norm2(av - vb @ (vb.T @ av))
    if res > tol:
        raise InputError(
            "V",
            f"a subspace with ‖(I−P_(V+B)) A V‖ = {res:.2e}",
            "an (A, im B)-controlled invariant (A V ⊆ V + im B)",
        )


def input_selection(B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Input selection ``U`` (orthonormal columns) with :math:`\operatorname{im}(BU) =
    \operatorname{im}B \cap \mathcal{V}` and ``BU`` of full column rank."""
    b = _as_matrix(B, "B")
    v = _basis(V, "V", b.shape[0], rtol)
    scale = _norm2(b)
    if b.shape[1] == 0 or scale == 0:
        return np.zeros((b.shape[1], 0))
    N = _kernel_abs(_off(v, b), rtol * scale) if v.shape[1] else _kernel_abs(b, rtol * scale)
    if N.shape[1] == 0:
        return N
    # drop directions of ker B: keep the row-space component of N
    row = orth(b.T, rtol)
    return _orth_abs(row @ (row.T @ N), rtol)


# ----------------------------------------------------------------------------------------------
# eigenvalue assignment


def _sorted_eigs(M: Array) -> Array:
    if M.size == 0:
        return np.zeros(0, dtype=complex)
    return _sorted(np.linalg.eigvals(M))


def spectrum_error(
    achieved: Array, requested: Sequence[complex] | Array, floor: float = 1.0
) -> float:
    """Largest relative distance between two spectra after optimal matching.

    Each requested eigenvalue is matched to a distinct achieved one (assignment problem);
    the error is ``max |λ_req − λ_ach| / max(floor, |λ_req|)`` (``floor`` [same unit as λ]
    keeps a requested zero from dividing by zero).
    """
    from scipy.optimize import linear_sum_assignment

    a = np.asarray(achieved, dtype=complex).ravel()
    r = np.asarray(requested, dtype=complex).ravel()
    if r.size == 0:
        return 0.0
    if a.size != r.size:
        return float("inf")
    cost = np.abs(a[:, None] - r[None, :])
    i, j = linear_sum_assignment(cost)
    return float(np.max(cost[i, j] / np.maximum(floor, np.abs(r[j]))))


def _conjugate_closed(p: Array) -> bool:
    p = np.asarray(p, dtype=complex)
    return spectrum_error(np.conj(p), p) < 1e-9


def butterworth(n: int, omega: float) -> Array:
    r"""``n`` well-damped eigenvalues on the circle of radius ``omega`` [rad/s].

    The Butterworth pattern :math:`\omega\, e^{j(\pi/2 + \pi(2k+1)/(2n))}`: distinct, conjugate
    closed, damping ratio ≥ ``sin(π/(2n))``; used as the default when no eigenvalues are given.
    """
    if n == 0:
        return np.zeros(0, dtype=complex)
    k = np.arange((n + 1) // 2)
    upper = omega * np.exp(1j * (np.pi / 2 + np.pi * (2 * k + 1) / (2 * n)))
    pairs = [x for x in upper if abs(x.imag) > 1e-12 * omega]
    p = np.array([*pairs, *np.conj(pairs)] + ([complex(-omega)] if n % 2 else []), dtype=complex)
    return np.asarray(p, dtype=complex)


def _controllable_split(
    a: Array, b: Array, rtol: float, cols: Array | None = None, scale: float = 1.0
) -> tuple[Array, Array]:
    """Orthonormal bases (Rc, Ru) of the reachable subspace of (a, b) and its complement.

    ``b`` computed from an input matrix (a projection ``Zᵀ B``): ``cols`` are that matrix's
    column norms and ``scale`` the largest singular value of its normalized columns, so the
    rank of ``b`` is decided against its operands (a column that vanishes by the projection
    stays zero instead of becoming a unit direction of noise); without ``cols``, ``b`` is an
    input matrix of its own (:func:`_input_basis`)."""
    if not b.shape[1]:
        return np.zeros((a.shape[0], 0)), np.eye(a.shape[0])
    bb = _input_basis(b, rtol) if cols is None else _orth_abs(b / cols[None, :], rtol * scale)
    rc = _reachable(_normalized(a), bb, rtol) if bb.shape[1] else np.zeros((a.shape[0], 0))
    return rc, complement(rc) if rc.shape[1] < a.shape[0] else np.zeros((a.shape[0], 0))


@single_threaded
def place(A: object, B: object, poles: Sequence[complex] | Array) -> Array:
    """Gain ``G`` with ``eig(A + B G) = poles`` for a controllable pair (A, B).

    Works on an orthonormal basis ``Q`` of ``im B`` (its rank decided on B's normalized
    columns, so an input's units do not matter; nearly dependent inputs warn,
    :data:`WEAK_INPUT_RTOL`) of the time-normalized pair ``A/s`` (``s`` the larger of ``‖A‖₂``
    and the largest requested modulus). Methods, all O(n³):

    * several inputs: the robust method of Kautsky, Nichols & Van Dooren (their method 0,
      :func:`_place_robust`): closed-loop eigenvectors chosen in their allowable subspaces to be
      as orthogonal as possible, so the assigned eigenvalues are as insensitive as the request
      allows;
    * one input (the gain is then unique), or an eigenvalue requested more often than
      ``rank B`` (no diagonalizable closed loop exists): the Schur method of Varga, the
      algorithm of SLICOT SB01BD (:func:`_place_schur`), and the Krylov/Ackermann form
      (:func:`_place_single`) when that misses.

    The gain whose closed loop is nearest the request (:func:`spectrum_error`, relative to each
    requested eigenvalue's modulus) is returned. When it misses by more than
    :data:`PLACE_RTOL` a :class:`GeograspWarning` reports the miss and the eigenvector
    condition that causes it, and above :data:`PLACE_FAIL` the request is refused
    (:class:`SolverError`): an assignment is only as accurate as about ``eps·κ(X)·‖A‖/|λ|``,
    and a request far from the open loop through few inputs can make ``κ`` huge for *every*
    gain (:func:`friend` reports the achieved spectrum and ``κ`` in its result).

    Raises:
        InputError: wrong number of poles, or a list that is not closed under conjugation.
        SolverError: an uncontrollable pair, or a request no gain meets to :data:`PLACE_FAIL`.
    """
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != n:
        raise InputError("poles", f"{p.size} eigenvalues", f"{n} (the size of the system)")
    if n == 0:
        return np.zeros((b.shape[1], 0))
    if not _conjugate_closed(p):
        raise InputError("poles", p.tolist(), "a list closed under complex conjugation")
    # rank decided on B's normalized columns (an input's units do not matter)
    sn = np.linalg.svd(_column_normalized(b)[0], compute_uv=False)
    r = int(np.sum(sn > RTOL * sn[0])) if sn.size and sn[0] > 0 else 0
    if r == 0:
        raise SolverError("place: the input matrix is zero; no eigenvalue can be assigned")
    _warn_weak_inputs(sn, r, "place")
    Ub, sb, Vbt = np.linalg.svd(b, full_matrices=False)
    Q = Ub[:, :r]
    s = max(_norm2(a), float(np.max(np.abs(p))), 1e-300)
    an, pn = a / s, p / s
    if r == n:
        # fully actuated: A + Q Kq = a real block form with the requested spectrum
        Kq, err = Q.T @ (_real_block(pn) - an), 0.0
    else:
        Kq, err = _best_gain(an, Q, pn, s)
    if err > PLACE_RTOL:
        _, X = np.linalg.eig(an + Q @ Kq)
        miss = (
            f"the closed loop misses the requested eigenvalues by {err:.2g} (relative); its "
            f"eigenvectors have condition {np.linalg.cond(X):.2g}, which bounds the accuracy of "
            f"any assignment of this request through {r} input(s)"
        )
        if err > PLACE_FAIL:
            raise SolverError(
                f"place: {miss}; request eigenvalues nearer the open loop's (or fewer of them)"
            )
        warnings.warn(f"place: {miss}", GeograspWarning, stacklevel=2)
    # back to the original input coordinates: B = Ub_r diag(sb) Vbt_r
    G = Vbt[:r].T @ np.diag(1.0 / sb[:r]) @ (Kq * s)
    if not np.all(np.isfinite(G)):
        raise SolverError("place: eigenvalue assignment produced a non-finite gain")
    return np.asarray(G)


PLACE_RTOL: float = 1e-6
"""A closed loop whose spectrum misses the request by more than this (relative to each
requested eigenvalue's modulus) is reported by :func:`place` with a warning."""

PLACE_FAIL: float = 0.1
"""A miss above this (10 % of an eigenvalue's modulus) is no assignment: :class:`SolverError`."""

_PLACE_ACCEPT = 1e-9
"""A method's gain is kept without trying the next when its closed loop misses the requested
spectrum by at most this."""


def _best_gain(a: Array, q: Array, p: Array, scale: float) -> tuple[Array, float]:
    """The gain (of ``a + q K``) nearest the request among the methods of :func:`place`, and
    its miss; a later method runs only when the earlier ones miss by more than
    :data:`_PLACE_ACCEPT`. ``scale``: the time normalization (``a = A / scale``), for
    messages."""
    r = q.shape[1]
    mult = max(int(np.sum(np.abs(p - x) <= 1e-9 * max(1.0, abs(x)))) for x in p)
    methods: list[Callable[[Array, Array, Array], Array | None]] = []
    if r > 1 and mult <= r:
        methods.append(_place_robust)
    methods.append(lambda a_, q_, p_: _place_schur(a_, q_, p_, scale))
    if r == 1:
        methods.append(lambda a_, q_, p_: _place_single(a_, q_[:, 0], p_)[None, :])
    best: Array | None = None
    best_err = float("inf")
    failure: SolverError | None = None
    for method in methods:
        try:
            K = method(a, q, p)
        except (SolverError, np.linalg.LinAlgError, ValueError) as exc:
            if isinstance(exc, SolverError) and failure is None:
                failure = exc
            continue
        if K is None or not np.all(np.isfinite(K)):
            continue
        err = spectrum_error(np.linalg.eigvals(a + q @ K), p, floor=1e-12)
        if err < best_err:
            best, best_err = K, err
        if best_err <= _PLACE_ACCEPT:
            break
    if best is None or (best_err > PLACE_FAIL and failure is not None):
        if failure is not None:
            raise failure
        raise SolverError("place: no method assigned the requested eigenvalues")
    return best, best_err


def _allowable(a: Array, q: Array, lams: Sequence[complex]) -> list[Array]:
    """Orthonormal bases of the allowable eigenvector subspaces
    ``S(λ) = {x : (a − λI) x ∈ im q} = ker U₁ᵀ(a − λI)`` (``U₁`` a basis of ``(im q)^⊥``).

    With ``x = q y + U₁ z`` the condition reads ``(M₂ − λI) z = −M₁ y`` (``M₁ = U₁ᵀ a q``,
    ``M₂ = U₁ᵀ a U₁``), so one complex Schur form ``M₂ = W T Wᴴ`` gives every
    ``S(λ) = span(q − U₁ W (T − λI)⁻¹ Wᴴ M₁)`` by a triangular solve: O(n³) once and
    O(n² m) an eigenvalue. Where ``λ`` is (nearly) an eigenvalue of ``M₂`` the kernel is taken
    by an SVD instead. Real for real ``λ``."""
    n, r = q.shape
    Qf = np.linalg.qr(q, mode="complete")[0]
    u1 = Qf[:, r:]
    M1 = u1.T @ a @ q
    T, W = sla.schur(u1.T @ a @ u1, output="complex")
    WM1 = W.conj().T @ M1
    out = []
    for lam in lams:
        d = np.abs(np.diag(T) - lam)
        if d.size and float(np.min(d)) > 1e-8 * max(1.0, abs(lam)):
            Y = sla.solve_triangular(T - lam * np.eye(T.shape[0]), WM1)
            S = q - u1 @ (W @ Y)
        else:
            S = np.linalg.svd(u1.T @ (a - lam * np.eye(n)))[2][n - r :].conj().T
        out.append(np.linalg.qr(S.real if lam.imag == 0 else S)[0])
    return out


_ROBUST_ENOUGH = 1e4
""":func:`_place_robust` stops sweeping once ``κ_F(X) = √n ‖X⁻¹‖_F`` is below this."""


def _place_robust(a: Array, q: Array, p: Array, sweeps: int = 6) -> Array:
    r"""Robust assignment (Kautsky, Nichols & Van Dooren 1985, method 0) for ``r = rank q > 1``.

    The closed-loop eigenvectors ``x_j`` are chosen in their allowable subspaces ``S(λ_j)``
    (:func:`_allowable`); a sweep replaces each ``x_j`` by the unit vector of ``S(λ_j)`` nearest
    the direction orthogonal to all the other eigenvectors (the ``j``-th row of ``X⁻¹``), which
    decreases ``‖X⁻¹‖_F`` and so the eigenvalue sensitivities; ``X⁻¹`` follows each column by
    a Sherman–Morrison update (O(n²)), so a sweep costs O(n³). A conjugate pair takes a complex
    column and its conjugate; the gain ``qᵀ(X Λ X⁻¹ − a)`` is real. Sweeps stop when
    ``‖X⁻¹‖_F`` improves by less than 2 %, when ``κ_F(X) ≤`` :data:`_ROBUST_ENOUGH`, or after
    ``sweeps`` (the first few give nearly all the gain: 1e-3 → 1e-5 relative miss on a
    200-state chain, where ten give 8e-6)."""
    n, r = q.shape
    tol = 1e-12 * np.maximum(1.0, np.abs(p))
    reals = np.sort(p[np.abs(p.imag) <= tol].real)
    ups = p[p.imag > tol]
    lam = np.concatenate([reals.astype(complex), np.ravel(np.column_stack([ups, ups.conj()]))])
    kinds = [0] * reals.size + [1, 2] * ups.size  # real, pair's first, pair's conjugate
    bases = iter(_allowable(a, q, [z for z, k in zip(lam, kinds, strict=True) if k != 2]))
    S = [next(bases) if k != 2 else np.zeros((n, 0)) for k in kinds]
    rng = np.random.default_rng(20261216)
    X = np.zeros((n, n), dtype=complex)
    for j, k in enumerate(kinds):
        v = np.conj(X[:, j - 1]) if k == 2 else S[j] @ rng.standard_normal(r)
        X[:, j] = v / np.linalg.norm(v)
    Xi = np.linalg.inv(X)
    prev = float(np.linalg.norm(Xi))
    for _ in range(sweeps):
        if np.sqrt(n) * prev <= _ROBUST_ENOUGH:
            break  # κ_F(X) this small already determines the eigenvalues to ~1e-12
        for j, k in enumerate(kinds):
            if k == 2:
                continue
            y = Xi[j].conj()
            v = S[j] @ (S[j].conj().T @ y)
            nv = float(np.linalg.norm(v))
            if nv <= 1e-12 * float(np.linalg.norm(y)):
                continue
            v = v.real / nv if k == 0 else v / nv
            for jj, vv in [(j, v)] + ([(j + 1, np.conj(v))] if k == 1 else []):
                den = Xi[jj] @ vv
                if abs(den) < 1e-8:
                    break  # the new column would make X singular: keep the old one
                Xi -= np.outer(Xi @ (vv - X[:, jj]), Xi[jj]) / den
                X[:, jj] = vv
        Xi = np.linalg.inv(X)  # refresh: no drift of the updates from one sweep to the next
        cur = float(np.linalg.norm(Xi))
        if cur > 0.98 * prev:
            break
        prev = cur
    M = np.linalg.solve(X.T, (X * lam[None, :]).T).T.real
    return np.asarray(q.T @ (M - a))


def _place_schur(a: Array, b: Array, p: Array, scale: float = 1.0) -> Array | None:
    """Gain ``K`` with ``eig(a + b K) = p`` by the Schur method (Varga 1981, the algorithm of
    SLICOT SB01BD): in the real Schur form ``T = Zᵀ (a + b K) Z``, the last 1×1 or 2×2 block
    gets the next requested eigenvalue(s) through a gain acting on its coordinates only (which
    keeps ``T`` block upper triangular), is re-standardized and moved to the top by ``trexc``,
    and the loop goes on with the unassigned part below it: O(n³) in all, each step backward
    stable. A block whose rows of ``Zᵀ b`` vanish is an uncontrollable eigenvalue:
    :class:`SolverError`. ``None`` when a swap fails (blocks too close) or a 2×2 step is not
    controllable through a rank-one input block; the caller then uses another method."""
    n, m = b.shape
    T, Z = sla.schur(a, output="real")
    T = np.array(T, order="F")
    Z = np.array(Z, order="F")
    K = np.zeros((m, n))
    Bt = Z.T @ b
    nb = _norm2(b) or 1.0
    reals = sorted((x.real for x in p if abs(x.imag) <= 1e-12 * max(1.0, abs(x))), reverse=True)
    pairs = [x for x in p if x.imag > 1e-12 * max(1.0, abs(x))]
    trexc = sla.lapack.dtrexc
    nfix = 0
    while nfix < n:
        two = n - nfix >= 2 and T[n - 1, n - 2] != 0.0
        # the requested eigenvalue(s) nearest the block's own (SB01BD's rule): the smallest
        # move, hence the smallest gain and the best-conditioned closed loop
        here = np.linalg.eigvals(T[n - 2 :, n - 2 :]) if two else np.array([T[n - 1, n - 1]])
        if two:
            k = 2
            target: tuple[Any, ...]
            if pairs:
                target = ("pair", _take_nearest(pairs, here[0]))
            else:
                l1 = _take_nearest(reals, here[0])
                target = ("reals", l1, _take_nearest(reals, here[1]))
        elif reals:
            k = 1
            target = ("real", _take_nearest(reals, here[0]))
        else:
            # only pairs left: bring another 1×1 block next to the last one
            j = next(
                (
                    i
                    for i in range(n - 2, nfix - 1, -1)
                    if (i == nfix or T[i, i - 1] == 0.0) and T[i + 1, i] == 0.0
                ),
                None,
            )
            if j is None:
                return None
            if j != n - 2:
                T, Z, info = trexc(T, Z, j + 1, n - 1)
                if info != 0:
                    return None
                Bt = Z.T @ b
            k = 2
            target = ("pair", _take_nearest(pairs, T[n - 1, n - 1]))
        lo = n - k
        Bk, Tk = Bt[lo:], T[lo:, lo:]
        if _norm2(Bk) <= 1e-12 * nb:
            ev = np.linalg.eigvals(Tk) * scale
            raise SolverError(
                f"place: the pair is not controllable to working precision: eigenvalue(s) "
                f"{format_eigs(ev)} cannot be "
                "moved"
            )
        f = _place_block(Tk, Bk, target)
        if f is None:
            return None
        T[:, lo:] += Bt @ f
        K += f @ Z[:, lo:].T
        if k == 2:  # standardize the 2×2 block (real eigenvalues: triangular)
            T2, Q2 = sla.schur(T[lo:, lo:], output="real")
            T[lo:, :] = Q2.T @ T[lo:, :]
            T[:, lo:] = T[:, lo:] @ Q2
            Z[:, lo:] = Z[:, lo:] @ Q2
            T[lo:, lo:] = T2
            if target[0] == "reals":
                T[n - 1, n - 2] = 0.0
        T[lo:, :lo] = 0.0
        # move the assigned block(s) up, next to those assigned before: one 2×2 block for a
        # pair, two 1×1 blocks (each its own move) for two reals
        moves = (
            [(lo + 1, nfix + 1), (lo + 2, nfix + 2)]
            if target[0] == "reals"
            else [(lo + 1, nfix + 1)]
        )
        for ifst, ilst in moves:
            if ifst > ilst:
                T, Z, info = trexc(T, Z, ifst, ilst)
                if info != 0:
                    return None
        Bt = Z.T @ b
        nfix += k
    return K


def _take_nearest(pool: list[Any], z: complex) -> Any:
    """Remove and return the element of ``pool`` nearest ``z`` (pairs by their upper member)."""
    i = int(np.argmin([min(abs(x - z), abs(np.conj(x) - z)) for x in pool]))
    return pool.pop(i)


def format_eigs(ev: Array) -> str:
    """Eigenvalues for a message (real ones without an imaginary part)."""
    return ", ".join(
        f"{x.real:.4g}" if x.imag == 0 else f"{x:.4g}"
        for x in np.atleast_1d(np.asarray(ev, dtype=complex))
    )


def _place_block(Tk: Array, Bk: Array, target: tuple[Any, ...]) -> Array | None:
    """Local gain ``f`` (m × k) with ``eig(Tk + Bk f)`` the target (k = 1 or 2)."""
    if target[0] == "real":
        lam = float(target[1])
        return np.asarray(Bk.T * ((lam - Tk[0, 0]) / float((Bk @ Bk.T)[0, 0])))
    if target[0] == "pair":
        z = complex(target[1])
        Mt = np.array([[z.real, abs(z.imag)], [-abs(z.imag), z.real]])
        tr, det = 2 * z.real, abs(z) ** 2
    else:
        l1, l2 = float(target[1]), float(target[2])
        Mt = np.array([[l1, Tk[0, 1]], [0.0, l2]])
        tr, det = l1 + l2, l1 * l2
    U, sv, Vt = np.linalg.svd(Bk)
    if sv.size > 1 and sv[1] > 1e-8 * sv[0]:
        return np.asarray(np.linalg.pinv(Bk) @ (Mt - Tk))
    # rank-one input block: Ackermann on the 2×2 pair (Tk, b2), b2 = Bk v
    b2 = U[:, 0] * sv[0]
    C = np.column_stack([b2, Tk @ b2])
    if abs(np.linalg.det(C)) <= 1e-12 * max(1.0, _norm2(Tk)) * sv[0] ** 2:
        return None
    pT = Tk @ Tk - tr * Tk + det * np.eye(2)
    h = -np.linalg.solve(C, pT)[1]
    return np.outer(Vt[0], h)


def _real_block(p: Array) -> Array:
    """A real matrix with spectrum ``p`` (conjugate pairs as 2×2 rotation blocks)."""
    n = p.size
    M = np.zeros((n, n))
    used = np.zeros(n, dtype=bool)
    i = 0
    order = np.argsort(-np.abs(p.imag))
    for k in order:
        if used[k]:
            continue
        used[k] = True
        if abs(p[k].imag) > 1e-12 * max(1.0, abs(p[k])):
            j = next(
                jj
                for jj in order
                if not used[jj] and abs(p[jj] - np.conj(p[k])) < 1e-9 * max(1, abs(p[k]))
            )
            used[j] = True
            M[i : i + 2, i : i + 2] = [[p[k].real, abs(p[k].imag)], [-abs(p[k].imag), p[k].real]]
            i += 2
        else:
            M[i, i] = p[k].real
            i += 1
    return M


def _place_single(a: Array, b: Array, p: Array) -> Array:
    """Single-input assignment via an orthonormal Krylov (controller-Hessenberg) basis.

    In the basis ``Q`` of the Krylov space of ``(a, b)`` (Arnoldi), ``H = Qᵀ a Q`` is upper
    Hessenberg and ``Qᵀ b = β e₁``. The gain ``k`` with ``eig(H + β e₁ k) = p`` is the first row
    of the polynomial ``p(H)`` solved against the sub-diagonal product (Ackermann in Hessenberg
    form), which avoids the ill-conditioned controllability matrix.
    """
    n = a.shape[0]
    Q = np.zeros((n, n))
    H = np.zeros((n, n))
    beta = np.linalg.norm(b)
    Q[:, 0] = b / beta
    for j in range(n):
        w = a @ Q[:, j]
        for i in range(j + 1):
            H[i, j] = Q[:, i] @ w
            w = w - H[i, j] * Q[:, i]
        for i in range(j + 1):  # re-orthogonalize
            c = Q[:, i] @ w
            H[i, j] += c
            w = w - c * Q[:, i]
        if j + 1 < n:
            h = np.linalg.norm(w)
            if h < 1e-12:
                raise SolverError("place: the pair is not controllable from the chosen input")
            H[j + 1, j] = h
            Q[:, j + 1] = w / h
    # Ackermann: k = -e_nᵀ C⁻¹ p(H) in Hessenberg coordinates, with C upper triangular whose
    # last row is (0, ..., 0, β Π h_{i+1,i}).
    coeffs = np.real(np.poly(p))
    P = np.zeros((n, n))
    for c in coeffs:
        P = P @ H + c * np.eye(n)
    last = beta * np.prod(np.diag(H, -1)) if n > 1 else beta
    k_h = -P[n - 1] / last
    return np.asarray(k_h @ Q.T)


@dataclass(frozen=True)
class Friend:
    r"""A friend ``F`` of a controlled invariant :math:`\mathcal{V}` and what it achieved.

    Attributes:
        F: the gain (m × n) with :math:`(A + BF)\mathcal{V} \subseteq \mathcal{V}`.
        V: orthonormal basis of :math:`\mathcal{V}` (n × k).
        R: orthonormal basis of :math:`\mathcal{R}_\mathcal{V}` (n × r).
        internal_assigned: eigenvalues placed on :math:`\mathcal{R}_\mathcal{V}` (achieved).
        internal_fixed: eigenvalues of :math:`(A+BF)` on :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}`
            (the same for every friend; the invariant zeros when V = V*(ker C)).
        external_assigned: eigenvalues placed on the assignable part of
            :math:`\mathcal{X}/\mathcal{V}` (achieved).
        external_fixed: eigenvalues on :math:`\mathcal{X}/\mathcal{V}` no friend can move.
        invariance_residual: :math:`\|(I-P_\mathcal{V})(A+BF)V\|_2 / \|A\|_2`.
        spectrum_error: largest relative miss (:func:`spectrum_error`) between the spectrum of
            the returned closed loop ``eig(A + BF)`` and the one aimed at (the assigned
            eigenvalues and the fixed ones); 0 when nothing was assigned. Its accuracy is
            limited by :attr:`eigenvector_condition` (``~ eps κ ‖A+BF‖``).
        U: m × k input selection, ``im(B U) = im B ∩ V`` with ``B U`` of full column rank: the
            inputs that act inside V (feedback through them keeps V invariant).
    """

    F: Array
    V: Array
    R: Array
    internal_fixed: Array
    external_assigned: Array
    external_fixed: Array
    invariance_residual: float
    spectrum_error: float
    U: Array
    A_R: Array = field(repr=False)
    """``Rᵀ(A + BF)R`` in coordinates where R is orthonormal (balanced for :func:`friend`)."""
    closed_loop: Array = field(default_factory=lambda: np.zeros(0, dtype=complex))
    """``eig(A + BF)`` of the returned gain (sorted; empty when nothing was assigned)."""
    A_cl: Array = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    """``A + BF``."""

    @cached_property
    def eigenvector_condition(self) -> float:
        """``κ₂(X)`` of the eigenvector matrix of ``A + BF``: eigenvalues of the returned
        closed loop are determined to about ``eps κ ‖A + BF‖`` (inf for a defective loop)."""
        if self.A_cl.size == 0:
            return 1.0
        _, X = np.linalg.eig(self.A_cl)
        return float(np.linalg.cond(X))

    @cached_property
    def internal_assigned(self) -> Array:
        r"""Eigenvalues of ``A + BF`` on :math:`\mathcal{R}_\mathcal{V}` (sorted; computed on
        first use: an analysis that only needs R_V and the fixed eigenvalues skips them)."""
        return _sorted_eigs(self.A_R) if self.A_R.size else np.zeros(0, dtype=complex)

    @property
    def gain_norm(self) -> float:
        """``‖F‖₂``."""
        return _norm2(self.F)

    @property
    def eigenvalues(self) -> Array:
        """The whole closed-loop spectrum of ``A + BF`` (sorted): computed from the returned
        gain when eigenvalues were assigned, else from the blocks."""
        if self.closed_loop.size:
            return self.closed_loop
        ev = np.concatenate(
            [
                self.internal_assigned,
                self.internal_fixed,
                self.external_assigned,
                self.external_fixed,
            ]
        )
        return ev[np.lexsort((ev.imag, ev.real))]

    def check(self, rtol: float = 1e-8) -> bool:
        """True when the invariance residual and the spectrum error are below ``rtol``
        (spectrum error against ``1e3·rtol``, an eigenvalue assignment being less accurate)."""
        return self.invariance_residual <= rtol and self.spectrum_error <= 1e3 * rtol


@dataclass(frozen=True)
class Regulator:
    """An LQR design ``u = G x`` and the spectrum of ``A + B G`` it achieved (sorted).

    Attributes:
        G: m × n gain. eigenvalues: closed-loop eigenvalues (each ``Re λ < −margin``).
        margin: the stability margin it was designed for [1/s].
    """

    G: Array
    eigenvalues: Array
    margin: float


LQR_MARGINS = (0.1, 0.03, 0.01, 0.003, 0.001)
"""Default margins of :func:`lqr`, as fractions of the time scale ω, tried in turn."""

LQR_GAIN_BUDGET = 1e3
"""Largest default gain of :func:`lqr` relative to the plant's own, in balanced coordinates:
``‖G_b‖ ‖B_b‖ / ‖A_b‖``."""


@single_threaded
def lqr(
    A: object,
    B: object,
    margin: float | Sequence[float] | None = None,
    omega: float | None = None,
    accept: Callable[[Array], bool] | None = None,
    balance: bool = True,
) -> Regulator:
    r"""Linear-quadratic regulator for ``ẋ = A x + B u``, ``u = G x``, with a guaranteed
    stability margin: every eigenvalue of ``A + B G`` has ``Re λ < −margin``.

    Weights come from the system's own scales: with the balancing ``D`` of ``A`` (exact powers
    of two), ``Q = D⁻²`` (unit weight on the balanced state) and ``R = (‖D⁻¹B‖₂/ω)² I`` with
    ``ω`` the time scale (default :func:`time_scale` of ``A``, the RMS modulus of its nonzero
    eigenvalues). The Riccati equation is solved for ``A + margin·I``.

    The margin a pair can meet is bounded by the eigenvalues no input moves (those of ``A`` on
    the complement of the reachable subspace): ``margin < −max Re λ_u``, computed directly.
    The default margin is the largest of :data:`LQR_MARGINS` ``· ω``, each clipped at half
    that bound, whose gain stays within :data:`LQR_GAIN_BUDGET` of the plant's own (balanced
    ``‖G_b‖ ‖B_b‖ / ‖A_b‖``), else the smallest: so a slow fixed mode lowers the margin to what
    it allows, on any unit scale, instead of failing the design. Where the spectrum
    spans decades, ω is set by the fastest modes, and a margin of 10 % of it drags the slow
    ones so far left that the gain grows by 1e5 and more (stiff contacts on light links). This
    keeps gains of the order of the plant's own (a Butterworth pattern through few inputs can
    need 1e5 times more).

    ``balance=False`` takes ``Q = I`` in the given coordinates (``D = I``): for coordinates
    that are already unit-free, where the design must not depend on which orthonormal basis
    of a subspace it is given (balancing is not rotation invariant).

    ``margin`` may also be a sequence, clipped and tried in turn the same way; ``accept(G)``
    (``G`` the gain in the original coordinates) then replaces the budget test. The last margin
    is taken whatever its gain.

    Raises:
        SolverError: the pair is not stabilizable (naming the eigenvalue no input moves), or a
            given margin is beyond the bound (naming it and the bound).
    """
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    if n == 0:
        return Regulator(np.zeros((b.shape[1], 0)), np.zeros(0, dtype=complex), 0.0)
    om = time_scale(a) if omega is None else float(omega)
    # solve in the balanced coordinates x = D x_b, where the weight is the identity: the
    # same problem as Q = D⁻² in the original ones, but a well-conditioned Hamiltonian
    d = _balance(a) if balance else np.ones(n)
    ab0 = a * (1.0 / d)[:, None] * d[None, :]
    bn = b / d[:, None]
    nb = _norm2(bn)
    rho = (nb / om) ** 2 or 1.0

    def solve(alpha: float) -> tuple[Array, Array]:
        return _lqr_balanced(ab0 + alpha * np.eye(n), bn, rho, om + alpha, alpha)

    def ok(Gb: Array) -> bool:
        return accept(Gb / d[None, :]) if accept is not None else _in_budget(Gb, ab0, nb)

    def limit() -> tuple[float, str]:
        # computed only once a margin fails (a reachable subspace: ~1 ms at n = 60)
        cap, blocking = _margin_limit(ab0, bn)
        if not blocking.size:
            return float("inf"), ""
        what = f"the eigenvalue(s) {format_eigs(blocking)} cannot be moved by the inputs"
        if not cap > STAB_RTOL * _norm2(ab0):
            # no margin by the rank decision; a nearly unreachable mode may still be moved
            return float("inf"), what
        return cap, f"{what}, so the largest margin possible is {cap:.3g}"

    if isinstance(margin, (int, float)):
        alpha = float(margin)
        try:
            Gb, ev = solve(alpha)
        except SolverError as e:
            cap, reach = limit()
            if alpha >= cap:
                raise SolverError(f"lqr: margin {alpha:.3g} is out of reach: {reach}") from None
            raise SolverError(f"{e}; {reach}" if reach else str(e)) from None
    else:
        span = [f * om for f in LQR_MARGINS] if margin is None else [float(m) for m in margin]
        alphas = sorted(set(span), reverse=True)
        try:
            alpha, Gb, ev = _first_in_budget(solve, ok, alphas, strict=True)
        except SolverError:
            # a margin the pair cannot meet: clip the list at half the bound (closer, the
            # shifted Hamiltonian approaches the imaginary axis), so the largest margin the
            # pair can meet is tried, and say which eigenvalue blocks when none works
            cap, reach = limit()
            alphas = sorted({min(a, cap / 2) for a in span}, reverse=True)
            try:
                alpha, Gb, ev = _first_in_budget(solve, ok, alphas)
            except SolverError as e:
                raise SolverError(f"{e}; {reach}" if reach else str(e)) from None
    # u = Gb x_b = Gb D⁻¹ x; eig(A + B G) = eig of the shifted closed loop, minus the shift
    return Regulator(np.asarray(Gb / d[None, :]), _sorted(ev - alpha), alpha)


def _margin_limit(ab: Array, bn: Array) -> tuple[float, Array]:
    """The largest stability margin any feedback can give ``(ab, bn)``: ``−max Re λ`` over the
    eigenvalues of ``ab`` on the complement of its reachable subspace (those no input moves),
    with them; ``inf`` and none for a reachable pair."""
    if not bn.shape[1]:
        ev = np.linalg.eigvals(ab)
        return float(-np.max(ev.real)), ev
    _, Ru = _controllable_split(ab, bn, RTOL)
    if not Ru.shape[1]:
        return float("inf"), np.zeros(0, dtype=complex)
    ev = np.linalg.eigvals(Ru.T @ ab @ Ru)
    return float(-np.max(ev.real)), ev[ev.real >= np.max(ev.real) - 1e-9 * max(1.0, _norm2(ab))]


def _first_in_budget(
    solve: Callable[[float], tuple[Array, Array]],
    ok: Callable[[Array], bool],
    alphas: Sequence[float],
    strict: bool = False,
) -> tuple[float, Array, Array]:
    """The first margin of ``alphas`` (descending) whose gain ``ok`` accepts, else the last
    (taken whatever its gain). A margin whose Riccati equation fails counts as not accepted
    (``strict``: raises at once); at the last one the failure is raised."""
    for k, alpha in enumerate(alphas):
        try:
            Gb, ev = solve(alpha)
        except SolverError:
            if strict or k == len(alphas) - 1:
                raise
            continue  # a smaller margin may be met
        if k == len(alphas) - 1 or ok(Gb):
            break
    return alpha, Gb, ev


def _in_budget(Gb: Array, ab: Array, nb: float) -> bool:
    """``‖G_b‖ ‖B_b‖ ≤ LQR_GAIN_BUDGET ‖A_b‖`` (2-norms), decided by Frobenius bounds when they
    suffice (``‖G‖₂ ≤ ‖G‖_F``, ``‖A‖₂ ≥ ‖A‖_F/√n``; microseconds), else by the 2-norms."""
    bound = LQR_GAIN_BUDGET / (nb or 1.0)
    if np.linalg.norm(Gb) <= bound * np.linalg.norm(ab) / np.sqrt(ab.shape[0]):
        return True
    return _norm2(Gb) <= bound * _norm2(ab)


def _lqr_balanced(
    ab: Array, bn: Array, rho: float, scale: float, alpha: float
) -> tuple[Array, Array]:
    """The LQR gain ``G_b`` of the shifted balanced problem (``Q = I``, ``R = ρ I``) and the
    spectrum of ``ab + bn G_b``: doubling, else the Schur method, else scipy."""
    n = ab.shape[0]
    R = rho * np.eye(bn.shape[1])
    Q = np.eye(n)
    # overflow on the way to an unstabilizable pair's failure is expected and checked for
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        # γ = 0.3 ω: the fewest doubling steps over the shipped scenes and batch families (8
        # on the Allegro grasps against 10 at γ = ω)
        got = _care_sda(ab, bn @ bn.T / rho, Q, 0.3 * scale)
        if got is None:
            got = _care(ab, bn, Q, R)
        if got is None:
            try:
                P = sla.solve_continuous_are(ab, bn, Q, R)
                ev = np.linalg.eigvals(ab - bn @ (bn.T @ P) / rho)
            except (np.linalg.LinAlgError, ValueError) as e:
                raise SolverError(
                    f"lqr: the pair is not stabilizable with margin {alpha:.3g} ({e})"
                ) from None
            if not (np.all(np.isfinite(ev)) and np.all(ev.real < 0)):  # scipy does not check
                raise SolverError(
                    f"lqr: the pair is not stabilizable with margin {alpha:.3g} (the Riccati "
                    "solution does not stabilize it)"
                )
        else:
            P, ev = got
    return -(bn.T @ P) / rho, ev


@single_threaded
def lqr_gain(
    A: object,
    B: object,
    margin: float | None = None,
    omega: float | None = None,
    balance: bool = True,
) -> Array:
    """The gain ``G`` of :func:`lqr`."""
    return lqr(A, B, margin, omega, balance=balance).G


def _sorted(ev: Array) -> Array:
    return ev[np.lexsort((ev.imag, ev.real))]


def _care_sda(
    A: Array, G: Array, Q: Array, gamma: float, maxit: int = 40
) -> tuple[Array, Array] | None:
    r"""Stabilizing solution of ``AᵀX + XA − XGX + Q = 0`` (``G, Q ⪰ 0``) by the
    structure-preserving doubling algorithm (Chu, Fan, Lin 2005) on n × n matrices.

    The Cayley transform :math:`(H+\gamma I)(H-\gamma I)^{-1}` of the Hamiltonian, written in
    standard symplectic form with :math:`A_- = A - \gamma I`, :math:`W = A_-^T + Q A_-^{-1} G`:

    .. math:: E_0 = I + 2\gamma W^{-T},\quad G_0 = 2\gamma W^{-T} G A_-^{-T},\quad
       H_0 = 2\gamma W^{-1} Q A_-^{-1},

    then :math:`E_{k+1} = E_k (I + G_k H_k)^{-1} E_k`, :math:`G_{k+1} = G_k + E_k (I + G_k
    H_k)^{-1} G_k E_k^T`, :math:`H_{k+1} = H_k + E_k^T H_k (I + G_k H_k)^{-1} E_k \to X`,
    quadratically (``E_k ~ S^{2^k}`` with ``S`` the Cayley image of the closed loop): 6–10
    steps on the shipped grasps, about 3 times faster than the ordered Schur form of the
    2n × 2n Hamiltonian. ``gamma`` [1/s]: the Cayley shift (:func:`lqr` uses 0.3 ω).

    Returns ``(X, eig(A − G X))``, or ``None`` (use the Schur method) when a step is
    ill-conditioned, it does not converge, the residual is not small or the closed loop is not
    stable.
    """
    n = A.shape[0]
    eye = np.eye(n)
    eps = np.finfo(float).eps
    Ami = _inverse(A - gamma * eye, 1e3 * eps)
    if Ami is None:
        return None
    AmiG = Ami @ G  # A₋⁻¹ G
    Wi = _inverse(A.T - gamma * eye + Q @ AmiG, 1e3 * eps)
    if Wi is None:
        return None
    E = eye + 2 * gamma * Wi.T
    Gk = 2 * gamma * Wi.T @ AmiG.T
    Hk = 2 * gamma * Wi @ Q @ Ami
    for _ in range(maxit):
        # explicit (I + GH)⁻¹ from getrf/getri and two products: half the cost of an LU solve
        # with 2n right-hand sides at these sizes (the residual check below guards accuracy)
        Mi = _inverse(eye + Gk @ Hk, 0.0)
        if Mi is None:
            return None
        ME = Mi @ E
        dH = E.T @ (Hk @ ME)
        Hk = Hk + dH
        step = np.linalg.norm(dH, 1)
        if not np.isfinite(step):
            return None
        # quadratic convergence: what the later steps would add is ~ step² (relative), so a
        # step of 1e-10 leaves X converged (1e-17 from iterating on to 1e-14: one step less)
        if step <= 1e-10 * np.linalg.norm(Hk, 1):
            break
        Gk = Gk + E @ (Mi @ Gk) @ E.T
        E = E @ ME
    else:
        return None
    X = (Hk + Hk.T) / 2
    # the accuracy the problem allows, as for the Schur method: ~ eps · cond([I; X]) ≈ eps ‖X‖
    kappa = max(1.0, float(np.linalg.norm(X, 1))) if np.all(np.isfinite(X)) else 1.0
    return _riccati_accept(A, G, Q, X, kappa)


def _inverse(M: Array, rcond_min: float) -> Array | None:
    """``M⁻¹`` by LAPACK getrf/getri, or None when ``M`` is singular or its reciprocal
    condition number (1-norm estimate) is below ``rcond_min``."""
    getrf, getri, gecon = sla.lapack.get_lapack_funcs(("getrf", "getri", "gecon"), (M,))
    lu, piv, info = getrf(M)
    if info != 0:
        return None
    if rcond_min > 0:
        rc, info = gecon(lu, np.linalg.norm(M, 1), norm="1")
        if info != 0 or rc < rcond_min:
            return None
    inv, info = getri(lu, piv)
    return np.asarray(inv) if info == 0 and np.all(np.isfinite(inv)) else None


def _care(A: Array, B: Array, Q: Array, R: Array) -> tuple[Array, Array] | None:
    """Stabilizing solution of ``AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0`` by the Schur method (Laub):
    the stable invariant subspace of the Hamiltonian from one ordered real Schur form, several
    times cheaper than scipy's QZ-based solver on these sizes. Returns ``(P, eig(A − B R⁻¹BᵀP))``,
    or ``None`` (use scipy) when the stable subspace has the wrong dimension, the residual is not
    small or the regulator is not stabilizing."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    try:
        _, Z, sdim = sla.schur(H, output="real", sort="lhp")
        if sdim != n:
            return None
        lu = sla.lu_factor(Z[:n, :n].T, check_finite=False)
        P = sla.lu_solve(lu, Z[n:, :n].T, check_finite=False).T
        rcond, _ = sla.lapack.dgecon(lu[0], np.linalg.norm(Z[:n, :n], 1), norm="1")
    except (np.linalg.LinAlgError, ValueError):
        return None
    if rcond <= 0:
        return None
    # accuracy the problem allows: ~ eps · cond(Z11) (scipy's QZ solver does no better); the
    # spectrum is that of the closed loop the gain from this P gives (the stable eigenvalues
    # of H, in T11, can differ from it by the conditioning of P)
    return _riccati_accept(A, G, Q, (P + P.T) / 2, 1.0 / rcond)


def _riccati_accept(
    A: Array, G: Array, Q: Array, X: Array, kappa: float
) -> tuple[Array, Array] | None:
    """``(X, eig(A − G X))`` when ``X`` solves ``AᵀX + XA − XGX + Q = 0`` to the accuracy the
    problem allows (``max(1e-10, 100 eps κ)`` relative, ``κ`` a condition estimate) and the
    closed loop is stable; else None."""
    if not np.all(np.isfinite(X)):
        return None
    res = A.T @ X + X @ A - X @ G @ X + Q
    scale = np.linalg.norm(A.T @ X, 1) + np.linalg.norm(Q, 1) + 1e-300
    if np.linalg.norm(res, 1) > max(1e-10, 100 * np.finfo(float).eps * kappa) * scale:
        return None
    ev = np.linalg.eigvals(A - G @ X)
    if not np.all(ev.real < 0):
        return None
    return np.asarray(X), ev


def time_scale(M: Array) -> float:
    """RMS modulus of the nonzero eigenvalues of ``M`` (``‖M‖``, or 1, when all vanish).

    "Nonzero" is relative to the largest modulus (``> 1e-6 max |λ|``), so rounding-level
    eigenvalues of integrators and rigid modes do not dilute the mean."""
    n = M.shape[0]
    ev = np.linalg.eigvals(M) if n else np.zeros(0)
    mods = np.abs(ev)
    top = float(mods.max()) if mods.size else 0.0
    nz = mods[mods > 1e-6 * top] if top > 0 else mods[:0]
    return float(np.sqrt(np.mean(nz**2))) if nz.size else (_norm2(M) or 1.0)


def _default_poles(M: Array) -> Array:
    """Default eigenvalues for a block with open-loop matrix ``M``: a Butterworth pattern whose
    radius is the RMS modulus of the nonzero open-loop eigenvalues (the block's own time scale),
    or ``‖M‖₂`` (1 if zero) when all open-loop eigenvalues vanish."""
    return butterworth(M.shape[0], time_scale(M))


@single_threaded
def friend(
    A: object,
    B: object,
    V: object,
    internal: Sequence[complex] | Array | None = None,
    external: Sequence[complex] | Array | None = None,
    rtol: float = RTOL,
    assign: bool = True,
    method: str = "place",
    lqr_balance: bool = True,
) -> Friend:
    r"""A state feedback ``F`` with :math:`(A + BF)\mathcal{V} \subseteq \mathcal{V}`.

    Construction: the minimum-norm gain that makes V invariant,
    :math:`F_0 = -\big((I-P_\mathcal{V})B\big)^+ (I-P_\mathcal{V}) A P_\mathcal{V}` (zero when
    :math:`A\mathcal{V} \subseteq \mathcal{V}` already, e.g. for the whole space); then place
    ``internal`` on :math:`\mathcal{R}_\mathcal{V}` through the inputs
    :math:`\operatorname{im}B\cap\mathcal{V}` (which keep V invariant), and ``external`` on the
    reachable part of the induced pair on :math:`\mathcal{X}/\mathcal{V}` with a gain that
    vanishes on V. Eigenvalues on :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}` and the unreachable
    part of :math:`\mathcal{X}/\mathcal{V}` are fixed and reported.

    Args:
        A: n × n state matrix.
        B: n × m input matrix.
        V: basis of an (A, im B)-controlled invariant.
        internal: ``dim R_V`` eigenvalues for :math:`\mathcal{R}_\mathcal{V}`; default: a
            Butterworth pattern at the block's own time scale (:func:`butterworth`).
        external: eigenvalues for the assignable part of :math:`\mathcal{X}/\mathcal{V}`, same
            default.
        rtol: rank tolerance.
        method: for a block without a requested list: ``place`` (the Butterworth default) or
            ``lqr`` (:func:`lqr_gain`, smaller gains on weakly actuated blocks).
        lqr_balance: with ``method="lqr"``, balance each block before weighting it
            (:func:`lqr`'s ``balance``); False for unit-free coordinates, where the design then
            depends on the subspaces alone, not on the bases the friend picks for them.
        assign: when False, return the least-squares friend ``F_0`` without placing any
            eigenvalue: enough for the fixed eigenvalues and ``R_V``, which do not depend on
            the friend, at a fraction of the cost.

    Raises:
        InputError: V is not a controlled invariant, or a list has the wrong length.
    """
    A_ = _square(A)
    n = A_.shape[0]
    B_ = _as_matrix(B, "B", rows=n)
    if method not in ("place", "lqr"):
        raise InputError("method", method, "'place' or 'lqr'")
    bal = _Balanced(A_)
    core = _friend_core(
        bal.a * bal.norm,  # balanced, not normalized: eigenvalues are those of A
        bal.norm,
        bal.mat_in(B_),
        bal.sub_in(_as_matrix(V, "V", rows=n), rtol),
        internal,
        external,
        rtol,
        assign,
        method == "lqr",
        lqr_balance,
    )
    F = core.F / bal.D[None, :]
    v = bal.sub_out(core.V, rtol)
    resid = 0.0
    Acl = A_ + B_ @ F
    if 0 < v.shape[1] < n:
        AV = Acl @ v
        resid = _norm2(AV - v @ (v.T @ AV)) / (_norm2(A_) or 1.0)
    err, closed = 0.0, np.zeros(0, dtype=complex)
    if assign and n:
        # the error of the closed loop actually returned, not of the blocks it was built from
        closed = _sorted_eigs(Acl)
        err = spectrum_error(
            closed,
            np.concatenate([core.targets, core.internal_fixed, core.external_fixed]),
        )
    return Friend(
        F=F,
        V=v,
        R=bal.sub_out(core.R, rtol),
        internal_fixed=core.internal_fixed,
        external_assigned=core.external_assigned,
        external_fixed=core.external_fixed,
        invariance_residual=resid,
        spectrum_error=err,
        U=core.U,
        A_R=core.A_R,
        closed_loop=closed,
        A_cl=Acl,
    )


@dataclass(frozen=True)
class _FriendCore:
    F: Array
    V: Array
    R: Array
    U: Array
    A_R: Array
    internal_fixed: Array
    external_assigned: Array
    external_fixed: Array
    targets: Array


def _friend_core(
    a: Array,
    sa: float,
    b: Array,
    v: Array,
    internal: Sequence[complex] | Array | None,
    external: Sequence[complex] | Array | None,
    rtol: float,
    assign: bool,
    lqr: bool,
    lqr_balance: bool = True,
) -> _FriendCore:
    """:func:`friend` in (balanced) coordinates where the rank decisions are well posed;
    ``sa = ‖a‖₂``."""
    n = a.shape[0]
    m = b.shape[1]
    k = v.shape[1]
    an = a / sa
    # rank decisions on the column-normalized inputs (an input's units do not change im b);
    # gains stay minimal in the caller's input coordinates
    bn, c = _column_normalized(b) if m else (b, np.ones(0))
    if m:
        Ub, sb, _ = np.linalg.svd(bn, full_matrices=False)
        rb = int(np.sum(sb > rtol * sb[0])) if sb[0] > 0 else 0
        bq = Ub[:, :rb]
        row = _qr_basis(b.T @ bq) if rb else np.zeros((m, 0))  # row space of b
        if assign:
            _warn_weak_inputs(sb, rb, "friend")
    else:
        bq, row, sb = np.zeros((n, 0)), np.zeros((0, 0)), np.zeros(1)
    whole = k == n
    if not whole:
        _require_controlled_invariant(an, bq, v)
    # F0 = -((I-P_V) b)^+ (I-P_V) a P_V: the smallest gain that keeps V invariant (the rank of
    # (I-P_V) b decided on its normalized columns, the pseudo-inverse in b's own coordinates)
    if 0 < k < n and m:
        Pb = _off(v, b)
        Um, sm, Vmt = np.linalg.svd(Pb, full_matrices=False)
        # against the operand's scale ‖b_n‖ (not ‖(I-P_V) b_n‖, which is small when the
        # inputs act nearly inside V): a direction that leaves V by rounding is no input
        sn = np.linalg.svd(Pb / c[None, :], compute_uv=False)
        rm = int(np.sum(sn > rtol * float(sb[0])))
        U0 = Vmt[:rm].T @ ((Um[:, :rm].T @ _off(v, a @ v)) / sm[:rm, None])
        F = -U0 @ v.T
    else:
        F = np.zeros((m, n))
    Acl = a + b @ F
    R = _rv(an, bq, v, rtol) if k else v
    # inputs acting inside V: im(b U) = im b ∩ V, restricted to the row space of b
    if whole or not m:
        Usel = row if m else np.zeros((0, 0))
    else:
        Nn = _kernel_abs(_off(v, bn) if k else bn, rtol * float(sb[0]))
        Usel = _span(row @ (row.T @ (Nn / c[:, None])), rtol) if Nn.shape[1] else Nn
    r = R.shape[1]
    req_int = np.asarray(internal, dtype=complex).ravel() if internal is not None else None
    if req_int is not None and req_int.size != r:
        raise InputError("internal", f"{req_int.size} eigenvalues", f"{r} (dim R_V)")
    p_int = np.zeros(0, dtype=complex)
    if r and assign:
        Gr, p_int = _assign_block(R.T @ Acl @ R, R.T @ b @ Usel, req_int, lqr, lqr_balance)
        F = F + Usel @ Gr @ R.T
        Acl = a + b @ F
    # quotient V / R_V
    W = _intersect(v, complement(R) if r else np.eye(n), rtol) if k > r else np.zeros((n, 0))
    int_fixed = _sorted_eigs(W.T @ Acl @ W)
    # external: X / V
    Z = complement(v) if k < n else np.zeros((n, 0))
    A_Z = Z.T @ Acl @ Z
    B_Z = Z.T @ b
    Rc, Ru = (
        _controllable_split(A_Z, B_Z, rtol, c, float(sb[0]))
        if Z.shape[1]
        else (np.zeros((0, 0)), np.zeros((0, 0)))
    )
    nc = Rc.shape[1]
    req_ext = np.asarray(external, dtype=complex).ravel() if external is not None else None
    if req_ext is not None and req_ext.size != nc:
        raise InputError(
            "external", f"{req_ext.size} eigenvalues", f"{nc} (the assignable part of X/V)"
        )
    p_ext = np.zeros(0, dtype=complex)
    if nc and assign:
        Gc, p_ext = _assign_block(Rc.T @ A_Z @ Rc, Rc.T @ B_Z, req_ext, lqr, lqr_balance)
        F = F + Gc @ Rc.T @ Z.T
        Acl = a + b @ F
        A_Z = Z.T @ Acl @ Z
    ext_assigned = _sorted_eigs(Rc.T @ A_Z @ Rc) if nc else np.zeros(0, dtype=complex)
    ext_fixed = _sorted_eigs(Ru.T @ A_Z @ Ru) if Ru.size else np.zeros(0, dtype=complex)
    A_Rcl = R.T @ Acl @ R
    return _FriendCore(
        F=F,
        V=v,
        R=R,
        U=Usel,
        A_R=A_Rcl,
        internal_fixed=int_fixed,
        external_assigned=ext_assigned,
        external_fixed=ext_fixed,
        targets=np.concatenate([p_int, p_ext]),
    )


def _assign_block(
    A: Array, B: Array, requested: Array | None, lqr: bool, balance: bool = True
) -> tuple[Array, Array]:
    """Gain and target spectrum for one block of a friend: the requested eigenvalues placed, or
    without a list the LQR default (its achieved spectrum is the target) or the Butterworth one."""
    if requested is None and lqr:
        G = lqr_gain(A, B, balance=balance)
        return G, _sorted_eigs(A + B @ G)
    p = requested if requested is not None else _default_poles(A)
    return place(A, B, p), p


def internal_eigenvalues(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Fixed internal eigenvalues of a controlled invariant: the spectrum of :math:`A+BF` on
    :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}` (independent of the friend F)."""
    return friend(A, B, V, rtol=rtol, assign=False).internal_fixed


def external_fixed_eigenvalues(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Eigenvalues on :math:`\mathcal{X}/\mathcal{V}` that no friend can move."""
    return friend(A, B, V, rtol=rtol, assign=False).external_fixed


@single_threaded
def invariant_zeros(A: object, B: object, C: object, rtol: float = RTOL) -> Array:
    r"""Invariant zeros of (A, B, C): the fixed internal eigenvalues of
    :math:`\mathcal{V}^*(A, \operatorname{im}B, \ker C)`."""
    a = _square(A)
    n = a.shape[0]
    c = _as_matrix(C, "C", cols=n)
    b = _as_matrix(B, "B", rows=n)
    bal = _Balanced(a)
    kb = bal.kernel_in(c, rtol)  # ker C decided in balanced coordinates, rows normalized
    vb = _vstar(bal.a, _input_basis(bal.mat_in(b), rtol), kb, rtol) if kb.shape[1] < n else kb
    return internal_eigenvalues(a, b, bal.sub_out(vb, rtol), rtol)


def is_stable(eigs: Array, scale: float, stab_rtol: float = STAB_RTOL) -> bool:
    """True when every eigenvalue satisfies ``Re λ < −stab_rtol·scale`` (``scale``: ``‖A‖₂``)."""
    e = np.asarray(eigs, dtype=complex)
    return bool(np.all(e.real < -stab_rtol * max(scale, 1e-300)))


def is_internally_stabilizable(
    A: object, B: object, V: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> bool:
    """True when the fixed internal eigenvalues of V are stable with a margin."""
    a = _square(A)
    return is_stable(internal_eigenvalues(a, B, V, rtol), _norm2(a), stab_rtol)


def is_externally_stabilizable(
    A: object, B: object, V: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> bool:
    """True when the unassignable eigenvalues on X/V are stable with a margin."""
    a = _square(A)
    return is_stable(external_fixed_eigenvalues(a, B, V, rtol), _norm2(a), stab_rtol)


@single_threaded
def max_stabilizable_controlled_invariant(
    A: object, B: object, K: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> Array:
    r""":math:`\mathcal{V}_g`: the largest internally stabilizable controlled invariant in
    :math:`\mathcal{K}`: :math:`\mathcal{R}_{\mathcal{V}^*}` plus the stable invariant subspace
    of :math:`A+BF` on :math:`\mathcal{V}^*/\mathcal{R}_{\mathcal{V}^*}` (ordered Schur form)."""
    a = _square(A)
    vs = max_controlled_invariant(a, B, K, rtol)
    fr = friend(a, B, vs, rtol=rtol, assign=False)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    R = fr.R
    if vs.shape[1] == R.shape[1]:
        return R
    W = _intersect(vs, complement(R) if R.shape[1] else np.eye(n), rtol)
    Aw = W.T @ (a + b @ fr.F) @ W
    margin = stab_rtol * (_norm2(a) or 1.0)
    T, Zs, k = sla.schur(Aw, output="real", sort=lambda x, y: x < -margin)
    del T
    return _orth_abs(np.hstack([R, W @ Zs[:, :k]]), rtol)


@dataclass(frozen=True)
class DecouplingTest:
    """Disturbance decoupling by state feedback: ``ẋ = Ax + Bu + Dw``, output ``e = E x``.

    Attributes:
        solvable: im D ⊆ V*(A, im B, ker E) (decoupling without stability).
        solvable_with_stability: also internally stable: ``V_m = V* ∩ S*(A, ker E, im B + im D)``
            internally stabilizable and (A, B) stabilizable (Basile–Marro Th. 4.2-4).
        Vstar: basis of V*.
    """

    solvable: bool
    solvable_with_stability: bool
    Vstar: Array


@single_threaded
def disturbance_decoupling(
    A: object, B: object, D: object, E: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> DecouplingTest:
    """Test the disturbance decoupling problem with and without internal stability."""
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    d = _as_matrix(D, "D", rows=n)
    e = _as_matrix(E, "E", cols=n)
    # every subspace in balanced coordinates, where the rank decisions do not see units
    bal = _Balanced(a)
    kb = bal.kernel_in(e, rtol)
    bb = _input_basis(bal.mat_in(b), rtol)
    db = _input_basis(bal.mat_in(d), rtol)
    vsb = _vstar(bal.a, bb, kb, rtol) if kb.shape[1] < n else kb
    vs = bal.sub_out(vsb, rtol)
    ok = contains(vsb, db) if db.shape[1] else True
    if not ok:
        return DecouplingTest(False, False, vs)
    s1 = _sstar(bal.a, kb, _orth_abs(np.hstack([bb, db]), rtol), rtol)
    vm = bal.sub_out(_intersect(vsb, s1, rtol), rtol)
    stab_int = is_internally_stabilizable(a, b, vm, rtol, stab_rtol) if vm.shape[1] else True
    stab_ext = is_externally_stabilizable(a, b, np.zeros((n, 0)), rtol, stab_rtol)
    return DecouplingTest(True, stab_int and stab_ext, vs)


__all__ = [
    "LQR_GAIN_BUDGET",
    "LQR_MARGINS",
    "RANK_BAND",
    "RTOL",
    "STAB_RTOL",
    "DecouplingTest",
    "Friend",
    "RankDecision",
    "Regulator",
    "basis",
    "butterworth",
    "canonical_basis",
    "complement",
    "contains",
    "controllability_subspace",
    "decide_rank",
    "disturbance_decoupling",
    "external_fixed_eigenvalues",
    "friend",
    "image",
    "input_selection",
    "internal_eigenvalues",
    "intersection",
    "invariant_zeros",
    "inverse_image",
    "is_controlled_invariant",
    "is_externally_stabilizable",
    "is_internally_stabilizable",
    "is_stable",
    "kernel",
    "lqr",
    "lqr_gain",
    "max_controlled_invariant",
    "max_invariant",
    "max_stabilizable_controlled_invariant",
    "min_conditioned_invariant",
    "orth",
    "place",
    "projector",
    "reachable_subspace",
    "spectrum_error",
    "subspace_distance",
    "time_scale",
]
