"""Tests of the subspace core: properties over random systems, dualities, hand-derived cases."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geograsp import subspace as ss
from geograsp.errors import GeograspWarning, InputError, SolverError
from geograsp.subspace.algebra import _balance
from geograsp.subspace.care import _care, _care_sda
from geograsp.subspace.placement import _real_block

# ------------------------------------------------------------------------------------------
# random systems


def _mechanical(seed: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random mass-spring-damper chain-like system with few actuated dofs and a position
    output kernel: (A, B, K-basis). ``scale`` multiplies stiffness and damping (SI-like)."""
    rng = np.random.default_rng(seed)
    dof = int(rng.integers(2, 7))
    m_act = int(rng.integers(1, dof + 1))
    p_out = int(rng.integers(1, dof + 1))
    L = rng.standard_normal((dof + 1, dof))
    Kst = scale * (L.T @ L + 0.1 * np.eye(dof))
    Cd = 0.05 * Kst / scale * rng.uniform(0.5, 2) * np.sqrt(scale)
    M = np.diag(rng.uniform(0.5, 2.0, dof)) / scale**0.25
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((dof, dof)), np.eye(dof)], [-Minv @ Kst, -Minv @ Cd]])
    Bu = rng.standard_normal((dof, m_act))
    B = np.vstack([np.zeros((dof, m_act)), Minv @ Bu])
    E = np.hstack([rng.standard_normal((p_out, dof)), np.zeros((p_out, dof))])
    return A, B, ss.kernel(E)


def _generic(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 11))
    m = int(rng.integers(0, 4))
    k = int(rng.integers(0, n + 1))
    A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-3, 3)
    B = rng.standard_normal((n, m))
    K = rng.standard_normal((n, k))
    return A, B, ss.orth(K) if k else np.zeros((n, 0))


systems = st.one_of(
    st.builds(_mechanical, st.integers(0, 10_000), st.sampled_from([1.0, 1e3, 1e5])),
    st.builds(_generic, st.integers(0, 10_000)),
)


def _inclusion_residual(V: np.ndarray, W: np.ndarray) -> float:
    """‖(I − P_V) W‖ (V orthonormal)."""
    if W.shape[1] == 0:
        return 0.0
    return float(np.linalg.norm(W - V @ (V.T @ W), 2))


@settings(max_examples=60, deadline=None)
@given(systems)
def test_vstar_properties_and_duality(sys: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    A, B, K = sys
    n = A.shape[0]
    V = ss.max_controlled_invariant(A, B, K)
    assert ss.contains(K, V)
    An = A / np.linalg.norm(A, 2)
    VB = ss.subspace_sum(V, B) if B.shape[1] else V
    assert _inclusion_residual(VB, An @ V) < 1e-7
    # maximality by duality: V*(A, B, K) = S*(Aᵀ, ker Bᵀ, K^⊥)^⊥
    kerBT = ss.kernel(B.T) if B.shape[1] else np.eye(n)
    Sd = ss.min_conditioned_invariant(A.T, kerBT, ss.complement(K))
    assert ss.subspace_distance(V, ss.complement(Sd)) < 1e-6


@settings(max_examples=60, deadline=None)
@given(systems)
def test_sstar_properties(sys: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    A, B, K = sys
    D = B
    C = K
    S = ss.min_conditioned_invariant(A, C, D)
    assert ss.contains(S, ss.orth(D)) if D.shape[1] else True
    An = A / np.linalg.norm(A, 2)
    assert _inclusion_residual(S, An @ ss.intersection(S, C)) < 1e-7


@settings(max_examples=50, deadline=None)
@given(systems)
def test_friend_and_controllability_subspace(
    sys: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    A, B, K = sys
    V = ss.max_controlled_invariant(A, B, K)
    R = ss.controllability_subspace(A, B, V)
    assert ss.contains(V, R)
    fr = ss.friend(A, B, V)
    assert fr.invariance_residual < 1e-9
    # R_V = <A + BF | im B ∩ V> for the friend returned
    if B.shape[1]:
        U = ss.input_selection(B, V)
        R2 = ss.reachable_subspace(A + B @ fr.F, B @ U) if U.shape[1] else np.zeros((A.shape[0], 0))
        # the reference goes through A + BF, whose gain can reach 1e6 on SI-scaled systems
        assert R2.shape[1] == R.shape[1]
        assert ss.subspace_distance(R, R2) < 1e-4
    # the whole spectrum is accounted for
    ev = np.linalg.eigvals(A + B @ fr.F)
    # eigenvalues of a non-normal closed loop are conditioned like sqrt(eps) at worst
    assert ss.spectrum_error(ev, fr.eigenvalues) < 1e-4


@settings(max_examples=40, deadline=None)
@given(systems, st.integers(0, 1000))
def test_friend_places_requested_spectrum(
    sys: tuple[np.ndarray, np.ndarray, np.ndarray], seed: int
) -> None:
    A, B, K = sys
    V = ss.max_controlled_invariant(A, B, K)
    probe = ss.friend(A, B, V)
    rng = np.random.default_rng(seed)
    # requested eigenvalues at the model's own time scale (its spectral radius)
    scale = max(float(np.max(np.abs(np.linalg.eigvals(A)))), 1e-3 * np.linalg.norm(A, 2))
    r, e = probe.R.shape[1], probe.external_assigned.size
    # well-spread requested spectra (close real values would force huge, ill-conditioned gains)
    internal = ss.butterworth(r, scale * rng.uniform(0.5, 2.0))
    external = ss.butterworth(e, scale * rng.uniform(0.5, 2.0))
    fr = ss.friend(A, B, V, internal=internal, external=external)
    # rounding in (A + BF)V grows with the gain: relative to ‖A‖ it is eps·‖B‖‖F‖/‖A‖
    amplification = 1.0 + np.linalg.norm(B, 2) * fr.gain_norm / np.linalg.norm(A, 2)
    assert fr.invariance_residual < 1e-9 * amplification
    # the friend reports the miss of the closed loop it returns (not of its blocks)
    ev = np.linalg.eigvals(A + B @ fr.F)
    want = np.concatenate([internal, external, fr.internal_fixed, fr.external_fixed])
    miss = ss.spectrum_error(ev, want)
    assert abs(miss - fr.spectrum_error) <= 1e-12 + 1e-6 * miss
    # eigenvalue assignment through few inputs is intrinsically ill-conditioned for long
    # lists (the single-input gain is unique); the miss must be reported, and small on small
    # systems whose gain stays within a million times the plant's scale (hypothesis found a
    # 6-state single-input chain at 1e5 N/m needing ‖B‖‖F‖/‖A‖ = 9e6: a 0.7 % miss there is
    # the conditioning of the problem, not a defect)
    if A.shape[0] <= 6 and amplification < 1e6:
        assert miss < 1e-3


@settings(max_examples=60, deadline=None)
@given(systems)
def test_input_selection_definition(sys: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    A, B, K = sys
    V = ss.max_controlled_invariant(A, B, K)
    U = ss.input_selection(B, V)
    if B.shape[1] == 0:
        assert U.shape == (0, 0)
        return
    BU = B @ U
    assert ss.contains(V, BU) if U.shape[1] else True
    inter = ss.intersection(ss.orth(B), V)
    assert (ss.orth(BU).shape[1] if U.shape[1] else 0) == inter.shape[1]
    if U.shape[1]:
        assert np.linalg.matrix_rank(BU) == U.shape[1]


# ------------------------------------------------------------------------------------------
# building blocks


def test_zero_subspace_is_n_by_0() -> None:
    assert ss.orth(np.zeros((4, 2))).shape == (4, 0)
    assert ss.kernel(np.eye(3)).shape == (3, 0)
    assert ss.intersection(np.eye(3)[:, :1], np.eye(3)[:, 1:]).shape == (3, 0)
    assert ss.complement(np.eye(3)).shape == (3, 0)
    assert ss.complement(np.zeros((3, 0))).shape == (3, 3)


def test_sum_intersection_dimension_formula() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(2, 9))
        V = rng.standard_normal((n, int(rng.integers(0, n + 1))))
        W = rng.standard_normal((n, int(rng.integers(0, n + 1))))
        dv = ss.orth(V).shape[1] if V.shape[1] else 0
        dw = ss.orth(W).shape[1] if W.shape[1] else 0
        dsum = ss.subspace_sum(V, W).shape[1]
        dint = ss.intersection(V, W).shape[1]
        assert dsum + dint == dv + dw


def test_image_and_inverse_image_adjoint() -> None:
    rng = np.random.default_rng(1)
    A = rng.standard_normal((5, 3)) @ rng.standard_normal((3, 6))  # rank 3
    W = rng.standard_normal((5, 2))
    X = ss.inverse_image(A, W)
    Wo = ss.orth(W)
    AX = A @ X
    assert np.linalg.norm(AX - Wo @ (Wo.T @ AX), 2) < 1e-12 * np.linalg.norm(A, 2)
    # A⁻¹W ⊇ ker A and dim = dim ker A + dim (W ∩ im A)
    assert X.shape[1] == ss.kernel(A).shape[1] + ss.intersection(W, ss.orth(A)).shape[1]
    assert ss.subspace_distance(ss.image(A, np.eye(6)), ss.orth(A)) < 1e-12


def test_subspace_distance_ignores_basis() -> None:
    rng = np.random.default_rng(2)
    V = rng.standard_normal((6, 3))
    T = rng.standard_normal((3, 3))
    assert ss.subspace_distance(V, V @ T) < 1e-12
    assert abs(ss.subspace_distance(np.eye(3)[:, :1], np.eye(3)[:, 1:2]) - 1.0) < 1e-12


def test_least_squares_friend_is_the_smallest_and_carries_the_input_selection() -> None:
    """F₀ (assign=False) vanishes where nothing must be done (V = X, V A-invariant), keeps V
    invariant otherwise, and has no component on inputs that act inside V; its U is
    input_selection(B, V)."""
    rng = np.random.default_rng(13)
    n, m = 8, 3
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    assert np.array_equal(ss.friend(A, B, np.eye(n), assign=False).F, np.zeros((m, n)))
    inv = ss.reachable_subspace(A, B[:, :1])  # A-invariant
    assert np.linalg.norm(ss.friend(A, B, inv, assign=False).F) < 1e-9 * np.linalg.norm(A)
    V = ss.max_controlled_invariant(A, B, ss.kernel(rng.standard_normal((2, n))))
    fr = ss.friend(A, B, V, assign=False)
    assert fr.invariance_residual < 1e-10
    assert ss.subspace_distance(fr.U, ss.input_selection(B, V)) < 1e-9
    if fr.U.shape[1]:
        assert np.linalg.norm(fr.F.T @ fr.U) < 1e-9 * (1 + np.linalg.norm(fr.F))


def test_canonical_basis_depends_on_the_subspace_only() -> None:
    rng = np.random.default_rng(11)
    for n, k in ((6, 3), (10, 1), (9, 8)):
        V = rng.standard_normal((n, k))
        C = ss.canonical_basis(V)
        Theta, _ = np.linalg.qr(rng.standard_normal((k, k)))
        C2 = ss.canonical_basis(2.5 * V @ Theta)  # another (non-orthonormal) basis
        assert np.allclose(C.T @ C, np.eye(k), atol=1e-12)
        assert ss.subspace_distance(C, V) < 1e-12
        assert np.allclose(C, C2, atol=1e-10)
    assert np.array_equal(ss.canonical_basis(rng.standard_normal((4, 4))), np.eye(4))
    assert ss.canonical_basis(np.zeros((5, 0))).shape == (5, 0)


def test_orthonormal_basis_passes_through_and_others_are_rebuilt() -> None:
    rng = np.random.default_rng(12)
    Q, _ = np.linalg.qr(rng.standard_normal((7, 3)))
    assert np.array_equal(ss.projector(Q), Q @ Q.T)
    # a spanning set: its columns' lengths (units) do not change the span, dependence does
    M = Q @ np.diag([1.0, 1e-3, 1e-12])
    assert np.isclose(np.trace(ss.projector(M)), 3.0)
    D = Q @ np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1e-12]])  # q1, q2, q1 + ~0
    P = ss.projector(D)
    assert np.isclose(np.trace(P), 2.0) and np.allclose(P @ P, P, atol=1e-12)


def _well_conditioned_request(
    n: int, m: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, poles) for which a gain with *orthogonal* closed-loop eigenvectors exists:
    ``A = X Λ Xᵀ − B F₀`` with X orthogonal and Λ a normal real block of the poles, so
    ``A + B F₀ = X Λ Xᵀ`` places them with κ = 1 and an accurate assignment is possible."""
    rng = np.random.default_rng(seed)
    X = np.linalg.qr(rng.standard_normal((n, n)))[0]
    mag, ang = rng.uniform(1.0, 10.0, n // 2), rng.uniform(0.1, 1.4, n // 2)
    upper = mag * np.exp(1j * (np.pi - ang))
    p = np.concatenate([upper, upper.conj(), -rng.uniform(1.0, 10.0, n % 2)])
    B = rng.standard_normal((n, m))
    A = X @ _real_block(p) @ X.T - B @ (3.0 * rng.standard_normal((m, n)))
    return A, B, p


@pytest.mark.parametrize(("n", "m"), [(5, 1), (9, 2), (20, 1), (20, 5), (60, 3), (60, 15)])
def test_place_meets_a_well_conditioned_request_to_round_off(n: int, m: int) -> None:
    for seed in range(3):
        A, B, p = _well_conditioned_request(n, m, seed)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no shortfall to report
            G = ss.place(A, B, p)
        assert ss.spectrum_error(np.linalg.eigvals(A + B @ G), p, floor=1e-12) < 1e-9


def test_place_reports_its_shortfall_truthfully() -> None:
    """A cluster of 8 eigenvalues 1e-7 apart through one input (a gain that is unique and a
    closed loop near a Jordan block): no method meets 1e-6, and the warning states the miss
    of the returned gain."""
    rng = np.random.default_rng(1)
    A, b = rng.standard_normal((8, 8)), rng.standard_normal((8, 1))
    p = -1.0 - 1e-7 * np.arange(8)
    with pytest.warns(GeograspWarning, match="misses the requested eigenvalues") as rec:
        G = ss.place(A, b, p)
    message = str(rec[0].message)
    stated = float(message.split(" by ")[1].split(" ")[0])
    kappa = float(message.split("condition ")[1].split(",")[0])
    s = max(np.linalg.norm(A, 2), 1.0)  # place measures the miss on A / s
    true = ss.spectrum_error(np.linalg.eigvals(A + b @ G) / s, p / s, floor=1e-12)
    assert true > 1e-6
    # the same to within what the closed loop's conditioning lets any eigensolver determine
    assert abs(stated - true) <= 10 * np.finfo(float).eps * kappa


def test_place_repeated_beyond_rank_b() -> None:
    """A triple eigenvalue through two inputs needs a Jordan block (Schur method): placed to
    the sqrt(eps)-like accuracy such a block allows, any shortfall reported."""
    rng = np.random.default_rng(0)
    A, B = rng.standard_normal((6, 6)), rng.standard_normal((6, 2))
    p = np.array([-1.0, -1.0, -1.0, -2.0, -2.0, -3.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeograspWarning)
        G = ss.place(A, B, p)
    assert ss.spectrum_error(np.linalg.eigvals(A + B @ G), p) < 1e-3


def test_place_refuses_what_it_cannot_assign() -> None:
    A = np.diag([-1.0, -2.0, 3.0])
    with pytest.raises(SolverError, match=r"not controllable.*eigenvalue\(s\) 3 cannot"):
        ss.place(A, np.array([[1.0], [1.0], [0.0]]), [-1.0, -2.0, -3.0])
    # a long request far from the open loop through few inputs: no gain comes within 10 %
    rng = np.random.default_rng(32)
    A, B = rng.standard_normal((30, 30)) / np.sqrt(30), rng.standard_normal((30, 2))
    k = np.arange(15)
    p = np.concatenate([-(1 + k / 30) + 1j * (1 + k / 30), -(1 + k / 30) - 1j * (1 + k / 30)])
    with pytest.raises(SolverError, match="eigenvectors have condition"):
        ss.place(A, B, p)


def test_bad_input_messages() -> None:
    with pytest.raises(InputError, match=r"A.shape: got \(2, 3\), expected a square matrix"):
        ss.max_controlled_invariant(np.zeros((2, 3)), np.zeros((2, 1)), np.eye(2))
    with pytest.raises(InputError, match="finite entries"):
        ss.orth(np.array([[np.nan, 1.0]]))
    with pytest.raises(InputError, match="controlled invariant"):
        # span{e1} is not invariant under a swap, and there is no input to correct it
        ss.friend(np.array([[0, 1.0], [1, 0]]), np.zeros((2, 0)), np.array([[1.0], [0.0]]))
    with pytest.raises(InputError, match="poles"):
        ss.place(np.eye(2), np.eye(2)[:, :1], [-1.0])


# ------------------------------------------------------------------------------------------
# hand-derived cases


def two_finger(
    k: float, c: float, m: float, mo: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finger 1 → object ← finger 2 on a line, springs k [N/m] and dampers c [N·s/m].

    State [q1, q2, u, q̇1, q̇2, u̇]; t1 = k(q1 − u) + c(q̇1 − u̇), t2 = k(u − q2) + c(u̇ − q̇2);
    object force t1 − t2; output E: the object position u.
    """
    J = np.array([[1.0, 0.0], [0.0, -1.0]])
    G = np.array([[1.0, -1.0]])
    S = np.hstack([J, -G.T])
    Minv = np.diag([1 / m, 1 / m, 1 / mo])
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ S.T @ (k * S), -Minv @ S.T @ (c * S)]])
    B = np.vstack([np.zeros((3, 2)), Minv[:, :2]])
    E = np.array([[0, 0, 1.0, 0, 0, 0]])
    return A, B, E


@pytest.mark.parametrize(
    "k,c,m,mo", [(1.0, 1.0, 1.0, 1.0), (1e5, 50.0, 0.05, 0.2), (3.0, 0.5, 2.0, 1.0)]
)
def test_two_finger_squeeze(k: float, c: float, m: float, mo: float) -> None:
    A, B, E = two_finger(k, c, m, mo)
    V = ss.max_controlled_invariant(A, B, ss.kernel(E))
    # V* = {u = 0, u̇ = 0, k (q1 + q2) + c (q̇1 + q̇2) = 0}
    expected = ss.kernel(np.array([[0, 0, 1.0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0], [k, k, 0, c, c, 0]]))
    assert V.shape[1] == 3
    assert ss.subspace_distance(V, expected) < 1e-8
    R = ss.controllability_subspace(A, B, V)
    squeeze = np.array([[1.0, -1, 0, 0, 0, 0], [0, 0, 0, 1, -1, 0]]).T
    assert R.shape[1] == 2 and ss.subspace_distance(R, ss.orth(squeeze)) < 1e-8
    z = ss.invariant_zeros(A, B, E)
    assert z.shape == (1,)
    assert abs(z[0] - (-k / c)) < 1e-6 * k / c
    assert ss.is_internally_stabilizable(A, B, V)


def test_chain_of_integrators() -> None:
    n = 4
    A = np.diag(np.ones(n - 1), 1)
    B = np.eye(n)[:, -1:]
    C = np.eye(n)[:1]
    assert ss.reachable_subspace(A, B).shape[1] == n
    assert ss.max_controlled_invariant(A, B, ss.kernel(C)).shape[1] == 0
    assert ss.invariant_zeros(A, B, C).size == 0
    # V* in ker of the first n-1 states: only 0; in ker x1 with B = all: ker x1 itself
    assert ss.max_controlled_invariant(A, np.eye(n), ss.kernel(C)).shape[1] == n - 1
    fr = ss.friend(A, B, np.zeros((n, 0)), external=[-1, -2, -3, -4])
    assert ss.spectrum_error(np.linalg.eigvals(A + B @ fr.F), [-1, -2, -3, -4]) < 1e-8
    # a double zero at 0 is not stable, whatever its rounding
    assert not ss.is_stable(np.array([-2e-31, 0.0]), scale=1.0)


def test_unstable_invariant_zero() -> None:
    # G(s) = (s - 1) / ((s + 2)(s + 3)) in controllable canonical form
    A = np.array([[0.0, 1.0], [-6.0, -5.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[-1.0, 1.0]])
    z = ss.invariant_zeros(A, B, C)
    assert z.shape == (1,) and abs(z[0] - 1.0) < 1e-9
    V = ss.max_controlled_invariant(A, B, ss.kernel(C))
    assert V.shape[1] == 1
    assert not ss.is_internally_stabilizable(A, B, V)
    assert ss.max_stabilizable_controlled_invariant(A, B, ss.kernel(C)).shape[1] == 0
    dd = ss.disturbance_decoupling(A, B, V, C)
    assert dd.solvable and not dd.solvable_with_stability


def test_empty_and_full_subspaces() -> None:
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    B = rng.standard_normal((5, 2))
    assert ss.max_controlled_invariant(A, B, np.zeros((5, 0))).shape == (5, 0)
    assert ss.max_controlled_invariant(A, B, np.eye(5)).shape == (5, 5)
    assert ss.min_conditioned_invariant(A, np.eye(5), np.zeros((5, 0))).shape == (5, 0)
    assert ss.min_conditioned_invariant(A, np.zeros((5, 0)), B).shape == (5, 2)
    assert ss.max_invariant(A, np.eye(5)).shape == (5, 5)
    fr = ss.friend(A, B, np.eye(5))
    assert fr.external_assigned.size == 0 and fr.invariance_residual == 0.0


def test_scaled_mechanical_same_structure() -> None:
    """The SI-scaled two-finger system gives the dimensions and zero of the normalized one."""
    for scale in (1.0, 1e2, 1e4, 1e6):
        A, B, E = two_finger(scale, 0.05 * scale, 0.05, 0.05)
        V = ss.max_controlled_invariant(A, B, ss.kernel(E))
        R = ss.controllability_subspace(A, B, V)
        z = ss.invariant_zeros(A, B, E)
        assert (V.shape[1], R.shape[1], z.size) == (3, 2, 1)
        assert abs(z[0] + 20.0) < 1e-6 * 20


@settings(max_examples=30, deadline=None)
@given(systems)
def test_fixed_eigenvalues_do_not_depend_on_the_friend(
    sys: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    """The unassigned friend F0 reports the same fixed eigenvalues and R_V as a placing one."""
    A, B, K = sys
    V = ss.max_controlled_invariant(A, B, K)
    placed = ss.friend(A, B, V)
    bare = ss.friend(A, B, V, assign=False)
    assert bare.spectrum_error == 0.0 and bare.invariance_residual < 1e-8
    assert ss.subspace_distance(placed.R, bare.R) < 1e-9 if placed.R.shape[1] else True
    scale = max(float(np.linalg.norm(A, 2)), 1e-300)
    assert ss.spectrum_error(bare.internal_fixed / scale, placed.internal_fixed / scale) < 1e-6
    assert ss.spectrum_error(bare.external_fixed / scale, placed.external_fixed / scale) < 1e-6


@pytest.mark.parametrize("seed", range(6))
def test_riccati_solvers_agree_with_scipy(seed: int) -> None:
    """The doubling algorithm and the ordered-Schur method give scipy's stabilizing solution,
    and report the closed loop's spectrum (certified stable by the Lyapunov inequality of the
    solution, its eigenvalues computed on demand)."""
    import scipy.linalg as sla

    rng = np.random.default_rng(100 + seed)
    n, m = int(rng.integers(3, 30)), int(rng.integers(1, 6))
    A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-1, 2)
    B = rng.standard_normal((n, m))
    Q = np.eye(n)
    R = np.eye(m) * 10.0 ** rng.uniform(-2, 1)
    P = sla.solve_continuous_are(A, B, Q, R)
    G = B @ np.linalg.solve(R, B.T)
    omega = float(np.sqrt(np.mean(np.abs(np.linalg.eigvals(A)) ** 2)))
    for got in (_care_sda(A, G, Q, omega), _care(A, B, Q, R)):
        assert got is not None
        X, closed = got
        ev = closed.eigenvalues()
        np.testing.assert_allclose(X, P, rtol=1e-7, atol=1e-9 * np.linalg.norm(P))
        # eigenvalues of A − G X move with rounding in proportion to ‖G X‖
        tol = 1e-8 * max(1.0, float(np.linalg.norm(G @ X, 2)))
        assert ss.spectrum_error(ev, np.linalg.eigvals(A - G @ X)) < tol
        assert np.all(ev.real < 0)


def test_lqr_default_margin_backs_off_to_what_the_pair_can_meet() -> None:
    """An uncontrollable slow mode at −0.02 next to a fast controllable one (ω ≈ 7.07): no
    margin at or above 0.02 can be met (hand-derived: the mode is fixed), so the default takes
    half of it, 0.01 (the old fixed list fell to 0.001 ω = 0.007; before that it raised), and an
    explicit margin beyond it raises naming the eigenvalue and the bound."""
    A = np.diag([-0.02, -10.0])
    B = np.array([[0.0], [1.0]])
    reg = ss.lqr(A, B)
    assert reg.margin == pytest.approx(0.01)
    ev = np.linalg.eigvals(A + B @ reg.G)
    assert np.all(ev.real < -reg.margin) and np.min(np.abs(ev + 0.02)) < 1e-12
    with pytest.raises(
        SolverError, match=r"margin 0\.5 is out of reach: the eigenvalue\(s\) -0\.02 cannot be"
    ):
        ss.lqr(A, B, margin=0.5)
    with pytest.raises(SolverError, match=r"not stabilizable.*eigenvalue\(s\) 0\.3 cannot"):
        ss.lqr(np.diag([0.3, -10.0]), B)


def test_lqr_meets_a_margin_below_its_list_when_the_list_fails() -> None:
    """Three fast oscillators (10³–5·10³ s⁻¹) and a slow mode at −0.1 that the input reaches
    through 1e-8, in rotated coordinates: the Riccati equation for margin 20 has no accurate
    stabilizing solution (the slow mode must be dragged past −20 through that input), so the
    list [20] failed and the pair was called not stabilizable. A stabilizing design with a
    smaller margin exists (hand-derived: below 0.1 the slow mode needs no feedback); the search
    goes on below the list and meets one within the gain budget, every eigenvalue left of it.
    With 5e-9 none of the margins tried down to the stability threshold 2e-8 ‖A‖ = 0.5 is met,
    and the error says which were tried. Margins must be finite and non-negative."""
    w = np.array([1e3, 2e3, 5e3])
    n = 2 * w.size + 1
    A0 = np.zeros((n, n))
    for i, wi in enumerate(w):
        A0[2 * i, 2 * i + 1] = 1.0
        A0[2 * i + 1, 2 * i] = -(wi**2)
        A0[2 * i + 1, 2 * i + 1] = -0.02 * wi
    A0[-1, -1] = -0.1
    Q = np.linalg.qr(np.random.default_rng(0).normal(size=(n, n)))[0]
    for eps in (1e-8, 5e-9):
        B0 = np.zeros((n, 1))
        B0[1::2, 0] = 1.0
        B0[-1, 0] = eps
        A, B = Q @ A0 @ Q.T, Q @ B0
        if eps == 1e-8:
            reg = ss.lqr(A, B, margin=[20.0], omega=2000.0, balance=False)
            assert 0.5 < reg.margin < 20.0
            ev = np.linalg.eigvals(A + B @ reg.G)
            assert np.all(ev.real < -reg.margin)
        else:
            with pytest.raises(SolverError, match=r"a decade apart down to 0\.5"):
                ss.lqr(A, B, margin=[20.0], omega=2000.0, balance=False)
    for bad in (np.inf, np.nan, -1.0):
        with pytest.raises(InputError, match="finite margins"):
            ss.lqr(A0, B0, margin=[bad])
    # a failed margin at or below the threshold: no search, no claim about smaller margins
    with pytest.raises(SolverError) as e:
        ss.lqr(np.diag([1.0, -2.0]), np.array([[0.0], [1.0]]), margin=[1e-9])
    assert "down to" not in str(e.value)


def test_time_scale_of_rounding_and_of_badly_scaled_eigenvalues() -> None:
    """A double integrator's computed eigenvalues are rounding (no time scale: ‖M‖ is taken),
    as are a rotated triple chain's (6e-7 at norm 1); an oscillator of 1e6 s⁻¹ written with
    ‖M‖ = 1e12 keeps its frequency (1e6, hand-derived), though it is below 1e-6 ‖M‖ too."""
    assert ss.time_scale(np.array([[-7e-18, 1.34], [1e-18, 5e-18]])) == pytest.approx(1.34)
    Q = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    assert ss.time_scale(Q @ np.diag([1.0, 1.0], 1) @ Q.T) == pytest.approx(1.0)
    w = 1e6
    assert ss.time_scale(np.array([[0.0, 1.0], [-(w**2), -1e4]])) == pytest.approx(w, rel=1e-9)


def test_lqr_margin_follows_the_time_unit() -> None:
    """The same chain with time in milliseconds (A, B ×1e-3) gets the margin ×1e-3, also when
    a fixed slow mode bounds it (the issue's case: a mode near −1/β blocked every listed
    margin in millimetre units)."""
    k, mass, nq = 1e5, 0.05, 4
    L = 2 * np.eye(nq) - np.eye(nq, k=1) - np.eye(nq, k=-1)
    A = np.block([[np.zeros((nq, nq)), np.eye(nq)], [-k / mass * L, -1e-4 * k / mass * L]])
    B = np.vstack([np.zeros((nq, 1)), np.eye(nq)[:, [0]] / mass])
    # a fixed mode at -1 (uncontrollable: its own state, no input)
    A = np.block([[A, np.zeros((2 * nq, 1))], [np.zeros((1, 2 * nq)), -np.ones((1, 1))]])
    B = np.vstack([B, np.zeros((1, 1))])
    reg = ss.lqr(A, B)
    assert reg.margin <= 0.5 + 1e-12
    assert np.all(np.linalg.eigvals(A + B @ reg.G).real < -reg.margin)
    fast = ss.lqr(A / 1e3, B / 1e3)
    assert fast.margin == pytest.approx(reg.margin / 1e3, rel=1e-6)


def test_lqr_margin_gain_and_reported_spectrum() -> None:
    """A stiff, badly scaled mechanical chain (k = 1e5 N/m, m = 0.05 kg): every closed-loop
    eigenvalue lies left of −margin, the reported spectrum is eig(A + B G), and the gain is the
    Riccati gain of the balanced problem (scipy, independently)."""
    import scipy.linalg as sla

    k, mass, nq = 1e5, 0.05, 4
    L = 2 * np.eye(nq) - np.eye(nq, k=1) - np.eye(nq, k=-1)
    A = np.block([[np.zeros((nq, nq)), np.eye(nq)], [-k / mass * L, -0.01 * k / mass * L]])
    B = np.vstack([np.zeros((nq, 2)), np.eye(nq)[:, [0, nq - 1]] / mass])
    margin = 5.0
    reg = ss.lqr(A, B, margin=margin)
    ev = np.linalg.eigvals(A + B @ reg.G)
    assert np.all(ev.real < -margin * (1 - 1e-9))
    assert ss.spectrum_error(reg.eigenvalues, ev) < 1e-8
    # independent: the same weights through scipy in the balanced coordinates
    d = _balance(A)
    ab = A / d[:, None] * d[None, :] + margin * np.eye(2 * nq)
    bn = B / d[:, None]
    rho = (np.linalg.norm(bn, 2) / ss.time_scale(A)) ** 2
    P = sla.solve_continuous_are(ab, bn, np.eye(2 * nq), rho * np.eye(2))
    np.testing.assert_allclose(reg.G, -(bn.T @ P) / rho / d[None, :], rtol=1e-6)
    # the default margin is the largest of LQR_MARGINS·ω whose balanced gain is in budget
    om = ss.time_scale(A)
    abn = np.linalg.norm(A / d[:, None] * d[None, :], 2) / np.linalg.norm(bn, 2)

    def balanced_gain(r: ss.Regulator) -> float:
        return float(np.linalg.norm(r.G * d[None, :], 2))

    dflt = ss.lqr(A, B)
    k = [pytest.approx(f * om) for f in ss.LQR_MARGINS].index(dflt.margin)
    assert balanced_gain(dflt) <= ss.LQR_GAIN_BUDGET * abn
    for f in ss.LQR_MARGINS[:k]:  # every larger margin costs more than the budget
        assert balanced_gain(ss.lqr(A, B, margin=f * om)) > ss.LQR_GAIN_BUDGET * abn
    assert np.all(np.linalg.eigvals(A + B @ dflt.G).real < -dflt.margin * (1 - 1e-9))


def test_spectral_norm_equals_the_largest_singular_value_on_any_scale() -> None:
    """``_norm2`` (from the Gram matrix's largest eigenvalue, scaled) equals the SVD's largest
    singular value to a few ulps on random matrices of every shape and of scales 1e-150..1e150,
    also with columns 1e-9 of the others; empty and zero matrices have norm 0."""
    from geograsp.subspace.rank import _norm2

    rng = np.random.default_rng(7)
    for _ in range(500):
        m, n = (int(k) for k in rng.integers(1, 40, 2))
        A = rng.standard_normal((m, n)) * 10.0 ** rng.uniform(-150, 150)
        if rng.random() < 0.3:
            A[:, : max(1, n // 2)] *= 1e-9
        ref = float(np.linalg.svd(A, compute_uv=False)[0])
        assert abs(_norm2(A) - ref) <= 1e-13 * ref
    assert _norm2(np.zeros((3, 2))) == 0.0 and _norm2(np.zeros((0, 3))) == 0.0


def test_svd_falls_back_when_the_divide_and_conquer_driver_returns_nan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """OpenBLAS's ``gesdd`` returned NaN singular vectors, with success, on a finite block of
    norm 1 inside the V* iteration (fuzz seed 2014): ``geograsp._arrays.svd`` then answers with
    ``gesvd``. Checked by making numpy's SVD return NaN vectors (and fail to converge); NaN
    input is left to fail as before."""
    from geograsp._arrays import svd

    rng = np.random.default_rng(3)
    A = rng.standard_normal((9, 6))
    ref = np.linalg.svd(A, compute_uv=False)
    real = np.linalg.svd

    def nan_vectors(a, full_matrices=True, compute_uv=True):  # type: ignore[no-untyped-def]
        out = real(a, full_matrices=full_matrices, compute_uv=compute_uv)
        return (out[0] * np.nan, out[1], out[2]) if compute_uv else out

    def diverges(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise np.linalg.LinAlgError("SVD did not converge")

    for fake in (nan_vectors, diverges):
        monkeypatch.setattr(np.linalg, "svd", fake)
        U, s, Vt = svd(A, full_matrices=False)
        np.testing.assert_allclose(s, ref, rtol=1e-12)
        np.testing.assert_allclose(U @ np.diag(s) @ Vt, A, atol=1e-12)
    monkeypatch.setattr(np.linalg, "svd", diverges)
    with pytest.raises(np.linalg.LinAlgError):
        svd(np.full((3, 3), np.nan))


def test_the_pbh_split_of_a_reachable_subspace_is_right_or_withheld() -> None:
    """The PBH split behind R_V (:func:`geograsp.subspace.invariants._rv_spectral`) on pairs
    built with a known reachable subspace ``T[:, :nc]``: unreachable modes 1e-6 to 1e-3 from a
    reachable one, Jordan couplings, a mildly non-orthogonal basis, one input. It returns that
    subspace (projector distance ≤ 1e-5) or None (the staircase's answer is kept), never
    another one: without the eigenvalue-uncertainty guard 12 in 3000 such pairs counted a mode
    no input reaches (true PBH distance 1e-16) as reached, its computed eigenvalue being
    1.4e-9 off (an independent review's construction; seeded)."""
    from geograsp.subspace.invariants import _rv_spectral

    right = 0
    for seed in range(600):
        rng = np.random.default_rng(seed)
        nc, nu = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        n = nc + nu
        lc = rng.uniform(-1, 1, nc) * 10 ** rng.uniform(-3, 0, nc)
        lu = lc[rng.integers(nc)] + 10 ** rng.uniform(-5.9, -3) * rng.choice([-1, 1]) + np.zeros(nu)
        if nu > 1 and rng.random() < 0.5:
            lu = lu + np.cumsum(rng.uniform(2e-6, 1e-4, nu))
        M = np.zeros((n, n))
        M[:nc, :nc] = np.diag(lc) + np.triu(rng.standard_normal((nc, nc)), 1) * 0.3
        M[nc:, nc:] = np.diag(lu) + np.diag(np.ones(nu - 1), 1) * rng.uniform(0, 1)
        M[:nc, nc:] = rng.standard_normal((nc, nu)) * 10 ** rng.uniform(-2, 0)
        b = np.vstack([rng.uniform(0.5, 1, (nc, 1)), np.zeros((nu, 1))])
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        T = Q * 10 ** rng.uniform(-0.5, 0.5, n)[None, :]
        A = T @ M @ np.linalg.inv(T)
        A /= np.linalg.norm(A, 2)
        B = np.linalg.qr(T @ b)[0]
        R, _ = _rv_spectral(A, B, np.eye(n), ss.RTOL)
        if R is None:
            continue
        assert R.shape[1] == nc, seed
        Rt = np.linalg.qr(T[:, :nc])[0]
        assert np.linalg.norm(R @ R.T - Rt @ Rt.T, 2) <= 1e-5, seed
        right += 1
    assert right >= 100  # it does decide a good share (881 of 3000 over the same family)


def test_whole_space_bases_skip_the_rank_decision_with_the_same_answers() -> None:
    """A nonsingular diagonal basis is the whole space without an SVD (the V* test of a grasp
    with no coordinated rigid-body motion): V* in it is the identity, as the iteration gives
    for the same space written as a rotated basis; a diagonal with a zero entry, or any
    off-diagonal entry, is not taken as whole. Eigenvalues handed to ``unmovable_unstable``
    give what it computes itself."""
    from geograsp.subspace.algebra import _is_whole

    rng = np.random.default_rng(3)
    n = 6
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, 2))
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    whole = ss.max_controlled_invariant(A, B, np.diag(rng.uniform(0.1, 10.0, n)))
    np.testing.assert_array_equal(whole, np.eye(n))
    assert ss.subspace_distance(ss.max_controlled_invariant(A, B, Q), np.eye(n)) < 1e-12
    assert _is_whole(np.eye(n)) and not _is_whole(np.diag([1.0, 0.0, 1.0]))
    assert not _is_whole(np.eye(n) + np.eye(n, k=1)) and not _is_whole(np.eye(n)[:, :3])
    A2 = np.diag([0.0, 0.5, -1.0, -2.0])
    B2 = np.array([[0.0], [0.0], [1.0], [1.0]])
    own = ss.unmovable_unstable(A2, B2)
    given = ss.unmovable_unstable(A2, B2, eigenvalues=np.linalg.eigvals(A2))
    np.testing.assert_array_equal(np.sort_complex(own), np.sort_complex(given))
    assert own.size == 2  # 0 and 0.5: unstable with the margin and not reached


def test_riccati_acceptance_certifies_stability_and_rejects_the_anti_stabilizing_solution() -> None:
    """``AᵀX + XA − XGX + Q = 0`` for A = diag(1, −2), G = Q = I has, per axis, the roots
    ``x = a ± √(a² + 1)`` (hand-derived). The stabilizing one (X ≻ 0) is accepted by the
    Lyapunov certificate, with no eigenvalue computed, and its closed loop's eigenvalues are
    ``−√(a² + 1)``; the anti-stabilizing one solves the equation exactly too but gives an
    unstable loop, and is refused."""
    from geograsp.subspace.care import _riccati_accept

    a = np.array([1.0, -2.0])
    A, G, Q = np.diag(a), np.eye(2), np.eye(2)
    root = np.sqrt(a**2 + 1.0)
    got = _riccati_accept(A, G, Q, np.diag(a + root), 1.0)
    assert got is not None and got[1].known is None
    np.testing.assert_allclose(np.sort(got[1].eigenvalues().real), np.sort(-root), rtol=1e-14)
    assert _riccati_accept(A, G, Q, np.diag(a - root), 1.0) is None


def test_lqr_searches_below_a_list_met_only_over_the_budget() -> None:
    """A slow mode at −0.02 the input reaches only through 1e-7 beside a fast one at −1000
    (ω ≈ 707): every listed margin (0.1 … 0.001 ω) drags the slow mode left of −0.7, which
    needs gains above the budget (1e3 times the plant's own, ``‖G‖‖B‖/‖A‖``). The old rule took
    the last of them whatever its gain (kept as ``budget=False``: 1.7e4 here); the default now
    searches below the list and takes a margin within the budget, the largest to the
    bisection's resolution (the next step up, ×10^(1/8), is over it)."""
    A = np.diag([-0.02, -1e3])
    B = np.array([[1e-7], [1.0]])

    def gain(G: np.ndarray) -> float:  # D = I: a diagonal A is balanced as it is
        return float(np.linalg.norm(G, 2) * np.linalg.norm(B, 2) / np.linalg.norm(A, 2))

    omega = ss.time_scale(A)
    listed = [f * omega for f in ss.LQR_MARGINS]
    assert all(gain(ss.lqr(A, B, margin=m).G) > ss.LQR_GAIN_BUDGET for m in listed)
    old = ss.lqr(A, B, budget=False)
    assert old.margin == pytest.approx(min(listed)) and gain(old.G) > ss.LQR_GAIN_BUDGET
    reg = ss.lqr(A, B)
    assert reg.margin < min(listed) and gain(reg.G) <= ss.LQR_GAIN_BUDGET
    assert gain(ss.lqr(A, B, margin=reg.margin * 10 ** (1 / 8)).G) > ss.LQR_GAIN_BUDGET
    assert np.all(np.linalg.eigvals(A + B @ reg.G).real < -reg.margin)


def test_the_controlled_invariance_residual_measures_what_the_friend_checks() -> None:
    """A V with A V ⊆ V + im B has residual 0 (to rounding); tilting it out of every such
    subspace gives the distance by hand: for A = diag(1, 2, 3) (‖A‖ = 3), B = e₃ and
    V = span(e₁ + ε e₂) the part of Â V outside V + im B is ε/3 up to O(ε²) relative."""
    A = np.diag([1.0, 2.0, 3.0])
    B = np.array([[0.0], [0.0], [1.0]])
    assert ss.controlled_invariance_residual(A, B, np.eye(3)[:, :1]) < 1e-15
    eps = 1e-4
    v = np.array([[1.0], [eps], [0.0]]) / np.sqrt(1 + eps**2)
    res = ss.controlled_invariance_residual(A, B, v)
    assert res == pytest.approx(eps / 3, rel=1e-6)


def test_unmovable_modes_of_a_zero_matrix_are_those_no_input_reaches() -> None:
    """``A = 0`` with inputs on every state: nothing is unmovable (the inputs taken at the size
    of ``A``, zero, had made every eigenvalue read as unmovable); with one state unreached its
    zero eigenvalue is (listed with its multiplicity, 2)."""
    assert ss.unmovable_unstable(np.zeros((2, 2)), np.eye(2)).size == 0
    assert ss.unmovable_unstable(np.zeros((1, 1)), np.ones((1, 1))).size == 0
    got = ss.unmovable_unstable(np.zeros((2, 2)), np.array([[1.0], [0.0]]))
    assert got.size == 2 and np.all(got == 0)
