"""Rank decisions: thresholds relative to the right scale, ambiguous ranks, the audit of how close
they come, orthonormal bases of images and kernels, and input checks.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from geograsp._arrays import norm2 as _norm2
from geograsp._arrays import svd as _svd
from geograsp.errors import InputError, NumericalError, described, warn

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


def _as_matrix(M: object, name: str, rows: int | None = None, cols: int | None = None) -> Array:
    """Return ``M`` as a finite 2-D float array, checking its shape."""
    a = np.asarray(M, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1) if rows is None or a.shape[0] == rows else a.reshape(1, -1)
    if a.ndim != 2:
        raise InputError(name, described(f"an array of shape {a.shape}"), "a 2-D matrix")
    if rows is not None and a.shape[0] != rows:
        raise InputError(f"{name}.shape", a.shape, f"{rows} rows")
    if cols is not None and a.shape[1] != cols:
        raise InputError(f"{name}.shape", a.shape, f"{cols} columns")
    if not np.all(np.isfinite(a)):
        raise InputError(name, described("a matrix with NaN or inf entries"), "finite entries")
    return a


def _square(A: object, name: str = "A") -> Array:
    a = _as_matrix(A, name)
    if a.shape[0] != a.shape[1]:
        raise InputError(f"{name}.shape", a.shape, "a square matrix")
    return a


def _normalized(A: Array) -> Array:
    s = _norm2(A)
    return A / s if s > 0 else A


def _column_normalized(M: Array) -> tuple[Array, Array]:
    """``(M diag(1/c), c)`` with ``c`` the column norms (1 for a zero column)."""
    c = np.linalg.norm(M, axis=0) if M.size else np.ones(M.shape[1])
    c = np.where(c > 0, c, 1.0)
    return M / c[None, :], c


WEAK_INPUT_RTOL: float = 1e-6
"""Nearly dependent inputs: when the column-normalized input matrix has
``σ_min/σ_max < WEAK_INPUT_RTOL`` (but above the rank tolerance) a feedback along the weak
direction needs gains ``~ 1/σ_min`` times larger; :func:`friend` and :func:`place` warn
(:class:`~geograsp.errors.GeograspWarning`) and keep the direction (no regularization)."""


def _warn_weak_inputs(s: Array, r: int, where: str) -> None:
    """Warn when the kept singular values of a column-normalized input matrix spread beyond
    :data:`WEAK_INPUT_RTOL`."""
    if r > 1 and s[r - 1] < WEAK_INPUT_RTOL * s[0]:
        warn(
            f"{where}: inputs nearly dependent (σ_min/σ_max = {s[r - 1] / s[0]:.2g} of the "
            f"column-normalized B): gains along the weak direction grow as "
            f"{s[0] / s[r - 1]:.2g} times"
        )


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
    U, s, _ = _svd(M, full_matrices=False)
    _audit(s, atol)
    r = int(np.sum(s > atol))
    return U[:, :r].copy()


def _kernel_abs(M: Array, atol: float) -> Array:
    """Orthonormal basis of ``ker M`` with singular values ``≤ atol`` taken as zero."""
    n = M.shape[1]
    if M.shape[0] == 0 or n == 0:
        return np.eye(n)
    # Vt is n × n either way; the thin SVD of a tall M skips the m × m U (a fifth of the time
    # at 44 × 6)
    _, s, Vt = _svd(M, full_matrices=M.shape[0] < n)
    _audit(s, atol)
    r = int(np.sum(s > atol))
    return Vt[r:].T.copy()


def _orth_rel(a: Array, rtol: float) -> Array:
    """Orthonormal basis of ``im a`` from one SVD, threshold ``rtol·σ_max(a)``."""
    if a.size == 0:
        return np.zeros((a.shape[0], 0))
    U, s, _ = _svd(a, full_matrices=False)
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
    _, s, Vt = _svd(a, full_matrices=a.shape[0] < n)  # Vt is n × n either way
    r = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    return Vt[r:].T.copy()


def _sorted_eigs(M: Array) -> Array:
    if M.size == 0:
        return np.zeros(0, dtype=complex)
    return _sorted(np.linalg.eigvals(M))


def format_eigs(ev: Array) -> str:
    """Eigenvalues for a message (real ones without an imaginary part, no negative zeros)."""
    zs = [complex(x.real + 0.0, x.imag + 0.0) for x in np.atleast_1d(np.asarray(ev, dtype=complex))]
    return ", ".join(f"{z.real:.4g}" if z.imag == 0 else f"{z:.4g}" for z in zs)


def _sorted(ev: Array) -> Array:
    return ev[np.lexsort((ev.imag, ev.real))]
