r"""The analysis stage: everything the paper needs before a controller is designed.

``analyze(lin, blocks)`` runs, on the linearized model: the five-way classification, reachable
internal forces (and those not reachable), rigid-body motions, H1/H2 with margins, the general
V* solvability test, and, when H2 fails, the nearest H2-admissible stiffness (a convex
program, :func:`~geograsp.analysis.repair.repair_stiffness`):

.. math::
    \min_K \sum_i \frac{\|K_i - K_i^0\|_F^2}{\|K_i^0\|_F^2}\quad\text{s.t.}\quad
    \Gamma_{uc}^T M_o^{-1} G K G^T N = 0,\quad K_i = K_i^T \succeq \kappa_i I

with ``N`` an orthonormal basis of :math:`\ker\Gamma_{uc}^T` (H2 is linear in K because
:math:`\Gamma_{uc}` depends on J and G only), per-contact blocks ``K_i`` (optionally diagonal)
and the floor :math:`\kappa_i = 10^{-2}\lambda_{\min}(K_i^0)`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from geograsp import subspace as ss
from geograsp.analysis.decoupling import THEOREM1_TOL, theorem1_invariance, vstar_test
from geograsp.analysis.linear import LinearModel, checked_rows
from geograsp.analysis.repair import (
    StiffnessRepair,
    programs_compiled,
    repair_stiffness,
    repaired_model,
)
from geograsp.analysis.report import analysis_to_json, format_analysis
from geograsp.analysis.result import CHECK_RTOL, GraspAnalysis, SelfCheck, _verified, self_checks
from geograsp.analysis.structure import (
    Hypothesis,
    UnitScales,
    classify,
    grasp_rigid_body,
    hypothesis_h1,
    hypothesis_h2,
    internal_forces,
    kernels,
    object_motion_output,
    proportional_damping,
)
from geograsp.errors import InputError, SolverError, expect, positive_number
from geograsp.threads import single_threaded

Array = np.ndarray


RTOL_RANGE = "a relative rank tolerance in (0, 1e-3]"


@single_threaded
def analyze(
    lin: LinearModel,
    sizes: list[int] | None = None,
    repair: bool = True,
    diagonal: bool = False,
    rtol: float = ss.RTOL,
) -> GraspAnalysis:
    """Analyse a linearized grasp.

    Args:
        lin: the linear model of eq. (1).
        sizes: the number of rows of each contact (for per-contact stiffness blocks); default
            the model's own (:attr:`LinearModel.blocks`: a grasp model's contacts, else one
            block a row).
        repair: propose the nearest H2-admissible stiffness when H2 fails.
        diagonal: restrict the repaired blocks to diagonal matrices.
        rtol: the rank tolerance relative to each matrix's scale (in (0, 1e-3]).
    """
    expect(lin, LinearModel, "lin", "a LinearModel (gm.linearize())")
    sizes = lin.blocks if sizes is None else checked_rows(sizes, lin.t, "sizes")
    if positive_number(rtol, "rtol", RTOL_RANGE) > 1e-3:
        raise InputError("rtol", rtol, RTOL_RANGE)
    tm: dict[str, float] = {}
    t0 = time.perf_counter()
    metric = UnitScales.of(lin.J, lin.G, lin.prismatic, lin.B_in, lin.length)  # free of units
    ker = kernels(lin.J, lin.G, rtol, metric)
    cl = classify(lin.J, lin.G, rtol, ker)
    t1 = time.perf_counter()
    reach = None if lin.B_in is None or lin.actuators == lin.nv else lin.J_reach
    itf = internal_forces(
        lin.J, lin.G, lin.K, lin.C_t, rtol, ker_G=ker.G, B=lin.B, J_reach=reach, metric=metric,
        ker_G_scaled=ker.G_scaled,
    )  # fmt: skip
    t2 = time.perf_counter()
    rb = grasp_rigid_body(lin, rtol, ker)
    E_uc = object_motion_output(lin, rb)
    t3 = time.perf_counter()
    h1 = hypothesis_h1(lin.G, rtol, ker)
    h2 = hypothesis_h2(lin.G, lin.K, lin.Mo, rb.Gamma_uc)
    damp = proportional_damping(lin.K, lin.B, c=metric.c)
    actuated = Hypothesis(lin.fully_actuated, float(lin.actuators), float(lin.nv))
    t4 = time.perf_counter()
    assert itf.E_ti is not None
    vs = vstar_test(lin, E_uc, itf.E_ti, rtol, image=itf.output_basis)
    t1_holds = Hypothesis(True, 0.0, THEOREM1_TOL)
    if np.any(lin.K_geo) and h1.holds and h2.holds and damp.holds and actuated.holds:
        t1_holds = theorem1_invariance(lin, rb.Gamma_uc, rtol)
    t5 = time.perf_counter()
    rep = None
    compiled = programs_compiled()
    if repair and not h2.holds:
        try:
            rep = repair_stiffness(lin, rb.Gamma_uc, sizes, diagonal, c=metric.c)
        except SolverError as e:
            rep = StiffnessRepair(str(e), None, float("nan"), (), diagonal, None)
    t6 = time.perf_counter()
    tm.update(
        classification=t1 - t0,
        internal_forces=t2 - t1,
        rigid_body=t3 - t2,
        hypotheses=t4 - t3,
        vstar=t5 - t4,
        repair=t6 - t5,
        # the cvxpy repair's first call with a slot layout compiles its program (~0.6 s once a
        # process): said apart so that a one-off analysis is not read as the steady cost
        repair_compile=(t6 - t5) if programs_compiled() > compiled else 0.0,
        total=t6 - t0,
    )
    a = GraspAnalysis(
        classification=cl,
        internal=itf,
        rigid=rb,
        E_uc=E_uc,
        H1=h1,
        H2=h2,
        vstar=vs,
        repair=rep,
        timings=tm,
        damping=damp,
        actuated=actuated,
        theorem1=t1_holds,
        model_fingerprint=lin.fingerprint,
    )
    return _verified(replace(a, checks=self_checks(lin, a)))


__all__ = [  # analyze, and the stage's other names, importable from here as before the split
    "CHECK_RTOL",
    "GraspAnalysis",
    "SelfCheck",
    "StiffnessRepair",
    "analysis_to_json",
    "analyze",
    "format_analysis",
    "repair_stiffness",
    "repaired_model",
    "self_checks",
]
