"""Rerun recordings read back with rerun.chunk.RrdReader: entities, mesh assets, series equal to
the simulation, stored blueprint, `rerun rrd verify`, and a writer killed with SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from geograsp.model import build_model, load_scene
from geograsp.pipeline.cli import main
from geograsp.pipeline.record import ascii_text, write_recording
from geograsp.pipeline.run import run_scene

ROOT = Path(__file__).resolve().parents[1]
rerun_chunk = pytest.importorskip("rerun.chunk")


def _rerun_binary() -> str:
    import rerun_cli

    return str(Path(rerun_cli.__file__).parent / "rerun")


def verify(path: Path) -> bool:
    r = subprocess.run(
        [_rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    return r.returncode == 0


def scalar_series(path: Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    chunks = (
        rerun_chunk.RrdReader(str(path))
        .stream()
        .filter(content=entity, is_static=False, components="Scalars:scalars")
        .to_chunks()
    )
    ts, vs = [], []
    for c in chunks:
        rb = c.to_record_batch()
        t = rb.column("sim_time")
        ts.append(t.cast(pa.int64()).to_numpy() / 1e9)
        vs.append(np.array(rb.column("Scalars:scalars").to_pylist(), dtype=float))
    t, v = np.concatenate(ts), np.concatenate(vs)
    o = np.argsort(t, kind="stable")
    return t[o], v[o]


@pytest.fixture(scope="module")
def paper_recording(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    gm = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    runs = {k: run_scene(gm, k, "linear", duration=2.0) for k in ("decoupled", "baseline")}
    path = write_recording(
        tmp_path_factory.mktemp("rrd") / "paper.rrd", gm, runs["decoupled"].analysis, runs
    )
    return path, runs


def test_entities_blueprint_and_verify(paper_recording) -> None:  # type: ignore[no-untyped-def]
    path, _ = paper_recording
    r = rerun_chunk.RrdReader(str(path))
    (entry,) = r.recordings()
    assert entry.application_id == "geograsp"
    paths = set(r.store().schema().entity_paths())
    for e in (
        "/series/e_ti_norm",
        "/series/e_uc_norm",
        "/report",
        "/scene",
        "/matrices/J",
        "/matrices/G",
        "/matrices/F/decoupled",
        "/world/decoupled/object",
        "/world/baseline/object",
        "/world/decoupled/contacts/force",
        "/world/decoupled/contacts/internal",
        "/world/decoupled/object/gamma_uc",
        "/world/decoupled/internal_forces/dir_0",
        "/series/decoupled/tau",
        "/series/baseline/tau",
        "/series/decoupled/e_ti",
    ):
        assert e in paths, e
    assert len(r.blueprints()) == 1
    assert verify(path)


def test_series_equal_the_simulation(paper_recording) -> None:  # type: ignore[no-untyped-def]
    path, runs = paper_recording
    for key, attr in (("e_ti_norm", "e_ti_norm"), ("e_uc_norm", "e_uc_norm")):
        t, v = scalar_series(path, f"/series/{key}")
        for col, name in enumerate(("decoupled", "baseline")):
            sim = runs[name].simulation
            np.testing.assert_allclose(t, sim.time, atol=1e-9)
            np.testing.assert_allclose(v[:, col], getattr(sim, attr), rtol=1e-12, atol=1e-300)


def _positions(path: Path, entity: str, column: str) -> tuple[np.ndarray, list[np.ndarray]]:
    """(times [s], per time the positions) of a temporal 3-D component read back."""
    chunks = rerun_chunk.RrdReader(str(path)).stream().filter(content=entity, is_static=False)
    ts: list[float] = []
    vs: list[np.ndarray] = []
    for c in chunks.to_chunks():
        rb = c.to_record_batch()
        if column not in rb.schema.names:
            continue
        ts += list(rb.column("sim_time").cast(pa.int64()).to_numpy() / 1e9)
        vs += [np.array(v, dtype=float) for v in rb.column(column).to_pylist()]
    o = np.argsort(ts, kind="stable")
    return np.array(ts)[o], [vs[k] for k in o]


def test_contact_markers_move_with_the_bodies(paper_recording) -> None:  # type: ignore[no-untyped-def]
    """Contact points, frames and force-arrow origins are logged at every animation step:
    where the run moves the grasp, their positions at the start and the end differ."""
    path, runs = paper_recording
    assert runs["baseline"].simulation.metrics.object_translation_max > 1e-3
    for entity, column in (
        ("/world/baseline/contacts/points", "Points3D:positions"),
        ("/world/baseline/contacts/force", "Arrows3D:origins"),
        ("/world/baseline/contacts/frames", "Arrows3D:origins"),
        ("/world/baseline/internal_forces/dir_0", "Arrows3D:origins"),
    ):
        t, p = _positions(path, entity, column)
        assert len(t) > 100 and t[0] == 0.0 and t[-1] == pytest.approx(2.0), entity
        assert p[0].shape == p[-1].shape
        assert np.max(np.abs(p[-1] - p[0])) > 1e-3, entity


def test_force_scale_per_run_is_clamped() -> None:
    """A run whose forces blew up gets shorter arrows of its own, within a factor 10 of the
    reference scale, and does not shrink the other runs' arrows."""
    from geograsp.pipeline.record.contacts import FORCE_SCALE_RANGE, force_scale

    calm = np.full((50, 4), 2.0)
    wild = calm.copy()
    wild[-5:] = 1e9
    wild[-1] = np.nan
    s_calm, s_wild = force_scale(2.0, calm, 1.0), force_scale(2.0, wild, 1.0)
    assert s_calm == pytest.approx(0.25 / 2.0)
    assert s_calm / FORCE_SCALE_RANGE == pytest.approx(s_wild)


def test_robot_meshes_are_resolved(tmp_path: Path) -> None:
    """The Allegro's visual meshes (package://example-robot-data/...) must be in the file:
    without ROS_PACKAGE_PATH Rerun's importer silently drops them."""
    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    run = run_scene(gm, "decoupled", "linear", duration=0.2)
    before = os.environ.get("ROS_PACKAGE_PATH")
    path = write_recording(tmp_path / "allegro.rrd", gm, run.analysis, {"decoupled": run})
    assert os.environ.get("ROS_PACKAGE_PATH") == before  # restored
    chunks = rerun_chunk.RrdReader(str(path)).stream().filter(components="Asset3D:blob").to_chunks()
    visual = [c for c in chunks if "visual_geometries" in str(c.entity_path)]
    assert len(visual) >= 16
    assert "/series/decoupled/normal_forces" in set(
        rerun_chunk.RrdReader(str(path)).store().schema().entity_paths()
    )
    assert verify(path)


def _writer_stopped_in_its_series(out: Path) -> subprocess.Popen[str]:
    """A process writing the paper recording to ``out``, held (60 s) where the series are
    logged: returned once it is there, for a signal to end it."""
    script = textwrap.dedent(f"""
        import time
        import geograsp.pipeline.record as rec
        import geograsp.pipeline.record.write as rec_write
        from geograsp.model import build_model, load_scene
        from geograsp.pipeline.run import run_scene
        gm = build_model(load_scene({str(ROOT / "urdf/scenes/planar_squeeze.yaml")!r}))
        run = run_scene(gm, "decoupled", "linear", duration=1.0)
        def slow_series(*a, **k):
            print("ready", flush=True)
            time.sleep(60)
        rec_write._log_series = slow_series
        rec.write_recording({str(out)!r}, gm, run.analysis, {{"decoupled": run}})
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "ready"
    return p


def test_sigterm_leaves_a_verified_file(tmp_path: Path) -> None:
    out = tmp_path / "killed.rrd"
    p = _writer_stopped_in_its_series(out)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=60) == 143
    assert out.is_file() and verify(out)
    paths = set(rerun_chunk.RrdReader(str(out)).store().schema().entity_paths())
    assert "/world/decoupled/object" in paths


def test_sigkill_leaves_no_partial_file_under_the_final_name(tmp_path: Path) -> None:
    """A SIGKILLed writer left a partial .rrd under its final name ("Missing RRD footer"); the
    recording is now written under a temporary name and renamed when complete, and the next
    write removes the killed writer's temporary."""
    out = tmp_path / "killed.rrd"
    p = _writer_stopped_in_its_series(out)
    time.sleep(0.5)
    p.send_signal(signal.SIGKILL)
    assert p.wait(timeout=60) == -signal.SIGKILL
    assert not out.exists()
    assert list(tmp_path.glob(".killed.rrd.tmp-*"))
    gm = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    from geograsp.analysis.analyze import analyze

    lin = gm.linearize()
    write_recording(out, gm, analyze(lin, [c.rows for c in gm.contacts]))
    assert verify(out) and not list(tmp_path.glob(".killed.rrd.tmp-*"))


def test_cli_record_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = str(ROOT / "urdf/scenes/planar_squeeze.yaml")
    out = tmp_path / "a.rrd"
    assert main(["analyze", scene, "--record", str(out)]) == 0
    assert verify(out)
    out2 = tmp_path / "s.rrd"
    assert main(["simulate", scene, "--duration", "1", "--record", str(out2)]) == 0
    assert verify(out2)
    capsys.readouterr()
    assert main(["simulate", scene, "--duration", "1", "--record", str(tmp_path / "x.txt")]) == 2
    assert "--record: got" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "missing.rrd")]) == 2
    (tmp_path / "notes.txt").write_text("x")
    assert main(["view", str(tmp_path / "notes.txt")]) == 2  # not a recording
    assert "view: got" in capsys.readouterr().err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland variables")
def test_view_without_a_display_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a headless machine `geograsp view` is one line with what to do instead (the viewer
    failed with a winit EventLoopError and exit 1)."""
    out = tmp_path / "a.rrd"
    assert (
        main(["analyze", str(ROOT / "urdf/scenes/planar_squeeze.yaml"), "--record", str(out)]) == 0
    )
    capsys.readouterr()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("geograsp: error: view: got no display") and "--web-viewer" in err
    assert "--screenshot OUT.png" in err and "--asset DIR/robot.rrd" in err
    assert len(err.strip().splitlines()) == 1


def test_view_screenshot_user_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """--screenshot wants a .png; without a Vulkan driver it is one line and exit 2; --time
    only goes with it."""
    import geograsp.pipeline.record.screenshot as shot

    out = tmp_path / "a.rrd"
    scene = str(ROOT / "urdf/scenes/planar_squeeze.yaml")
    assert main(["analyze", scene, "--record", str(out)]) == 0
    capsys.readouterr()
    assert main(["view", str(out), "--screenshot", str(tmp_path / "a.jpg")]) == 2
    assert "expected a .png file" in capsys.readouterr().err
    assert main(["view", str(out), "--time", "1"]) == 2
    assert "--time only with --screenshot" in capsys.readouterr().err
    monkeypatch.setattr(shot, "renderer_available", lambda: False)
    assert main(["view", str(out), "--screenshot", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err
    assert "mesa-vulkan-drivers" in err and len(err.strip().splitlines()) == 1


def test_recording_text_is_ascii() -> None:
    assert (
        ascii_text("ker Gᵀ ∩ ker G, ‖e_uc‖ ≥ 1, Γ_uc")
        == "ker G^T  cap  ker G, ||e_uc|| >= 1, Gamma_uc"
    )


def test_batch_robot_asset_and_small_grasp_files(tmp_path: Path) -> None:
    from geograsp.pipeline.batch import load_spec, run_batch

    spec = load_spec(ROOT / "urdf/batches/allegro_cylinders.yaml")
    run_batch(spec, tmp_path / "r.parquet", limit=2, record_dir=tmp_path / "rec", quiet=True)
    asset = tmp_path / "rec" / "robot.rrd"
    grasp = tmp_path / "rec" / "grasp_000000.rrd"
    assert verify(asset) and verify(grasp)
    a_chunks = (
        rerun_chunk.RrdReader(str(asset)).stream().filter(components="Asset3D:blob").to_chunks()
    )
    g_chunks = (
        rerun_chunk.RrdReader(str(grasp)).stream().filter(components="Asset3D:blob").to_chunks()
    )
    assert len(a_chunks) >= 16 and len(g_chunks) == 0  # meshes once, in the asset
    paths = set(rerun_chunk.RrdReader(str(grasp)).store().schema().entity_paths())
    assert "/world/grasp/tf/joint_1.0" in paths and "/world/grasp/object" in paths
    assert grasp.stat().st_size < asset.stat().st_size / 2
    # `geograsp view` puts the robot back: one --asset for the batch's grasp files
    from geograsp.pipeline.record import view_command

    other = tmp_path / "rec" / "grasp_000001.rrd"
    cmd = view_command([str(grasp), str(other)])
    assert cmd[1:] == ["--asset", str(asset), str(grasp), str(other)]
    assert view_command([str(asset)])[1:] == [str(asset)]  # the asset alone: as given


def test_scene_list_batch_recordings_carry_their_own_robot(tmp_path: Path) -> None:
    """A list of scene files may mix robots: each grasp file then holds its own robot and no
    shared robot.rrd is written (one asset would have put the first robot into every file)."""
    from geograsp.pipeline.batch import load_spec, run_batch
    from geograsp.pipeline.record import view_command

    spec = tmp_path / "list.yaml"
    spec.write_text(
        f"scenes: [{ROOT / 'urdf/scenes/planar_squeeze.yaml'}, "
        f"{ROOT / 'urdf/scenes/panda_embrace.yaml'}]\n"
    )
    rec = tmp_path / "rec"
    run_batch(load_spec(spec), tmp_path / "r.parquet", record_dir=rec, quiet=True)
    assert not (rec / "robot.rrd").exists()
    panda = rec / "grasp_000001.rrd"
    assert verify(panda)
    meshes = rerun_chunk.RrdReader(str(panda)).stream().filter(components="Asset3D:blob")
    assert len(meshes.to_chunks()) > 0
    assert view_command([str(panda)])[1:] == [str(panda)]


def test_demo_writes_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The demo records all five runs (the nonlinear ones and the observer's too) and ends with
    a verdict a run."""
    out = tmp_path / "demo.rrd"
    assert main(["demo", "--out", str(tmp_path), "--record", str(out)]) == 0
    assert verify(out)
    paths = set(rerun_chunk.RrdReader(str(out)).store().schema().entity_paths())
    assert {
        "/world/decoupled/object",
        "/world/baseline/object",
        "/world/decoupled_nonlinear/object",
        "/world/baseline_nonlinear/object",
        "/world/decoupled_observer/object",
        "/series/decoupled_observer/object_estimate",
    } <= paths
    text = capsys.readouterr().out
    verdict = text.split("verdict:\n")[1].split("\n\n")[0].splitlines()
    assert len(verdict) == 5
    assert "joints+forces" in verdict[4] and "the object moves" in verdict[4]
    assert "decoupled on the linear plant: squeeze of 1 N reached" in verdict[0]
    assert "no rigid-body motion along Γ_uc" in verdict[0]
    assert "baseline on the linear plant" in verdict[1] and "the object moves" in verdict[1]


def _lavapipe() -> bool:
    icd = Path("/usr/share/vulkan/icd.d")
    return icd.is_dir() and any("lvp" in p.name for p in icd.iterdir())


@pytest.mark.slow
@pytest.mark.skipif(not _lavapipe(), reason="needs Mesa's lavapipe (apt mesa-vulkan-drivers)")
def test_headless_screenshot(paper_recording, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The stored blueprint renders in the headless viewer (no glyph panic, a real image)."""
    from rerun.experimental import ViewerClient

    path, _ = paper_recording
    port = 9881
    p = subprocess.Popen(
        [
            _rerun_binary(),
            "--headless",
            "--renderer",
            "vulkan",
            "--port",
            str(port),
            "--window-size",
            "1280x720",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        client = None
        for _ in range(60):
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                client.get_state()
                break
            except Exception:
                time.sleep(0.5)
        assert client is not None
        client.open(str(path))
        for _ in range(60):
            st = client.get_state()
            if not st.loading and st.recordings:
                break
            time.sleep(0.3)
        client.set_time("sim_time", duration=1.5, play_state="paused")
        time.sleep(4)
        out = tmp_path / "shot.png"
        client.save_screenshot(str(out))
        assert out.is_file() and out.stat().st_size > 20_000
    finally:
        p.terminate()
        _, err = p.communicate(timeout=30)
    assert "panicked" not in err


def _views(node):  # type: ignore[no-untyped-def]
    """Every view of a blueprint (containers walked)."""
    import rerun.blueprint as rrb

    if isinstance(node, rrb.Blueprint):
        node = node.root_container
    if hasattr(node, "contents") and not isinstance(node, rrb.View):
        return [v for c in node.contents for v in _views(c)]
    return [node]


def test_blueprint_fits_the_content(paper_recording) -> None:  # type: ignore[no-untyped-def]
    """An analysis file gets no plots; a simulation file gets the norms (with units), the
    object's displacement and one tab a run of its per-contact and per-joint series, every
    view on an entity the file holds."""
    import rerun.blueprint as rrb

    from geograsp.pipeline.record.blueprint import blueprint

    path, runs = paper_recording
    analysis = _views(blueprint(["analysis"], [""]))
    assert analysis and not [v for v in analysis if isinstance(v, rrb.TimeSeriesView)]
    from geograsp.pipeline.record.series import run_series

    gm = runs["decoupled"].model
    keys = {n: list(run_series(gm, r)) for n, r in runs.items()}
    views = _views(blueprint(list(runs), [""] * 2, runs, keys))
    plots = {str(v.name): str(v.origin) for v in views if isinstance(v, rrb.TimeSeriesView)}
    assert "‖e_uc‖ object motion along Γ_uc, E_uc x [m, rad]" in plots
    assert "‖e_ti‖ internal force [N]" in plots
    assert {"/series/object_translation", "/series/object_rotation"} <= set(plots.values())
    assert "/series/baseline/tau" in plots.values()
    stored = set(rerun_chunk.RrdReader(str(path)).store().schema().entity_paths())
    for v in views:
        origin = str(v.origin)
        assert origin == "/" or origin in stored, origin


def test_series_are_named_by_contact_and_joint(tmp_path: Path) -> None:
    from geograsp.pipeline.record.series import joint_names, run_series

    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    run = run_scene(gm, "decoupled", "linear", duration=0.2)
    series = run_series(gm, run)
    vals, names = series["normal_forces"]
    assert vals.shape[1] == len(names) and names[0] == f"c0 {gm.contacts[0].link}"
    assert series["tau"][1] == joint_names(gm) and "joint_0.0" in joint_names(gm)
    assert series["friction_margin"][1] == names
    path = write_recording(tmp_path / "a.rrd", gm, run.analysis, {"decoupled": run})
    _, v = scalar_series(path, "/series/object_translation")
    np.testing.assert_allclose(v[:, 0], run.simulation.object_displacement[:, 0])


def _text(path: Path, entity: str) -> str:
    chunks = rerun_chunk.RrdReader(str(path)).stream().filter(content=entity).to_chunks()
    return str(chunks[0].to_record_batch().column("TextDocument:text").to_pylist()[0][0])


def test_report_opens_with_a_verdict_table(paper_recording) -> None:  # type: ignore[no-untyped-def]
    path, runs = paper_recording
    text = _text(path, "/report")
    head = text.split("## Analysis")[0]
    assert "## Verdict" in head and "max e_uc norm [m, rad]" in head
    for name, r in runs.items():
        row = next(ln for ln in head.splitlines() if ln.startswith(f"| {name} |"))
        assert f"| {r.simulation.metrics.outcome} |" in row and r.controller.route in row
        assert " m, " in row and " rad |" in row and "+1 N" in row
    assert "green" in head and "orange" in head and "colour: the run's" in head


def test_batch_grasp_files_carry_parameters_and_scene(tmp_path: Path) -> None:
    from geograsp.pipeline.batch import load_spec, run_batch

    spec = load_spec(ROOT / "urdf/batches/allegro_cylinders.yaml")
    run_batch(spec, tmp_path / "r.parquet", limit=1, record_dir=tmp_path / "rec", quiet=True)
    grasp = tmp_path / "rec" / "grasp_000000.rrd"
    scene = _text(grasp, "/scene")
    assert scene.startswith("# generated scene") and "allegro_right_hand" in scene
    report = _text(grasp, "/report")
    assert "## Generated grasp" in report and "| radius |" in report
    assert re.search(r"\| radius \| [0-9.e-]+ \| m \|", report)  # units beside the values


def test_the_plot_window_shows_the_objects_drift_to_its_end() -> None:
    """The paper's baseline on the linear plant: ‖e_ti‖ settles at 1.1 s but the object's drift
    along Γ_uc peaks near 3.7 s and settles later; the plots' default window reaches past
    where ‖e_uc‖ last leaves a 5 % band of its peak around its final value (it had ended at
    1.5 × ‖e_ti‖'s settling time, 1.7 s, showing half the rise and neither peak nor plateau)."""
    from geograsp.pipeline.record.blueprint import time_window
    from geograsp.pipeline.run import run_scene

    run = run_scene(ROOT / "urdf/scenes/planar_squeeze.yaml", controller="baseline")
    s = run.simulation
    e = np.asarray(s.e_uc_norm)
    peak = float(s.time[int(np.argmax(e))])
    late = np.nonzero(np.abs(e - e[-1]) > 0.05 * e.max())[0]
    assert s.metrics.settling_time < 1.5 and peak > 3.0
    w = time_window([run])
    assert w is None or w >= max(peak, float(s.time[late[-1]]))


def test_gamma_uc_arrows_show_a_rotation_as_its_axis() -> None:
    """Γ_uc's arrows, derived by hand: the Panda embrace's column (0, 0, −0.144, 0, 0.990, 0)
    is mostly a rotation about y, so at an object size of 0.1 m (0.0990 m of motion at the
    edge against 0.144 m of translation) it draws a translation arrow along −z of share
    0.144/0.175 and an axis along +y of share 0.099/0.175, the two summing past the single
    full-length −z arrow it had drawn ("the object can drop"); a pure planar rotation draws only
    its axis, along z; a column's share under 5 % is left out."""
    from geograsp.pipeline.record.write import gamma_arrows

    col = np.array([[0.0, 0.0, -0.144, 0.0, 0.990, 0.0]]).T
    vecs, labels, _ = gamma_arrows(col, 6, 0.1)
    total = np.hypot(0.144, 0.1 * 0.990)
    assert labels == ["Gamma_uc", ""]  # one label a column
    np.testing.assert_allclose(vecs[0], [0, 0, -0.144 / total * 0.06], atol=1e-15)
    np.testing.assert_allclose(vecs[1], [0, 0.1 * 0.990 / total * 0.06, 0], atol=1e-15)
    vecs, labels, _ = gamma_arrows(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.01]]).T, 3, 0.2)
    assert labels == ["Gamma_uc,1 axis", "Gamma_uc,2"]  # column 2 turns 0.2 %: no axis
    np.testing.assert_allclose(vecs[0], [0, 0, 0.12])


def test_force_arrows_end_at_their_contact_points(paper_recording) -> None:  # type: ignore[no-untyped-def]
    """A contact force on the object is drawn pressing into it: each arrow's tip (origin plus
    vector) is its contact point at every animation step (drawn from the point, the arrows ran
    into the object and its shape hid them)."""
    path, _ = paper_recording
    t_p, points = _positions(path, "/world/baseline/contacts/points", "Points3D:positions")
    for entity in ("/world/baseline/contacts/force", "/world/baseline/internal_forces/dir_0"):
        t_o, origins = _positions(path, entity, "Arrows3D:origins")
        t_v, vectors = _positions(path, entity, "Arrows3D:vectors")
        assert np.array_equal(t_o, t_p) and np.array_equal(t_v, t_p)
        tips = np.array(origins) + np.array(vectors)
        assert np.max(np.abs(np.array(vectors))) > 1e-3
        np.testing.assert_allclose(tips, np.array(points), rtol=0, atol=1e-6)  # float32


def test_a_grasp_without_preload_or_squeeze_draws_a_newton_at_the_usual_scale() -> None:
    """The reference force of a file with neither preload nor squeeze (the paper's analysis
    recording) is the default 1 N squeeze, not 1e-6 N (its report had said 5e6 m a newton)."""
    from geograsp.pipeline.record.contacts import reference_force

    gm = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    assert not np.any(gm.t_o)
    assert reference_force(gm, []) == 1.0 and reference_force(gm, [0.5]) == 0.5


def test_the_recordings_report_states_the_grasp_forces_and_units_by_joint() -> None:
    """The report of a recording opens its analysis with ``analyze``'s grasp-force line (force
    closure, the preload's friction margin), says "none to measure" where Γ_uc = 0 (as the
    run's report does, not "numerically zero"), and gives a generated grasp's joint angles the
    unit of their joint (it had said "rad (m for a prismatic joint)" on the Allegro, which has
    none)."""
    from geograsp.model.report import format_grasp_forces
    from geograsp.pipeline.record.report import report

    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    run = run_scene(gm, "decoupled", "linear", duration=0.2)
    assert not run.analysis.rigid.Gamma_uc.shape[1]
    text = report(
        "t", run.analysis, {"decoupled": run}, {"decoupled": 0.01}, {"q_joint_1.0": 0.2}, gm
    )
    assert format_grasp_forces(gm) in text
    assert "none to measure (Gamma_uc = 0)" in text and "numerically zero" not in text
    assert "| q_joint_1.0 | 0.2 | rad |" in text


def test_the_plot_window_of_a_lost_grasp_is_around_the_loss() -> None:
    """The Panda's soft roll under the baseline on the nonlinear plant slips at 0.48 s and
    diverges at 3.3 s: the plots open past the slip (the roll that lost the grasp) and well
    before the divergence, whose values had squeezed the roll into the first pixels."""
    from geograsp.pipeline.record.blueprint import time_window

    run = run_scene(ROOT / "urdf/scenes/panda_soft_roll.yaml", "baseline", "nonlinear")
    m = run.simulation.metrics
    assert m.first_loss is not None and m.diverged_at is not None
    w = time_window([run])
    assert w is not None and m.first_loss.time + 0.3 <= w < 0.5 * m.diverged_at


def test_a_lost_grasp_is_marked_where_it_was_lost(tmp_path: Path) -> None:
    """The soft roll's baseline: one marker on the ‖e_uc‖ plot at the first slip (its time
    and the run's ‖e_uc‖ there), named by contact and state in the plot's legend."""
    run = run_scene(ROOT / "urdf/scenes/panda_soft_roll.yaml", "baseline", "nonlinear")
    loss = run.simulation.metrics.first_loss
    assert loss is not None
    path = write_recording(tmp_path / "r.rrd", run.model, run.analysis, {"baseline": run})
    t, v = scalar_series(path, "/series/e_uc_norm/first_loss_baseline")
    s = run.simulation
    k = int(np.searchsorted(s.time, loss.time))
    assert t.tolist() == [pytest.approx(loss.time, abs=1e-9)]
    assert v.ravel().tolist() == [pytest.approx(float(s.e_uc_norm[k]), rel=1e-12)]
