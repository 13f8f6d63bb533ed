"""Invariant subspaces: reachable subspaces, V* (largest controlled invariant), S* (smallest
conditioned invariant), R_V (the controllability subspace on V), input selection.

Part of :mod:`geograsp.subspace` (see its docstring for the conventions)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from geograsp._arrays import svd as _svd
from geograsp.errors import InputError, described
from geograsp.subspace.algebra import (
    _Balanced,
    _basis,
    _input_basis,
    _intersect,
    _inverse_image,
    _is_whole,
    _off,
    complement,
    contains,
    subspace_sum,
)
from geograsp.subspace.rank import (
    RTOL,
    _as_matrix,
    _kernel_abs,
    _norm2,
    _normalized,
    _orth_abs,
    _square,
    orth,
)
from geograsp.threads import single_threaded

Array = np.ndarray


@single_threaded
def reachable_subspace(A: object, B: object, rtol: float = RTOL) -> Array:
    r"""Reachable subspace :math:`\langle A \mid \operatorname{im} B\rangle`, the smallest
    A-invariant subspace containing ``im B`` (iteration ``W ← im B + A W``)."""
    A_ = _square(A)
    bal = _Balanced(A_)
    b = _as_matrix(B, "B", rows=A_.shape[0])
    return bal.sub_out(_reachable(bal.a, _input_basis(bal.mat_in(b), rtol), rtol), rtol)


def _reachable(a: Array, b: Array, rtol: float) -> Array:
    """Block Krylov iteration on orthonormal ``b`` (``‖a‖₂ = 1``): only the directions added in
    the last step are mapped by ``a``; what they add beyond the current basis (projected out
    twice, for orthogonality to rounding) is kept when its singular values exceed ``rtol``.
    One SVD of ``n × (new directions)`` a step instead of one of the whole growing basis."""
    n = a.shape[0]
    w = b
    new = b
    while new.shape[1] and w.shape[1] < n:
        x = a @ new
        x -= w @ (w.T @ x)
        x -= w @ (w.T @ x)
        new = _orth_abs(x, rtol)
        w = np.hstack([w, new])
    return w


def max_invariant(A: object, K: object, rtol: float = RTOL) -> Array:
    """Largest A-invariant subspace contained in ``im K``."""
    a = _square(A)
    return max_controlled_invariant(a, np.zeros((a.shape[0], 0)), K, rtol)


@single_threaded
def max_controlled_invariant(A: object, B: object, K: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{V}^*(A, \operatorname{im}B, \mathcal{K})`: the largest
    :math:`(A,\operatorname{im}B)`-controlled invariant contained in :math:`\mathcal{K}`.

    Algorithm (Basile–Marro 4.1-2): :math:`\mathcal{V}_0 = \mathcal{K}`,
    :math:`\mathcal{V}_{i+1} = \mathcal{K} \cap A^{-1}(\mathcal{V}_i + \operatorname{im}B)`, which
    decreases until its dimension stops changing (at most ``n`` steps).
    """
    A_ = _square(A)
    n = A_.shape[0]
    B_ = _as_matrix(B, "B", rows=n)
    K_ = _as_matrix(K, "K", rows=n)
    if _is_whole(K_):
        return np.eye(n)  # K is the whole space, which is invariant: no balancing either
    bal = _Balanced(A_)
    k = bal.sub_in(K_, rtol)
    if k.shape[1] == n:
        return np.eye(n)  # the whole space is invariant
    b = _input_basis(bal.mat_in(B_), rtol)
    return bal.sub_out(_vstar(bal.a, b, k, rtol), rtol)


def _vstar(a: Array, b: Array, k: Array, rtol: float) -> Array:
    # V_{i+1} = V_i ∩ A⁻¹(V_i + im B): the same sequence as K ∩ A⁻¹(V_i + im B) (it decreases,
    # so V_{i+1} ⊆ V_i ⊆ K), written so that its dimension cannot grow under rounding: with K
    # in place of V_i two rank decisions near their thresholds alternated on a random Panda
    # grasp (fuzz seed 329) and the loop never ended
    v = k
    while True:
        pre = _inverse_image(a, _orth_abs(np.hstack([v, b]), rtol), rtol, 1.0)
        v_new = _intersect(v, pre, rtol)
        if v_new.shape[1] == v.shape[1]:
            return v_new
        v = v_new


@single_threaded
def min_conditioned_invariant(A: object, C: object, D: object, rtol: float = RTOL) -> Array:
    r""":math:`\mathcal{S}^*(A, \mathcal{C}, \operatorname{im}D)`: the smallest
    :math:`(A, \mathcal{C})`-conditioned invariant containing ``im D``.

    ``C`` is a basis of the conditioning subspace (e.g. the kernel of an output matrix).
    Algorithm (Basile–Marro 4.1-1): :math:`\mathcal{S}_0 = \operatorname{im}D`,
    :math:`\mathcal{S}_{i+1} = \operatorname{im}D + A(\mathcal{S}_i \cap \mathcal{C})`.
    """
    A_ = _square(A)
    n = A_.shape[0]
    bal = _Balanced(A_)
    c = bal.sub_in(_as_matrix(C, "C", rows=n), rtol)
    d = bal.sub_in(_as_matrix(D, "D", rows=n), rtol)
    return bal.sub_out(_sstar(bal.a, c, d, rtol), rtol)


def _sstar(a: Array, c: Array, d: Array, rtol: float) -> Array:
    # S_{i+1} = S_i + A(S_i ∩ C) (with S_0 = im D): the same increasing sequence as
    # im D + A(S_i ∩ C), written so that its dimension cannot shrink under rounding
    s = _orth_abs(d, rtol) if d.shape[1] else d
    while True:
        s_new = _orth_abs(np.hstack([s, a @ _intersect(s, c, rtol)]), rtol)
        if s_new.shape[1] <= s.shape[1]:
            return s
        s = s_new


def is_controlled_invariant(A: object, B: object, V: object, rtol: float = 1e-7) -> bool:
    """True when ``A V ⊆ V + im B`` (checked with the normalized ``A``)."""
    a = _normalized(_square(A))
    n = a.shape[0]
    b = orth(_as_matrix(B, "B", rows=n))
    v = _basis(V, "V", n)
    return contains(subspace_sum(v, b), a @ v, rtol) if v.shape[1] else True


def _rv(a: Array, b: Array, v: Array, rtol: float) -> Array:
    if v.shape[1] == a.shape[0]:  # R_X: the reachable subspace
        return _reachable(a, b, rtol) if b.shape[1] else v[:, :0]
    return _intersect(v, _sstar(a, v, b, rtol), rtol)


def _rv_spectral(acl: Array, bsel: Array, v: Array, rtol: float) -> tuple[Array | None, Array]:
    r""":math:`\mathcal{R}_\mathcal{V}` as the invariant subspace of ``acl`` (``‖acl‖₂ = 1``, a
    friend's closed loop) restricted to ``V`` for the eigenvalues the inputs ``bsel``
    (orthonormal, ``im bsel = im B ∩ V``) reach: those whose PBH distance
    ``σ_min([A_V − λI, B_V])`` exceeds ``rtol`` (relative to ``‖[A_V B_V]‖``), taken from an
    ordered real Schur form; with the relative PBH distances (for the caller's rank audit).

    The staircase of :func:`_reachable` decides one rank a step on vectors that shrink like the
    powers of ``acl`` where the spectrum spans decades with few inputs; a decision at its
    threshold there leaves a subspace that is not invariant (dimension 4 of a 7-dimensional
    V* whose modes come as one real and three conjugate pairs: invariant only to 9e-5), while
    the PBH test at each mode decides on that mode alone (Hautus: every mode reached is
    ``R_V = V``). The subspace is None where the split is not determined: a PBH distance
    within ten times its eigenvalue's own uncertainty (``κ eps ‖A_V‖``, ``κ`` the eigenvalue's
    condition number) of the threshold (the PBH distance is 1-Lipschitz in λ: at a computed
    eigenvalue off by 1e-9, a mode no input reaches showed 1.4e-9), a reached and an unreached
    mode that coincide (an eigenvalue can be partly reachable), a Schur reordering LAPACK
    cannot do, or inputs that do not lie in the subspace found (to 1e-6)."""
    k = v.shape[1]
    av = v.T @ acl @ v
    bv = v.T @ bsel
    ev, vl, vr = sla.eig(av, left=True, right=True)
    scale = _norm2(np.hstack([av, bv])) or 1.0
    eye = np.eye(k)
    pbh = (
        np.array([float(_svd(np.hstack([av - z * eye, bv]), compute_uv=False)[-1]) for z in ev])
        / scale
    )
    # first-order uncertainty of each computed eigenvalue: κ eps ‖A_V‖ (κ = 1/|y*x|, unit x, y)
    cos = np.abs(np.sum(np.conj(vl) * vr, axis=0)) / (
        np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0)
    )
    unsure = np.finfo(float).eps * _norm2(av) / np.maximum(cos, 1e-300) / scale
    if np.any(np.abs(pbh - rtol) <= 10.0 * unsure):
        return None, pbh
    reach = pbh > rtol
    if reach.all():  # Hautus: every mode reached, whatever their multiplicities
        return v, pbh
    if not reach.any():
        return None, pbh  # inputs act inside V, yet reach no mode: undecidable here
    # the split is determined by the spectrum only when no reached mode is also an unreached
    # one (within one set, repeated modes are split alike)
    if float(np.min(np.abs(ev[reach][:, None] - ev[~reach][None, :]))) <= 1e-6 * scale:
        return None, pbh

    def chosen(re: float, im: float) -> bool:
        return bool(reach[int(np.argmin(np.abs(ev - complex(re, im))))])

    try:
        _, Q, sdim = sla.schur(av, output="real", sort=chosen)
    except np.linalg.LinAlgError:  # "could not be separated" / "do not satisfy sort condition"
        return None, pbh
    if sdim != int(reach.sum()):
        return None, pbh  # a conjugate pair split by rounding
    q = Q[:, :sdim]
    if _norm2(bv - q @ (q.T @ bv)) > 1e-6:
        return None, pbh
    return v @ q, pbh


def controlled_invariance_residual(A: object, B: object, V: object) -> float:
    r""":math:`\|(I - P_{\mathcal V + \operatorname{im} B})\, \hat A V\|_2` with
    :math:`\hat A = A / \|A\|_2` and ``V`` orthonormal: 0 when ``A V ⊆ V + im B``; the measure
    :func:`friend` checks a subspace against (to 1e-7) before it computes a friend."""
    a = _normalized(_square(A))
    n = a.shape[0]
    return _controlled_residual(a, orth(_as_matrix(B, "B", rows=n)), _basis(V, "V", n))


def _controlled_residual(a: Array, b: Array, v: Array) -> float:
    """:func:`controlled_invariance_residual` of a normalized ``a``, orthonormal ``b``, ``v``."""
    if v.shape[1] == 0:
        return 0.0
    vb = _orth_abs(np.hstack([v, b]), RTOL)
    av = a @ v
    return float(_norm2(av - vb @ (vb.T @ av)))


def _require_controlled_invariant(a: Array, b: Array, v: Array, tol: float = 1e-7) -> None:
    res = _controlled_residual(a, b, v)
    if res > tol:
        raise InputError(
            "V",
            described(f"a subspace with ‖(I−P_(V+B)) A V‖ = {res:.2e}"),
            "an (A, im B)-controlled invariant (A V ⊆ V + im B)",
        )


def input_selection(B: object, V: object, rtol: float = RTOL) -> Array:
    r"""Input selection ``U`` (orthonormal columns) with :math:`\operatorname{im}(BU) =
    \operatorname{im}B \cap \mathcal{V}` and ``BU`` of full column rank."""
    b = _as_matrix(B, "B")
    v = _basis(V, "V", b.shape[0], rtol)
    scale = _norm2(b)
    if b.shape[1] == 0 or scale == 0:
        return np.zeros((b.shape[1], 0))
    N = _kernel_abs(_off(v, b), rtol * scale) if v.shape[1] else _kernel_abs(b, rtol * scale)
    if N.shape[1] == 0:
        return N
    # drop directions of ker B: keep the row-space component of N
    row = orth(b.T, rtol)
    return _orth_abs(row @ (row.T @ N), rtol)


def _controllable_split(
    a: Array, b: Array, rtol: float, cols: Array | None = None, scale: float = 1.0
) -> tuple[Array, Array]:
    """Orthonormal bases (Rc, Ru) of the reachable subspace of (a, b) and its complement.

    ``b`` computed from an input matrix (a projection ``Zᵀ B``): ``cols`` are that matrix's
    column norms and ``scale`` the largest singular value of its normalized columns, so the
    rank of ``b`` is decided against its operands (a column that vanishes by the projection
    stays zero instead of becoming a unit direction of noise); without ``cols``, ``b`` is an
    input matrix of its own (:func:`_input_basis`)."""
    if not b.shape[1]:
        return np.zeros((a.shape[0], 0)), np.eye(a.shape[0])
    bb = _input_basis(b, rtol) if cols is None else _orth_abs(b / cols[None, :], rtol * scale)
    rc = _reachable(_normalized(a), bb, rtol) if bb.shape[1] else np.zeros((a.shape[0], 0))
    return rc, complement(rc) if rc.shape[1] < a.shape[0] else np.zeros((a.shape[0], 0))


def _rows_equilibrated(m: Array, floor: float = 1e-12) -> Array:
    r"""``m`` with every row divided by its largest entry (rows below ``floor`` of the largest
    entry of ``m`` left as they are: rounding noise is not scaled up into a row the inputs would
    seem to reach). The PBH rank at ``λ`` does not change, and a rank-revealing SVD then does not
    depend on how the masses scale the rows of the state equations: the rigid-body mode of a
    grasp whose object weighs 1000 times the robot had a distance 5.5e-9 of ``‖[a b]‖`` (below
    the threshold: "no feedback stabilizes the grasp") against 8e-6 with the robot as heavy,
    though at ``λ = 0`` the test is ``rank [K_s, E_q]`` for both, free of the masses; with the
    rows equilibrated 3.2e-7 and 1.6e-5."""
    size = np.abs(m).max(axis=1)
    top = float(size.max(initial=0.0))
    return m / np.where(size > floor * top, size, 1.0)[:, None] if top > 0 else m


def _unmovable(
    a: Array,
    b: Array,
    below: float,
    rtol: float = 1e-7,
    ev: Array | None = None,
    structural: bool = False,
) -> tuple[Array, Array]:
    """Eigenvalues ``λ`` of ``a`` with ``Re λ ≥ below`` that no input moves to ``rtol``: the PBH
    distance ``σ_min([a − λI, βb]) / ‖[a βb]‖₂ ≤ rtol`` (``β = ‖a‖/‖b‖``), and those
    distances. The LQR margin
    search bounds its margin by them, and names them, where the Krylov rank decision of
    :func:`_controllable_split` saw the whole space as reachable: with one input the later
    Krylov directions shrink like the powers of ``a``, so a mode unreachable to round-off and
    one reachable only through a 1e8 gain look alike there, while the PBH test at the mode
    itself separates them (the adaptive gripper on soft contacts: two modes at +40.5 s⁻¹ with
    distances 1e-15). ``structural``: the verdict "no feedback stabilizes" (rows equilibrated,
    :func:`_rows_equilibrated`; distances relative to the equilibrated matrix's norm) rather
    than the LQR's bound on its margin, where an input that reaches a mode only through a
    gain of 1e8 of the plant's own is as good as none."""
    if ev is None:  # ``ev``: the eigenvalues of ``a`` when the caller has them
        ev = np.linalg.eigvals(a) if a.size else np.zeros(0, dtype=complex)
    # ``b`` at the size of ``a``: the test is then the same in any time unit and input scale
    # ((a, b) → (τ a, b) scales the whole matrix; the design coordinates' unit-norm inputs had
    # made the distance grow with the time unit: a grasp written in seconds refused as
    # "unmovable" where in tenths of a second it got a stable design)
    nb, na = (_norm2(b) if b.size else 0.0), (_norm2(a) if a.size else 0.0)
    b = b * (na / nb) if nb > 0 and na > 0 else b  # (A = 0: the inputs as they are)
    scale = _norm2(np.hstack([a, b])) or 1.0
    lam, dist = [], []
    tested: dict[complex, float] = {}  # one PBH test per distinct value (a hand's six zeros)
    for z in np.sort_complex(ev[ev.real >= below]):
        key = next((k for k in tested if abs(k - z) <= 1e-9 * scale), None)
        if key is None:
            m = np.hstack([a - z * np.eye(a.shape[0]), b])
            key = complex(z)
            if structural:
                sv = _svd(_rows_equilibrated(m), compute_uv=False)
                tested[key] = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
            else:
                tested[key] = float(_svd(m, compute_uv=False)[-1]) / scale
        if tested[key] <= rtol:
            lam.append(z)
            dist.append(tested[key])
    return np.asarray(lam, dtype=complex), np.asarray(dist)
