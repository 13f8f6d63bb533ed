"""The batch summary (counts, rate, failure causes) and the PNG of histograms."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geograsp.pipeline.batch.evaluate import STAGES

Array = np.ndarray


@dataclass(frozen=True)
class Penetration:
    """How deep the robot's geometry reaches into the object at the grasps' poses: the median
    and the largest of the ok grasps' ``penetration_max`` [m]."""

    median: float
    deepest: float


@dataclass(frozen=True)
class Summary:
    """Counts over the results table."""

    total: int
    ok: int
    failed: int
    defective: int
    h2_failures: int
    repairs: int
    failures_by_cause: dict[str, int]
    """Failures by cause: the error's text before its offending value, each number shown as
    its value when the group's failures share it and as its range when it varies."""
    rate: float
    """Grasps per second of this run's evaluations [1/s] (0 when there were none)."""
    stage_means: dict[str, float]
    evaluated: int | None = None
    """Grasps this run evaluated (the rest of ``total`` came from earlier runs); None when
    unknown (a summary of a table)."""
    force_closure: int = 0
    """Grasps whose preload balances the object inside every friction cone."""
    outcomes: dict[str, int] | None = None
    """Simulated grasps by outcome (held, slipped, separated, diverged); None without
    simulation."""
    penetration: Penetration | None = None
    """Median and largest ``penetration_max`` of the ok grasps [m] (how deep the robot's
    geometry reaches into the object); None when no grasp has contacts from geometry."""

    def format(self) -> str:
        """A readable summary."""
        stages = ", ".join(f"{k} {v * 1e3:.2f}" for k, v in self.stage_means.items())
        if self.evaluated == 0:
            speed = f"nothing left to evaluate: all {self.total} were in the table"
        elif self.evaluated is not None and self.evaluated < self.total:
            speed = (
                f"rate {self.rate:.1f} grasps/s over the {self.evaluated} evaluated now "
                f"({self.total - self.evaluated} resumed from earlier runs)"
            )
        else:
            speed = f"rate {self.rate:.1f} grasps/s"
        lines = [
            f"{self.total} grasps: {self.ok} ok, {self.failed} failed; "
            f"{self.defective} defective, {self.h2_failures} with H2 failing, "
            f"{self.repairs} with a proposed stiffness repair; {self.force_closure} in force "
            "closure",
            f"{speed}; mean per stage [ms]: {stages}",
        ]
        if self.penetration is not None:
            p = self.penetration
            lines.insert(
                1,
                f"robot geometry inside the object (penetration_max of the ok grasps): median "
                f"{p.median * 1e3:.2f} mm, deepest {p.deepest * 1e3:.2f} mm",
            )
        if self.outcomes:
            told = ", ".join(f"{n} {k}" for k, n in self.outcomes.items())
            lines.insert(1, f"simulated: {told}")
        for cause, n in sorted(self.failures_by_cause.items(), key=lambda kv: -kv[1]):
            lines.append(f"  failed ({n}): {cause}")
        return "\n".join(lines)


def failure_cause(error: str) -> str:
    """The cause of a failure: its text up to the offending values (``: got …``), with
    measured numbers and bracketed vectors replaced by ``#``, so that equal causes group
    together. Digits that name something stay (``H1``, ``V*``, ``Theorem 1``, ``link2``); a
    cause longer than 160 characters is cut at a word, with ``…``."""
    return _masked(error)[0].replace(_SLOT, "#")


_SLOT = "\x00"


def _masked(error: str) -> tuple[str, list[str] | None]:
    """:func:`failure_cause` with each number's place marked ``_SLOT``, and the numbers in
    order (None where a list of them became one ``#, …``)."""
    import re

    head = error.split(": got ")[0]
    head = re.sub(r"\[[^\]]*\]", "[#]", head)
    real = r"(?:\d+(?:\.\d+)?|\.\d+)(?:e[-+]?\d+)?"
    number = rf"-?{real}(?:[-+]{real}j)?"  # a complex eigenvalue is one number
    values: list[str] = []

    def slot(m: re.Match[str]) -> str:
        values.append(m.group(0))
        return _SLOT

    # not inside a name (link_1.0, H1) and not cut before more digits; a full stop may follow
    head = re.sub(rf"(?<![\w.])(?<!Theorem ){number}(?!\w)(?!\.\d)", slot, head)
    listed = re.sub(rf"{_SLOT}(?:, {_SLOT})+", "#, …", head)  # a list of numbers is one
    aligned = listed == head  # the slots are the numbers in order (a cut keeps the first ones)
    if len(listed) > 160:
        listed = listed[:160].rsplit(" ", 1)[0] + " …"
    return listed, (values if aligned else None)


def _shown(masked: list[tuple[str, list[str] | None]]) -> str:
    """The cause of a group of failures (their :func:`_masked` forms, one cause) as the summary
    prints it: each number that is the same in every failure written out, one that varies as
    its range (``moves freely in 1–3 direction(s)``), ``#`` where they are not comparable."""
    text = masked[0][0]
    columns = [v for _, v in masked]
    if any(v is None for v in columns):
        return text.replace(_SLOT, "#")
    parts = text.split(_SLOT)
    out = [parts[0]]
    for j, rest in enumerate(parts[1:]):  # (a cut text has fewer slots than numbers)
        got = [v[j] for v in columns if v is not None]  # (all are: checked above)
        if len(set(got)) == 1:
            fill = got[0]
        else:
            try:
                by = sorted(got, key=float)
                fill = f"{by[0]}–{by[-1]}"
            except ValueError:  # complex
                fill = "#"
        out += [fill, rest]
    return "".join(out)


def summarize(
    rows: list[dict[str, Any]],
    rate: float,
    evaluated: int | None = None,
    this_run: set[int] | None = None,
) -> Summary:
    """Counts of defective grasps, H2 failures, repairs and failures by cause; the per-stage
    mean times over the grasps of ``this_run`` (ids) when given and any of them is in
    ``rows`` (a resumed run's earlier rows kept their own, perhaps other, stages), else over
    all rows."""
    ok = [r for r in rows if r.get("status") == "ok"]
    groups: dict[str, list[tuple[str, list[str] | None]]] = {}
    for r in rows:
        if r.get("status") == "failed":
            m = _masked(str(r.get("error")))  # once: the cause (its key) and its numbers
            groups.setdefault(m[0].replace(_SLOT, "#"), []).append(m)
    causes = {_shown(ms): len(ms) for ms in groups.values()}
    timed = [r for r in rows if this_run is None or r.get("grasp_id") in this_run] or rows
    means = {
        s: float(np.mean([r.get(f"t_{s}") or 0.0 for r in timed])) if timed else 0.0 for s in STAGES
    }
    return Summary(
        total=len(rows),
        ok=len(ok),
        failed=len(rows) - len(ok),
        defective=sum(1 for r in ok if r.get("defective")),
        h2_failures=sum(1 for r in ok if r.get("H2") is False),
        repairs=sum(1 for r in ok if r.get("stiffness_repair_change") is not None),
        failures_by_cause=causes,
        rate=rate,
        stage_means=means,
        evaluated=evaluated,
        force_closure=sum(1 for r in ok if r.get("force_closure")),
        outcomes=_outcomes(ok),
        penetration=_penetration(ok),
    )


def _penetration(ok: list[dict[str, Any]]) -> Penetration | None:
    """Median and largest ``penetration_max`` over the rows that have one [m]."""
    got = [float(r["penetration_max"]) for r in ok if r.get("penetration_max") is not None]
    return Penetration(float(np.median(got)), max(got)) if got else None


def _outcomes(ok: list[dict[str, Any]]) -> dict[str, int] | None:
    """Counts of the simulated outcomes, in the order held, slipped, separated, diverged."""
    got = [r["outcome"] for r in ok if r.get("outcome")]
    if not got:
        return None
    order = ("held", "slipped", "separated", "diverged")
    return {k: got.count(k) for k in order if k in got}


def histograms(rows: list[dict[str, Any]], path: Path, name: str | None = None) -> Path:
    """PNG of histograms of the structure and the controller figures (``name``: the spec's,
    in the title).

    Drawn with matplotlib's object API (no pyplot import) and one ``stairs`` artist per panel
    instead of a patch per bin: a third of the time, which matters at the end of a short batch.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    keys = [
        ("dim_ker_JT", "dim ker Jᵀ (defectiveness)"),
        ("dim_internal_forces", "dim R_ti"),
        ("dim_coordinated", "dim Γ_uc"),
        ("n_contacts", "contacts"),
        ("H2_residual", "H2 residual"),
        ("stiffness_repair_change", "repair: relative ΔK"),
        ("spectral_abscissa", "closed-loop spectral abscissa [1/s]"),
        ("e_uc_max", "max ‖e_uc‖ (simulated)"),
        ("grasp_margin_relative", "preload: min friction margin"),
        ("squeeze_margin_relative", "optimal squeeze: min friction margin"),
        ("friction_margin_min_relative", "simulated: min friction margin"),
        ("outcome", "simulated outcome"),
    ]
    xlabels = {
        "dim_ker_JT": "dimension",
        "dim_internal_forces": "dimension",
        "dim_coordinated": "dimension",
        "n_contacts": "contacts in the grasp",
        "H2_residual": "residual (0: H2 holds)",
        "stiffness_repair_change": "relative change of K",
        "spectral_abscissa": "max Re λ [1/s]",
        "e_uc_max": "log₁₀ max ‖e_uc‖ [m, rad] (< 1e-9 at −9)",
        "grasp_margin_relative": "margin / μ f_n (≤ −1 drawn at −1)",
        "squeeze_margin_relative": "margin / μ f_n (≤ −1 drawn at −1)",
        "friction_margin_min_relative": "margin / μ f_n (≤ −1 drawn at −1)",
        "outcome": "outcome",
    }
    whole_keys = {"dim_ker_JT", "dim_internal_forces", "dim_coordinated", "n_contacts"}
    margin_keys = {
        "grasp_margin_relative",
        "squeeze_margin_relative",
        "friction_margin_min_relative",
    }
    fig = Figure(figsize=(16, 10.5), dpi=90)
    axes = fig.subplots(3, 4)
    for ax, (k, title) in zip(axes.ravel(), keys, strict=True):
        vals = [r[k] for r in rows if r.get(k) is not None and r.get("status") == "ok"]
        if k == "e_uc_max":  # where Γ_uc = 0 there is nothing to leak: not a perfect 1e-9
            have = [r for r in rows if r.get(k) is not None and r.get("status") == "ok"]
            vals = [r[k] for r in have if r.get("dim_coordinated") != 0]
            if len(vals) < len(have):
                title += f"\n({len(have) - len(vals)} grasps with Γ_uc = 0 left out)"
        if k == "outcome" and vals:  # categorical: one bar per outcome
            counts_by = _outcomes([r for r in rows if r.get("status") == "ok"]) or {}
            ax.bar(list(counts_by), list(counts_by.values()), color="#4477aa")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel("grasps")
        elif vals:
            x = np.asarray(vals, dtype=float)
            if k in margin_keys:  # relative margins: [−1, 1], a violation beyond −1 at −1
                x = np.clip(x, -1.0, 1.0)
            if k == "e_uc_max":  # decades, round-off at the numerical zero (it had drawn a
                # 1e-17-wide axis of rounding noise as if it were data)
                from geograsp.pipeline.figures import E_UC_ZERO

                x = np.log10(np.maximum(x, E_UC_ZERO))
            whole = k in whole_keys and np.ptp(x) <= 60
            # whole-number columns (dimensions, counts): one bar per value
            bins: Any = np.arange(x.min() - 0.5, x.max() + 1.5) if whole else 30
            if k in margin_keys:
                bins = np.linspace(-1.0, 1.0, 41)
            if k == "e_uc_max":  # half decades from the numerical zero to at least 1e-5
                bins = np.arange(-9.25, max(float(np.ceil(x.max())), -5.0) + 0.5, 0.5)
            counts, edges = np.histogram(x, bins=bins)
            ax.stairs(counts, edges, fill=True, color="#4477aa")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of grasps
            ax.set_ylabel("grasps")
            if whole:  # (dimensions and counts: from 0 at the least, not −1)
                ax.set_xlim(max(x.min() - 1.5, -0.5), x.max() + 1.5)
                ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        else:
            why = "no values"
            if any(r.get("status") == "ok" for r in rows):
                why = {
                    "e_uc_max": "not simulated (--simulate)",
                    "friction_margin_min_relative": "not simulated (--simulate)",
                    "outcome": "not simulated (--simulate)",
                    "stiffness_repair_change": "no repair: H2 held in every grasp",
                }.get(k, why)
            ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
        if k == "spectral_abscissa" and any(r.get("plant") == "nonlinear" for r in rows):
            title += "\n(designed with geometric stiffness)"
        ax.set_title(title)
        if vals:
            ax.set_xlabel(xlabels[k])
        ax.grid(alpha=0.3)
    n_ok = sum(1 for r in rows if r.get("status") == "ok")
    fig.suptitle(f"{name + ': ' if name else ''}{len(rows)} grasps ({n_ok} ok)")
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.05, top=0.93, wspace=0.25, hspace=0.4)
    fig.savefig(path)
    return path
