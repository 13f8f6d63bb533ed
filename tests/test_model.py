"""Tests of the model stage: Jacobians by finite differences, G by the textbook formula and by a
Pinocchio free-flyer object, the paper's J and G, preload cones, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from corpus import pinch_model

from geograsp.errors import GeograspError, RobotError, SceneError
from geograsp.model import build_model, load_scene, parse_scene
from geograsp.model.geometry import skew
from geograsp.model.grasp import GraspModel
from geograsp.pipeline.casestudy import PAPER_G, PAPER_J
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))


@pytest.fixture(scope="module")
def models() -> dict[str, GraspModel]:
    return {p.stem: build_model(load_scene(p)) for p in SCENES}


def test_paper_J_and_G_exactly(models: dict[str, GraspModel]) -> None:
    gm = models["planar_squeeze"]
    np.testing.assert_allclose(gm.J, PAPER_J, atol=1e-12)
    np.testing.assert_allclose(gm.G, PAPER_G, atol=1e-12)
    np.testing.assert_allclose(gm.Mh, np.eye(2))
    np.testing.assert_allclose(gm.Mo, np.eye(3))


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_J_against_finite_differences(models: dict[str, GraspModel], scene: str) -> None:
    """Each row of J is D_i · d(p_i)/dq (point velocity, world) and D_i · ω for moment rows."""
    gm = models[scene]
    m = gm.robot.model
    d = m.createData()
    h = 1e-7
    Jfd = np.zeros_like(gm.J)
    pin.forwardKinematics(m, d, gm.q0)
    base = [
        (d.oMi[c.joint].act(c.point_in_joint), d.oMi[c.joint].rotation.copy()) for c in gm.contacts
    ]
    for k in range(m.nv):
        dq = np.zeros(m.nv)
        dq[k] = h
        q1 = pin.integrate(m, gm.q0, dq)
        pin.forwardKinematics(m, d, q1)
        rows = []
        for c, (p0, R0) in zip(gm.contacts, base, strict=True):
            v = (d.oMi[c.joint].act(c.point_in_joint) - p0) / h
            w = pin.log3(d.oMi[c.joint].rotation @ R0.T) / h
            rows.append(c.directions @ np.concatenate([v, w]))
        Jfd[:, k] = np.concatenate(rows)
    scale = max(np.abs(gm.J).max(), 1e-3)
    assert np.abs(Jfd - gm.J).max() < 1e-5 * scale


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_G_against_textbook_and_pinocchio(models: dict[str, GraspModel], scene: str) -> None:
    gm = models[scene]
    Ro, po = gm.object_rotation, gm.object_position
    # textbook world-frame block G̃_i = [[I, 0], [[c_i − o]×, I]] acting on world forces/moments,
    # expressed in object axes by blkdiag(Ro, Ro)ᵀ
    dofs = [0, 1, 5] if gm.scene.plane else list(range(6))
    cols = []
    for c in gm.contacts:
        Gw = np.block([[np.eye(3), np.zeros((3, 3))], [skew(c.point - po), np.eye(3)]])
        cols.append((np.kron(np.eye(2), Ro).T @ Gw @ c.directions.T)[dofs])
    np.testing.assert_allclose(gm.G, np.hstack(cols), atol=1e-12)
    if gm.scene.plane:
        return
    # independent: a free-flyer object model in Pinocchio, LOCAL_WORLD_ALIGNED point Jacobian
    om = pin.Model()
    jo = om.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
    od = om.createData()
    qo = pin.SE3ToXYZQUAT(pin.SE3(Ro, po))
    pin.computeJointJacobians(om, od, qo)
    rows = []
    for c in gm.contacts:
        Jo = pin.getFrameJacobian(
            om, od, jo, pin.SE3(np.eye(3), Ro.T @ (c.point - po)), pin.LOCAL_WORLD_ALIGNED
        )
        rows.append(c.directions @ Jo)
    np.testing.assert_allclose(gm.G.T, np.vstack(rows), atol=1e-10)


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_preload_balances_inside_cones(models: dict[str, GraspModel], scene: str) -> None:
    """Every shipped grasp has force closure: the preload balances the wrench, its normal forces
    lie in the stated bounds, and each contact's reported margin equals μ f_n − ‖f_t‖ (with
    the torsion term μ m / μ_t for soft fingers) computed here from the contact rows."""
    gm = models[scene]
    f = gm.forces
    assert f.force_closure and f.reason is None
    np.testing.assert_allclose(
        gm.G @ gm.t_o + gm.w_ext, 0, atol=1e-6 * max(1.0, np.abs(gm.t_o).max())
    )
    planar = gm.scene.plane is not None
    k = 0
    for i, c in enumerate(gm.contacts):
        t = gm.t_o[k : k + c.rows]
        k += c.rows
        if not c.normal_defined:
            assert np.isnan(f.margin[i])
            continue
        if planar:
            fn, ft, m = t[1], abs(t[0]), 0.0
        else:
            fn, ft = t[2], float(np.linalg.norm(t[:2]))
            m = t[3] * c.friction / c.torsional_friction if c.model == "soft_finger" else 0.0
        assert gm.scene.squeeze - 1e-6 <= fn <= f.f_max + 1e-6
        expected = c.friction * fn - np.hypot(ft, m)
        assert f.margin[i] == pytest.approx(expected, abs=1e-9 * max(1.0, fn))
        assert f.margin_relative[i] == pytest.approx(expected / (c.friction * fn), abs=1e-9)
        assert f.margin_relative[i] >= f.margin_relative_min - 1e-12 > 0


def test_two_finger_pinch_margin_equals_its_closed_form() -> None:
    """A planar pinch: two fingers pressing along ∓x on an object at their midpoint, a weight W
    along −y. By symmetry each tangential force is W/2, so the best smallest relative margin
    with normal forces at most f̄ is 1 − W / (2 μ f̄) (at f_n = f̄ on both), from the default
    cap 4 max(squeeze, W) or a stated one."""
    W, mu = 2.0, 0.5
    for cap, expect_cap in ((None, 4 * W), (3.0, 3.0)):
        f = pinch_model(W, mu, cap).forces
        assert f.force_closure and f.f_max == expect_cap
        assert f.margin_relative_min == pytest.approx(1 - W / (2 * mu * expect_cap), abs=1e-6)
    gm = pinch_model(W, mu, 1.0)  # μ f̄ = W/4 per finger: W/2 each cannot be carried
    assert not gm.forces.force_closure
    assert "needs a normal force above max_normal_force = 1 N" in str(gm.forces.reason)
    assert gm.forces.margin_relative_min < 0  # the least-violating balance, reported
    np.testing.assert_allclose(gm.G @ gm.t_o + gm.w_ext, 0, atol=1e-9)


def test_infeasible_preload_is_a_verdict_naming_the_reason() -> None:
    """Frictionless side contacts (horizontal normals) cannot carry the box's weight: the model
    still builds, with ``force_closure`` false and the reason, not an exception."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(path.read_text())
    for c in data["contacts"]:
        c["model"] = "frictionless"
        c["stiffness"] = 8000.0
        for key in ("friction", "torsional_friction"):  # no such rows to limit
            c.pop(key, None)
    gm = build_model(parse_scene(data, path))
    assert not gm.forces.force_closure
    assert "cannot balance the object wrench" in str(gm.forces.reason)


def test_a_wrench_no_forces_balance_has_no_margin_and_no_squeeze() -> None:
    """One soft-finger contact cannot hold the box's weight (its moment about the contact is not
    in im G): the least-squares preload's friction margin says nothing about holding the object,
    so the smallest margin is NaN (null in the JSON and the batch; an arm grasp of one contact
    had read ``grasp_margin_relative`` 0.555 beside ``force_closure`` false) and the squeeze is
    ``unbalanced`` with no margin either."""
    import yaml

    from geograsp.analysis.analyze import analyze
    from geograsp.analysis.squeeze import grasp_squeeze
    from geograsp.model.report import grasp_forces_to_json

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"] = data["contacts"][:1]
    gm = build_model(parse_scene(data, path))
    f = gm.forces
    assert not f.force_closure and not f.balanced and "not in im G" in str(f.reason)
    assert np.isnan(f.margin_relative_min) and f.balance_residual(gm.G, gm.w_ext) > 1.0
    assert grasp_forces_to_json(gm)["margin_relative"] is None
    lin = gm.linearize()
    sq = grasp_squeeze(gm, lin, analyze(lin, [c.rows for c in gm.contacts]))
    assert sq.status == "unbalanced" and np.isnan(sq.margin_relative)
    assert not np.any(sq.reference) and "none holds the object" in sq.summary()
    # a balanced preload says so
    assert build_model(parse_scene(yaml.safe_load(path.read_text()), path)).forces.balanced


def test_contact_keys_the_model_has_no_rows_for_and_bad_damping_are_refused() -> None:
    """A limit for rows the contact model does not have (torsion on a hard finger, friction on
    a frictionless contact, rolling on a soft finger) would be ignored, and a damping matrix
    that is not symmetric positive definite puts energy into the contact (or is not a
    damping): each is one error naming the field (all had been accepted)."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    neg = [[-1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
    skew = [[1.0, 0.5, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
    for change, field, expected in (
        ({"model": "hard_finger", "torsional_friction": 0.01}, "torsional_friction", "no tor"),
        ({"model": "frictionless", "friction": 0.8}, "friction", "no friction"),
        ({"rolling_limit": 0.01}, "rolling_limit", "no rolling_limit for a soft_finger"),
        ({"damping": neg}, "damping", "positive semidefinite"),
        ({"damping": skew}, "damping", "symmetric"),
    ):
        data = yaml.safe_load(path.read_text())
        c = data["contacts"][0]
        c.pop("torsional_friction", None)
        c.update(change)
        if c.get("model") == "frictionless":
            c["stiffness"] = 8000.0
        with pytest.raises(SceneError, match=rf"contacts\[0\]\.{field}: .*{expected}"):
            parse_scene(data, path)
    # in a plane a soft finger's moment row is a rolling one: no torsion to limit
    plane = ROOT / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(plane.read_text())
    data["contacts"][0].update(model="soft_finger", torsional_friction=0.01)
    with pytest.raises(SceneError, match=r"torsional_friction: .*none has torsion in a plane"):
        parse_scene(data, plane)
    data["contacts"][0].pop("torsional_friction")
    parse_scene({**data, "contacts": [{**data["contacts"][0], "rolling_limit": 0.01}]}, plane)


def test_a_semidefinite_damping_matrix_is_a_contact_with_undamped_directions() -> None:
    """Damping is dissipation, ``ṙᵀ B ṙ ≥ 0``: a symmetric positive semidefinite matrix is a
    contact with undamped directions, as β = 0 makes all of them (a singular one had been
    refused while β = 0 was accepted). The zero matrix is β = 0's model; one undamped
    direction of four gives the B it states; a negative eigenvalue stays refused."""
    import yaml

    from geograsp.model import parse_scene

    path = ROOT / "urdf/scenes/baxter_hug.yaml"

    def lin_with(damping: object):  # type: ignore[no-untyped-def]
        data = yaml.safe_load(path.read_text())
        data["contacts"][0]["damping"] = damping  # a soft finger: 4 rows
        gm = build_model(parse_scene(data, path))
        return gm, gm.linearize()

    gm0, lin0 = lin_with(0.0)
    rows = gm0.contacts[0].rows
    assert rows == 4
    _, linz = lin_with(np.zeros((4, 4)).tolist())
    np.testing.assert_array_equal(linz.A, lin0.A)
    partial = np.diag([0.0, 0.01, 0.01, 0.02])
    gm1, _ = lin_with(partial.tolist())
    np.testing.assert_array_equal(gm1.contacts[0].B, partial)
    with pytest.raises(SceneError, match=r"damping: .*positive semidefinite .*min eigenvalue"):
        lin_with(np.diag([-1e-3, 0.01, 0.01, 0.02]).tolist())


def test_contact_parameters_refused_with_one_line() -> None:
    """μ = 0 on a contact with friction rows, a non-positive torsional friction, a cap below
    the squeeze: one error naming the field."""
    import yaml

    path = ROOT / "urdf/scenes/baxter_hug.yaml"
    for key, value, field in (
        ("friction", 0.0, r"contacts\[0\]\.friction"),
        ("friction", -0.1, r"contacts\[0\]\.friction: got -0.1, expected μ > 0 for a soft"),
        ("torsional_friction", 0.0, r"contacts\[0\]\.torsional_friction"),
        ("torsional_friction", -1.0, r"contacts\[0\]\.torsional_friction"),
    ):
        data = yaml.safe_load(path.read_text())
        data["contacts"][0][key] = value
        with pytest.raises(SceneError, match=field):
            parse_scene(data, path)
    data = yaml.safe_load(path.read_text())
    data["max_normal_force"] = 1.0
    with pytest.raises(
        SceneError, match=r"max_normal_force: got 1\.0, expected a force no smaller"
    ):
        parse_scene(data, path)


def test_automatic_contacts_that_do_not_touch_are_gaps() -> None:
    """The embrace's automatic candidates 4.85 mm and 1.15 mm from the cylinder carry no force:
    they are gaps, not contacts; a wider touch tolerance makes them contacts again."""
    import yaml

    path = ROOT / "urdf/scenes/panda_embrace_auto.yaml"
    gm = build_model(load_scene(path))
    assert {g.link for g in gm.gaps} == {"panda_link5", "panda_hand"} or len(gm.gaps) == 2
    assert all(g.distance > 0.0005 for g in gm.gaps)
    assert all(c.distance is not None and c.distance <= 0.0005 for c in gm.contacts)
    data = yaml.safe_load(path.read_text())
    data["contacts"]["auto"]["touch_tolerance"] = 0.01
    wide = build_model(parse_scene(data, path))
    assert len(wide.contacts) == len(gm.contacts) + len(gm.gaps) and not wide.gaps


def test_auto_contact_distance_gradient() -> None:
    """For automatic contacts, d(distance)/dq = −nᵀ J_p at the witness point."""
    sc = load_scene(ROOT / "urdf" / "scenes" / "allegro_cylinder.yaml")
    data = yaml_of(sc.text)
    # a sphere: box–sphere witness points are unique (a cylinder lying on a flat phalanx has a
    # line of nearest points, where the distance is not differentiable)
    data["object"]["shape"] = {"type": "sphere", "radius": 0.04}
    data["contacts"] = {"auto": {"threshold": 0.01, "stiffness": 500.0}}
    scene = parse_scene(data, sc.path, sc.text)
    gm = build_model(scene)
    assert len(gm.contacts) >= 3
    from geograsp.model.geometry import object_geometry

    cm = gm.robot.collision
    og = object_geometry(scene)
    oMo = pin.SE3(gm.object_rotation, gm.object_position)
    for c in gm.contacts:
        _check_gradient(gm, c, cm, og, oMo)


def _check_gradient(gm: GraspModel, c: object, cm: object, og: object, oMo: object) -> None:
    from geograsp.model.coal_distance import _distance
    from geograsp.model.geometry import _geom_placement

    m = gm.robot.model
    d = m.createData()
    gid = next(
        i for i, g in enumerate(cm.geometryObjects) if m.frames[g.parentFrame].name == c.link
    )  # type: ignore[attr-defined]
    Jp = np.zeros((3, m.nv))
    h = 1e-6
    for k in range(m.nv):
        vals = []
        for s in (1, -1):
            dq = np.zeros(m.nv)
            dq[k] = s * h
            q1 = pin.integrate(m, gm.q0, dq)
            pin.forwardKinematics(m, d, q1)
            vals.append(
                _distance(
                    cm.geometryObjects[gid].geometry, _geom_placement(gm.robot, d, gid), og, oMo
                )[0]
            )
        Jp[0, k] = (vals[0] - vals[1]) / (2 * h)
    n = c.rotation[:, 2]
    pin.computeJointJacobians(m, d, gm.q0)
    Jl = pin.getFrameJacobian(
        m, d, c.joint, pin.SE3(np.eye(3), c.point_in_joint), pin.LOCAL_WORLD_ALIGNED
    )
    np.testing.assert_allclose(Jp[0], -n @ Jl[:3], atol=2e-5)


def test_fast_helpers_agree_with_the_library_ones() -> None:
    """The distance-only query equals coal's full query; block_diag and _csc equal scipy's;
    frame_from_normal(s) are rotations with z along the normal (y world z in a plane)."""
    import scipy.linalg as sla

    from geograsp._arrays import block_diag
    from geograsp.model.coal_distance import DistanceQuery, _distance
    from geograsp.model.geometry import (
        _geom_placement,
        frame_from_normal,
        frames_from_normals,
        object_geometry,
    )
    from geograsp.model.margin_layout import csc as _csc

    sc = load_scene(ROOT / "urdf" / "scenes" / "allegro_cylinder.yaml")
    gm = build_model(sc)
    m, cm = gm.robot._model, gm.robot._collision
    d = m.createData()
    pin.forwardKinematics(m, d, gm.q0)
    og = object_geometry(sc)
    oMo = pin.SE3(gm.object_rotation, gm.object_position)
    query = DistanceQuery(og, oMo)
    for gid, go in enumerate(cm.geometryObjects):
        M = _geom_placement(gm.robot, d, gid)
        assert query(go.geometry, M) == pytest.approx(
            _distance(go.geometry, M, og, oMo)[0], abs=1e-12
        )
    rng = np.random.default_rng(5)
    blocks = [rng.standard_normal((k, k + 1)) for k in (1, 3, 2)]
    assert np.array_equal(block_diag(blocks), sla.block_diag(*blocks))
    M = rng.standard_normal((7, 5)) * (rng.random((7, 5)) < 0.4)
    assert np.array_equal(_csc(M).toarray(), M)
    for n in (np.array([0.0, 0.0, 2.0]), rng.standard_normal(3), np.array([1.0, 1e-9, 0.0])):
        R = frame_from_normal(n)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], n / np.linalg.norm(n), atol=1e-15)
    N = rng.standard_normal((20, 3)) * rng.choice([1e-3, 1.0, 1e3], (20, 1))
    for planar in (False, True):
        if planar:
            N[:, 2] = 0.0  # in-plane normals
        Rs = frames_from_normals(N, planar)
        np.testing.assert_allclose(
            Rs.transpose(0, 2, 1) @ Rs, np.broadcast_to(np.eye(3), Rs.shape), atol=1e-14
        )
        np.testing.assert_allclose(np.linalg.det(Rs), 1.0, atol=1e-14)
        np.testing.assert_allclose(Rs[:, :, 2], N / np.linalg.norm(N, axis=1)[:, None], atol=1e-15)
        if planar:
            np.testing.assert_array_equal(Rs[:, :, 1], np.broadcast_to([0.0, 0.0, 1.0], (20, 3)))


def yaml_of(text: str) -> dict:  # type: ignore[type-arg]
    import yaml

    return dict(yaml.safe_load(text))


def test_model_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", str(ROOT / "urdf/scenes/planar_squeeze.yaml"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in (
        "scene",
        "plane",
        "nv",
        "d",
        "t",
        "urdf",
        "q0",
        "object_pose",
        "J",
        "G",
        "K",
        "B",
        "Mh",
        "Mo",
        "A",
        "B_tau",
        "B_w",
        "C_t",
        "contacts",
    ):
        assert key in doc
    assert Path(doc["urdf"]).is_absolute()
    assert (doc["nv"], doc["d"], doc["t"]) == (2, 3, 4)
    assert set(doc["contacts"][0]) >= {"link", "model", "point", "rotation", "rows"}
    assert np.array(doc["A"]).shape == (10, 10)


# ------------------------------------------------------------------------------------------
# bad input: one line naming field, value, expectation; CLI exit code 2


BASE = {
    "plane": "xy",
    "robot": {"urdf": str(ROOT / "urdf/planar_squeeze.urdf"), "inertia": "identity"},
    "object": {
        "pose": {"position": [1, 2, 0]},
        "mass": 1.0,
        "inertia": "identity",
        "gravity": False,
    },
    "contacts": [
        {"link": "link1", "point": [0, 2, 0], "axes": "world", "stiffness": 1.0},
        {"link": "link2", "point": [2, 2, 0], "axes": "world", "stiffness": 1.0},
    ],
}


def _with(path: str, value: object) -> dict:  # type: ignore[type-arg]
    import copy

    d = copy.deepcopy(BASE)
    node: object = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]  # type: ignore[index]
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    elif value is _DROP:
        node.pop(last)  # type: ignore[attr-defined]
    else:
        node[last] = value  # type: ignore[index]
    return d


_DROP = object()


@pytest.mark.parametrize(
    "path,value,message",
    [
        (
            "contacts.0.link",
            "link9",
            r"contacts\[0\].link: got 'link9', expected a link of the robot "
            r"\(did you mean 'link2'\?\): .*link1",
        ),
        (
            "robot.q0",
            {"theta": 0.1, "thta": 1.0},
            r"robot.q0.thta: got 'thta', expected a joint of the robot: theta, d",
        ),
        ("contacts.0.point", [0, 2], r"contacts\[0\].point: .*expected a list of 3 numbers"),
        ("contacts.0.axes", _DROP, r"contacts\[0\].normal: got nothing,"),
        ("contacts.0.stiffness", [[1, 2], [2, 1]], r"contacts\[0\].stiffness: .*positive definite"),
        (
            "contacts.0.stiffness",
            float("nan"),
            r"contacts\[0\].stiffness: got nan, expected a finite number",
        ),
        ("object.mass", float("inf"), r"object.mass: got inf, expected a finite number"),
        (
            "robot.urdf",
            "/nonexistent/robot.urdf",
            r"robot.urdf: got '/nonexistent/robot.urdf', expected an existing URDF",
        ),
        ("contacts.1.point", [2.5, 2, 0], r"contacts\[1\].point: .*within 0.005 m of link 'link2'"),
        ("object.gravty", True, r"object.gravty: got an unknown key,.*did you mean 'gravity'"),
    ],
)
def test_bad_scene_messages(path: str, value: object, message: str) -> None:
    with pytest.raises(GeograspError, match=message) as ei:
        build_model(parse_scene(_with(path, value)))
    assert "\n" not in str(ei.value)
    assert isinstance(ei.value, ValueError)


def test_zero_normal_and_unknown_robot() -> None:
    d = _with("contacts.0", {"link": "link1", "point": [0, 2, 0], "normal": [0, 0, 0]})
    with pytest.raises(
        SceneError, match=r"contacts\[0\].normal: got \[0.0, 0.0, 0.0\], expected a non-zero"
    ):
        parse_scene(d)
    d = _with("robot", {"name": "pandaa"})
    with pytest.raises(RobotError, match=r"robot.name: got 'pandaa'.*did you mean 'panda'"):
        build_model(parse_scene(d))


def test_yaml_not_a_mapping_and_cli_exit_code(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "list.yaml"
    f.write_text("- 1\n- 2\n")
    assert main(["model", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected a mapping" in err
    assert main(["model", str(tmp_path / "missing.yaml")]) == 2
    assert "expected an existing scene file" in capsys.readouterr().err


@pytest.mark.parametrize("scene", [p.stem for p in SCENES])
def test_geometric_linearization_matches_finite_differences(
    models: dict[str, GraspModel], scene: str
) -> None:
    """A with the geometric-stiffness terms is the Jacobian of the nonlinear plant (Pinocchio
    dynamics, spring-damper contacts, rigid object) to ~1e-6; without them, the mismatch is
    exactly the neglected M⁻¹ K_geo."""
    from geograsp.model.plant import build_plant

    gm = models[scene]
    plant = build_plant(gm)
    z = np.zeros(plant.nv)
    acc0 = plant.acceleration(plant.x0, z, plant.tau_o)
    A_fd = plant.linearize_fd(1e-6)
    scale = np.abs(A_fd).max()
    assert np.abs(acc0).max() < 1e-8 * scale  # the reference is an equilibrium
    lin_geo = gm.linearize(geometric=True)
    assert np.abs(lin_geo.A - A_fd).max() < 1e-6 * scale
    lin = gm.linearize()
    m = plant.nv
    nv = lin.nv  # the model coordinates (coupled and passive joints reduced by the actuation)
    M = np.block([[lin.Mh, np.zeros((nv, gm.d))], [np.zeros((gm.d, nv)), gm.Mo]])
    dropped = -np.linalg.solve(M, lin_geo.K_geo)
    np.testing.assert_allclose(A_fd[m:, :m] - lin.A[m:, :m], dropped, atol=1e-6 * scale)


def test_planar_nearest_point_contact_lies_in_the_plane() -> None:
    """A nearest-point contact in a plane: coal's normal (rounding out of the plane included)
    is projected onto it, so the frame lies exactly in the plane and the contact keeps its
    two rows; a normal that is mostly out of the plane is one clear error."""
    import yaml

    path = ROOT / "urdf" / "scenes" / "planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"] = [
        {"link": "link1", "point": "nearest", "model": "hard_finger", "stiffness": 1.0}
    ]
    gm = build_model(parse_scene(data, path))
    (c,) = gm.contacts
    assert c.rows == 2 and gm.J.shape == (2, 2) and gm.G.shape == (3, 2)
    np.testing.assert_array_equal(c.rotation[2], [0.0, 1.0, 0.0])  # y = world z, x, z in plane
    np.testing.assert_allclose(c.rotation.T @ c.rotation, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(c.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-5)  # link1 → object
    data["object"]["pose"]["position"] = [1.0, 2.0, 0.202]  # 2 mm over link1: the normal along z
    with pytest.raises(SceneError, match=r"contacts\[0\]\.point: got nearest, with a normal"):
        build_model(parse_scene(data, path))


@pytest.mark.parametrize("grasp_id", [1, 4, 10, 11])
def test_random_sticking_grasps_plant_jacobian_is_the_geometric_A(grasp_id: int) -> None:
    """Generated Allegro grasps (the shipped family: random cylinders and poses, closing rule,
    automatic contacts with line contacts split, power or fingertip sets) whose preload holds
    inside the cones: the reference is a sticking equilibrium of the nonlinear plant and its
    finite-difference Jacobian is eq. (1)'s A with the geometric stiffness (1e-6 relative)."""
    from geograsp.model.plant import build_plant
    from geograsp.pipeline.batch import load_spec
    from geograsp.pipeline.batch.generate import _close_joints, generate

    spec = load_spec(ROOT / "urdf/batches/allegro_cylinders.yaml")
    data, _ = generate(spec, grasp_id)
    _close_joints(data, spec, spec.base)
    gm = build_model(parse_scene(data, spec.base))
    assert gm.forces.force_closure
    plant = build_plant(gm)
    z = np.zeros(plant.nv)
    law = plant.contact_law(plant.x0, z)
    assert np.all(law.state == 0)  # every contact sticks at the reference
    A_fd = plant.linearize_fd(1e-6)
    scale = np.abs(A_fd).max()
    assert np.abs(plant.acceleration(plant.x0, z, plant.tau_o)).max() < 1e-8 * scale
    assert np.abs(gm.linearize(geometric=True).A - A_fd).max() < 1e-6 * scale


def test_a_hand_placed_point_off_the_object_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    """A contact touches both bodies: with the paper's box moved 1 m (or written in
    millimetres on its metre robot), the hand-placed points still lie on the links but not on
    the object, and the scene is refused naming the point and its distance from the object's
    surface (it was analysed as a grasp). The shipped scenes' points are within 3.4 mm."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    base = yaml.safe_load(path.read_text())
    moved = json.loads(json.dumps(base))
    moved["object"]["pose"]["position"][1] += 1.0
    with pytest.raises(SceneError, match=r"contacts\[0\]\.point: .*object's surface \(it is 0\.8"):
        build_model(parse_scene(moved, path))
    mm = json.loads(json.dumps(base))
    mm["object"]["pose"]["position"] = [1000.0, 2000.0, 0.0]
    mm["object"]["shape"]["size"] = [2000.0, 400.0, 200.0]
    with pytest.raises(SceneError, match=r"contacts\[0\]\.point: .*object's surface"):
        build_model(parse_scene(mm, path))
    pressed = json.loads(json.dumps(base))
    pressed["object"]["pose"]["position"][0] -= 0.008  # link 1's point 8 mm inside the box
    with pytest.raises(SceneError, match=r"\(it is 0\.0080 m inside the object; a contact"):
        build_model(parse_scene(pressed, path))
    pressed["point_tolerance"] = 0.01
    build_model(parse_scene(pressed, path))  # a larger tolerance admits it
    bad = ROOT / "urdf/scenes/_moved_object.yaml"
    try:
        bad.write_text(yaml.safe_dump(moved))
        assert main(["analyze", str(bad)]) == 2
    finally:
        bad.unlink()
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_quaternion_must_be_a_unit_one_up_to_rounding() -> None:
    """[0, 0, 0.7071, 0.7071] and [0, 0, 0.71, 0.71] (norms 0.99999, 1.004) are the 90° turn about
    z, normalized; a mistyped
    [0.7071, 0, 0, 0.8] (norm 1.068) is refused naming the field and its norm (it was
    normalized into another orientation without a word)."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    base = yaml.safe_load(path.read_text())
    ok = json.loads(json.dumps(base))
    ok["object"]["pose"] = {"position": [1.0, 2.0, 0.0], "quaternion": [0, 0, 0.7071, 0.7071]}
    R = parse_scene(ok, path).object.rotation
    assert np.allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-4)
    ok["object"]["pose"]["quaternion"] = [0, 0, 0.71, 0.71]  # two decimals: norm 1.004
    assert np.allclose(parse_scene(ok, path).object.rotation, R, atol=1e-4)
    bad = json.loads(json.dumps(base))
    bad["object"]["pose"]["quaternion"] = [0.7071, 0, 0, 0.8]
    with pytest.raises(SceneError, match=r"object\.pose\.quaternion: .*unit quaternion.*1\.068"):
        parse_scene(bad, path)


def test_a_pose_the_robot_cannot_take_and_an_impossible_inertia_are_refused() -> None:
    """A ``q0`` outside the joint's URDF limits (the Allegro thumb at 1.40 rad, limit 1.396)
    and an object inertia whose principal moments break I₃ ≤ I₁ + I₂ (no rigid body has it)
    are one error naming the field (both had been accepted)."""
    import yaml

    path = ROOT / "urdf/scenes/allegro_cylinder.yaml"
    data = yaml.safe_load(path.read_text())
    data["robot"]["q0"]["joint_12.0"] = 1.40
    with pytest.raises(SceneError, match=r"robot\.q0\.joint_12\.0: got 1.4, .*limits \[0.263"):
        build_model(parse_scene(data, path))
    data = yaml.safe_load(path.read_text())
    data["object"]["inertia"] = [1e-3, 1e-3, 1e-1]
    with pytest.raises(SceneError, match=r"object\.inertia: .*I3 ≤ I1 \+ I2"):
        parse_scene(data, path)
    data["object"]["inertia"] = [1e-3, 1e-3, 2e-3]  # a thin disc: the equality holds
    parse_scene(data, path)


def test_a_contact_listed_twice_is_said_once(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The same link at the same point twice counts the contact twice: the scene loads (the
    fuzz uses coincident contacts for rank-deficient grasps), with one warning naming both
    entries, which the command line prints as one line like its errors."""
    import warnings

    import yaml

    from geograsp.errors import GeograspWarning
    from geograsp.pipeline.cli import main

    path = ROOT / "urdf/scenes/allegro_cylinder.yaml"
    data = yaml.safe_load(path.read_text())
    data["contacts"].append(dict(data["contacts"][0]))
    with pytest.warns(
        GeograspWarning, match=r"contacts\[12\]: palm_link .* again \(contacts\[0\]\)"
    ):
        parse_scene(data, path)
    copy = tmp_path / "twice.yaml"  # the robot is example-robot-data's: no relative paths
    copy.write_text(yaml.safe_dump(data))
    with warnings.catch_warnings():  # the suite's configuration ignores it for the fuzz
        warnings.simplefilter("always", GeograspWarning)
        assert main(["model", str(copy)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("geograsp: warning: contacts[12]: palm_link")


def test_a_hand_given_normal_out_of_the_object_is_refused() -> None:
    """The paper's box held at its ends with normals ±x: inward ones load, and one tilted 60°
    from inward is kept; a tangent or an outward one (from the object out through the link) is
    one error naming the normal (they had been accepted and preloaded into tension, reported
    only as no force closure)."""
    import yaml

    path = ROOT / "urdf/scenes/planar_squeeze.yaml"
    # inward; tilted 60° from it (kept); tangent and outward (refused)
    c60, s60 = 0.5, float(np.sqrt(3) / 2)
    for n0, ok in (([1, 0, 0], True), ([c60, s60, 0], True), ([0, 1, 0], False),
                   ([-1, 0, 0], False)):  # fmt: skip
        data = yaml.safe_load(path.read_text())
        data["squeeze"] = 1.0
        for c, n in zip(data["contacts"], (n0, [-1, 0, 0]), strict=True):
            del c["axes"]
            c.update(normal=n, friction=0.5)
        if ok:
            gm = build_model(parse_scene(data, path))
            assert gm.forces.force_closure or n0[0] < 1
        else:
            with pytest.raises(SceneError, match=r"contacts\[0\]\.normal: .*not point into it"):
                build_model(parse_scene(data, path))
