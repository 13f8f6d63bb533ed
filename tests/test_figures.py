"""The comparison figure: every line named, one e_uc scale for both runs, round-off marked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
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


def test_every_top_line_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from geograsp.model import build_model, load_scene
    from geograsp.pipeline.run import comparison_figure, run_scene

    gm = build_model(load_scene(ROOT / "urdf" / "scenes" / "planar_squeeze.yaml"))
    runs = [run_scene(gm, "decoupled", "linear", duration=1.0)]
    seen: list[Any] = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: seen.append(fig) or real_close(fig))
    comparison_figure(runs, tmp_path / "f.png", "test")
    for ax in seen[0].axes:
        names = [line.get_label() for line in ax.get_lines()]
        assert names and not [n for n in names if n.startswith("_")], names
        legend = ax.get_legend()
        assert legend is not None and len(legend.get_texts()) == len(names)


def test_batch_histograms_label_both_axes(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from geograsp.pipeline.batch import summary

    rows = [
        {
            "status": "ok",
            "dim_ker_JT": k % 3,
            "dim_internal_forces": 4,
            "dim_coordinated": 1,
            "n_contacts": 5 + k % 2,
            "H2_residual": 1e-9 * k,
            "spectral_abscissa": -3.0 - k,
            "e_uc_max": 1e-4 * k,
            "grasp_margin_relative": 0.1 * k,
            "outcome": "held" if k % 2 else "slipped",
        }
        for k in range(6)
    ]
    saved: list[Figure] = []
    real = Figure.savefig
    Figure.savefig = lambda self, *a, **k: saved.append(self) or real(self, *a, **k)  # type: ignore[method-assign]
    try:
        summary.histograms(rows, tmp_path / "h.png")
    finally:
        Figure.savefig = real  # type: ignore[method-assign]
    drawn = [ax for ax in saved[0].axes if ax.get_yticks().size]
    assert len(drawn) >= 9
    for ax in drawn:
        assert ax.get_xlabel() and ax.get_ylabel() == "grasps", ax.get_title()


def test_batch_histograms_leave_out_the_leak_of_grasps_with_nothing_to_leak(
    tmp_path: Path,
) -> None:
    """Grasps with Γ_uc = 0 have no e_uc (its maximum is 0 by construction): the e_uc panel
    leaves them out and says how many, instead of drawing them in the "numerically zero" bin
    beside decoupled runs (a diverged grasp with Γ_uc = 0 had read as perfect decoupling)."""
    from matplotlib.figure import Figure

    from geograsp.pipeline.batch import summary

    rows = [
        {"status": "ok", "dim_coordinated": k % 2, "e_uc_max": 0.0 if k % 2 == 0 else 1e-3}
        for k in range(6)
    ]
    saved: list[Figure] = []
    real = Figure.savefig
    Figure.savefig = lambda self, *a, **k: saved.append(self) or real(self, *a, **k)  # type: ignore[method-assign]
    try:
        summary.histograms(rows, tmp_path / "h.png", "spec.yaml")
    finally:
        Figure.savefig = real  # type: ignore[method-assign]
    fig = saved[0]
    assert fig.texts[0].get_text().startswith("spec.yaml: 6 grasps")
    (ax,) = [a for a in fig.axes if a.get_title().startswith("max ‖e_uc‖")]
    assert "3 grasps with Γ_uc = 0 left out" in ax.get_title()
    (stairs,) = ax.patches  # one StepPatch: the counts a bin
    counts, edges = stairs.get_data()[:2]
    assert counts.sum() == 3  # the three at 1e-3, none at the numerical zero
    assert counts[edges[:-1] < -8.0].sum() == 0


def test_the_observer_figure_shows_the_full_state_runs_object_beside_the_estimate(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The paper case, full state against a Kalman estimate: the full-state panel draws the
    object's true position deviation (the state it measured, equal to the observer run's true
    one here) instead of an empty axis, on the estimate panel's scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from geograsp.model import build_model, load_scene
    from geograsp.pipeline.run import comparison_figure, run_scene

    gm = build_model(load_scene(ROOT / "urdf" / "scenes" / "planar_squeeze.yaml"))
    full = run_scene(gm, "decoupled", "linear", duration=3.0)
    seen = run_scene(
        gm, "decoupled", "linear", duration=3.0, sensors="joints+forces", estimate_error=0.1
    )
    figs: list[Any] = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: figs.append(fig) or real_close(fig))
    comparison_figure([full, seen], tmp_path / "o.png", "test")
    (fig,) = figs
    left, right = [ax for ax in fig.axes if ax.get_title().startswith("object position")]
    assert left.get_title() == "object position deviation (measured)"
    assert [ln.get_label() for ln in left.get_lines()] == ["true x (measured)", "true y (measured)"]
    np.testing.assert_array_equal(left.get_lines()[0].get_ydata(), full.simulation.u[:, 0])
    assert left.get_ylim() == right.get_ylim()
