"""Invariant zeros, stabilizability of controlled invariants, and disturbance decoupling.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from geograsp.subspace.algebra import _Balanced, _input_basis, _intersect, complement, contains
from geograsp.subspace.friends import friend
from geograsp.subspace.invariants import _sstar, _unmovable, _vstar, max_controlled_invariant
from geograsp.subspace.rank import RTOL, STAB_RTOL, _as_matrix, _norm2, _orth_abs, _square
from geograsp.threads import single_threaded

Array = np.ndarray


@single_threaded
def invariant_zeros(A: object, B: object, C: object, rtol: float = RTOL) -> Array:
    r"""Invariant zeros of (A, B, C): the fixed internal eigenvalues of
    :math:`\mathcal{V}^*(A, \operatorname{im}B, \ker C)`."""
    a = _square(A)
    n = a.shape[0]
    c = _as_matrix(C, "C", cols=n)
    b = _as_matrix(B, "B", rows=n)
    bal = _Balanced(a)
    kb = bal.kernel_in(c, rtol)  # ker C decided in balanced coordinates, rows normalized
    vb = _vstar(bal.a, _input_basis(bal.mat_in(b), rtol), kb, rtol) if kb.shape[1] < n else kb
    return internal_eigenvalues(a, b, bal.sub_out(vb, rtol), rtol)


def unstable(eigs: Array, scale: float, stab_rtol: float = STAB_RTOL) -> Array:
    """The eigenvalues not left of ``−stab_rtol·scale`` (``scale``: ``‖A‖₂``): those that make
    :func:`is_stable` false."""
    e = np.asarray(eigs, dtype=complex)
    return e[~(e.real < -stab_rtol * max(scale, 1e-300))]


def internal_eigenvalues(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Fixed internal eigenvalues of a controlled invariant: the spectrum of :math:`A+BF` on
    :math:`\mathcal{V}/\mathcal{R}_\mathcal{V}` (independent of the friend F)."""
    return friend(A, B, V, rtol=rtol, assign=False).internal_fixed


def external_fixed_eigenvalues(A: object, B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Eigenvalues on :math:`\mathcal{X}/\mathcal{V}` that no friend can move."""
    return friend(A, B, V, rtol=rtol, assign=False).external_fixed


def is_stable(eigs: Array, scale: float, stab_rtol: float = STAB_RTOL) -> bool:
    """True when every eigenvalue satisfies ``Re λ < −stab_rtol·scale`` (``scale``: ``‖A‖₂``)."""
    return unstable(eigs, scale, stab_rtol).size == 0


PBH_RTOL: float = 1e-8
r"""An eigenvalue ``λ`` the inputs cannot move: :math:`\sigma_{min} \le` ``PBH_RTOL``
:math:`\sigma_{max}` of :math:`[\lambda I - A,\ B]` with its rows equilibrated (the PBH test
with a tolerance relative to scale; :func:`unmovable_unstable`)."""


def unmovable_unstable(
    A: object,
    B: object,
    stab_rtol: float = STAB_RTOL,
    pbh_rtol: float = PBH_RTOL,
    eigenvalues: Array | None = None,
) -> Array:
    """The eigenvalues of ``A`` not stable with the margin (:func:`unstable`) that no input
    moves (PBH distance ≤ ``pbh_rtol``, the smallest singular value of ``[A − λI, B]`` with its
    rows equilibrated over its largest, so that the masses scaling the state equations do not
    decide it: :func:`~geograsp.subspace.invariants._rows_equilibrated`): while any is left,
    no feedback ``A + B F`` is stable, whatever subspace it keeps invariant. ``eigenvalues``:
    those of ``A`` when the caller has them (computed here otherwise)."""
    a = _square(A)
    b = _as_matrix(B, "B", rows=a.shape[0])
    ev = None if eigenvalues is None else np.asarray(eigenvalues, dtype=complex).ravel()
    return _unmovable(a, b, -stab_rtol * max(_norm2(a), 1e-300), pbh_rtol, ev, structural=True)[0]


def is_internally_stabilizable(
    A: object, B: object, V: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> bool:
    """True when the fixed internal eigenvalues of V are stable with a margin."""
    a = _square(A)
    return is_stable(internal_eigenvalues(a, B, V, rtol), _norm2(a), stab_rtol)


def is_externally_stabilizable(
    A: object, B: object, V: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> bool:
    """True when the unassignable eigenvalues on X/V are stable with a margin."""
    a = _square(A)
    return is_stable(external_fixed_eigenvalues(a, B, V, rtol), _norm2(a), stab_rtol)


@single_threaded
def max_stabilizable_controlled_invariant(
    A: object, B: object, K: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> Array:
    r""":math:`\mathcal{V}_g`: the largest internally stabilizable controlled invariant in
    :math:`\mathcal{K}`: :math:`\mathcal{R}_{\mathcal{V}^*}` plus the stable invariant subspace
    of :math:`A+BF` on :math:`\mathcal{V}^*/\mathcal{R}_{\mathcal{V}^*}` (ordered Schur form)."""
    a = _square(A)
    vs = max_controlled_invariant(a, B, K, rtol)
    fr = friend(a, B, vs, rtol=rtol, assign=False)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    R = fr.R
    if vs.shape[1] == R.shape[1]:
        return R
    W = _intersect(vs, complement(R) if R.shape[1] else np.eye(n), rtol)
    Aw = W.T @ (a + b @ fr.F) @ W
    margin = stab_rtol * (_norm2(a) or 1.0)
    T, Zs, k = sla.schur(Aw, output="real", sort=lambda x, y: x < -margin)
    del T
    return _orth_abs(np.hstack([R, W @ Zs[:, :k]]), rtol)


@dataclass(frozen=True)
class DecouplingTest:
    """Disturbance decoupling by state feedback: ``ẋ = Ax + Bu + Dw``, output ``e = E x``.

    Attributes:
        solvable: im D ⊆ V*(A, im B, ker E) (decoupling without stability).
        solvable_with_stability: also internally stable: ``V_m = V* ∩ S*(A, ker E, im B + im D)``
            internally stabilizable and (A, B) stabilizable (Basile–Marro Th. 4.2-4).
        Vstar: basis of V*.
    """

    solvable: bool
    solvable_with_stability: bool
    Vstar: Array


@single_threaded
def disturbance_decoupling(
    A: object, B: object, D: object, E: object, rtol: float = RTOL, stab_rtol: float = STAB_RTOL
) -> DecouplingTest:
    """Test the disturbance decoupling problem with and without internal stability."""
    a = _square(A)
    n = a.shape[0]
    b = _as_matrix(B, "B", rows=n)
    d = _as_matrix(D, "D", rows=n)
    e = _as_matrix(E, "E", cols=n)
    # every subspace in balanced coordinates, where the rank decisions do not see units
    bal = _Balanced(a)
    kb = bal.kernel_in(e, rtol)
    bb = _input_basis(bal.mat_in(b), rtol)
    db = _input_basis(bal.mat_in(d), rtol)
    vsb = _vstar(bal.a, bb, kb, rtol) if kb.shape[1] < n else kb
    vs = bal.sub_out(vsb, rtol)
    ok = contains(vsb, db) if db.shape[1] else True
    if not ok:
        return DecouplingTest(False, False, vs)
    s1 = _sstar(bal.a, kb, _orth_abs(np.hstack([bb, db]), rtol), rtol)
    vm = bal.sub_out(_intersect(vsb, s1, rtol), rtol)
    stab_int = is_internally_stabilizable(a, b, vm, rtol, stab_rtol) if vm.shape[1] else True
    stab_ext = is_externally_stabilizable(a, b, np.zeros((n, 0)), rtol, stab_rtol)
    return DecouplingTest(True, stab_int and stab_ext, vs)
