"""The analysis as `geograsp analyze` reports it: the JSON document and the text report."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from geograsp._text import format_spectrum, percent
from geograsp.analysis.decoupling import FRAGILE_DECADES, REACH_RTOL, THEOREM1_BROKEN
from geograsp.analysis.result import GraspAnalysis

Array = np.ndarray


def analysis_to_json(a: GraspAnalysis) -> dict[str, Any]:
    """The ``geograsp analyze --json`` document."""
    cl = a.classification
    rep = None
    if a.repair is not None:
        rep = {
            "status": a.repair.status,
            "K": a.repair.K.tolist() if a.repair.K is not None else None,
            "relative_change": None
            if np.isnan(a.repair.relative_change)
            else a.repair.relative_change,
            "per_contact": list(a.repair.per_contact),
            "diagonal": a.repair.diagonal,
            "H2_after": None
            if a.repair.h2_after is None
            else {"holds": a.repair.h2_after.holds, "residual": a.repair.h2_after.value},
        }
    return {
        "classification": {
            "redundant": cl.redundant,
            "indeterminate": cl.indeterminate,
            "graspable": cl.graspable,
            "defective": cl.defective,
            "hyperstatic": cl.hyperstatic,
            "dims": {
                "ker_J": cl.dim_ker_J,
                "ker_GT": cl.dim_ker_GT,
                "ker_G": cl.dim_ker_G,
                "ker_JT": cl.dim_ker_JT,
                "ker_JT_cap_ker_G": cl.dim_ker_JT_cap_ker_G,
            },
        },
        "internal_forces": {
            "dim": a.internal.dim,
            "basis": a.internal.basis.tolist(),
            "dim_unreachable": int(a.internal.unreachable.shape[1]),
        },
        "rigid_body": {
            "Gamma_uc": a.rigid.Gamma_uc.tolist(),
            "dim_coordinated": a.rigid.dim_coordinated,
            "dim_redundant": int(a.rigid.Gamma_r.shape[1]),
            "dim_indeterminate": int(a.rigid.Gamma_i.shape[1]),
        },
        "H1": {"holds": a.H1.holds, "margin": a.H1.value, "tol": a.H1.tol},
        "H2": {"holds": a.H2.holds, "residual": a.H2.value, "tol": a.H2.tol},
        "proportional_damping": {
            "holds": a.damping.holds,
            "residual": a.damping.value,
            "tol": a.damping.tol,
        },
        "full_actuation": {
            "holds": a.actuated.holds,
            "actuators": int(a.actuated.value),
            "coordinates": int(a.actuated.tol),
        },
        "self_checks": {c.name: c.value for c in a.checks},
        "decoupling": {
            "solvable": a.solvable,
            "by_H2": a.by_H2,
            # Theorem 1's subspace tested on the model's own A (with geometric-stiffness terms)
            "theorem1_invariance_residual": float(a.theorem1.value),
            "by_Vstar": a.by_Vstar,
            "dim_Vstar": int(a.vstar.Vstar.shape[1]),
            "dim_R_Vstar": int(a.vstar.R_Vstar.shape[1]),
            "fixed_internal_eigenvalues": [
                [float(z.real), float(z.imag)] for z in a.vstar.fixed_internal
            ],
            "unmovable_eigenvalues": [[float(z.real), float(z.imag)] for z in a.vstar.unmovable],
            "vstar_ambiguity": a.vstar.ambiguity,
            "vstar_rank_margin_decades": (
                None if math.isinf(a.vstar.rank_margin) else float(a.vstar.rank_margin)
            ),
            "vstar_reachable_residual": float(a.vstar.reachable_residual),
        },
        "stiffness_repair": rep,
        "timings": a.timings,
    }


def format_analysis(a: GraspAnalysis) -> str:
    """A readable report."""
    cl = a.classification
    cls = [
        n
        for n, v in (
            ("redundant", cl.redundant),
            ("indeterminate", cl.indeterminate),
            ("graspable", cl.graspable),
            ("defective", cl.defective),
            ("hyperstatic", cl.hyperstatic),
        )
        if v
    ]
    lines = [
        f"classification: {', '.join(cls) or 'none'}",
        f"  dim ker J = {cl.dim_ker_J}, ker Gᵀ = {cl.dim_ker_GT}, ker G = {cl.dim_ker_G}, "
        f"ker Jᵀ = {cl.dim_ker_JT}, ker Jᵀ ∩ ker G = {cl.dim_ker_JT_cap_ker_G}",
        f"reachable internal forces: dim {a.internal.dim} of {cl.dim_ker_G} "
        f"({a.internal.unreachable.shape[1]} internal directions cannot be squeezed)",
        f"rigid-body motions: coordinated {a.rigid.dim_coordinated}, redundant "
        f"{a.rigid.Gamma_r.shape[1]}, indeterminate {a.rigid.Gamma_i.shape[1]}",
        f"H1 (ker Gᵀ = 0): {'holds' if a.H1.holds else 'fails'}, margin {a.H1.value:.3g} "
        f"(tol {a.H1.tol:g})",
        f"H2 (ker Γ_ucᵀ Mo⁻¹GKGᵀ-invariant): {'holds' if a.H2.holds else 'fails'}, residual "
        f"{a.H2.value:.3g} (tol {a.H2.tol:g})",
        f"V* test: dim V* = {a.vstar.Vstar.shape[1]}, dim R_V* = {a.vstar.R_Vstar.shape[1]}, "
        f"rank E_ti R_V* = {a.vstar.output_rank} of {a.vstar.target_rank}; fixed internal "
        f"eigenvalues {format_spectrum(a.vstar.fixed_internal)}"
        + (
            f"; unstable and unmovable by the inputs {format_spectrum(a.vstar.unmovable)}"
            if a.vstar.unmovable.size
            else ""
        ),
        *(
            [
                f"  (dim im E_ti = {a.vstar.target_rank}, more than dim R_ti = {a.internal.dim}: "
                "the internal forces a state produces, through passive joints' deflections or "
                "damping not proportional to K, beside the R_ti the actuators hold at rest)"
            ]
            if a.vstar.target_rank > a.internal.dim
            else []
        ),
        *([] if a.vstar.ambiguity is None else [f"  {a.vstar.ambiguity}: not used"]),
        *(
            [
                f"  its rank decisions come within {a.vstar.rank_margin:.1f} decades of their "
                "threshold: rounding may change this verdict"
            ]
            if a.vstar.ambiguity is None and a.vstar.rank_margin < FRAGILE_DECADES
            else []
        ),
        *(
            [
                f"  R_V* is invariant only to {a.vstar.reachable_residual:.1g} (ill-conditioned "
                "rank decisions): a loop designed on it may not be stable"
            ]
            if a.vstar.ambiguity is None and a.vstar.reachable_residual > REACH_RTOL
            else []
        ),
        *(
            []
            if a.damping.holds
            else [
                f"damping not proportional (B ≠ βK, residual {a.damping.value:.3g}): Theorem 1 "
                "does not apply, only the V* route can decouple"
            ]
        ),
        *(
            []
            if a.actuated.holds
            else [
                f"{int(a.actuated.value)} actuator{'s' * (int(a.actuated.value) != 1)} for "
                f"{int(a.actuated.tol)} robot coordinates "
                "(passive joints or joint springs): Theorem 1 does not apply, only the V* route "
                "can decouple"
            ]
        ),
        *(
            []
            if a.theorem1.holds
            else [
                f"{THEOREM1_BROKEN} (residual {a.theorem1.value:.2g}): only the V* route can "
                "decouple"
            ]
        ),
        f"decoupled squeeze: by H2 {'yes' if a.by_H2 else 'no'}, by V* "
        f"{'yes' if a.by_Vstar else 'no'}",
    ]
    if a.repair is not None:
        r = a.repair
        if r.K is None:
            lines.append(f"stiffness repair: {r.status}")
        else:
            lines.append(
                f"stiffness repair ({'diagonal' if r.diagonal else 'SPD'} blocks): "
                f"{percent(r.relative_change)} relative change (per contact "
                f"{', '.join(percent(c) for c in r.per_contact)}); H2 after: "
                f"{'holds' if r.h2_after and r.h2_after.holds else 'fails'}; the repaired "
                "stiffness is stiffness_repair.K in --json"
            )
    first = a.timings.get("repair_compile", 0.0)
    lines.append(
        f"analysis time {a.timings['total'] * 1e3:.2f} ms"
        + (
            f", {first * 1e3:.0f} ms of it the stiffness repair's first call in this process "
            "(compiling its convex program, reused after)"
            if first > 0
            else ""
        )
    )
    return "\n".join(lines)
