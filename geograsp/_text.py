"""Text formatting shared by the reports (no numerics beyond display rounding)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def finite_or_none(x: float) -> float | None:
    """``x`` as a JSON number, or None (null) for NaN and ±inf (JSON has neither)."""
    return float(x) if np.isfinite(x) else None


def percent(x: float, digits: int = 1) -> str:
    """``x`` as a percentage to ``digits`` decimals, with no sign on a value that rounds to zero
    (a margin of -1e-16 on the friction-cone boundary prints ``0.0%``, not ``-0.0%``)."""
    return f"{round(100.0 * float(x), digits) + 0.0:.{digits}f}%"


def format_spectrum(eigenvalues: ArrayLike, digits: int = 4) -> str:
    """A spectrum as people write it: ``-4 (×2), -1 ± 1j, -0.5``.

    Entries are sorted by their printed real part, then by the size of the imaginary part.
    An imaginary part below ``10^-(digits+2) · max(1, max |λ|)`` is dropped: that is below what
    the text shows, and above the round-off an eigenvalue solver leaves on a repeated real
    eigenvalue (about √ε‖A‖: a placed double pole at -4 comes back as -4 ± 2e-7j). A complex
    conjugate pair is written once, ``a ± bj``; a complex value without its conjugate stays
    ``a + bj`` or ``a - bj``. Values that print identically to ``digits`` significant digits
    are merged into one entry with their multiplicity. An empty spectrum is ``none``.
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    if ev.size == 0:
        return "none"
    tol = 10.0 ** -(digits + 2) * max(1.0, float(np.abs(ev).max()))
    # (real text, |imag| text or "") -> [count with imag ≥ 0, count with imag < 0]
    groups: dict[tuple[str, str], list[int]] = {}
    for z in ev:
        mag = abs(float(z.imag))
        key = (f"{float(z.real) + 0.0:.{digits}g}", f"{mag:.{digits}g}" if mag > tol else "")
        groups.setdefault(key, [0, 0])[int(bool(key[1]) and z.imag < 0)] += 1
    entries: list[str] = []
    for (re, im), (up, lo) in sorted(
        groups.items(), key=lambda g: (float(g[0][0]), g[0][1] != "", float(g[0][1] or 0))
    ):
        if not im:
            entries.append(_times(re, up))
            continue
        for text, k in ((f"{re} ± {im}j", min(up, lo)), (f"{re} + {im}j", up - min(up, lo))):
            if k:
                entries.append(_times(text, k))
        if lo > up:
            entries.append(_times(f"{re} - {im}j", lo - up))
    return ", ".join(entries)


def _times(text: str, k: int) -> str:
    return text if k == 1 else f"{text} (×{k})"


__all__ = ["finite_or_none", "format_spectrum", "percent"]
