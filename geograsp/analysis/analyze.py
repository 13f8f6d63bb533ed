r"""The analysis stage: everything the paper needs before a controller is designed.

``analyze(lin, blocks)`` runs, on the linearized model: the five-way classification, reachable
internal forces (and those not reachable), rigid-body motions, H1/H2 with margins, the general
V* solvability test, and, when H2 fails, the nearest H2-admissible stiffness (cvxpy):

.. math::
    \min_K \sum_i \frac{\|K_i - K_i^0\|_F^2}{\|K_i^0\|_F^2}\quad\text{s.t.}\quad
    \Gamma_{uc}^T M_o^{-1} G K G^T N = 0,\quad K_i = K_i^T \succeq \kappa_i I

with ``N`` an orthonormal basis of :math:`\ker\Gamma_{uc}^T` (H2 is linear in K because
:math:`\Gamma_{uc}` depends on J and G only), per-contact blocks ``K_i`` (optionally diagonal)
and the floor :math:`\kappa_i = 10^{-2}\lambda_{\min}(K_i^0)`.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg as sla

from geograsp import subspace as ss
from geograsp._text import format_spectrum
from geograsp.analysis.decoupling import FRAGILE_DECADES, VstarTest, vstar_test
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.structure import (
    Classification,
    Hypothesis,
    InternalForces,
    RigidBody,
    classify,
    hypothesis_h1,
    hypothesis_h2,
    internal_forces,
    kernels,
    object_motion_output,
    proportional_damping,
    rigid_body,
)
from geograsp.errors import NumericalError, SolverError
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class StiffnessRepair:
    """The nearest H2-admissible stiffness.

    Attributes:
        status: ``optimal``, or the solver status / reason when infeasible.
        K: repaired t × t stiffness (None when infeasible).
        relative_change: ``‖K − K0‖_F / ‖K0‖_F``.
        per_contact: relative Frobenius change of each contact block.
        diagonal: whether blocks were restricted to diagonal matrices.
        h2_after: H2 re-evaluated on the repaired model (None when infeasible).
    """

    status: str
    K: Array | None
    relative_change: float
    per_contact: tuple[float, ...]
    diagonal: bool
    h2_after: Hypothesis | None


@dataclass(frozen=True)
class SelfCheck:
    """One invariant a :class:`GraspAnalysis` verifies about itself: ``value ≤ tol`` (a
    residual) or, for an identity between dimensions, ``value`` 0 when it holds."""

    name: str
    value: float
    tol: float

    @property
    def ok(self) -> bool:
        """The check passed."""
        return bool(self.value <= self.tol)


CHECK_RTOL: float = 1e-7
"""Tolerance of the analysis' residual self-checks (relative residuals: ``‖G B‖/‖G‖``,
``‖J Γ_qc − Gᵀ Γ_uc‖/‖[J −Gᵀ]‖``, the V* friend's invariance residual); 100 times the rank
tolerance, which bounds what a correct basis can leave."""


@dataclass(frozen=True)
class GraspAnalysis:
    """Structure, internal forces, rigid-body motions, H1/H2, solvability, repair.

    ``damping`` is Theorem 1's third assumption, proportional damping ``B = βK``; ``checks``
    the invariants :func:`analyze` verified before returning (a failure is a
    :class:`~geograsp.errors.NumericalError`, never a silently wrong result)."""

    classification: Classification
    internal: InternalForces
    rigid: RigidBody
    E_uc: Array = field(repr=False)
    H1: Hypothesis
    H2: Hypothesis
    vstar: VstarTest = field(repr=False)
    repair: StiffnessRepair | None
    timings: dict[str, float]
    damping: Hypothesis = field(default_factory=lambda: Hypothesis(True, 0.0, 0.0))
    checks: tuple[SelfCheck, ...] = ()

    @property
    def by_H2(self) -> bool:
        """Decoupled control guaranteed by Theorem 1 (H1, H2 and proportional damping hold)."""
        return self.H1.holds and self.H2.holds and self.damping.holds

    @property
    def by_Vstar(self) -> bool:
        """Decoupled, stable control of every reachable internal force by the V* test."""
        return self.vstar.solvable and self.vstar.stable

    @property
    def solvable(self) -> bool:
        """Either route works."""
        return self.by_H2 or self.by_Vstar


def self_checks(
    lin: LinearModel, a: GraspAnalysis, tol: float = CHECK_RTOL
) -> tuple[SelfCheck, ...]:
    """The invariants of an analysis of ``lin`` (see :class:`SelfCheck`):

    * ``G B = 0`` for the internal-force basis and ``J Γ_qc = Gᵀ Γ_uc`` for the rigid-body one
      (relative residuals), orthonormal bases;
    * ``dim R_ti + dim unreachable = dim ker G``; ``dim Γ_uc ≤ rank J``; ``ker Jᵀ ∩ ker G`` no
      larger than either kernel; H1 ⇔ ``dim ker Gᵀ = 0``;
    * the V* friend keeps V* invariant.
    """
    cl = a.classification
    rank_J = lin.nv - cl.dim_ker_J

    def ident(name: str, holds: bool) -> SelfCheck:
        return SelfCheck(name, 0.0 if holds else 1.0, 0.0)

    def orthonormal(M: Array) -> float:
        return float(np.max(np.abs(M.T @ M - np.eye(M.shape[1])))) if M.shape[1] else 0.0

    return (
        SelfCheck("internal forces: ‖G B‖/‖G‖", a.internal.residual(lin.G), tol),
        SelfCheck("internal forces: B orthonormal", orthonormal(a.internal.basis), tol),
        SelfCheck("rigid body: ‖J Γ_qc − Gᵀ Γ_uc‖/‖[J −Gᵀ]‖", a.rigid.residual(lin.J, lin.G), tol),
        SelfCheck("rigid body: Γ_uc orthonormal", orthonormal(a.rigid.Gamma_uc), tol),
        ident(
            "dim R_ti + dim unreachable = dim ker G",
            a.internal.dim + a.internal.unreachable.shape[1] == cl.dim_ker_G,
        ),
        ident("dim Γ_uc ≤ rank J", a.rigid.dim_coordinated <= rank_J),
        ident(
            "dim ker Jᵀ ∩ ker G ≤ min(dim ker Jᵀ, dim ker G)",
            0 <= cl.dim_ker_JT_cap_ker_G <= min(cl.dim_ker_JT, cl.dim_ker_G),
        ),
        ident("H1 ⇔ dim ker Gᵀ = 0", a.H1.holds == (cl.dim_ker_GT == 0)),
        SelfCheck("V* friend: invariance residual", a.vstar.friend.invariance_residual, tol),
    )


def _verified(a: GraspAnalysis) -> GraspAnalysis:
    """``a`` when every self-check passes, else a NumericalError naming the first failure."""
    for c in a.checks:
        if not c.ok:
            raise NumericalError(
                f"analysis self-check failed: {c.name} = {c.value:.3g} (tolerance {c.tol:g})"
            )
    return a


def _blocks_from_K(K: Array, sizes: list[int]) -> list[Array]:
    out, k = [], 0
    for r in sizes:
        out.append(K[k : k + r, k : k + r])
        k += r
    return out


@dataclass(frozen=True)
class _RepairProgram:
    """The repair QP/SDP for one slot layout, with the grasp's numbers as cvxpy parameters
    (DPP): cvxpy canonicalizes it once, later grasps only substitute their data (a batch solves
    it thousands of times).

    The unknowns are one vector ``x``: per slot the upper triangle of a symmetric r × r block
    (or its diagonal), mapped to the column-major vec of the block by the constant ``maps[i]``.
    One parameter of each kind covers all slots, which keeps cvxpy's per-solve work small.
    Slots beyond the grasp's contacts are padding: target I, weight 1, floor 0 and no constraint
    columns, so their optimum is the interior point K = I and the real blocks' optimum is the
    unpadded one (the programs decouple)."""

    problem: Any = field(repr=False)
    slots: tuple[int, ...]  # block size r of each slot
    x: Any  # cp.Variable: the stacked block parameters
    weight: Any  # Σ r² per-entry weights 1/‖K_i⁰‖_F
    target: Any  # Σ r² stacked vec(K_i⁰)/‖K_i⁰‖_F
    floor: Any  # per slot κ_i
    constraint: Any  # rows × len(x): Σ M_i S_i x_i = 0
    maps: tuple[Array, ...]  # S_i: r² × (r(r+1)/2 or r)
    offsets: tuple[int, ...]  # start of slot i in x
    entries: tuple[int, ...]  # start of slot i in weight and target

    def block(self, i: int, x: Array) -> Array:
        """Slot i's r × r block from a value of x."""
        S, o, r = self.maps[i], self.offsets[i], self.slots[i]
        return (S @ x[o : o + S.shape[1]]).reshape(r, r, order="F")


def _block_map(r: int, diagonal: bool) -> Array:
    """S with vec(K) = S p for the free parameters p of a block: the diagonal, or the upper
    triangle column by column."""
    idx = (
        [(i, i) for i in range(r)] if diagonal else [(i, j) for j in range(r) for i in range(j + 1)]
    )
    S = np.zeros((r * r, len(idx)))
    for k, (i, j) in enumerate(idx):
        S[j * r + i, k] = S[i * r + j, k] = 1.0
    return S


_PAD = 4  # contacts per padding step of the repair program (see _slots)


def _slots(sizes: list[int]) -> tuple[tuple[int, ...], list[int]]:
    """The padded slot layout of a block structure and the slot of each contact: contacts are
    grouped by block size (ascending) and each group is padded to a multiple of ``_PAD``, so
    that the few layouts of a batch share compiled programs (the contact count varies)."""
    slots: list[int] = []
    where = [0] * len(sizes)
    for r in sorted(set(sizes)):
        members = [i for i, s in enumerate(sizes) if s == r]
        for k, i in enumerate(members):
            where[i] = len(slots) + k
        slots += [r] * (-(-len(members) // _PAD) * _PAD)
    return tuple(slots), where


@lru_cache(maxsize=64)
def _repair_program(slots: tuple[int, ...], rows: int, diagonal: bool) -> _RepairProgram:
    import cvxpy as cp
    import scipy.sparse as sp

    maps = tuple(_block_map(r, diagonal) for r in slots)
    offsets = tuple(int(o) for o in np.cumsum([0] + [S.shape[1] for S in maps[:-1]]))
    n_x = sum(S.shape[1] for S in maps)
    x = cp.Variable(n_x)
    weight = cp.Parameter(sum(r * r for r in slots), nonneg=True)
    target = cp.Parameter(weight.shape)
    floor = cp.Parameter(len(slots), nonneg=True)
    vec = sp.block_diag(maps, format="csr") @ x
    cons: list[Any] = []
    for i, (r, S, o) in enumerate(zip(slots, maps, offsets, strict=True)):
        xi = x[o : o + S.shape[1]]
        if diagonal:
            cons.append(xi >= floor[i])
        else:
            cons.append(cp.reshape(S @ xi, (r, r), order="F") - floor[i] * np.eye(r) >> 0)
    constraint = cp.Parameter((rows, n_x)) if rows else None
    if constraint is not None:
        cons.append(constraint @ x == 0)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(weight, vec) - target)), cons)
    entries = tuple(int(o) for o in np.cumsum([0] + [r * r for r in slots[:-1]]))
    return _RepairProgram(prob, slots, x, weight, target, floor, constraint, maps, offsets, entries)


@single_threaded
def repair_stiffness(
    lin: LinearModel,
    Gamma_uc: Array,
    sizes: list[int],
    diagonal: bool = False,
    floor_ratio: float = 1e-2,
) -> StiffnessRepair:
    r"""Nearest H2-admissible stiffness (see module docstring); re-checks H2 on the result.

    H2's condition :math:`C_L K C_R = 0`, with :math:`C_L = \tilde\Gamma^T C^{-1} G` and
    :math:`C_R = G^T C^{-T} \tilde N` (``Mo = C Cᵀ``; :math:`\tilde\Gamma` an orthonormal
    basis of :math:`C^T \Gamma_{uc}` and :math:`\tilde N` its complement: H2 in kinetic-energy
    coordinates, :func:`~geograsp.analysis.structure.hypothesis_h2`), is linear in the blocks:
    :math:`\sum_i (C_{R,i}^T \otimes C_{L,i}) \operatorname{vec} K_i = 0` (column-major vec),
    scaled to a unit largest entry."""
    import cvxpy as cp

    K0 = _blocks_from_K(lin.K, sizes)
    # H2 in the kinetic-energy coordinates ũ = Cᵀu (Mo = C Cᵀ, see hypothesis_h2):
    # Γ̃ᵀ C⁻¹ G K Gᵀ C⁻ᵀ Ñ = 0 with Γ̃ = orth(Cᵀ Γ_uc) and Ñ its Euclidean complement
    C = np.linalg.cholesky(0.5 * (lin.Mo + lin.Mo.T))
    Gt = ss.orth(C.T @ Gamma_uc) if Gamma_uc.shape[1] else np.zeros((lin.d, 0))
    N = ss.complement(Gt) if Gt.shape[1] else np.eye(lin.d)
    CG = np.linalg.solve(C, lin.G)  # C⁻¹ G
    CL = Gt.T @ CG
    CR = CG.T @ N
    rows = CL.shape[0] * CR.shape[1]
    slots, where = _slots(sizes)
    prog = _repair_program(slots, rows, diagonal)
    w = np.ones(prog.weight.shape)
    T = np.concatenate([np.eye(r).ravel() for r in slots])  # padding: K = I
    f = np.zeros(len(slots))
    A = np.zeros((rows, prog.x.shape[0]))
    k = 0
    for r, Ki, s in zip(sizes, K0, where, strict=True):
        S, o, e = prog.maps[s], prog.offsets[s], prog.entries[s]
        nrm = float(np.linalg.norm(Ki, "fro"))
        w[e : e + r * r] = 1.0 / nrm
        T[e : e + r * r] = Ki.ravel(order="F") / nrm
        f[s] = floor_ratio * float(np.linalg.eigvalsh(Ki)[0])
        A[:, o : o + S.shape[1]] = np.kron(CR[k : k + r].T, CL[:, k : k + r]) @ S
        k += r
    prog.weight.value = w
    prog.target.value = T
    prog.floor.value = f
    if prog.constraint is not None:
        prog.constraint.value = A / (float(np.max(np.abs(A))) or 1.0)
    prob = prog.problem
    try:
        # no warm start (cvxpy's default would reuse the previous grasp's solver state, which
        # makes the result depend on the process's history: tables must be deterministic)
        with warnings.catch_warnings():
            # "solution may be inaccurate": the status says so (optimal_inaccurate) and is kept
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL, warm_start=False)
    except cp.error.SolverError as e:
        return StiffnessRepair(f"solver failed: {e}", None, float("nan"), (), diagonal, None)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        what = "diagonal blocks" if diagonal else "symmetric blocks"
        return StiffnessRepair(
            f"infeasible: no {what} with eigenvalues ≥ {floor_ratio} × the original minimum "
            f"make ker Γ_ucᵀ Mo⁻¹GKGᵀ-invariant ({prob.status})",
            None,
            float("nan"),
            (),
            diagonal,
            None,
        )
    xv = np.asarray(prog.x.value, dtype=float)
    Kn = sla.block_diag(*[prog.block(s, xv) for s in where])  # symmetric by construction
    per = tuple(
        float(np.linalg.norm(a - b, "fro") / np.linalg.norm(b, "fro"))
        for a, b in zip(_blocks_from_K(Kn, sizes), K0, strict=True)
    )
    h2 = hypothesis_h2(lin.G, Kn, lin.Mo, Gamma_uc)
    rel = float(np.linalg.norm(Kn - lin.K, "fro") / np.linalg.norm(lin.K, "fro"))
    return StiffnessRepair(prob.status, Kn, rel, per, diagonal, h2)


def repaired_model(lin: LinearModel, K: Array, sizes: list[int]) -> LinearModel:
    """The linear model with stiffness K; damping keeps each block's ratio β_i = tr B_i / tr K_i
    when the original B_i was proportional to K_i, else B is kept."""
    Bb = []
    for Bi, Ki, Kn in zip(
        _blocks_from_K(lin.B, sizes),
        _blocks_from_K(lin.K, sizes),
        _blocks_from_K(K, sizes),
        strict=True,
    ):
        beta = np.trace(Bi) / np.trace(Ki)
        Bb.append(beta * Kn if np.allclose(Bi, beta * Ki, rtol=1e-9, atol=1e-12) else Bi)
    return LinearModel.from_matrices(
        lin.J, lin.G, K, sla.block_diag(*Bb), lin.Mh, lin.Mo, lin.K_geo
    )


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
            one block per row.
        repair: propose the nearest H2-admissible stiffness when H2 fails.
        diagonal: restrict the repaired blocks to diagonal matrices.
    """
    sizes = sizes or [1] * lin.t
    tm: dict[str, float] = {}
    t0 = time.perf_counter()
    ker = kernels(lin.J, lin.G, rtol)
    cl = classify(lin.J, lin.G, rtol, ker)
    t1 = time.perf_counter()
    itf = internal_forces(lin.J, lin.G, lin.K, lin.C_t, rtol, ker_G=ker.G, B=lin.B)
    t2 = time.perf_counter()
    rb = rigid_body(lin.J, lin.G, rtol=rtol, ker=ker)
    E_uc = object_motion_output(lin, rb)
    t3 = time.perf_counter()
    h1 = hypothesis_h1(lin.G, rtol, ker)
    h2 = hypothesis_h2(lin.G, lin.K, lin.Mo, rb.Gamma_uc)
    damp = proportional_damping(lin.K, lin.B)
    t4 = time.perf_counter()
    assert itf.E_ti is not None
    vs = vstar_test(lin, E_uc, itf.E_ti, rtol, image=itf.output_basis)
    t5 = time.perf_counter()
    rep = None
    if repair and not h2.holds:
        try:
            rep = repair_stiffness(lin, rb.Gamma_uc, sizes, diagonal)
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
    )
    return _verified(replace(a, checks=self_checks(lin, a)))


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
        "self_checks": {c.name: c.value for c in a.checks},
        "decoupling": {
            "solvable": a.solvable,
            "by_H2": a.by_H2,
            "by_Vstar": a.by_Vstar,
            "dim_Vstar": int(a.vstar.Vstar.shape[1]),
            "dim_R_Vstar": int(a.vstar.R_Vstar.shape[1]),
            "fixed_internal_eigenvalues": [
                [float(z.real), float(z.imag)] for z in a.vstar.fixed_internal
            ],
            "vstar_ambiguity": a.vstar.ambiguity,
            "vstar_rank_margin_decades": (
                None if math.isinf(a.vstar.rank_margin) else float(a.vstar.rank_margin)
            ),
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
        f"eigenvalues {format_spectrum(a.vstar.fixed_internal)}",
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
            []
            if a.damping.holds
            else [
                f"damping not proportional (B ≠ βK, residual {a.damping.value:.3g}): Theorem 1 "
                "does not apply, only the V* route can decouple"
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
                f"{r.relative_change:.1%} relative change; H2 after: "
                f"{'holds' if r.h2_after and r.h2_after.holds else 'fails'}"
            )
    lines.append(f"analysis time {a.timings['total'] * 1e3:.2f} ms")
    return "\n".join(lines)


__all__ = [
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
