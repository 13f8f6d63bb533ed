"""Small array helpers shared across the pipeline's stages."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

Array = np.ndarray


def symmetric(M: Array) -> bool:
    """``M = Mᵀ`` to 1e-9 of its norm: the symmetry every input matrix is checked for."""
    return bool(np.linalg.norm(M - M.T) <= 1e-9 * max(float(np.linalg.norm(M)), 1e-300))


def semidefinite(eigenvalues: Array) -> bool:
    """The eigenvalues of a symmetric matrix are ``≥ 0`` up to rounding (down to −1e-12 of the
    largest magnitude): a positive semidefinite matrix, as a damping must be."""
    ev = np.asarray(eigenvalues)
    return bool(ev.min(initial=0.0) >= -1e-12 * float(np.abs(ev).max(initial=0.0)))


def block_diag(blocks: Sequence[Array]) -> Array:
    """Block-diagonal matrix of square or rectangular blocks (scipy's costs 10× more at these
    sizes: it goes through the array-API layer)."""
    r = sum(b.shape[0] for b in blocks)
    c = sum(b.shape[1] for b in blocks)
    out = np.zeros((r, c))
    i = j = 0
    for b in blocks:
        out[i : i + b.shape[0], j : j + b.shape[1]] = b
        i += b.shape[0]
        j += b.shape[1]
    return out


def norm2(A: Array) -> float:
    r"""The spectral norm :math:`\|A\|_2 = \sigma_{max}(A)` (0 for an empty matrix), from the
    largest eigenvalue of the smaller Gram matrix of ``A / max|a_ij|`` (scaled so that the
    square neither overflows nor underflows): the largest eigenvalue of a symmetric matrix is
    accurate to a few ulps of itself, so this is exact to rounding like the SVD, at a third to
    half of its cost on the tall blocks here. A vector's is its Euclidean norm."""
    if not A.size:
        return 0.0
    if A.ndim == 1:
        return float(np.linalg.norm(A))
    s = float(np.max(np.abs(A)))
    if not s > 0 or not np.isfinite(s):  # zero, NaN, or an infinite entry (norm ∞)
        return s
    B = A / s
    gram = B.T @ B if B.shape[0] >= B.shape[1] else B @ B.T
    return s * float(np.sqrt(max(float(np.linalg.eigvalsh(gram)[-1]), 0.0)))


def svd(A: Array, full_matrices: bool = True, compute_uv: bool = True) -> Any:
    """``np.linalg.svd``, checked: OpenBLAS's divide-and-conquer ``gesdd`` can return NaN
    singular vectors with success (seen on a finite 46 × 56 block of norm 1 inside the V*
    iteration, which then stopped with "SVD did not converge"), and can fail to converge; the
    QR-iteration driver ``gesvd`` is used then."""
    try:
        out: Any = np.linalg.svd(A, full_matrices=full_matrices, compute_uv=compute_uv)  # type: ignore[call-overload]
        parts = out if compute_uv else (out,)
        if all(np.isfinite(x).all() for x in parts) or not np.isfinite(A).all():
            return out
    except np.linalg.LinAlgError:
        if not np.isfinite(A).all():
            raise
    import scipy.linalg as sla

    return sla.svd(A, full_matrices=full_matrices, compute_uv=compute_uv, lapack_driver="gesvd")


__all__ = ["block_diag", "norm2", "svd"]
