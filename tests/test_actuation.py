"""Coupled, synergy-driven and passive joints (geograsp.model.actuation), checked against
independent derivations: finite differences of the plant, numpy's own im(P K J S), a permuted
identity synergy, and the dual subspace relation to the fully actuated grasp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from geograsp import subspace as ss
from geograsp.analysis.analyze import analyze
from geograsp.errors import GeograspError
from geograsp.model import build_model, load_scene
from geograsp.model.plant import build_plant
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
ALLEGRO = ROOT / "urdf/scenes/allegro_cylinder.yaml"
PANDA = ROOT / "urdf/scenes/panda_embrace.yaml"


def _scene(tmp_path: Path, base: Path, actuation: dict[str, object] | None) -> Path:
    data = yaml.safe_load(base.read_text())
    if actuation is not None:
        data["robot"]["actuation"] = actuation
    p = tmp_path / base.name
    p.write_text(yaml.safe_dump(data))
    return p


def _projector(V: np.ndarray) -> np.ndarray:
    Q = ss.orth(V) if V.shape[1] else V
    return Q @ Q.T


def test_panda_mimic_fingers_are_one_coordinate() -> None:
    """The Panda's finger_joint2 mimics finger_joint1: one coordinate moves both, its column of
    T is (…, 1, 1), and the reduced J is the full J times T."""
    gm = build_model(load_scene(PANDA))
    a = gm.actuation
    assert a is not None and a.actuators == 8 and a.T.shape == (9, 8)
    assert a.coupled == (("panda_finger_joint1", "panda_finger_joint2"),)
    assert np.array_equal(a.T[-2:, -1], [1.0, 1.0])
    lin = gm.linearize()
    assert np.allclose(lin.J, gm.J @ a.T)
    assert lin.B_tau.shape[1] == 8


def test_coupled_plant_jacobian_is_eq_1_by_finite_differences() -> None:
    """The coupled plant (joints held on the mimic coupling) linearized by central differences
    is the reduced eq. (1) with its geometric terms (1e-7 relative)."""
    gm = build_model(load_scene(PANDA))
    lin = gm.linearize(geometric=True)
    A_fd = build_plant(gm).linearize_fd()
    assert np.abs(A_fd - lin.A).max() <= 1e-7 * np.abs(lin.A).max()


def test_a_permuted_identity_synergy_reproduces_the_fully_actuated_grasp(tmp_path: Path) -> None:
    """S = I over the joints in another order (a permutation: the reduced path runs, with T a
    permutation matrix): the same spectrum of A, the same structure and the same reachable
    internal forces (as projectors in contact space)."""
    gm0 = build_model(load_scene(ALLEGRO))
    names = list(gm0.robot.joint_names)[::-1]
    S = np.eye(len(names)).tolist()
    gm = build_model(
        load_scene(_scene(tmp_path, ALLEGRO, {"synergies": {"joints": names, "matrix": S}}))
    )
    assert gm.actuation is not None and not gm.actuation.identity
    l0, l1 = gm0.linearize(), gm.linearize()
    e0 = np.sort_complex(np.linalg.eigvals(l0.A))
    e1 = np.sort_complex(np.linalg.eigvals(l1.A))
    assert np.allclose(e0, e1, rtol=1e-9, atol=1e-9 * np.abs(e0).max())
    a0, a1 = analyze(l0), analyze(l1)
    assert a0.classification == a1.classification
    assert np.linalg.norm(_projector(a0.internal.basis) - _projector(a1.internal.basis)) < 1e-9
    assert (a0.by_H2, a0.by_Vstar) == (a1.by_H2, a1.by_Vstar)


def test_a_rank_deficient_synergy_reaches_im_PKJS(tmp_path: Path) -> None:
    """Three postural synergies for the Allegro's 16 joints: the reachable internal forces are
    im(P K J S) (P computed here with numpy: I − K Gᵀ (G K Gᵀ)⁺ G), a subspace of the fully
    actuated grasp's."""
    gm0 = build_model(load_scene(ALLEGRO))
    names = list(gm0.robot.joint_names)
    rng = np.random.default_rng(7)
    S = rng.standard_normal((len(names), 3))
    spec = {"synergies": {"joints": names, "matrix": S.tolist()}}
    gm = build_model(load_scene(_scene(tmp_path, ALLEGRO, spec)))
    assert gm.actuation is not None and gm.actuation.actuators == 3
    a = analyze(gm.linearize())
    K, G, J = gm.K, gm.G, gm.J
    P = np.eye(K.shape[0]) - K @ G.T @ np.linalg.pinv(G @ K @ G.T) @ G
    want = ss.orth(P @ K @ J @ S)
    assert a.internal.dim == want.shape[1] == 3
    assert np.linalg.norm(_projector(a.internal.basis) - _projector(want)) < 1e-8
    full = analyze(gm0.linearize()).internal.basis
    Pf = _projector(full)
    assert np.linalg.norm(Pf @ a.internal.basis - a.internal.basis) < 1e-8


def test_passive_joint_plant_matches_eq_1(tmp_path: Path) -> None:
    """The index's distal joint passive with a spring: eq. (1) gains the spring in A and loses
    one input, the coupled plant's finite-difference Jacobian is that A, and Theorem 1 no longer
    applies (only the V* route may decouple)."""
    spec = {"passive": {"joint_3.0": {"stiffness": 0.05, "damping": 0.001}}}
    gm = build_model(load_scene(_scene(tmp_path, ALLEGRO, spec)))
    a = gm.actuation
    assert a is not None and a.passive == ("joint_3.0",) and a.actuators == 15
    lin = gm.linearize(geometric=True)
    assert lin.B_tau.shape[1] == 15 and not lin.fully_actuated
    A_fd = build_plant(gm).linearize_fd()
    assert np.abs(A_fd - lin.A).max() <= 1e-7 * np.abs(lin.A).max()
    an = analyze(lin, [c.rows for c in gm.contacts])
    assert not an.by_H2 and not an.actuated.holds


def test_model_json_reports_the_actuation(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["model", str(PANDA), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    act = doc["actuation"]
    assert act["actuators"] == 8 and len(act["S"]) == 9 and len(act["S"][0]) == 8
    assert act["coupled"] == [["panda_finger_joint1", "panda_finger_joint2"]]
    assert act["passive"] == [] and len(doc["B_tau"][0]) == 8


@pytest.mark.parametrize(
    ("actuation", "match"),
    [
        ({"synergies": {"joints": ["joint_0.0", "joint_1.0"], "matrix": [[1.0]]}}, "shape"),
        ({"synergies": {"joints": ["joint_0.0"], "matrix": [[float("nan")]]}}, "matrix"),
        ({"synergies": {"joints": ["joint_0.0", "joint_1.0"], "matrix": [[1, 0], [1, 0]]}}, "zero"),
        ({"synergies": {"joints": ["joint_99"], "matrix": [[1.0]]}}, "joint_99"),
        ({"passive": {"joint_99": {"stiffness": 1.0}}}, "joint_99"),
        ({"passive": {"joint_3.0": {"stiffness": -1.0}}}, "stiffness"),
        ({"passive": {"joint_3.0": {"stifness": 1.0}}}, "stiffness"),
        ({"mimic": "yes"}, "mimic"),
        ({"synergies": {"joints": ["joint_0.0"], "csv": "missing.csv"}}, "csv"),
    ],
)
def test_bad_actuation_is_one_line(
    tmp_path: Path, actuation: dict[str, object], match: str
) -> None:
    p = _scene(tmp_path, ALLEGRO, actuation)
    with pytest.raises(GeograspError, match=match):
        build_model(load_scene(p))


def test_a_mimic_loop_is_refused(tmp_path: Path) -> None:
    urdf = tmp_path / "loop.urdf"
    links = "".join(f'<link name="l{i}"/>' for i in range(3))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
        f'<mimic joint="j{1 - i}"/></joint>'
        for i in range(2)
    )
    urdf.write_text(f'<robot name="loop">{links}{joints}</robot>')
    scene = {
        "robot": {"urdf": str(urdf), "inertia": "identity"},
        "object": {"mass": 1.0, "inertia": "identity", "gravity": False},
        "contacts": [{"link": "l2", "point": [0, 0, 0], "axes": "world"}],
    }
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    with pytest.raises(GeograspError, match="mimic"):
        build_model(load_scene(p))


def test_cli_bad_actuation_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = _scene(tmp_path, ALLEGRO, {"synergies": {"joints": ["joint_0.0"], "matrix": [[0.0]]}})
    assert main(["analyze", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robot.actuation.synergies" in err


GRIPPER = ROOT / "urdf/scenes/adaptive_gripper_cylinder.yaml"


def test_coupled_jacobian_by_finite_differences_on_the_coupled_configuration() -> None:
    """The adaptive gripper (right proximal joint a URDF mimic of the left one, contacts on
    the follower's link): moving each model coordinate by ±ε with the joints on the coupling
    (q = q0 + T δξ), the contact points fixed in their links move by J T δξ (central
    differences, Pinocchio forward kinematics, 1e-7 relative)."""
    import pinocchio as pin

    gm = build_model(load_scene(GRIPPER))
    a = gm.actuation
    assert a is not None and a.actuators == 1 and len(a.passive) == 2
    assert ("left_proximal", "right_proximal") in a.coupled
    model = gm.robot.model
    data = model.createData()
    JT = gm.linearize().J
    eps = 1e-6

    def points(q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        return np.array([data.oMi[c.joint].act(c.point_in_joint) for c in gm.contacts])

    for k in range(a.T.shape[1]):
        dp = (points(gm.q0 + eps * a.T[:, k]) - points(gm.q0 - eps * a.T[:, k])) / (2 * eps)
        rows = np.concatenate([c.directions[:, :3] @ dp[i] for i, c in enumerate(gm.contacts)])
        assert np.abs(rows - JT[:, k]).max() <= 1e-7 * np.abs(JT).max(), k


def test_a_batch_over_a_coupled_base_scene(tmp_path: Path) -> None:
    """A generator whose base scene has an actuation keeps it: every grasp is evaluated with one
    actuator."""
    from geograsp.pipeline.batch import load_spec, run_batch

    spec = tmp_path / "spec.yaml"
    spec.write_text(
        f"base: {GRIPPER}\ncount: 2\nseed: 1\n"
        "object: {shape: cylinder, radius: 0.025, length: [0.03, 0.05], mass: [0.05, 0.15]}\n"
    )
    from geograsp.model import parse_scene
    from geograsp.pipeline.batch.generate import generate

    sp = load_spec(spec)
    data, _ = generate(sp, 0)
    gm = build_model(parse_scene(data, GRIPPER))
    assert gm.actuation is not None and gm.actuation.actuators == 1
    _, summary = run_batch(sp, tmp_path / "out.parquet", workers=1, quiet=True)
    assert summary.ok == 2


def test_a_synergy_csv_is_the_inline_matrix(tmp_path: Path) -> None:
    """The same S from a CSV file (commas, spaces, a comment) and inline: the same T."""
    rows = [[1.0, 0.0], [0.5, 1.0], [0.0, 1.0]]
    joints = ["joint_1.0", "joint_2.0", "joint_3.0"]
    (tmp_path / "s.csv").write_text("# S, joints x actuators\n1, 0\n0.5 1\n0,1\n")
    inline = _scene(tmp_path, ALLEGRO, {"synergies": {"joints": joints, "matrix": rows}})
    a = build_model(load_scene(inline)).actuation
    csv = _scene(tmp_path, ALLEGRO, {"synergies": {"joints": joints, "csv": "s.csv"}})
    b = build_model(load_scene(csv)).actuation
    assert a is not None and b is not None and np.array_equal(a.T, b.T)


def test_the_report_says_why_im_E_ti_is_larger_than_R_ti() -> None:
    """The adaptive gripper's one actuator holds dim R_ti = 1 at rest, while its passive joints'
    deflections make im E_ti three-dimensional: the V* line's "3 of 3" beside "dim 1 of 9" read
    as a contradiction, so the report explains it (and only where the two differ)."""
    from geograsp.analysis.report import format_analysis

    gm = build_model(load_scene(GRIPPER))
    a = analyze(gm.linearize(), [c.rows for c in gm.contacts])
    assert a.vstar.target_rank > a.internal.dim
    text = format_analysis(a)
    assert f"(dim im E_ti = {a.vstar.target_rank}, more than dim R_ti = {a.internal.dim}" in text
    gm = build_model(load_scene(ALLEGRO))
    b = analyze(gm.linearize(), [c.rows for c in gm.contacts])
    assert b.vstar.target_rank == b.internal.dim and "dim im E_ti" not in format_analysis(b)
