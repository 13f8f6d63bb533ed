"""Friends of controlled invariants: the minimum-norm friend, eigenvalues placed on R_V and on the
quotient, and what they achieved.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from geograsp._arrays import svd as _svd
from geograsp.errors import InputError, described
from geograsp.subspace.algebra import (
    _Balanced,
    _intersect,
    _off,
    _qr_basis,
    _span,
    complement,
    invariance_residual,
)
from geograsp.subspace.invariants import (
    _controllable_split,
    _require_controlled_invariant,
    _rv,
    _rv_spectral,
)
from geograsp.subspace.placement import place, spectrum_error
from geograsp.subspace.rank import (
    RTOL,
    _as_matrix,
    _audit,
    _column_normalized,
    _kernel_abs,
    _norm2,
    _sorted_eigs,
    _square,
    _warn_weak_inputs,
)
from geograsp.subspace.riccati import _default_poles, lqr_gain
from geograsp.threads import single_threaded

Array = np.ndarray


@dataclass(frozen=True)
class Friend:
    r"""A friend ``F`` of a controlled invariant :math:`\mathcal{V}` and what it achieved.

    Attributes:
        F: the gain (m × n) with :math:`(A + BF)\mathcal{V} \subseteq \mathcal{V}`.
        V: orthonormal basis of :math:`\mathcal{V}` (n × k).
        R: orthonormal basis of :math:`\mathcal{R}_\mathcal{V}` (n × r).
        internal_assigned: eigenvalues placed on :math:`\mathcal{R}_\mathcal{V}` (achieved).
        internal_fixed: eigenvalues of :math:`(A+BF)` on :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}`
            (the same for every friend; the invariant zeros when V = V*(ker C)).
        external_assigned: eigenvalues placed on the assignable part of
            :math:`\mathcal{X}/\mathcal{V}` (achieved).
        external_fixed: eigenvalues on :math:`\mathcal{X}/\mathcal{V}` no friend can move.
        invariance_residual: :math:`\|(I-P_\mathcal{V})(A+BF)V\|_2 / \|A\|_2`.
        spectrum_error: largest relative miss (:func:`spectrum_error`) between the spectrum of
            the returned closed loop ``eig(A + BF)`` and the one aimed at (the assigned
            eigenvalues and the fixed ones); 0 when nothing was assigned. Its accuracy is
            limited by :attr:`eigenvector_condition` (``~ eps κ ‖A+BF‖``).
        U: m × k input selection, ``im(B U) = im B ∩ V`` with ``B U`` of full column rank: the
            inputs that act inside V (feedback through them keeps V invariant).
    """

    F: Array
    V: Array
    R: Array
    internal_fixed: Array
    external_assigned: Array
    external_fixed: Array
    invariance_residual: float
    spectrum_error: float
    U: Array
    A_R: Array = field(repr=False)
    """``Rᵀ(A + BF)R`` in coordinates where R is orthonormal (balanced for :func:`friend`)."""
    closed_loop: Array = field(default_factory=lambda: np.zeros(0, dtype=complex))
    """``eig(A + BF)`` of the returned gain (sorted; empty when nothing was assigned)."""
    A_cl: Array = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    """``A + BF``."""

    @cached_property
    def eigenvector_condition(self) -> float:
        """``κ₂(X)`` of the eigenvector matrix of ``A + BF``: eigenvalues of the returned
        closed loop are determined to about ``eps κ ‖A + BF‖`` (inf for a defective loop)."""
        if self.A_cl.size == 0:
            return 1.0
        _, X = np.linalg.eig(self.A_cl)
        return float(np.linalg.cond(X))

    @cached_property
    def internal_assigned(self) -> Array:
        r"""Eigenvalues of ``A + BF`` on :math:`\mathcal{R}_\mathcal{V}` (sorted; computed on
        first use: an analysis that only needs R_V and the fixed eigenvalues skips them)."""
        return _sorted_eigs(self.A_R) if self.A_R.size else np.zeros(0, dtype=complex)

    @property
    def gain_norm(self) -> float:
        """``‖F‖₂``."""
        return _norm2(self.F)

    @property
    def eigenvalues(self) -> Array:
        """The whole closed-loop spectrum of ``A + BF`` (sorted): computed from the returned
        gain when eigenvalues were assigned, else from the blocks."""
        if self.closed_loop.size:
            return self.closed_loop
        ev = np.concatenate(
            [
                self.internal_assigned,
                self.internal_fixed,
                self.external_assigned,
                self.external_fixed,
            ]
        )
        return ev[np.lexsort((ev.imag, ev.real))]

    def check(self, rtol: float = 1e-8) -> bool:
        """True when the invariance residual and the spectrum error are below ``rtol``
        (spectrum error against ``1e3·rtol``, an eigenvalue assignment being less accurate)."""
        return self.invariance_residual <= rtol and self.spectrum_error <= 1e3 * rtol


@single_threaded
def friend(
    A: object,
    B: object,
    V: object,
    internal: Sequence[complex] | Array | None = None,
    external: Sequence[complex] | Array | None = None,
    rtol: float = RTOL,
    assign: bool = True,
    method: str = "place",
    lqr_balance: bool = True,
    internal_budget: float | None = None,
    lqr_budget: bool = True,
) -> Friend:
    r"""A state feedback ``F`` with :math:`(A + BF)\mathcal{V} \subseteq \mathcal{V}`.

    Construction: the minimum-norm gain that makes V invariant,
    :math:`F_0 = -\big((I-P_\mathcal{V})B\big)^+ (I-P_\mathcal{V}) A P_\mathcal{V}` (zero when
    :math:`A\mathcal{V} \subseteq \mathcal{V}` already, e.g. for the whole space); then place
    ``internal`` on :math:`\mathcal{R}_\mathcal{V}` through the inputs
    :math:`\operatorname{im}B\cap\mathcal{V}` (which keep V invariant), and ``external`` on the
    reachable part of the induced pair on :math:`\mathcal{X}/\mathcal{V}` with a gain that
    vanishes on V. Eigenvalues on :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}` and the unreachable
    part of :math:`\mathcal{X}/\mathcal{V}` are fixed and reported.

    Args:
        A: n × n state matrix.
        B: n × m input matrix.
        V: basis of an (A, im B)-controlled invariant.
        internal: ``dim R_V`` eigenvalues for :math:`\mathcal{R}_\mathcal{V}`; default: a
            Butterworth pattern at the block's own time scale (:func:`butterworth`).
        external: eigenvalues for the assignable part of :math:`\mathcal{X}/\mathcal{V}`, same
            default.
        rtol: rank tolerance.
        method: for a block without a requested list: ``place`` (the Butterworth default) or
            ``lqr`` (:func:`lqr_gain`, smaller gains on weakly actuated blocks).
        lqr_balance: with ``method="lqr"``, balance each block before weighting it
            (:func:`lqr`'s ``balance``); False for unit-free coordinates, where the design then
            depends on the subspaces alone, not on the bases the friend picks for them.
        internal_budget: with ``method="lqr"`` and no ``internal`` list, the LQR gain on
            :math:`\mathcal{R}_\mathcal{V}` is applied only when ``‖G‖₂ ‖B_R‖₂ ≤ budget
            ‖A_R‖₂`` (its block's own scales); else those eigenvalues stay where ``F_0`` puts
            them (a caller that places them again, as the synthesis' outer loop does: an LQR
            that took its last margin whatever the gain, 6.6e11 on a fuzzed grasp, left it
            no margin it could meet). None: always applied. lqr_budget: :func:`lqr`'s
            ``budget`` (False: the last listed margin whatever its gain, a fallback).
        assign: when False, return the least-squares friend ``F_0`` without placing any
            eigenvalue: enough for the fixed eigenvalues and ``R_V``, which do not depend on
            the friend, at a fraction of the cost.

    Raises:
        InputError: V is not a controlled invariant, or a list has the wrong length.
    """
    A_ = _square(A)
    n = A_.shape[0]
    B_ = _as_matrix(B, "B", rows=n)
    if method not in ("place", "lqr"):
        raise InputError("method", method, "'place' or 'lqr'")
    bal = _Balanced(A_)
    core = _friend_core(
        bal.a * bal.norm,  # balanced, not normalized: eigenvalues are those of A
        bal.norm,
        bal.mat_in(B_),
        bal.sub_in(_as_matrix(V, "V", rows=n), rtol),
        internal,
        external,
        rtol,
        assign,
        method == "lqr",
        (lqr_balance, lqr_budget),
        internal_budget,
    )
    F = core.F / bal.D[None, :]
    v = bal.sub_out(core.V, rtol)
    Acl = A_ + B_ @ F
    resid = invariance_residual(Acl, v, _norm2(A_))
    err, closed = 0.0, np.zeros(0, dtype=complex)
    if assign and n:
        # the error of the closed loop actually returned, not of the blocks it was built from
        closed = _sorted_eigs(Acl)
        err = spectrum_error(
            closed,
            np.concatenate([core.targets, core.internal_fixed, core.external_fixed]),
        )
    return Friend(
        F=F,
        V=v,
        R=bal.sub_out(core.R, rtol),
        internal_fixed=core.internal_fixed,
        external_assigned=core.external_assigned,
        external_fixed=core.external_fixed,
        invariance_residual=resid,
        spectrum_error=err,
        U=core.U,
        A_R=core.A_R,
        closed_loop=closed,
        A_cl=Acl,
    )


@single_threaded
def controllability_subspace(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{R}_\mathcal{V}`: the reachable subspace on a controlled invariant
    :math:`\mathcal{V}`, computed as :math:`\mathcal{V} \cap \mathcal{S}^*(A, \mathcal{V},
    \operatorname{im}B)` (Basile–Marro Th. 4.1-6), and, where that subspace is not invariant
    under the least-squares friend (rank decisions at their threshold), from the PBH test at
    each mode of V (:func:`_rv_spectral`): the ``R`` of :func:`~geograsp.subspace.friend`.
    Equals :math:`\langle A+BF \mid \operatorname{im}B \cap \mathcal{V}\rangle` for every
    friend F.

    Raises:
        InputError: if ``V`` is not an ``(A, im B)``-controlled invariant.
    """
    return friend(A, B, V, rtol=rtol, assign=False).R


@dataclass(frozen=True)
class _FriendCore:
    F: Array
    V: Array
    R: Array
    U: Array
    A_R: Array
    internal_fixed: Array
    external_assigned: Array
    external_fixed: Array
    targets: Array


def _friend_core(
    a: Array,
    sa: float,
    b: Array,
    v: Array,
    internal: Sequence[complex] | Array | None,
    external: Sequence[complex] | Array | None,
    rtol: float,
    assign: bool,
    lqr: bool,
    lqr_opts: tuple[bool, bool] = (True, True),
    internal_budget: float | None = None,
) -> _FriendCore:
    """:func:`friend` in (balanced) coordinates where the rank decisions are well posed;
    ``sa = ‖a‖₂``."""
    n = a.shape[0]
    m = b.shape[1]
    k = v.shape[1]
    an = a / sa
    # rank decisions on the column-normalized inputs (an input's units do not change im b);
    # gains stay minimal in the caller's input coordinates
    bn, c = _column_normalized(b) if m else (b, np.ones(0))
    if m:
        Ub, sb, _ = _svd(bn, full_matrices=False)
        rb = int(np.sum(sb > rtol * sb[0])) if sb[0] > 0 else 0
        bq = Ub[:, :rb]
        row = _qr_basis(b.T @ bq) if rb else np.zeros((m, 0))  # row space of b
        if assign:
            _warn_weak_inputs(sb, rb, "friend")
    else:
        bq, row, sb = np.zeros((n, 0)), np.zeros((0, 0)), np.zeros(1)
    whole = k == n
    if not whole:
        _require_controlled_invariant(an, bq, v)
    # F0 = -((I-P_V) b)^+ (I-P_V) a P_V: the smallest gain that keeps V invariant (the rank of
    # (I-P_V) b decided on its normalized columns, the pseudo-inverse in b's own coordinates)
    if 0 < k < n and m:
        Pb = _off(v, b)
        Um, sm, Vmt = _svd(Pb, full_matrices=False)
        # against the operand's scale ‖b_n‖ (not ‖(I-P_V) b_n‖, which is small when the
        # inputs act nearly inside V): a direction that leaves V by rounding is no input
        sn = _svd(Pb / c[None, :], compute_uv=False)
        rm = int(np.sum(sn > rtol * float(sb[0])))
        U0 = Vmt[:rm].T @ ((Um[:, :rm].T @ _off(v, a @ v)) / sm[:rm, None])
        F = -U0 @ v.T
    else:
        F = np.zeros((m, n))
    Acl = a + b @ F
    R = _rv(an, bq, v, rtol) if k else v
    # inputs acting inside V: im(b U) = im b ∩ V, restricted to the row space of b
    if whole or not m:
        Usel = row if m else np.zeros((0, 0))
    else:
        Nn = _kernel_abs(_off(v, bn) if k else bn, rtol * float(sb[0]))
        Usel = _span(row @ (row.T @ (Nn / c[:, None])), rtol) if Nn.shape[1] else Nn
    if 0 < R.shape[1] < k and Usel.shape[1] and _leaves(Acl, R) > rtol * sa:
        # the staircase's R is not invariant under the friend: its rank decisions sat at their
        # threshold; the PBH split of the modes of V, where it is determined, replaces it
        Rs, pbh = _rv_spectral(Acl / sa, _span(b @ Usel, rtol), v, rtol)
        if Rs is not None and invariance_residual(Acl, Rs, sa) < invariance_residual(Acl, R, sa):
            R = Rs
            _audit(pbh, rtol)  # its decisions count in the verdict's rank margin
    r = R.shape[1]
    req_int = np.asarray(internal, dtype=complex).ravel() if internal is not None else None
    if req_int is not None and req_int.size != r:
        raise InputError("internal", described(f"{req_int.size} eigenvalues"), f"{r} (dim R_V)")
    p_int = np.zeros(0, dtype=complex)
    if r and assign:
        A_R, B_R = R.T @ Acl @ R, R.T @ b @ Usel
        Gr, p_int = _assign_block(A_R, B_R, req_int, lqr, lqr_opts)
        if (
            req_int is None
            and lqr
            and internal_budget is not None
            and _norm2(Gr) * _norm2(B_R) > internal_budget * _norm2(A_R)
        ):
            p_int = _sorted_eigs(A_R)  # over budget: left where the least-squares friend puts them
        else:
            F = F + Usel @ Gr @ R.T
            Acl = a + b @ F
    # quotient V / R_V
    W = _intersect(v, complement(R) if r else np.eye(n), rtol) if k > r else np.zeros((n, 0))
    int_fixed = _sorted_eigs(W.T @ Acl @ W)
    # external: X / V
    Z = complement(v) if k < n else np.zeros((n, 0))
    A_Z = Z.T @ Acl @ Z
    B_Z = Z.T @ b
    Rc, Ru = (
        _controllable_split(A_Z, B_Z, rtol, c, float(sb[0]))
        if Z.shape[1]
        else (np.zeros((0, 0)), np.zeros((0, 0)))
    )
    nc = Rc.shape[1]
    req_ext = np.asarray(external, dtype=complex).ravel() if external is not None else None
    if req_ext is not None and req_ext.size != nc:
        raise InputError(
            "external",
            described(f"{req_ext.size} eigenvalues"),
            f"{nc} (the assignable part of X/V)",
        )
    p_ext = np.zeros(0, dtype=complex)
    if nc and assign:
        Gc, p_ext = _assign_block(Rc.T @ A_Z @ Rc, Rc.T @ B_Z, req_ext, lqr, lqr_opts)
        F = F + Gc @ Rc.T @ Z.T
        Acl = a + b @ F
        A_Z = Z.T @ Acl @ Z
    ext_assigned = _sorted_eigs(Rc.T @ A_Z @ Rc) if nc else np.zeros(0, dtype=complex)
    ext_fixed = _sorted_eigs(Ru.T @ A_Z @ Ru) if Ru.size else np.zeros(0, dtype=complex)
    A_Rcl = R.T @ Acl @ R
    return _FriendCore(
        F=F,
        V=v,
        R=R,
        U=Usel,
        A_R=A_Rcl,
        internal_fixed=int_fixed,
        external_assigned=ext_assigned,
        external_fixed=ext_fixed,
        targets=np.concatenate([p_int, p_ext]),
    )


def _leaves(M: Array, R: Array) -> float:
    """``‖(I − R Rᵀ) M R‖_F`` for orthonormal ``R``: an upper bound of the invariance residual's
    2-norm, without its SVDs (on every friend's path)."""
    MR = M @ R
    return float(np.linalg.norm(MR - R @ (R.T @ MR)))


def _assign_block(
    A: Array, B: Array, requested: Array | None, lqr: bool, opts: tuple[bool, bool] = (True, True)
) -> tuple[Array, Array]:
    """Gain and target spectrum for one block of a friend: the requested eigenvalues placed, or
    without a list the LQR default (its achieved spectrum is the target; ``opts``: :func:`lqr`'s
    ``balance`` and ``budget``) or the Butterworth one."""
    if requested is None and lqr:
        G = lqr_gain(A, B, balance=opts[0], budget=opts[1])
        return G, _sorted_eigs(A + B @ G)
    p = requested if requested is not None else _default_poles(A)
    return place(A, B, p), p
