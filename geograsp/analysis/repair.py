"""The stiffness repair: the nearest contact stiffness (symmetric or diagonal blocks, eigenvalues
above a floor) that makes H2 hold, a convex program built for Clarabel directly (or stated in
cvxpy, the reference, compiled once per slot layout), and the repaired model."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg as sla

from geograsp import subspace as ss
from geograsp._arrays import block_diag
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.structure import (
    Hypothesis,
    hypothesis_h2,
)
from geograsp.errors import InputError
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class StiffnessRepair:
    """The nearest H2-admissible stiffness.

    Attributes:
        status: ``optimal``, or the solver status / reason when infeasible.
        K: repaired t × t stiffness (None when infeasible).
        relative_change: ``‖K − K0‖_F / ‖K0‖_F`` (moment rows and columns over the grasp's
            length when the analysis gives it: the same in every unit system).
        per_contact: relative Frobenius change of each contact block (the same way).
        diagonal: whether blocks were restricted to diagonal matrices.
        h2_after: H2 re-evaluated on the repaired model (None when infeasible).
    """

    status: str
    K: Array | None
    relative_change: float
    per_contact: tuple[float, ...]
    diagonal: bool
    h2_after: Hypothesis | None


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
    The blocks are unit-free (:func:`repair_stiffness`: ``K_i / ‖K_i⁰‖_F``), so every entry
    weighs alike. Slots beyond the grasp's contacts are padding: target I, floor 0 and no
    constraint columns, so their optimum is the interior point K = I and the real blocks'
    optimum is the unpadded one (the programs decouple)."""

    problem: Any = field(repr=False)
    slots: tuple[int, ...]  # block size r of each slot
    x: Any  # cp.Variable: the stacked block parameters
    target: Any  # Σ r² stacked vec(K_i⁰)/‖K_i⁰‖_F
    floor: Any  # per slot κ_i
    constraint: Any  # rows × len(x): Σ M_i S_i x_i = 0
    maps: tuple[Array, ...]  # S_i: r² × (r(r+1)/2 or r)
    offsets: tuple[int, ...]  # start of slot i in x
    entries: tuple[int, ...]  # start of slot i in target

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


def programs_compiled() -> int:
    """How many cvxpy repair programs (``solver="cvxpy"``) this process has compiled (one a
    slot layout; the first call with a layout pays cvxpy's compilation, ~0.6 s)."""
    return int(_repair_program.cache_info().misses)


@lru_cache(maxsize=64)
def _repair_program(slots: tuple[int, ...], rows: int, diagonal: bool) -> _RepairProgram:
    import cvxpy as cp
    import scipy.sparse as sp

    maps = tuple(_block_map(r, diagonal) for r in slots)
    offsets = tuple(int(o) for o in np.cumsum([0] + [S.shape[1] for S in maps[:-1]]))
    n_x = sum(S.shape[1] for S in maps)
    x = cp.Variable(n_x)
    target = cp.Parameter(sum(r * r for r in slots))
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
    prob = cp.Problem(cp.Minimize(cp.sum_squares(vec - target)), cons)
    entries = tuple(int(o) for o in np.cumsum([0] + [r * r for r in slots[:-1]]))
    return _RepairProgram(prob, slots, x, target, floor, constraint, maps, offsets, entries)


REPAIR_SOLVERS = ("clarabel", "cvxpy")
"""How :func:`repair_stiffness` solves its program: ``clarabel`` builds the conic program itself
(a quadratic objective, one positive-semidefinite or nonnegative cone a block, one equality
block) and calls Clarabel directly; ``cvxpy`` states the same program in cvxpy (the readable
reference, compiled once per slot layout) and lets it call Clarabel. Both solve it in
unit-free coordinates (:func:`repair_stiffness`) and agree to the solver's tolerance (tested;
a review's 125 solved cases, perturbed, with active floors and 1e-4 to 1e6 times the
stiffness: within 1.8e-5 relative, never one feasible where the other is not); the direct one
took 0.9–2.4 ms on the shipped grasps whose H2 fails against 2.8–7.8 ms through the compiled
cvxpy program (2.1–2.9 against 4.8–5.7 ms on the Allegro batch grasps whose H2 fails, 8
slots), and needs no cvxpy import (0.8 s once a process) or compilation (~0.6 s once a
layout)."""


@single_threaded
def repair_stiffness(
    lin: LinearModel,
    Gamma_uc: Array,
    sizes: list[int],
    diagonal: bool = False,
    floor_ratio: float = 1e-2,
    solver: str = "clarabel",
    c: Array | None = None,
) -> StiffnessRepair:
    r"""Nearest H2-admissible stiffness: the blocks :math:`K_i` (symmetric, or diagonal with
    ``diagonal``) that minimize :math:`\sum_i \|K_i - K_i^0\|_F^2 / \|K_i^0\|_F^2` with
    :math:`K_i \succeq \kappa_i I` (``κ_i = floor_ratio · λ_min(K_i⁰)``) and H2 holding;
    re-checks H2 on the result. ``solver``: one of :data:`REPAIR_SOLVERS`. ``c``: the contact
    rows' unit scales (:class:`~geograsp.analysis.ranks.UnitScales`, ``ℓ`` [m] on moment rows):
    the objective, the floors and the reported changes are then those of
    ``diag(c)⁻¹ K diag(c)⁻¹``, in N/m on every row, so the repair is the same in every unit
    system (as they are, torsion entries [N·m/rad] weighed 1e-6 of force entries in
    millimetres, a block's smallest eigenvalue was its torsion in metres and a force one in
    millimetres, and a soft-finger Panda grasp was repaired by 50 % in metres and 0.01 % in
    millimetres).

    H2's condition :math:`C_L K C_R = 0`, with :math:`C_L = \tilde\Gamma^T C^{-1} G` and
    :math:`C_R = G^T C^{-T} \tilde N` (``Mo = C Cᵀ``; :math:`\tilde\Gamma` an orthonormal
    basis of :math:`C^T \Gamma_{uc}` and :math:`\tilde N` its complement: H2 in kinetic-energy
    coordinates, :func:`~geograsp.analysis.structure.hypothesis_h2`), is linear in the blocks:
    :math:`\sum_i (C_{R,i}^T \otimes C_{L,i}) \operatorname{vec} K_i = 0` (column-major vec),
    scaled to a unit largest entry.

    Raises:
        InputError: an unknown ``solver``.
    """
    if solver not in REPAIR_SOLVERS:
        raise InputError("solver", solver, " or ".join(repr(s) for s in REPAIR_SOLVERS))
    cs = np.ones(lin.t) if c is None else np.asarray(c, dtype=float)
    Kw = lin.K / np.outer(cs, cs)  # the stiffness in N/m on every row (moments over ℓ)
    K0 = _blocks_from_K(Kw, sizes)
    # H2 in the kinetic-energy coordinates ũ = Cᵀu (Mo = C Cᵀ, see hypothesis_h2):
    # Γ̃ᵀ C⁻¹ G K Gᵀ C⁻ᵀ Ñ = 0 with Γ̃ = orth(Cᵀ Γ_uc) and Ñ its Euclidean complement
    C = np.linalg.cholesky(0.5 * (lin.Mo + lin.Mo.T))
    Gt = ss.orth(C.T @ Gamma_uc) if Gamma_uc.shape[1] else np.zeros((lin.d, 0))
    N = ss.complement(Gt) if Gt.shape[1] else np.eye(lin.d)
    CG = np.linalg.solve(C, lin.G)  # C⁻¹ G
    CL = (Gt.T @ CG) * cs[None, :]  # H2 on K = diag(c) Kw diag(c)
    CR = cs[:, None] * (CG.T @ N)
    starts = np.cumsum([0, *sizes[:-1]])
    # solved for X_i = K_i / ‖K_i⁰‖_F, unit-free: the objective is Σ ‖X_i − X_i⁰‖_F², the
    # floors κ_i / ‖K_i⁰‖_F, and H2's columns on vec X_i are ‖K_i⁰‖_F (C_R,iᵀ ⊗ C_L,i). In N/m
    # the floors and unknowns would be ~1e6 on stiff contacts against an objective of order 1:
    # Clarabel then stopped "optimal" 14 % away from the optimum, or called it infeasible
    nrm = [float(np.linalg.norm(Ki, "fro")) for Ki in K0]
    X0 = [Ki / n for Ki, n in zip(K0, nrm, strict=True)]
    M = [
        n * np.kron(CR[k : k + r].T, CL[:, k : k + r])
        for k, r, n in zip(starts, sizes, nrm, strict=True)
    ]
    f = [floor_ratio * float(np.linalg.eigvalsh(Xi)[0]) for Xi in X0]
    if solver == "clarabel":
        status, unit = _solve_direct(X0, M, f, diagonal)
    else:
        status, unit = _solve_cvxpy(X0, M, f, sizes, diagonal)
    if unit is not None and not _meets_constraints(unit, M, f):
        # a "solved" point that misses the floors or H2 in the unit-free coordinates: the
        # solver's tolerances are relative to its iterate, and on a weakly infeasible program
        # (constraints met only in the limit) it stops at a point ~1e6 times too large
        status, unit = "the solver's point misses the floors or H2", None
    blocks = None if unit is None else [n * Xi for Xi, n in zip(unit, nrm, strict=True)]
    if blocks is None and status.startswith("solver failed"):
        return StiffnessRepair(status, None, float("nan"), (), diagonal, None)
    if blocks is None:
        what = "diagonal blocks" if diagonal else "SPD blocks"
        return StiffnessRepair(
            f"infeasible: no {what} with eigenvalues ≥ {floor_ratio} × the original minimum "
            f"make ker Γ_ucᵀ Mo⁻¹GKGᵀ-invariant"
            + ("" if status == "infeasible" else f" ({status})"),
            None,
            float("nan"),
            (),
            diagonal,
            None,
        )
    Knw = block_diag(blocks)  # symmetric by construction
    per = tuple(
        float(np.linalg.norm(a - b, "fro") / np.linalg.norm(b, "fro"))
        for a, b in zip(blocks, K0, strict=True)
    )
    Kn = Knw * np.outer(cs, cs)
    h2 = hypothesis_h2(lin.G, Kn, lin.Mo, Gamma_uc)
    rel = float(np.linalg.norm(Knw - Kw, "fro") / np.linalg.norm(Kw, "fro"))
    return StiffnessRepair(status, Kn, rel, per, diagonal, h2)


FLOOR_TOL = 1e-3
"""How far below its floor a solved block's smallest eigenvalue may lie, as a fraction of the
floor: interior-point solvers meet the cones to ~1e-8 of the iterate, which is ~1e-5 of an
active floor here (measured up to 8e-6); a point on a weakly infeasible program misses them
by more than the floor itself."""

H2_TOL = 1e-6
"""How far a solved repair may miss H2 in the unit-free coordinates (blocks of unit norm, H2's
rows scaled to a unit largest entry); solved repairs meet it to ~1e-12."""


def _meets_constraints(unit: list[Array], M: list[Array], f: list[float]) -> bool:
    """Whether the unit-free blocks keep their floors to :data:`FLOOR_TOL` and H2 to
    :data:`H2_TOL`."""
    for Xi, fi in zip(unit, f, strict=True):
        if float(np.linalg.eigvalsh(Xi)[0]) < fi * (1.0 - FLOOR_TOL) - 1e-12:
            return False
    if not M or not M[0].shape[0]:
        return True
    A = np.hstack(M)
    x = np.concatenate([Xi.ravel(order="F") for Xi in unit])
    scale = float(np.max(np.abs(A))) or 1.0
    return float(np.linalg.norm(A @ x)) <= H2_TOL * scale


_CLARABEL_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
}
"""Clarabel's statuses in cvxpy's words, so both solvers report alike."""


def _solve_direct(
    X0: list[Array], M: list[Array], f: list[float], diagonal: bool
) -> tuple[str, list[Array] | None]:
    r"""The unit-free repair program (:func:`repair_stiffness`: blocks ``X_i`` near ``X_i⁰``,
    floors ``f``, H2's columns ``M``) in Clarabel's form: ``x`` stacks each block's free
    parameters ``p_i`` (:func:`_block_map`: ``vec X_i = S_i p_i``); objective
    :math:`\sum_i \|S_i p_i - \operatorname{vec} X_i^0\|^2`, i.e. ``P = 2 S_iᵀS_i`` and
    ``q = −2 S_iᵀ vec X_i⁰`` up to a constant; the equality rows :math:`\sum_i M_i S_i p_i = 0`
    scaled to a unit largest entry; and ``X_i − f_i I`` in the positive-semidefinite triangle
    cone (upper triangle by columns, off-diagonal entries times √2: ``p_i``'s own order) or,
    for diagonal blocks, ``p_i ≥ f_i``. Returns the status and the blocks (None unless
    solved)."""
    import clarabel
    import scipy.sparse as sp

    maps = [_block_map(Xi.shape[0], diagonal) for Xi in X0]
    P = block_diag([2.0 * (S.T @ S) for S in maps])
    q = np.concatenate([-2.0 * (S.T @ Xi.ravel(order="F")) for S, Xi in zip(maps, X0, strict=True)])
    rows: list[Array] = []
    rhs: list[Array] = []
    cones: list[Any] = []
    eq = np.hstack([Mi @ S for Mi, S in zip(M, maps, strict=True)])
    if eq.shape[0]:
        # an orthonormal basis of their row space: with H2's redundant rows (few contacts)
        # Clarabel ran to its iteration limit on infeasible programs
        _, sv, Vt = np.linalg.svd(eq, full_matrices=False)
        eq = Vt[: int(np.sum(sv > 1e-10 * sv[0]))] if sv.size and sv[0] > 0 else eq[:0]
    if eq.shape[0]:
        rows.append(eq)
        rhs.append(np.zeros(eq.shape[0]))
        cones.append(clarabel.ZeroConeT(eq.shape[0]))
    blocks = []
    for S, Xi, fi in zip(maps, X0, f, strict=True):
        r = Xi.shape[0]
        diag_entry = S.sum(axis=0) == 1  # parameters on the diagonal (off-diagonal ones map twice)
        scale = np.where(diag_entry, 1.0, np.sqrt(2.0))
        blocks.append(-np.diag(scale))  # s = scale ⊙ p − κ svec(I) in the cone
        rhs.append(np.where(diag_entry, -fi, 0.0))
        cones.append(clarabel.NonnegativeConeT(r) if diagonal else clarabel.PSDTriangleConeT(r))
    rows.append(block_diag(blocks))
    A = np.vstack(rows)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(
        sp.csc_matrix(np.triu(P)), q, sp.csc_matrix(A), np.concatenate(rhs), cones, settings
    ).solve()
    name = str(sol.status)
    status = _CLARABEL_STATUS.get(name, f"solver failed: Clarabel status {name}")
    if status not in ("optimal", "optimal_inaccurate"):
        return status, None
    x = np.asarray(sol.x, dtype=float)
    out, o = [], 0
    for S, Xi in zip(maps, X0, strict=True):
        r = Xi.shape[0]
        out.append((S @ x[o : o + S.shape[1]]).reshape(r, r, order="F"))
        o += S.shape[1]
    return status, out


def _solve_cvxpy(
    X0: list[Array], M: list[Array], f: list[float], sizes: list[int], diagonal: bool
) -> tuple[str, list[Array] | None]:
    """The unit-free repair program of :func:`_solve_direct` through cvxpy
    (:class:`_RepairProgram`, padded slots). Returns the status and the blocks
    (None unless solved)."""
    import cvxpy as cp

    slots, where = _slots(sizes)
    rows = M[0].shape[0] if M else 0
    prog = _repair_program(slots, rows, diagonal)
    T = np.concatenate([np.eye(r).ravel() for r in slots])  # padding: K = I
    fv = np.zeros(len(slots))
    A = np.zeros((rows, prog.x.shape[0]))
    for r, Xi, Mi, fi, s in zip(sizes, X0, M, f, where, strict=True):
        S, o, e = prog.maps[s], prog.offsets[s], prog.entries[s]
        T[e : e + r * r] = Xi.ravel(order="F")
        fv[s] = fi
        A[:, o : o + S.shape[1]] = Mi @ S
    prog.target.value = T
    prog.floor.value = fv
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
        return f"solver failed: {e}", None
    if prob.status not in ("optimal", "optimal_inaccurate"):
        return str(prob.status), None
    xv = np.asarray(prog.x.value, dtype=float)
    return str(prob.status), [prog.block(s, xv) for s in where]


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
    return lin.with_contacts(K, sla.block_diag(*Bb))
