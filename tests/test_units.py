"""Unit invariance of the subspace core: a change of state, input or output units
(``x' = T x``, ``u' = C_u⁻¹ u``, ``y' = C_y y`` with diagonal factors spread over 10^±6) is a
similarity of the problem, so every dimension and every invariant zero must be the same.
The oracle is the unscaled problem itself; the properties are exact (dimensions)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from geograsp import subspace as ss
from tests.test_subspace import systems

SPREAD = 6.0  # decades either way


def _scaled(A, B, K, seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    n, m = B.shape
    t = 10.0 ** rng.uniform(-SPREAD, SPREAD, n)
    cu = 10.0 ** rng.uniform(-SPREAD, SPREAD, m)
    A2 = A * t[:, None] / t[None, :]  # T A T⁻¹
    B2 = B * t[:, None] * cu[None, :]  # T B C_u
    K2 = K * t[:, None]  # a spanning set of T im K (not orthonormal)
    return A2, B2, K2, t


def _dims(A, B, K):  # type: ignore[no-untyped-def]
    V = ss.max_controlled_invariant(A, B, K)
    R = ss.controllability_subspace(A, B, V)
    S = ss.min_conditioned_invariant(A, K, B) if B.shape[1] else np.zeros((A.shape[0], 0))
    W = ss.reachable_subspace(A, B) if B.shape[1] else np.zeros((A.shape[0], 0))
    return V.shape[1], R.shape[1], S.shape[1], W.shape[1]


@settings(max_examples=60, deadline=None, derandomize=True)
@given(systems, st.integers(0, 10_000))
def test_dimensions_do_not_depend_on_state_and_input_units(sys, seed: int) -> None:  # type: ignore[no-untyped-def]
    A, B, K = sys
    A2, B2, K2, _ = _scaled(A, B, K, seed)
    assert _dims(A2, B2, K2) == _dims(A, B, K)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(systems, st.integers(0, 10_000))
def test_invariant_zeros_do_not_depend_on_units(sys, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Zeros of (A, B, C) with output rows in units spread by 10^±6 as well: the same number
    and the same values (they are eigenvalues: time units are untouched)."""
    A, B, K = sys
    n = A.shape[0]
    C = ss.complement(K).T if K.shape[1] < n else np.zeros((0, n))  # ker C = im K
    rng = np.random.default_rng(seed + 1)
    A2, B2, _, t = _scaled(A, B, K, seed)
    cy = 10.0 ** rng.uniform(-SPREAD, SPREAD, C.shape[0])
    C2 = C * cy[:, None] / t[None, :]  # C_y C T⁻¹
    z1 = ss.invariant_zeros(A, B, C)
    z2 = ss.invariant_zeros(A2, B2, C2)
    assert z1.size == z2.size
    if z1.size:
        assert ss.spectrum_error(z2, z1) < 1e-5


def test_the_mixed_units_case_that_lost_v_star() -> None:
    """A 3-state system in units (1e-6, 1, 1e6) with K = span(e1, e3): V* kept dimension 2
    (it was computed as 0 when the mapped basis lost its short column to a rank decision)."""
    rng = np.random.default_rng(4)
    A = rng.standard_normal((3, 3))
    B = rng.standard_normal((3, 1))
    K = np.eye(3)[:, [0, 2]]
    t = np.array([1e-6, 1.0, 1e6])
    ref = ss.max_controlled_invariant(A, B, K).shape[1]
    assert ref == 2
    A2, B2 = A * t[:, None] / t[None, :], B * t[:, None]
    assert ss.max_controlled_invariant(A2, B2, K * t[:, None]).shape[1] == ref
    assert ss.max_controlled_invariant(A2, B2, K).shape[1] == ref  # the same coordinate plane


def test_an_input_in_other_units_keeps_its_direction() -> None:
    """An input column scaled by 1e-10 (a torque in MN·m) is still an input: R_V* and the
    zeros of the two-finger squeeze stay those of the unscaled one."""
    A, B, K = _two_mass()
    Bs = B * np.array([1.0, 1e-10])[None, :]
    V = ss.max_controlled_invariant(A, B, K)
    Vs = ss.max_controlled_invariant(A, Bs, K)
    assert Vs.shape[1] == V.shape[1]
    assert (
        ss.controllability_subspace(A, Bs, Vs).shape[1]
        == (ss.controllability_subspace(A, B, V).shape[1])
    )
    C = ss.complement(K).T
    assert ss.invariant_zeros(A, Bs, C).size == ss.invariant_zeros(A, B, C).size


def _two_mass() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two masses on springs, a force on each, output: the first position."""
    Kst = np.array([[2.0, -1.0], [-1.0, 2.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Kst, -0.2 * Kst]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    K = ss.kernel(np.array([[1.0, 0.0, 0.0, 0.0]]))
    return A, B, K
