"""The grasp-force program against independent answers: a closed form in every force unit, and
an independent bisection (cvxpy) on random grasps that cannot be held inside their cones."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from corpus import pinch_model

from geograsp.model.cones import Cones
from geograsp.model.geometry import Contact, frame_from_normal, row_directions, skew
from geograsp.model.preload import grasp_forces


def test_pinch_margin_and_preload_are_the_same_in_any_force_unit() -> None:
    """The program is homogeneous in the forces: the pinch's best smallest relative margin is
    ``1 − W / (2 μ f̄)`` whatever the force unit, and the preload scales with it. A pull
    towards small forces that grew with the unit had halved the margin at 1e5 N and refused
    force closure at 1e7 N."""
    W, mu, cap = 2.0, 0.5, 8.0
    gm = pinch_model(W, mu, cap)
    ref = grasp_forces(gm.G, gm.w_ext, gm.contacts, gm.scene.squeeze, gm.planar, cap)
    for a in (1e-3, 1e3, 1e5, 1e7):
        f = grasp_forces(gm.G, a * gm.w_ext, gm.contacts, a * gm.scene.squeeze, gm.planar, a * cap)
        assert f.force_closure
        assert f.margin_relative_min == pytest.approx(1 - W / (2 * mu * cap), abs=1e-6)
        scale = np.abs(ref.preload).max()
        np.testing.assert_allclose(f.preload / a, ref.preload, atol=1e-6 * scale)


def _contact(p: np.ndarray, n: np.ndarray, model: str, mu: float) -> Contact:
    R = frame_from_normal(n / np.linalg.norm(n), False)
    D = row_directions(R, model, False)
    K = 1000.0 * np.eye(D.shape[0])
    return Contact("l", 1, model, D.shape[0], p, R, np.zeros(3), D, K, 0.0 * K, mu, True, None,
                   0.005)  # fmt: skip


def _grasp_matrix(contacts: list[Contact]) -> np.ndarray:
    cols = []
    for c in contacts:
        Ad = np.eye(6)
        Ad[:3, 3:] = -skew(c.point)
        cols.append(c.directions @ Ad)
    return np.vstack(cols).T


def _bisection(cs: list[Contact], G: np.ndarray, w: np.ndarray, f_min: float, f_max: float) -> Any:
    """The best smallest relative margin by bisection on ρ over SOC feasibility problems
    (cvxpy): an independent statement of the same program, or None if even ρ = −20 is not
    reachable."""
    import cvxpy as cp

    t = cp.Variable(G.shape[1])
    rho = cp.Parameter()
    cons: list[Any] = [G @ t + w == 0]
    k = 0
    for c in cs:
        ro = c.roles
        fn = t[k + ro.normal]
        cons += [fn >= f_min, fn <= f_max]
        parts = [t[k + j] for j in ro.tangents]
        if ro.torsion is not None:
            parts.append(c.friction / c.torsional_friction * t[k + ro.torsion])
        cons.append(cp.norm(cp.hstack(parts)) <= (1 - rho) * c.friction * fn)
        k += c.rows
    prob = cp.Problem(cp.Minimize(0), cons)

    def feasible(r: float) -> bool:
        rho.value = r
        try:
            prob.solve(solver="CLARABEL")
        except cp.SolverError:  # Clarabel gave up on a nearly infeasible level: not reached
            return False
        return prob.status == "optimal"

    lo, hi = -20.0, 1.0
    if not feasible(lo):
        return None
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_the_least_relative_violation_is_the_least() -> None:
    """Random grasps of 2–4 hard or soft fingers with low friction, most of which cannot hold
    their wrench inside the cones: the reported smallest relative margin (the least relative
    violation when negative) is no worse than an independent bisection's (and equal to 1e-4
    where the bisection's solver does not give up early), with squeeze 0 (where
    a contact best left unloaded had made it rounding noise, −4.6e8) and 0.5. It had kept the
    first Dinkelbach step's point, the best absolute margin over μ: 35–48 of 80 such grasps
    came out below the optimum (−13.6 against −0.62)."""
    rng = np.random.default_rng(7)
    compared = close = 0
    for trial in range(40):
        cs = []
        for _ in range(int(rng.integers(2, 5))):
            p = rng.standard_normal(3)
            p = 0.05 * p / np.linalg.norm(p)
            n = -p / np.linalg.norm(p) + 0.3 * rng.standard_normal(3)
            model = ("hard_finger", "soft_finger")[int(rng.integers(2))]
            cs.append(_contact(p, n, model, float(rng.choice([0.05, 0.3, 0.8]))))
        G = _grasp_matrix(cs)
        w = np.r_[2.0 * rng.standard_normal(3), 0.02 * rng.standard_normal(3)]
        squeeze = (0.0, 0.5)[trial % 2]
        f = grasp_forces(G, w, cs, squeeze, False)
        if not f.balanced:
            continue
        ref = _bisection(cs, G, w, squeeze, f.f_max)
        if ref is None:
            continue
        compared += 1
        # the forces are admissible and have the margin reported: no better margin exists
        # than the optimum, so being no worse than the bisection's (whose solver can also
        # miss a feasible level near infeasibility) pins it
        cones = Cones.of(cs, False)
        fn = f.preload[cones.normal]
        assert np.all(fn >= squeeze - 1e-7) and np.all(fn <= f.f_max + 1e-7)
        assert f.balance_residual(G, w) <= 1e-8 * max(1.0, float(np.linalg.norm(w)))
        assert f.margin_relative_min == np.min(cones.margins(f.preload)[1])
        assert f.margin_relative_min >= ref - 1e-4 * max(1.0, abs(ref)), trial
        close += abs(f.margin_relative_min - ref) <= 1e-4 * max(1.0, abs(ref))
    assert compared >= 25 and close >= compared - 3


def test_a_far_cap_keeps_the_balance() -> None:
    """With a normal-force cap far above the wrench (1e3 to 1e7 times) the forces still balance
    it and the margin is the closed form to 1e-4: normalized by the cap, the wrench fell below
    the solver's tolerances and a polish that held half the weight was taken."""
    W, mu = 2.0, 0.5
    for cap in (1e3, 1e5, 1e7):
        f = pinch_model(W, mu, cap).forces
        gm = pinch_model(W, mu, cap)
        assert f.force_closure and f.balanced
        assert f.balance_residual(gm.G, gm.w_ext) <= 1e-8 * W
        assert f.margin_relative_min == pytest.approx(1 - W / (2 * mu * cap), abs=1e-4)


def _pinch(model_a: str, model_b: str, mu: float = 0.5) -> list[Contact]:
    """Two contacts 0.1 m apart along x, pressing inwards (normals ±x)."""
    return [
        _contact(np.array([-0.05, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), model_a, mu),
        _contact(np.array([0.05, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), model_b, mu),
    ]


def test_a_frictionless_pinch_keeps_the_normal_bound() -> None:
    """A frictionless pinch pushed along x by 3 N with a 1 N squeeze needs 4 N at one contact:
    over a 2 N bound it is no force closure, and the reason names the bound (the bound had been
    dropped without friction rows, and 4 N over it was said to hold); within a 5 N bound it
    holds with exactly the balance 1 N / 4 N."""
    cs = _pinch("frictionless", "frictionless")
    G = _grasp_matrix(cs)
    w = np.array([3.0, 0, 0, 0, 0, 0])  # the wrench on the object: the left contact pushes back
    tight = grasp_forces(G, w, cs, 1.0, False, max_normal=2.0)
    assert not tight.force_closure and "max_normal_force = 2 N" in str(tight.reason)
    wide = grasp_forces(G, w, cs, 1.0, False, max_normal=5.0)
    assert wide.force_closure
    np.testing.assert_allclose(np.sort(wide.preload), [1.0, 4.0], atol=1e-7)
    # both on one face, pushed away from it: only pulls would hold it, and the reason does not
    # speak of friction cones the contacts do not have
    one_face = [
        _contact(np.array([-0.05, y, 0.0]), np.array([1.0, 0.0, 0.0]), "frictionless", 0.5)
        for y in (-0.02, 0.02)
    ]
    G1 = _grasp_matrix(one_face)
    away = grasp_forces(G1, np.array([3.0, 0, 0, 0, 0, 0]), one_face, 1.0, False, max_normal=5.0)
    assert not away.force_closure and "(the contacts are frictionless)" in str(away.reason)


def test_a_pulling_contact_is_outside_its_cone() -> None:
    """Relative margins by hand: a contact that pulls is −1 whether or not it carries a
    tangential force (a pure pull had read 0, "carries nothing"); one at the rounding level of
    the others' forces carries nothing (0), whatever the sign rounding gives it; and the least
    margin of a grasp counts a frictionless contact that pulls."""
    cones = Cones.of(_pinch("frictionless", "hard_finger"), False)
    pull = np.zeros(4)  # rows: frictionless normal, then the hard finger's (t1, t2, n)
    pull[0], pull[cones.normal[1]] = -1.5, 1.5
    assert cones.margins(pull)[1].tolist() == [-1.0, 1.0]
    tiny = pull.copy()
    tiny[0] = -1e-17
    assert cones.margins(tiny)[1].tolist() == [0.0, 1.0]
    hard = Cones.of(_pinch("hard_finger", "hard_finger"), False)
    t = np.zeros(6)
    t[hard.normal] = [-1.5, 1.5]
    assert hard.margins(t)[1].tolist() == [-1.0, 1.0]


def test_nothing_to_hold_and_nothing_pressing_is_no_force_closure() -> None:
    """Squeeze 0 and no wrench: unilateral contacts carry nothing, on their cones' boundary, so
    the verdict is no force closure with the reason (it had been force closure at margin 0)."""
    cs = _pinch("hard_finger", "hard_finger")
    f = grasp_forces(_grasp_matrix(cs), np.zeros(6), cs, 0.0, False)
    assert not f.force_closure and "carry no force" in str(f.reason)
    assert not np.any(f.preload)
