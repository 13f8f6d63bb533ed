"""The viewer layout of a recording, fitted to its content: the 3-D view with a camera framing
the robots and objects; for simulations the shared plots (‖e_ti‖, ‖e_uc‖, the object's whole
displacement) over a window around the transient, one tab a run with its per-contact and
per-joint series; the report, scene, J and G tabs. An analysis-only file gets no plots."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from geograsp.pipeline.run import E_UC_ZERO, Run

Array = np.ndarray

E_TI_ZERO = 1e-9
"""[N] the floor of the ‖e_ti‖ plot's y range (round-off is not drawn as a response)."""


@dataclass(frozen=True)
class Camera:
    """A 3-D eye: position and look target [m, world], z up."""

    position: Array
    target: Array


def camera(points: Array, row: bool = False) -> Camera:
    """An eye in front of (+x), left of and above the box of ``points`` (k × 3) [m], far enough
    to see all of it at the viewer's default field of view; for a ``row`` of runs side by side
    along y, square to the row (from the left it had seen the demo's five runs recede
    diagonally, each a few tens of pixels)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.1)
    direction = np.array([1.0, 0.0, 0.7]) if row else np.array([1.0, -0.5, 0.6])
    return Camera(target + direction / np.linalg.norm(direction) * 2.3 * radius, target)


def time_window(runs: Sequence[Run]) -> float | None:
    """The end [s] of the plots' default window: 1.5 × the latest time a run's shown signals
    settle (``‖e_ti‖``'s settling time, and where ``‖e_uc‖`` and the object's translation and
    rotation last leave a 5 % band of their peak around their final value: the object's drift
    along Γ_uc can outlast the squeeze's transient), at least a tenth of the run (the run's end
    if one never settled, its stop if it diverged); for a run that lost the grasp, three times
    the time of the first loss (at least 0.3 s past it); None if that is the whole run."""
    ends = []
    for r in runs:
        s = r.simulation
        m, T = s.metrics, float(s.time[-1])
        if m.first_loss is not None and m.outcome != "held":  # around the loss of grasp
            # (the first slip or separation and what follows it; a divergence seconds later
            # had squeezed the roll that lost the grasp into the first pixels)
            t_loss = m.first_loss.time
            around = max(3.0 * t_loss, t_loss + 0.3)
            if m.diverged_at is not None:
                around = min(around, 1.2 * m.diverged_at + 0.05)
            ends.append(min(around, T))
        elif m.diverged_at is not None:
            ends.append(min(1.2 * m.diverged_at + 0.05, T))
        elif math.isfinite(m.settling_time):
            slow = max([m.settling_time, *(_settled(s.time, y) for y in _object_signals(s))])
            ends.append(min(max(1.5 * slow, 0.1 * T), T))
        else:
            ends.append(T)
    last = max(ends, default=None)
    T = max((float(r.simulation.time[-1]) for r in runs), default=0.0)
    return None if last is None or last >= T else last


def _top(time: Array, y: Array, window: float | None) -> float:
    """The largest finite value of ``y`` up to ``window`` [s] (the whole run: None)."""
    y = np.asarray(y, dtype=float)
    if window is not None:
        y = y[np.asarray(time) <= window]
    return float(np.nanmax(y, initial=0.0)) if np.isfinite(y).any() else 0.0


def _object_signals(s: Any) -> list[Array]:
    """``‖e_uc‖`` and the object's translation and rotation along a run, as the shared plots
    draw them (:func:`~geograsp.pipeline.record.series._shared_values`)."""
    from geograsp.pipeline.record.series import _shared_values

    return [_shared_values(s, k) for k in ("e_uc_norm", "object_translation", "object_rotation")]


def _settled(time: Array, y: Array, band: float = 0.05) -> float:
    """The last time [s] ``y`` is farther than ``band`` of its peak from its final value (0
    when it never is, or when it stays at rounding level, below 1e-9 of its unit)."""
    y = np.asarray(y, dtype=float)
    top = float(np.max(np.abs(y), initial=0.0))
    if not (y.size and np.isfinite(top)) or top <= 1e-9:
        return 0.0
    out = np.nonzero(np.abs(y - y[-1]) > band * top)[0]
    return float(time[out[-1]]) if out.size else 0.0


def _plot(
    name: str,
    origin: str,
    window: float | None,
    floor: float | None = None,
    top: float = 0.0,
    legend: bool = True,
) -> Any:
    import rerun.blueprint as rrb

    # the legend in the top right corner: the transients are on the left (the default corner
    # had covered the first seconds of the demo's five runs)
    kw: dict[str, Any] = {
        "plot_legend": rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=legend)
    }
    if window is not None:
        kw["axis_x"] = rrb.TimeAxis(
            view_range=rrb.TimeRange(
                start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                end=rrb.TimeRangeBoundary.absolute(seconds=window),
            )
        )
    if floor is not None:  # from 0 to at least the tolerance
        kw["axis_y"] = rrb.ScalarAxis(range=(0.0, 1.05 * max(top, floor)), zoom_lock=False)
    return rrb.TimeSeriesView(name=name, origin=origin, **kw)


def _run_tab(
    name: str, keys: Sequence[str], window: float | None, counts: dict[str, int] | None = None
) -> Any:
    """One run's tab: its per-contact and per-joint plots in a grid of two columns (stacked in
    one, five plots had got 30–50 pixels each on a 900-pixel screen), each plot's legend shown
    only for up to :data:`LEGEND_MAX` lines (a crowded legend hid the data and showed two of
    twelve names; the lines keep one colour a contact or joint across the plots, and hovering
    names them). ``counts``: the number of lines of each plot."""
    import rerun.blueprint as rrb

    titles = {
        "normal_forces": "normal force by contact [N]",
        "friction_margin": "friction margin mu f_n - |f_t| by contact [N]",
        "tau": "joint torque by joint [N m; N for a prismatic joint]",
        "contact_state": "contact state (0 stick, 1 slip, 2 separated)",
        "object_estimate": "object position deviation, true and estimated [m]",
    }
    counts = counts or {}
    views = [
        _plot(
            f"{name}: {title}",
            f"/series/{name}/{k}",
            window,
            legend=counts.get(k, 0) <= LEGEND_MAX,
        )
        for k, title in titles.items()
        if k in keys
    ]
    return rrb.Grid(*views, grid_columns=2 if len(views) > 2 else 1, name=name)


LEGEND_MAX = 6
"""A plot with more lines than this hides its legend."""


def blueprint(
    names: Sequence[str],
    robot_names: Sequence[str],
    runs: dict[str, Run] | None = None,
    run_keys: dict[str, Sequence[str]] | None = None,
    eye: Camera | None = None,
    counts: dict[str, dict[str, int]] | None = None,
) -> Any:
    """The layout (see the module docstring). ``names``: the subtrees; ``robot_names``: the
    URDF robot name of each (empty: no visuals, collision geometry shown); ``runs``: the
    simulations (none: an analysis file); ``run_keys``: the per-run series logged;
    ``counts``: per run, the lines of each of them."""
    import rerun.blueprint as rrb

    runs = runs or {}
    hidden = {
        f"/robot_{r}/{n}/collision_geometries": rrb.EntityBehavior(visible=False)
        for r, n in zip(names, robot_names, strict=True)
        if n
    }
    eye_kw: dict[str, Any] = {}
    if eye is not None:
        eye_kw["eye_controls"] = rrb.EyeControls3D(
            position=eye.position.tolist(), look_target=eye.target.tolist(), eye_up=[0, 0, 1]
        )
    scene3d = rrb.Spatial3DView(name="grasp", origin="/", overrides=hidden, **eye_kw)  # type: ignore[arg-type]
    docs = [
        rrb.TextDocumentView(name="report", origin="/report"),
        rrb.TextDocumentView(name="scene", origin="/scene"),
        rrb.TensorView(name="J", origin="/matrices/J"),
        rrb.TensorView(name="G", origin="/matrices/G"),
    ]
    if not runs:
        right: Any = rrb.Tabs(*docs)
    else:
        w = time_window(list(runs.values()))
        sims = [r.simulation for r in runs.values()]
        # the y ranges fit what the window shows (a late divergence had squashed it)
        top_ti = max(_top(s.time, s.e_ti_norm, w) for s in sims)
        top_uc = max(_top(s.time, s.e_uc_norm, w) for s in sims)
        keys = run_keys or {}
        # legends of at most three runs: a plot this short shows three lines of one (the
        # demo's five had shown three); beyond, the verdict table names each run's colour
        legend = len(runs) <= 3
        right = rrb.Vertical(
            _plot("‖e_ti‖ internal force [N]", "/series/e_ti_norm", w, E_TI_ZERO, top_ti, legend),
            _plot(
                "‖e_uc‖ object motion along Γ_uc, E_uc x [m, rad]"
                + (
                    ""
                    if any(r.analysis.rigid.Gamma_uc.shape[1] for r in runs.values())
                    else " (Γ_uc = 0: none to measure)"
                ),
                "/series/e_uc_norm",
                w,
                E_UC_ZERO,
                top_uc,
                legend,
            ),
            rrb.Horizontal(
                _plot("object translation [m]", "/series/object_translation", w, legend=legend),
                _plot("object rotation [rad]", "/series/object_rotation", w, legend=legend),
            ),
            rrb.Tabs(
                *docs[:1],
                *(_run_tab(n, keys.get(n, ()), w, (counts or {}).get(n)) for n in runs),
                *docs[1:],
            ),
            row_shares=[2, 2, 2, 5],
        )
    # the viewer's side panels start collapsed (a click opens them): on a laptop screen they
    # left the plots so little room that their y axes showed one tick
    return rrb.Blueprint(
        rrb.Horizontal(scene3d, right, column_shares=[3, 2] if not runs else [1, 1]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
