"""A designed controller (Controller): its gains, tracked output, decoupling subspace and closed-
loop spectrum, and what checks it (the invariance residual)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from geograsp import subspace as ss
from geograsp._arrays import norm2
from geograsp.analysis.analyze import GraspAnalysis
from geograsp.analysis.forces import internal_force_projector
from geograsp.analysis.linear import LinearModel
from geograsp.errors import InputError

Array = np.ndarray


@dataclass(frozen=True)
class Controller:
    r"""A state feedback with integral internal-force action, ``τ' = F x + K_z z``,
    ``ż = y_ref − T x`` (``T`` maps the state to the tracked internal-force coordinates).

    Attributes:
        kind: ``decoupled`` or ``baseline``. route: ``theorem1``, ``vstar``, ``repaired`` or
            ``baseline``.
        linear: the linear model the controller was designed on (the repaired one for route
            ``repaired``).
        F: m × n state gain. K_z: m × r integral gain. T: r × n tracked-output matrix.
        W: t × r orthonormal basis of the tracked internal forces; their coordinates are
            ``y = Y_W e_ti`` (:attr:`tracked`: ``Wᵀ e`` for ``e`` in ``im W``).
        U: m × k input selection (None for the baseline). S, R_S: bases of the decoupling
            subspace and its reachable subspace (None for the baseline).
        eigenvalues: spectrum of the augmented closed loop ``[[A + B F, B K_z], [−T, 0]]``.
        fixed: eigenvalues no feedback of this structure could move.
        invariance_residual: ``‖(I − P_S)(A + B_τ F) S‖ / ‖A‖`` in the unit-free design
            coordinates (:func:`invariance_residual`; None for the baseline).
        rank_condition: ``E_ti R_S = im E_ti`` (None for the baseline).
        spectrum_error: largest relative miss of a requested eigenvalue.
        note: why the route differs from what the analysis' verdicts suggest (None when it
            does not): Theorem 1's subspace is not controlled invariant on a model with the
            geometric-stiffness terms, where H2 (a condition on K and G alone) still holds.
    """

    kind: str
    route: str
    linear: LinearModel = field(repr=False)
    F: Array
    K_z: Array
    T: Array
    W: Array
    U: Array | None
    S: Array | None = field(repr=False)
    R_S: Array | None = field(repr=False)
    eigenvalues: Array
    fixed: Array
    invariance_residual: float | None
    rank_condition: bool | None
    spectrum_error: float
    note: str | None = None

    @cached_property
    def tracked(self) -> Array:
        """``Y_W`` (r × t): the tracked coordinates ``y = Y_W e`` of an internal force ``e``
        (:func:`tracked_map`)."""
        return tracked_map(self.linear.K, self.W)

    @cached_property
    def tracked_metric(self) -> Array:
        """``L`` (r × r, upper triangular) with ``LᵀL = WᵀK⁻¹W``: ``‖L y‖ = ‖W y‖_{K⁻¹}``, the
        size of tracked coordinates ``y`` as an internal force in the compliance metric, the
        same in any units (``‖y‖`` is not: ``W`` is orthonormal in rows of N and N·m)."""
        if not self.W.shape[1]:
            return np.zeros((0, 0))
        S = self.W.T @ np.linalg.solve(self.linear.K, self.W)
        return np.asarray(np.linalg.cholesky(0.5 * (S + S.T)).T)

    def augmented(self) -> tuple[Array, Array]:
        """``(A_aug, B_ref)`` of the closed loop ``[x; z]' = A_aug [x; z] + B_ref y_ref``."""
        return augmented_loop(self.linear.A, self.linear.B_tau, self.F, self.K_z, self.T)

    def __repr__(self) -> str:  # the design; the fields hold the matrices
        route = f" route {self.route}," if self.route else ""
        return (
            f"Controller({self.kind},{route} {self.T.shape[0]} tracked internal force(s), "
            f"spectral abscissa {self.spectral_abscissa():.4g} 1/s, ‖F‖ "
            f"{np.linalg.norm(self.F, 2):.3g})"
        )

    def spectral_abscissa(self) -> float:
        """``max Re λ`` of the augmented closed loop."""
        return float(np.max(self.eigenvalues.real))

    def check(self, rtol: float = 1e-8) -> bool:
        """Stable with a margin and, for the decoupled controller, S invariant. The margin is
        relative to ``‖Â‖`` of the unit-free design coordinates, as the synthesis decides it
        (against the model's ``‖A‖`` a panda grasp in micrometres failed the check its design
        had passed, and 9 of 362 fuzzed designs failed it in SI)."""
        scale = self.linear.design.norm_A
        ok = ss.is_stable(self.eigenvalues, scale)
        if self.invariance_residual is not None:
            ok = ok and self.invariance_residual <= rtol
        return bool(ok)


def check_stable_poles(p: Array, fld: str, what: str = "a stable closed loop") -> None:
    """Refuse eigenvalues a stable loop cannot have (``Re λ ≥ 0``): placing them would give a
    loop that runs away (or an estimate that never converges), never what a user asks for.
    Shared by the controller's and the observer's pole lists.

    Raises:
        InputError: naming ``fld``, the first offending eigenvalues and ``what`` they are for.
    """
    bad = p[~(p.real < 0)]
    if bad.size:
        raise InputError(
            fld,
            ss.format_eigs(bad[:3]) + (", …" if bad.size > 3 else ""),
            f"eigenvalues with negative real parts [1/s] ({what})",
        )


def augmented_loop(A: Array, B: Array, F: Array, K_z: Array, T: Array) -> tuple[Array, Array]:
    """``[[A + B F, B K_z], [−T, 0]]`` and ``[0; I]``: state feedback plus integrators of the
    tracked outputs ``y = T x`` (``ż = y_ref − y``)."""
    r = T.shape[0]
    Aa = np.block([[A + B @ F, B @ K_z], [-T, np.zeros((r, r))]])
    return Aa, np.vstack([np.zeros((A.shape[0], r)), np.eye(r)])


def _loop_eigenvalues(lin: LinearModel, F: Array, K_z: Array, T: Array) -> Array:
    return _sorted(np.linalg.eigvals(augmented_loop(lin.A, lin.B_tau, F, K_z, T)[0]))


def invariance_residual(lin: LinearModel, F: Array, S: Array) -> float:
    """``‖(I − P_Ŝ)(Â + B̂ F̂) Ŝ‖₂ / ‖Â‖₂`` in the design coordinates (``Â + B̂ F̂ = D⁻¹ (A +
    B_τ F) D``, ``Ŝ`` the orthonormalized ``D⁻¹ S``): 0 when F keeps S invariant. Unit-free:
    in the model's coordinates, whose ``‖A‖`` mixes 1/s² and 1/s blocks, the same controller
    of the same loop read 5e-9 in seconds and 3e-5 in milliseconds."""
    dc = lin.design
    A_cl = (lin.A + lin.B_tau @ F) * (1.0 / dc.D)[:, None] * dc.D[None, :]
    return ss.invariance_residual(A_cl, dc.subspace(S), dc.norm_A)


def _tracked_basis(a: GraspAnalysis) -> Array:
    return a.internal.basis


def tracked_map(K: Array, W: Array) -> Array:
    r"""``Y_W = (Wᵀ K⁻¹ W)⁻¹ Wᵀ K⁻¹`` (r × t): the coordinates, in the basis ``W``, of an internal
    force's projection onto ``im W`` orthogonal in the compliance metric ``K⁻¹``, so
    ``Y_W W = I`` (``Y_W e = Wᵀ e`` for ``e`` in ``im W``). An internal force has parts outside the
    reachable ones only while the grasp moves, through damping that is not proportional
    (``P_NG B (J q̇ − Gᵀ u̇)``), or with passive joints; the Euclidean projection ``Wᵀ e``
    weighs those parts by the units of force and
    moment rows, the compliance metric (energy, the same factor on every row under a change
    of units) does not: a fuzzed hand grasp's design in millimetres had its integrator
    weights 1.7 % off the one in metres, and its closed loop another."""
    if not W.shape[1]:
        return np.zeros((0, W.shape[0]))
    KiW = np.linalg.solve(K, W)
    return np.asarray(np.linalg.solve(W.T @ KiW, KiW.T))


def _sorted(ev: Array) -> Array:
    return ev[np.lexsort((ev.imag, ev.real))]


def squeeze_reach(lin: LinearModel, W: Array, P_NG: Array | None = None) -> Array:
    r""":math:`C = M M_h^{-1} M^T` (r × r, symmetric positive semidefinite) with
    :math:`M = W^T P_{NG} K J`: the tracked internal force a joint deflection makes, weighed in
    the robot's kinetic-energy metric. A squeeze ``y`` needs at least the deflection
    :math:`\|\delta q\|_{M_h} = \sqrt{y^T C^{-1} y}` [√(kg)·m]; a direction the joints reach
    only through a weak lever has a small eigenvalue of ``C``. ``P_NG``: the projector onto
    ker G along im(K Gᵀ) when the analysis has it (computed here otherwise)."""
    P = internal_force_projector(lin.G, lin.K) if P_NG is None else P_NG
    if lin.B_in is None or lin.actuators == lin.nv:
        M = W.T @ (P @ (lin.K @ lin.J))
        C = M @ np.linalg.solve(lin.Mh, M.T)
    else:  # passive coordinates settle: the actuators' reach, their inverse inertia
        M = W.T @ (P @ (lin.K @ lin.J_reach))
        Mi = lin.B_in.T @ np.linalg.solve(lin.Mh, lin.B_in)
        C = M @ Mi @ M.T
    return np.asarray(0.5 * (C + C.T))


def reference_direction(
    lin: LinearModel,
    W: Array,
    inward: Array,
    reach: Array | None = None,
    weights: Array | None = None,
) -> Array:
    r"""Unit squeeze direction in the tracked coordinates ``y = Y_W e_ti``: the internal force the
    joints make when each closes in proportion to how much it adds to the inward squeeze.

    With :math:`M = W^T P_{NG} K J` (tracked internal force per joint deflection, [N/rad] or
    [N/m]) and ``inward`` the t rows of forces that push every contact into the object, the
    steepest-ascent deflection of the inward squeeze in the robot's kinetic-energy metric is
    :math:`\delta q \propto M_h^{-1} M^T W^T f_{in}` and the direction it makes is
    :math:`y \propto M M_h^{-1} M^T W^T f_{in}`. Unlike the plain projection :math:`W^T f_{in}`,
    it leaves out the internal forces the joints reach only through a weak lever (a singular
    value ``σ`` of ``M`` enters as ``σ²``): on the Allegro grasp the projection needs 0.30 rad of
    joint deflection a newton, this direction 0.045 rad. It is the projection itself when one
    internal force is reachable (the paper's case), and unit-consistent (``M_h`` weighs joints
    in [kg·m²] and [kg] alike). Falls back to the projection when ``M`` is zero. ``reach``:
    :func:`squeeze_reach` when the caller has it. Unit in ``‖diag(w) W y‖`` with ``weights`` ``w``
    (:meth:`~geograsp.model.grasp.GraspModel.row_weights`: moments over a stated length, so a
    newton of squeeze does not depend on the length unit), else in ``‖y‖``."""
    y = W.T @ inward
    if W.shape[1]:
        C = squeeze_reach(lin, W) if reach is None else reach
        reach = C @ y
        if np.linalg.norm(reach) > 1e-12 * norm2(C) * float(np.linalg.norm(y)):
            y = reach
    if float(np.linalg.norm(y)) < 1e-12:  # no inward part (or no internal force at all)
        y = np.zeros(W.shape[1])
        y[: min(1, y.size)] = 1.0
    nrm = float(np.linalg.norm(y if weights is None else weights * (W @ y)))
    return y / nrm if nrm > 0 else y
