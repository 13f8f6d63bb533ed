"""The viewer layout of a recording: the 3-D view, the time-series plots and the report, scene, J
and G tabs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

Array = np.ndarray


def blueprint(runs: Sequence[str], robot_names: Sequence[str]) -> Any:
    """3D view (collision geometry hidden), the two norms over time, and report/scene/tensors."""
    import rerun.blueprint as rrb

    hidden = {
        f"/robot_{r}/{n}/collision_geometries": rrb.EntityBehavior(visible=False)
        for r, n in zip(runs, robot_names, strict=True)
        if n
    }
    series = [
        rrb.TimeSeriesView(name="‖e_ti‖ internal force [N]", origin="/series/e_ti_norm"),
        rrb.TimeSeriesView(
            name="‖e_uc‖ object rigid-body displacement", origin="/series/e_uc_norm"
        ),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="grasp", origin="/", overrides=hidden),  # type: ignore[arg-type]
            rrb.Vertical(
                *series,
                rrb.Tabs(
                    rrb.TextDocumentView(name="report", origin="/report"),
                    rrb.TextDocumentView(name="scene", origin="/scene"),
                    rrb.TensorView(name="J", origin="/matrices/J"),
                    rrb.TensorView(name="G", origin="/matrices/G"),
                ),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
    )
