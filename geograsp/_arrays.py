"""Small array helpers shared across the pipeline's stages."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Array = np.ndarray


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


__all__ = ["block_diag"]
