"""Figures of single-scene runs in the style of the paper's figures 5, 6 and 8."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from geograsp.pipeline.run import Run

E_UC_ZERO = 1e-9
"""Below this [m, rad] a run's e_uc is marked numerically zero in the figures."""


def _object_axes(d: int) -> list[str]:
    """Names of the object coordinates of e_uc (object axes at its origin)."""
    return ["x", "y", "θ"] if d == 3 else ["x", "y", "z", "rx", "ry", "rz"]


def comparison_figure(runs: list[Run], path: Path, title: str) -> Path:
    """Figures in the style of the paper's 5, 6 and 8: internal force and rigid-body object
    displacement over time, one column per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    observed = any(r.simulation.estimate.size for r in runs)
    rows = 3 if observed else 2
    fig, axes = plt.subplots(
        rows, len(runs), figsize=(5.5 * len(runs), 3.25 * rows), sharex=True, squeeze=False
    )
    for j, run in enumerate(runs):
        s = run.simulation
        ax = axes[0, j]
        ref = float(np.linalg.norm(s.y_ref)) or 1.0
        along = s.y @ (s.y_ref / ref)
        ax.plot(s.time, along, lw=1.6, label="along the squeeze reference")
        if s.y.shape[1] > 1:  # with one reachable internal force there is no other direction
            ax.plot(
                s.time,
                np.linalg.norm(s.y - np.outer(along, s.y_ref / ref), axis=1),
                lw=1.2,
                label="orthogonal to it",
            )
        ax.axhline(ref, color="k", ls=":", lw=1, label=f"reference {ref:.3g} N")
        if observed:  # which column acts on an estimate (the figure title names the sensors)
            feedback = "Kalman estimate" if s.estimate.size else "full state"
            head = f"{run.controller.kind} ({s.plant} plant, {feedback}):\nreachable internal force"
        else:
            head = f"{run.controller.kind} ({s.plant} plant): reachable internal force"
        ax.set_title(head)
        ax.set_ylabel("e_ti [N]")
        ax.legend(loc="best")
        ax.grid(alpha=0.3)
        ax = axes[1, j]
        names = _object_axes(run.model.d)
        for i in range(s.e_uc.shape[1]):  # styles apart: components can coincide (y and θ
            # on the paper's case, Γ_uc ∝ (−2, 1, 1))
            style = ("-", "-.", ":")[i % 3]
            ax.plot(s.time, s.e_uc[:, i], style, lw=1.8 - 0.3 * i, label=f"e_uc {names[i]}")
        ax.plot(s.time, s.e_uc_norm, "k--", lw=1, label="‖e_uc‖")
        ax.set_title("coordinated rigid-body object displacement e_uc")
        if not observed:
            ax.set_xlabel("time [s]")
        ax.set_ylabel("e_uc [m, rad]")
        if float(np.max(s.e_uc_norm, initial=0.0)) < E_UC_ZERO:
            ax.text(  # low left, clear of the legend in the upper right
                0.03,
                0.1,
                f"numerically zero: max ‖e_uc‖ = {float(np.max(s.e_uc_norm, initial=0.0)):.1e}"
                f" < {E_UC_ZERO:g}",
                transform=ax.transAxes,
                ha="left",
                va="bottom",
            )
        ax.legend(loc="upper center", ncol=4, fontsize="small")  # in the band kept free below
        ax.grid(alpha=0.3)
        if observed:
            ax = axes[2, j]
            _estimate_panel(ax, run)
            ax.set_title(
                "object position deviation: true and estimated"
                if run.simulation.estimate.size
                else "object position deviation (measured)"
            )
            ax.set_xlabel("time [s]")
            ax.set_ylabel("[m]")
            if ax.get_lines():
                ax.legend(loc="best")
            ax.grid(alpha=0.3)
    if observed:  # one scale for the position panels, true beside estimated
        lo2 = min(a.get_ylim()[0] for a in axes[2])
        hi2 = max(a.get_ylim()[1] for a in axes[2])
        for a in axes[2]:
            a.set_ylim(lo2, hi2)
    # one scale for the e_uc panels, so round-off does not look like motion beside a drift
    lo = min(a.get_ylim()[0] for a in axes[1])
    hi = max(a.get_ylim()[1] for a in axes[1])
    for a, run in zip(axes[1], runs, strict=True):
        a.set_ylim(lo, hi + 0.25 * (hi - lo))  # a free band at the top for the legend
        peak = float(np.max(run.simulation.e_uc_norm, initial=0.0))
        if E_UC_ZERO <= peak < 0.02 * (hi - lo):  # flat at this scale, but not round-off
            a.text(0.03, 0.1, f"max ‖e_uc‖ = {peak:.1e} (flat at this shared scale)",
                   transform=a.transAxes, ha="left", va="bottom")  # fmt: skip
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _estimate_panel(ax: Any, run: Run) -> None:
    """The object's position deviation [m], true (solid) and as the observer estimated it
    (dashed), per axis; for a full-state run on the linear plant the true one alone (what the
    controller measured), else a note that it measured the whole state."""
    s = run.simulation
    k = 2 if run.model.d == 3 else 3
    if not s.estimate.size:
        if s.plant != "linear":  # the configuration, not a deviation: nothing to compare
            ax.text(0.5, 0.5, "full state measured (no observer)", transform=ax.transAxes,
                    ha="center", va="center")  # fmt: skip
            return
        for i, a in enumerate("xyz"[:k]):  # the true deviation, measured: the estimate's peer
            ax.plot(s.time, s.u[:, i], lw=1.4, label=f"true {a} (measured)")
        return
    nv = s.estimate.shape[1] // 2 - run.model.d
    est = s.estimate[:, nv : nv + k]
    true = est + s.estimation_error[:, nv : nv + k]
    for i, a in enumerate("xyz"[:k]):
        (line,) = ax.plot(s.time, true[:, i], lw=1.4, label=f"true {a}")
        ax.plot(s.time, est[:, i], "--", lw=1.2, color=line.get_color(), label=f"estimated {a}")


__all__ = ["E_UC_ZERO", "comparison_figure"]
