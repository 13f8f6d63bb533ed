"""The comparison figure: every line named, one e_uc scale for both runs, round-off marked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_comparison_figure_names_lines_and_shares_the_e_uc_scale(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from geograsp.model import build_model, load_scene
    from geograsp.pipeline.run import comparison_figure, run_scene

    gm = build_model(load_scene(ROOT / "urdf" / "scenes" / "planar_squeeze.yaml"))
    runs = [run_scene(gm, kind, "linear", duration=3.0) for kind in ("decoupled", "baseline")]
    seen: list[Any] = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: seen.append(fig) or real_close(fig))
    comparison_figure(runs, tmp_path / "f.png", "test")
    (fig,) = seen
    bottom = [ax for ax in fig.axes if ax.get_title().startswith("coordinated")]
    assert len(bottom) == 2
    assert bottom[0].get_ylim() == bottom[1].get_ylim()  # one scale
    for ax in bottom:
        labels = [line.get_label() for line in ax.get_lines()]
        assert labels == ["e_uc x", "e_uc y", "e_uc θ", "‖e_uc‖"]
    texts = [t.get_text() for t in bottom[0].texts]
    assert any(t.startswith("numerically zero") for t in texts)  # the decoupled run
    assert not bottom[1].texts  # the baseline drifts
