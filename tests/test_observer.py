"""Sensors, detectability and the observer (Remark 3), checked against independent derivations:
the observability matrix and the PBH test, a hand-built grasp whose object motion no joint sees,
the duality with pole placement, the separation principle, and the full-state run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from geograsp import subspace as ss
from geograsp.analysis.analyze import analyze
from geograsp.analysis.linear import LinearModel
from geograsp.analysis.observer import design_observer, observer_loop, with_controller
from geograsp.analysis.sensors import SENSOR_SETS, NoiseLevels, detectability, sensor_model
from geograsp.analysis.synthesis import synthesize
from geograsp.errors import InputError, SolverError
from geograsp.model import build_model, load_scene
from geograsp.model.keys import SCENE_KEYS
from geograsp.pipeline.casestudy import paper_linear_model
from geograsp.pipeline.cli import main
from geograsp.pipeline.cli_parser import SENSOR_SETS as CLI_SETS
from geograsp.pipeline.estimation import Estimation
from geograsp.pipeline.run import run_scene
from geograsp.pipeline.simulate import simulate_linear

ROOT = Path(__file__).resolve().parents[1]
SQUEEZE = ROOT / "urdf/scenes/planar_squeeze.yaml"
FINGERTIPS = ROOT / "urdf/scenes/allegro_fingertips.yaml"


def _projector(V: np.ndarray) -> np.ndarray:
    Q = ss.orth(V) if V.shape[1] else V
    return Q @ Q.T


def _unobservable_by_matrix(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """ker [C; CA; …; CA^(n−1)] (numpy SVD, rows normalized): independent of the library."""
    n = A.shape[0]
    rows, M = [], C.copy()
    for _ in range(n):
        rows.append(M)
        M = M @ A
    O = np.vstack(rows)
    O = O / np.linalg.norm(O, axis=1, keepdims=True).clip(1e-300)
    _, s, Vt = np.linalg.svd(O)
    rank = int(np.sum(s > 1e-9 * s[0]))
    return Vt[rank:].T


def test_sensor_sets_agree_and_noise_keys_are_the_scene_keys() -> None:
    assert CLI_SETS == SENSOR_SETS
    assert tuple(NoiseLevels().to_json()) == SCENE_KEYS["sensors.noise"]


def test_paper_case_joints_and_forces_is_observable_remark_3() -> None:
    """Remark 3: with joint-position and contact-force sensors the grasp is detectable (here
    observable); with joints alone the unobservable subspace is the observability matrix's
    kernel and every mode in it passes the PBH test."""
    lin = paper_linear_model()
    jf = detectability(lin, sensor_model(lin, "joints+forces"))
    assert jf.detectable and jf.unobservable_dim == 0
    se = sensor_model(lin, "joints")
    dj = detectability(lin, se)
    ref = _unobservable_by_matrix(lin.A, se.C)
    assert dj.unobservable_dim == ref.shape[1] > 0
    assert np.linalg.norm(_projector(dj.N) - _projector(ref)) < 1e-8
    assert dj.check()
    for lam in dj.eigenvalues:  # PBH: [A − λI; C] loses rank at an unobservable eigenvalue
        M = np.vstack([lin.A - lam * np.eye(lin.n), se.C])
        s = np.linalg.svd(M, compute_uv=False)
        assert s[-1] < 1e-8 * s[0]
    assert dj.detectable == bool(np.all(dj.eigenvalues.real < 0))


def _hidden_pair(rng: np.random.Generator, n: int, k: int, unit: int, scale: float) -> tuple:
    """(A, C) with a known k-dimensional unobservable subspace: in coordinates z = Tx the
    system is [A_oo 0; A_uo A_uu], C = [C_o 0] (Kalman's decomposition), and ``unit`` of C's rows
    measure one state coordinate alone (encoders), where the basis allows it."""
    m = n - k
    Az = rng.standard_normal((n, n))
    Az[:m, m:] = 0.0
    Cz = np.zeros((2, n))  # few outputs: ker C is larger than the hidden part, several steps
    Cz[:, :m] = rng.standard_normal((2, m))
    T = np.eye(n)
    T[m:, :m] = rng.standard_normal((k, m))  # x = T⁻¹ z keeps the first unit coordinates
    T[:, m:] = rng.standard_normal((n, k))
    T[:unit] = np.eye(n)[:unit]
    Ti = np.linalg.inv(T)
    A, C = Ti @ Az @ T, Cz @ T
    C = np.vstack([np.eye(n)[:unit] * scale, C])  # encoders first, in other units
    hidden = Ti[:, m:]  # x with z's observable part zero
    return A * scale, C, hidden


@pytest.mark.parametrize("seed", range(12))
def test_unobservable_subspace_against_the_observability_matrix_and_duality(seed: int) -> None:
    """The decreasing-kernel iteration (with encoder rows taken out exactly) against two
    independent derivations: the kernel of [C; CA; …] and the complement of the dual pair's
    reachable subspace; the known hidden subspace of a Kalman decomposition is contained."""
    rng = np.random.default_rng(seed)
    n, k = 10, int(rng.integers(0, 5))
    A, C, hidden = _hidden_pair(rng, n, k, unit=int(rng.integers(0, 4)), scale=10.0 ** (seed - 6))
    obs = ss.observability(A, C)
    ref = _unobservable_by_matrix(A / np.linalg.norm(A, 2), C)
    R = ss.reachable_subspace(A.T, C.T)
    dual = ss.complement(R) if R.shape[1] < n else np.zeros((n, 0))
    assert obs.dim == ref.shape[1] == dual.shape[1] >= k
    if obs.dim:
        assert np.linalg.norm(_projector(obs.N) - _projector(ref)) < 1e-7
        assert np.linalg.norm(_projector(obs.N) - _projector(dual)) < 1e-7
        assert np.linalg.norm(_projector(obs.N) @ hidden - hidden) < 1e-7 * np.linalg.norm(hidden)
        assert obs.invariance_residual(A) < 1e-10
        lam = np.sort_complex(np.linalg.eigvals(obs.N.T @ A @ obs.N))
        assert np.allclose(np.sort_complex(obs.eigenvalues), lam, rtol=1e-8, atol=1e-10)


def _free_sliding_grasp() -> LinearModel:
    """Two frictionless pushers along x on a planar object: its y translation deforms no
    contact (Gᵀ e_y = 0), a rigid-body motion that moves no joint."""
    J = np.eye(2)  # each contact row driven by one prismatic joint
    G = np.array([[1.0, -1.0], [0.0, 0.0], [0.5, 0.5]])
    return LinearModel.from_matrices(J, G, np.eye(2), np.eye(2), np.eye(2), np.eye(3))


def test_object_motion_invisible_to_the_joints_is_undetectable() -> None:
    lin = _free_sliding_grasp()
    se = sensor_model(lin, "joints")
    det = detectability(lin, se)
    assert not det.detectable
    # the unobservable subspace contains the free slide: position and velocity along y
    ey = np.zeros((lin.n, 2))
    ey[lin.slices()["du"].start + 1, 0] = 1.0
    ey[lin.slices()["udot"].start + 1, 1] = 1.0
    P = _projector(det.N)
    assert np.linalg.norm(P @ ey - ey) < 1e-9
    assert np.linalg.norm(_projector(det.object_directions)[1, 1] - 1.0) < 1e-9
    assert np.any(np.abs(det.eigenvalues) < 1e-9)  # the free mode (double zero)
    with pytest.raises(SolverError, match=r"not detectable.*eigenvalues"):
        design_observer(lin, se)
    # seeing the object makes it observable
    seen = detectability(lin, sensor_model(lin, "joints+object_pose"))
    assert seen.detectable and seen.unobservable_dim == 0


def test_kalman_and_luenberger_error_dynamics_have_the_reported_eigenvalues() -> None:
    lin = paper_linear_model()
    se = sensor_model(lin, "joints+forces")
    k = design_observer(lin, se)
    assert k.kind == "kalman"
    assert k.spectrum_residual(lin) < 1e-9
    assert np.all(k.eigenvalues.real < 0)
    # the filter Riccati equation in design coordinates holds (independent residual)
    poles = -np.arange(1.0, lin.n + 1.0)
    lu = design_observer(lin, se, poles=poles)
    got = np.sort(np.linalg.eigvals(lin.A - lu.L @ se.C).real)
    assert np.allclose(got, np.sort(poles), rtol=1e-7)
    assert lu.kind == "luenberger"
    with pytest.raises(Exception, match="observer poles"):
        design_observer(lin, se, poles=poles[:3])


def test_kalman_takes_diagonal_densities_as_vectors() -> None:
    """Vectors Q and R are the diagonal matrices: the same gain and the same filter Riccati
    solution, whose residual ``AP + PAᵀ − PCᵀR⁻¹CP + Q`` is round-off (computed here); bad vectors
    are one InputError naming the field."""
    rng = np.random.default_rng(7)
    n, p = 6, 3
    A = rng.normal(size=(n, n)) - 3.0 * np.eye(n)
    C = rng.normal(size=(p, n))
    q = rng.uniform(0.1, 2.0, n)
    r = rng.uniform(0.5, 3.0, p)
    dense = ss.kalman(A, C, np.diag(q), np.diag(r))
    vec = ss.kalman(A, C, q, r)
    assert np.allclose(vec.L, dense.L, rtol=1e-10, atol=1e-12)
    P = vec.P
    assert P is not None
    res = A @ P + P @ A.T - P @ C.T @ np.diag(1 / r) @ C @ P + np.diag(q)
    assert np.abs(res).max() < 1e-9 * max(1.0, np.abs(P).max() * np.abs(A).max())
    with pytest.raises(InputError, match=r"^R\[2\]: got 0.0, expected 3 finite entries > 0"):
        ss.kalman(A, C, q, np.r_[r[:-1], 0.0])
    with pytest.raises(InputError, match=r"^Q: got a vector of 5 entries, expected 6 finite"):
        ss.kalman(A, C, q[:-1], r)


def test_separation_principle() -> None:
    """The loop [x; z; x̂] has the controller's spectrum and the observer's."""
    lin = paper_linear_model()
    ctrl = synthesize(lin, analyze(lin, [2, 2]))
    obs = with_controller(ctrl, design_observer(lin, sensor_model(lin, "joints+forces")))
    want = np.concatenate([ctrl.eigenvalues, obs.eigenvalues])
    got = obs.closed_loop
    assert got.size == want.size
    for z in want:
        assert np.min(np.abs(got - z)) < 1e-6 * max(1.0, abs(z))
    M = observer_loop(ctrl, obs).A
    assert M.shape == (2 * lin.n + ctrl.T.shape[0],) * 2


@pytest.mark.parametrize("sensors", ["joints", "joints+forces", "joints+object_pose"])
def test_zero_initial_error_reproduces_the_full_state_run(sensors: str) -> None:
    """ε(0) = 0 and no noise: the error stays zero, so the decoupled run on the linear plant is
    the full-state one (e_uc to 1e-9, torques to 1e-9 of their peak)."""
    gm = build_model(load_scene(SQUEEZE))
    full = run_scene(gm, duration=3.0)
    obs = run_scene(gm, duration=3.0, sensors=sensors)
    assert obs.observer is not None and full.observer is None
    a, b = full.simulation, obs.simulation
    assert np.max(np.abs(a.e_uc - b.e_uc)) < 1e-9
    peak = float(np.max(np.abs(a.tau))) or 1.0
    assert np.max(np.abs(a.tau - b.tau)) < 1e-9 * peak
    assert b.metrics.estimation_error_max is not None
    assert b.metrics.estimation_error_max < 1e-9


def test_an_initial_error_leaks_into_e_uc_and_decays() -> None:
    """With the object's position estimate off, the feedback −B F ε acts outside B U: e_uc is
    no longer round-off (it is, at full state), and the estimate converges."""
    gm = build_model(load_scene(SQUEEZE))
    full = run_scene(gm, duration=10.0)
    run = run_scene(gm, duration=10.0, sensors="joints+forces", estimate_error=0.1)
    m = run.simulation.metrics
    assert full.simulation.metrics.e_uc_max < 1e-12
    assert m.e_uc_max > 1e-4
    assert m.estimation_error_max == pytest.approx(0.1, rel=1e-12)
    assert m.estimation_error_final is not None and m.estimation_error_final < 1e-6


def test_noise_is_seeded_and_measured() -> None:
    gm = build_model(load_scene(SQUEEZE))
    lin = gm.linearize()
    ctrl = synthesize(lin, analyze(lin, [2, 2]))
    obs = with_controller(ctrl, design_observer(lin, sensor_model(lin, "joints+forces")))
    est = Estimation(obs, np.zeros(lin.n), noise=True, seed=3)
    s1 = simulate_linear(ctrl, gm, 1.0, 1.0, estimation=est)
    s2 = simulate_linear(ctrl, gm, 1.0, 1.0, estimation=est)
    assert np.array_equal(s1.e_uc, s2.e_uc)
    assert s1.metrics.e_uc_max > 1e-9  # noise enters through B F, not only B U
    assert s1.estimation_error.shape == (s1.time.size, lin.n)


def test_detectability_does_not_depend_on_units() -> None:
    """The fingertip grasp in millimetres (noise levels scaled with their units): the same
    verdict, the same unobservable dimension and the same observer spectrum."""
    from test_grasp_units import rescaled

    gm = build_model(load_scene(FINGERTIPS))
    lin = gm.linearize()
    ell = 1e3
    lin_mm = rescaled(lin, gm, ell, 1.0)
    nz = NoiseLevels()
    nz_mm = NoiseLevels(
        joint_position=nz.joint_position,
        joint_velocity=nz.joint_velocity,
        force=nz.force * ell,
        moment=nz.moment * ell**2,
        object_position=nz.object_position * ell,
        object_rotation=nz.object_rotation,
        joint_acceleration=nz.joint_acceleration,
        object_acceleration=nz.object_acceleration * ell,
        object_angular_acceleration=nz.object_angular_acceleration,
    )
    mom = gm.moment_rows()
    for name in ("joints", "joints+forces"):
        s1, s2 = sensor_model(lin, name, nz, mom), sensor_model(lin_mm, name, nz_mm, mom)
        d1, d2 = detectability(lin, s1), detectability(lin_mm, s2)
        assert (d1.detectable, d1.unobservable_dim) == (d2.detectable, d2.unobservable_dim)
        e1 = design_observer(lin, s1, det=d1).eigenvalues
        e2 = design_observer(lin_mm, s2, det=d2).eigenvalues
        assert np.allclose(e1, e2, rtol=1e-6)


def test_cli_sensors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["analyze", str(SQUEEZE), "--json", "--sensors", "joints"]) == 0
    doc = json.loads(capsys.readouterr().out)
    det = doc["detectability"]
    assert det["sensors"] == "joints" and det["detectable"] is True
    assert det["unobservable_dim"] == len(det["unobservable_eigenvalues"]) > 0
    args = ["simulate", str(SQUEEZE), "--duration", "1", "--json"]
    assert main([*args, "--sensors", "joints+forces", "--estimate-error", "0.01"]) == 0
    doc = json.loads(capsys.readouterr().out)
    o = doc["observer"]
    assert (o["sensors"], o["kind"], o["detectable"]) == ("joints+forces", "kalman", True)
    assert o["unobservable_dim"] == 0 and len(o["eigenvalues"]) == 10
    assert doc["metrics"]["estimation_error_max"] == pytest.approx(0.01)
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["observer"] is None and doc["metrics"]["estimation_error_max"] is None
    # user mistakes: one line, exit 2
    for bad in (
        ["--estimate-error", "0.01"],  # no sensors
        ["--sensors", "joints", "--estimate-error", "-1"],
        ["--sensors", "joints", "--observer-poles", "-1,-2"],  # 2 of 10
    ):
        assert main([*args, *bad]) == 2, bad
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("geograsp: error:"), err
    with pytest.raises(SystemExit) as e:
        main([*args, "--sensors", "eyes"])
    assert e.value.code == 2


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("eyes", "sensors"),
        ({"set": "joints", "noise": {"force": -1}}, "sensors.noise.force"),
        ({"set": "joints", "noise": {"forse": 1}}, "force"),
        ({"sett": "joints"}, "set"),
        ([1, 2], "sensors"),
    ],
)
def test_scene_sensors_key_refuses_bad_values(value: object, match: str) -> None:
    import yaml

    from geograsp.model.scene import parse_scene

    data = yaml.safe_load(SQUEEZE.read_text())
    data["sensors"] = value
    with pytest.raises(Exception, match=match):
        parse_scene(data, SQUEEZE)


def test_scene_sensors_key_sets_the_default(tmp_path: Path) -> None:
    import yaml

    data = yaml.safe_load(SQUEEZE.read_text())
    data["robot"]["urdf"] = str((ROOT / "urdf/planar_squeeze.urdf").resolve())
    data["sensors"] = {"set": "joints+forces", "noise": {"force": 0.5}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    run = run_scene(p, duration=0.5)
    assert run.observer is not None and run.observer.sensors.name == "joints+forces"
    assert run.observer.sensors.noise.force == 0.5
    assert np.allclose(run.observer.sensors.sigma[-4:], 0.5)
