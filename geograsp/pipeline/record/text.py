"""Text in recordings (ASCII only: the headless viewer lacks some glyphs), run colours, and a
SIGTERM that ends a recording cleanly."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType

import numpy as np

Array = np.ndarray


APP_ID = "geograsp"


RUN_COLORS = {
    "analysis": [120, 120, 120],
    "grasp": [120, 120, 120],
    "decoupled": [40, 160, 80],
    "baseline": [220, 80, 40],
    "decoupled_nonlinear": [20, 100, 200],
    "baseline_nonlinear": [200, 60, 200],
}
"""Colour of a run's contact points and series lines (RGB); other names: ``OTHER_COLOR``."""

OTHER_COLOR = [80, 80, 200]


_ASCII = {
    "ᵀ": "^T",
    "⁻¹": "^-1",
    "⁺": "^+",
    "‖": "||",
    "Γ": "Gamma",
    "γ": "gamma",
    "τ": "tau",
    "β": "beta",
    "μ": "mu",
    "ω": "omega",
    "λ": "lambda",
    "∩": " cap ",
    "⊆": " in ",
    "≥": ">=",
    "≤": "<=",
    "≠": "!=",
    "×": "x",
    "·": "*",
    "−": "-",
    "±": "+/-",
    "→": "->",
    "⊕": "(+)",
    "⊖": "(-)",
    "∈": " in ",
    "≈": "~",
    "°": " deg",
    "…": "...",
    "–": "-",
    "—": "-",
    "²": "^2",
    "³": "^3",
    "⁴": "^4",
    "⁶": "^6",
    "₀": "0",
    "₁": "1",
    "₂": "2",
    "ₒ": "o",
    "ᵢ": "i",
    "⊥": "perp",
    "√": "sqrt",
    "∗": "*",
    "⋆": "*",
    "Σ": "Sum",
    "∂": "d",
    "ε": "eps",
    "✓": "ok",
    "’": "'",
    "“": '"',
    "”": '"',
}


def ascii_text(text: str) -> str:
    """Text the viewer's fonts can draw: the headless 0.41 viewer panics on glyphs its bundled
    monospace font lacks (seen with 'ᵀ'), so recordings carry an ASCII transliteration."""
    for k, v in _ASCII.items():
        text = text.replace(k, v)
    return text.encode("ascii", "replace").decode("ascii")


@contextlib.contextmanager
def _sigterm_exits() -> Iterator[None]:
    """While writing, SIGTERM raises SystemExit(143) so that ``finally`` writes the footer."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(143)

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
