"""Batch evaluation: determinism, resume after SIGKILL, failing grasps, Dask = local, summary."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from geograsp.errors import InputError
from geograsp.pipeline.batch import (
    Penetration,
    failure_cause,
    finished_ids,
    load_spec,
    parts_dir,
    run_batch,
    summarize,
)
from geograsp.pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
ALLEGRO = ROOT / "urdf/batches/allegro_cylinders.yaml"
ARM = ROOT / "urdf/batches/arm_cylinders.yaml"
TIMINGS = ("t_model", "t_analysis", "t_synthesis", "t_simulation", "t_record")


def _table(path: Path) -> list[dict]:  # type: ignore[type-arg]
    rows = pq.read_table(path).to_pylist()
    return [{k: v for k, v in r.items() if k not in TIMINGS} for r in rows]


def test_deterministic_and_ordered(tmp_path: Path) -> None:
    spec = load_spec(ARM)
    run_batch(spec, tmp_path / "a.parquet", limit=12, quiet=True)
    run_batch(spec, tmp_path / "b.parquet", limit=12, workers=2, chunk_size=3, quiet=True)
    ta, tb = _table(tmp_path / "a.parquet"), _table(tmp_path / "b.parquet")
    assert [r["grasp_id"] for r in ta] == list(range(12))
    assert ta == tb
    assert not parts_dir(tmp_path / "a.parquet").exists()
    assert (tmp_path / "a.png").is_file()


def test_failing_grasps_are_rows_and_summary_counts(tmp_path: Path) -> None:
    """A scene of the list that fails for its own reasons (a link the robot does not have) is
    a row with status failed; a scene file that does not exist is the spec's mistake, refused
    before any grasp runs (one line naming scenes[i], exit 2)."""
    broken = tmp_path / "broken.yaml"
    broken.write_text(
        (ROOT / "urdf/scenes/planar_squeeze.yaml")
        .read_text()
        .replace("../planar_squeeze.urdf", str(ROOT / "urdf/planar_squeeze.urdf"))
        .replace("link: link2", "link: link9")
    )
    spec_file = tmp_path / "bad.yaml"
    spec_file.write_text(
        textwrap.dedent(f"""
        scenes:
          - {ROOT / "urdf/scenes/planar_squeeze.yaml"}
          - {broken}
          - {ROOT / "urdf/scenes/panda_embrace.yaml"}
    """)
    )
    result = run_batch(load_spec(spec_file), tmp_path / "r.parquet", quiet=True)
    rows, summary = result  # it unpacks and indexes as the pair it was
    assert rows is result.rows and summary is result.summary
    assert len(result) == 2 and result[0] is rows and result[1] is summary
    assert result.table == tmp_path / "r.parquet" and result.table.is_file()
    assert result.histograms == tmp_path / "r.png" and result.histograms.is_file()
    status = [r["status"] for r in rows]
    assert status == ["ok", "failed", "ok"]
    assert "contacts[1].link: got 'link9'" in rows[1]["error"]
    missing = tmp_path / "missing.yaml"
    spec_file.write_text(spec_file.read_text().replace(str(broken), str(missing)))
    with pytest.raises(InputError, match=r"scenes\[1\]: got .*missing.yaml'?, expected an exist"):
        load_spec(spec_file)
    assert summary.total == 3 and summary.ok == 2 and summary.failed == 1
    table = pq.read_table(tmp_path / "r.parquet").to_pylist()
    again = summarize(table, 0.0)
    assert (again.defective, again.h2_failures, again.repairs) == (
        sum(1 for r in table if r["status"] == "ok" and r["defective"]),
        sum(1 for r in table if r["status"] == "ok" and r["H2"] is False),
        sum(1 for r in table if r["stiffness_repair_change"] is not None),
    )
    assert sum(again.failures_by_cause.values()) == again.failed


def test_resume_after_sigkill(tmp_path: Path) -> None:
    out = tmp_path / "k.parquet"
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from geograsp.pipeline.batch import load_spec, run_batch
        def tick(n):
            print("chunk", flush=True)
        run_batch(load_spec({str(ARM)!r}), Path({str(out)!r}), limit=24, chunk_size=2,
                  quiet=True, on_chunk=tick)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    for _ in range(3):
        assert p.stdout.readline().strip() == "chunk"
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert not out.exists()
    done = finished_ids(out)
    assert 6 <= len(done) < 24
    run_batch(load_spec(ARM), out, limit=24, chunk_size=2, quiet=True)
    ids = [r["grasp_id"] for r in pq.read_table(out).to_pylist()]
    assert ids == list(range(24))  # every grasp once, none twice
    run_batch(load_spec(ARM), tmp_path / "fresh.parquet", limit=24, quiet=True)
    assert _table(out) == _table(tmp_path / "fresh.parquet")
    # a re-run with the same --out does nothing new
    t0 = time.perf_counter()
    _, again = run_batch(load_spec(ARM), out, limit=24, quiet=True)
    assert time.perf_counter() - t0 < 5.0
    assert len(pq.read_table(out)) == 24
    assert again.evaluated == 0 and "nothing left to evaluate: all 24" in again.format()
    _, more = run_batch(load_spec(ARM), out, limit=26, quiet=True)
    assert more.evaluated == 2 and "over the 2 evaluated now (24 resumed" in more.format()


def _alive(pid: int) -> bool:
    """A process that still runs or sleeps (a zombie waiting to be reaped does not count)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_sigkill_leaves_no_orphan_workers(tmp_path: Path) -> None:
    """Killing a 2-worker batch ends its workers too (they waited for work forever, each with
    a copy of the parent's memory); the resume then completes the table."""
    out = tmp_path / "k.parquet"
    script = textwrap.dedent(f"""
        import multiprocessing as mp
        from pathlib import Path
        from geograsp.pipeline.batch import load_spec, run_batch
        def tick(n):
            print(*[p.pid for p in mp.active_children()], flush=True)
        run_batch(load_spec({str(ARM)!r}), Path({str(out)!r}), workers=2, limit=40,
                  chunk_size=2, quiet=True, on_chunk=tick)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    workers = [int(x) for x in p.stdout.readline().split()]
    assert len(workers) == 2 and all(_alive(w) for w in workers)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)
    rows, _ = run_batch(load_spec(ARM), out, limit=40, quiet=True)
    assert [r["grasp_id"] for r in rows] == list(range(40))


def _allegro_spec(folder: Path, **changes: object) -> Path:
    """A copy of the shipped Allegro spec with some top-level values changed."""
    import yaml

    data = yaml.safe_load(ALLEGRO.read_text())
    data["base"] = str(ALLEGRO.parent / data["base"])
    data.update(changes)
    path = folder / f"spec-{len(list(folder.glob('spec-*')))}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # key order is part of a spec
    return path


def test_resume_refuses_another_spec_and_extends_by_count(tmp_path: Path) -> None:
    """A table (or its parts) written for one spec is not resumed with another (it would mix
    two batches' rows): one error naming --out, exit 2, nothing touched. Raising only the count
    resumes: the finished grasps are kept and the new ones added."""
    out = tmp_path / "r.parquet"
    run_batch(load_spec(_allegro_spec(tmp_path, count=3)), out, quiet=True)
    before = out.read_bytes()
    other = _allegro_spec(tmp_path, count=3, seed=8)
    with pytest.raises(InputError, match=r"^out: .*another spec"):
        run_batch(load_spec(other), out, quiet=True)
    assert main(["batch", str(other), "--out", str(out)]) == 2
    assert out.read_bytes() == before
    # the same refusal from a part left by a killed run
    parts_out = tmp_path / "p.parquet"
    from geograsp.pipeline.batch import run_part
    from geograsp.pipeline.batch.store import _atomic_write_bytes

    part = run_part(load_spec(_allegro_spec(tmp_path)), [0], False, None)
    parts_dir(parts_out).mkdir()
    _atomic_write_bytes(part.data, parts_dir(parts_out) / "part-000000000.arrow")
    with pytest.raises(InputError, match="another spec"):
        run_batch(load_spec(other), parts_out, quiet=True)
    # the same spec with --simulate is another batch too: nonlinear designs on the model with
    # geometric stiffness, so even the analysis columns differ
    with pytest.raises(InputError, match=r"another spec or --simulate, \w+, not \w+\+simulate"):
        run_batch(
            load_spec(_allegro_spec(tmp_path, count=3)), out, simulate="nonlinear", quiet=True
        )
    assert out.read_bytes() == before
    # the closing joints close in the order given: another order is another batch
    import yaml

    data = yaml.safe_load(ALLEGRO.read_text())
    joints = data["closing"]["joints"]
    reordered = dict(data["closing"], joints=dict(reversed(list(joints.items()))))
    assert (
        load_spec(_allegro_spec(tmp_path, closing=reordered)).fingerprint
        != load_spec(_allegro_spec(tmp_path)).fingerprint
        == load_spec(_allegro_spec(tmp_path, description="another text")).fingerprint
    )
    # a larger count is the same batch, extended
    rows, _ = run_batch(load_spec(_allegro_spec(tmp_path, count=5)), out, quiet=True)
    assert [r["grasp_id"] for r in rows] == [0, 1, 2, 3, 4]
    run_batch(load_spec(_allegro_spec(tmp_path, count=5)), tmp_path / "f.parquet", quiet=True)
    assert _table(out) == _table(tmp_path / "f.parquet")


def test_resume_reads_arrow_and_legacy_parquet_parts(tmp_path: Path) -> None:
    """Committed parts in either format count as finished (nothing is recomputed) and end up
    in the table once."""
    from geograsp.pipeline.batch import run_chunk
    from geograsp.pipeline.batch.store import _atomic_write, _table

    spec = load_spec(ALLEGRO)
    out = tmp_path / "r.parquet"
    pd = parts_dir(out)
    pd.mkdir()
    first, second = run_chunk(spec, [0, 1], False, None), run_chunk(spec, [2], False, None)
    for rows in (first, second):
        rows[0]["error"] = "from the part"  # a mark a recomputation would not reproduce
    _atomic_write(_table(first), pd / "part-000000000.parquet")
    _atomic_write(_table(second), pd / "part-000000002.arrow")
    assert finished_ids(out) == {0, 1, 2}
    rows, _ = run_batch(spec, out, limit=4, quiet=True)
    assert [r["grasp_id"] for r in rows] == [0, 1, 2, 3]
    assert [r["error"] for r in rows[:3]] == ["from the part", None, "from the part"]
    assert not pd.exists()


def test_part_bytes_hold_the_chunks_rows() -> None:
    """A worker's Part decodes to exactly the rows run_chunk returns (types included: ints stay
    ints, nulls stay nulls), and column types follow the values whatever their Python type."""
    import numpy as np
    import pyarrow as pa

    from geograsp.pipeline.batch import run_chunk, run_part
    from geograsp.pipeline.batch.store import _table

    spec = load_spec(ALLEGRO)
    part = run_part(spec, [3, 4], False, None)
    decoded = pa.ipc.open_file(pa.py_buffer(part.data)).read_all()
    assert (part.first_id, part.n_rows) == (3, 2)
    rows = _table(run_chunk(spec, [3, 4], False, None))
    untimed = [c for c in decoded.column_names if not c.startswith("t_")]
    assert decoded.schema == rows.schema
    assert decoded.select(untimed).to_pylist() == rows.select(untimed).to_pylist()
    assert [r["grasp_id"] for r in decoded.to_pylist()] == [3, 4]
    t = _table(
        [
            {"a": 1, "b": np.int64(2), "c": 1.5, "d": True, "e": None, "error": None},
            {"a": None, "b": 3, "c": np.float64(2), "d": False, "e": None, "error": None},
            {"a": 2, "b": 4, "c": 3, "d": 1, "f": np.bool_(True)},
        ]
    )
    types = {f.name: str(f.type) for f in t.schema}
    assert types == {
        "f": "bool",
        "a": "int64",
        "b": "int64",
        "c": "double",
        "d": "string",
        "e": "double",
        "error": "string",
    }
    assert t.column("a").to_pylist() == [1, None, 2]
    assert t.column("d").to_pylist() == ["True", "False", "1"]


def test_dask_path_equals_local(tmp_path: Path) -> None:
    """The same chunks on a LocalCluster of two worker processes (the spec and the parts cross
    process boundaries, as on a real cluster) give the local table, to the last bit.

    The local table comes from a fresh process, as the cluster's workers are: coal's EPA
    depends in its last digits on the queries run before it in a process (after one
    cylinder-box query of the Baxter scene the next box-cylinder distance moves by 4e-13), so
    a table made in this test process would match only when no earlier test asked coal
    anything (docs/batch.md states the condition)."""
    distributed = pytest.importorskip("distributed")
    spec = load_spec(ALLEGRO)
    local = tmp_path / "local.parquet"
    cli = [sys.executable, "-m", "geograsp", "batch", str(ALLEGRO), "--out", str(local)]
    subprocess.run(
        [*cli, "--limit", "6", "--workers", "1"],
        check=True,
        capture_output=True,
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_batch(
            spec,
            tmp_path / "dask.parquet",
            limit=6,
            scheduler=cluster.scheduler_address,
            chunk_size=2,
            quiet=True,
        )
    assert _table(local) == _table(tmp_path / "dask.parquet")


def test_columns_and_simulation(tmp_path: Path) -> None:
    rows, _ = run_batch(
        load_spec(ALLEGRO), tmp_path / "s.parquet", limit=4, simulate=True, quiet=True
    )
    r = next(r for r in rows if r["status"] == "ok")
    for k in (
        "contact_set",
        "force_closure",
        "grasp_margin_relative",
        "squeeze_margin_relative",
        "squeeze_max_along_reference",
        "plant",
        "outcome",
        "friction_margin_min_relative",
        "object_translation_max",
        "object_rotation_max",
        "grasp_id",
        "seed",
        "radius",
        "length",
        "mass",
        "pos_x",
        "status",
        "error",
        "dim_ker_J",
        "dim_ker_JT",
        "dim_ker_G",
        "dim_ker_GT",
        "dim_internal_forces",
        "dim_coordinated",
        "defective",
        "H1",
        "H2",
        "decoupling_solvable",
        "stiffness_repair_change",
        "spectral_abscissa",
        "e_uc_max",
        "tracking_error",
        "t_model",
        "t_analysis",
        "t_synthesis",
        "t_simulation",
    ):
        assert k in r, k
    assert r["spectral_abscissa"] < 0 and r["tracking_error"] < 0.1
    assert np.isfinite(r["t_model"]) and r["t_simulation"] > 0
    # the family holds power grasps (no rigid-body motion left) and fingertip-and-palm ones
    # (coordinated rigid-body motions): grasp 3 draws the second set
    by_set = {x["contact_set"]: x for x in rows if x["status"] == "ok"}
    assert by_set[0]["dim_coordinated"] == 0 and by_set[1]["dim_coordinated"] > 0
    summary = summarize(rows, 1.0)
    assert summary.force_closure == sum(bool(x["force_closure"]) for x in rows)
    assert summary.outcomes is not None and sum(summary.outcomes.values()) == len(rows)
    assert "in force closure" in summary.format() and "simulated: " in summary.format()
    pens = sorted(x["penetration_max"] for x in rows)
    assert summary.penetration == Penetration(float(np.median(pens)), pens[-1])
    assert f"deepest {pens[-1] * 1e3:.2f} mm" in summary.format()
    for x in rows:
        assert x["outcome"] in ("held", "slipped", "separated", "diverged")
        assert x["force_closure"] == (x["grasp_margin_relative"] > 1e-6)
        if x["force_closure"]:  # the optimal squeeze never does worse than the preload alone
            assert x["squeeze_margin_relative"] >= x["grasp_margin_relative"] - 1e-7
    # text columns stay text in a batch without failures
    schema = pq.read_schema(tmp_path / "s.parquet")
    assert all(r["error"] is None for r in rows)
    assert str(schema.field("error").type) == "string"
    assert str(schema.field("status").type) == "string"


def test_bad_specs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("base: ../x.yaml\ncount: 3\nsed: 1\n")
    with pytest.raises(InputError, match=r"sed: got an unknown key,.*did you mean .seed."):
        load_spec(f)
    f.write_text(f"base: {ROOT / 'urdf/scenes/allegro_cylinder.yaml'}\ncount: -2\n")
    with pytest.raises(InputError, match="count: got -2, expected a whole number"):
        load_spec(f)
    assert main(["batch", str(f), "--out", str(tmp_path / "o.parquet")]) == 2
    assert "count: got -2" in capsys.readouterr().err
    assert main(["batch", str(ALLEGRO), "--out", str(tmp_path / "o.csv")]) == 2
    # the base scene gets the scene file's checks: one line, exit code 2, no traceback
    base = tmp_path / "base.yaml"
    f.write_text("base: base.yaml\ncount: 2\n")
    base.write_text("robot: [unclosed\n")
    with pytest.raises(InputError, match=r"base: got base.yaml: invalid YAML at line 2,"):
        load_spec(f)
    assert main(["batch", str(f), "--out", str(tmp_path / "o.parquet")]) == 2
    assert "base: got base.yaml: invalid YAML" in capsys.readouterr().err
    base.write_text("- a list\n")
    with pytest.raises(InputError, match=r"base: got base.yaml: a list, not a mapping,"):
        load_spec(f)
    f.write_text("scenes: [unclosed\n")
    with pytest.raises(InputError, match=r"spec: got s.yaml: invalid YAML at line 2,"):
        load_spec(f)
    # what was given is quoted when it is the user's value, described when it is not
    ALLEGRO_SCENE = ROOT / "urdf/scenes/allegro_cylinder.yaml"
    for text, want in (
        ("scenes: 5\n", "scenes: got 5, expected a non-empty list"),
        ("scenes: [1, 2]\n", "scenes: got [1, 2], expected a non-empty list"),
        (f"base: {ALLEGRO_SCENE}\ncount: 2\nseed: [1, 2]\n", "seed: got a list, expected a whole"),
        (f"base: {ALLEGRO_SCENE}\ncount: 2\nseed: list\n", "seed: got 'list', expected a whole"),
    ):
        f.write_text(text)
        with pytest.raises(InputError, match=re.escape(want)):
            load_spec(f)


def _closed_distance(data: dict, base: Path, joints: set[str]) -> float:
    """Smallest signed distance [m] from the geometries the named joints carry to the object,
    at the scene's q0, by coal's full query (witness points): a path independent of the
    closing rule's distance-only queries."""
    import pinocchio as pin

    from geograsp.model.coal_distance import _distance
    from geograsp.model.geometry import _geom_placement, _set_q0, object_geometry
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene

    scene = parse_scene(data, base)
    robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
    m, cm = robot._model, robot._collision
    d = m.createData()
    pin.forwardKinematics(m, d, _set_q0(robot, scene))
    og = object_geometry(scene)
    oMo = pin.SE3(scene.object.rotation, scene.object.position)
    ids = {m.getJointId(n) for n in joints}
    return min(
        _distance(g.geometry, _geom_placement(robot, d, i), og, oMo)[0]
        for i, g in enumerate(cm.geometryObjects)
        if g.parentJoint in ids
    )


def test_closing_rule_finds_the_touching_angle() -> None:
    """Every closed joint ends at its open value, at its limit, or where its link (or, when
    that never touches, what it moves) is exactly `penetration` inside the object (a link
    inside at the open value having opened on until it touches), measured
    with coal's full query (witness points), an independent path from the closing's own
    distance-only queries."""
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene
    from geograsp.pipeline.batch import generate
    from geograsp.pipeline.batch.generate import _close_joints

    spec = load_spec(ALLEGRO)
    assert spec.closing is not None
    pen = spec.closing["penetration"]
    target = spec.base_data["robot"]["q0"]
    inside = backed = 0
    for gid in range(6):
        data, _ = generate(spec, gid)
        angles = _close_joints(data, spec, spec.base).angles
        scene = parse_scene(data, spec.base)
        m = load_robot(scene.robot.urdf, scene.robot.name, collision=True)._model
        for name, theta in angles.items():
            j = m.joints[m.getJointId(name)]
            ends = (
                spec.closing["joints"][name],
                m.lowerPositionLimit[j.idx_q],
                m.upperPositionLimit[j.idx_q],
            )
            if min(abs(theta - e) for e in ends) < 1e-9:
                continue
            dist = _closed_distance(data, spec.base, {name})
            if dist > -pen + 2e-6:  # its own link never touches: what it moves stops it
                sub = {m.names[k] for k in m.subtrees[m.getJointId(name)]}
                dist = _closed_distance(data, spec.base, sub)
            # Brent's xtol 1e-5 rad moves a phalanx point by at most ~1 µm
            assert abs(dist + pen) < 2e-6, (gid, name, dist)
            inside += 1
            # a link inside at its open value opened on, away from the closing direction
            open_value = spec.closing["joints"][name]
            backed += (theta - open_value) * (target.get(name, open_value) - open_value) < 0
    assert inside >= 20  # most joints close onto the object
    assert backed >= 1  # grasp 3's distal index phalanx (it stayed open, inside, before)


def test_cli_batch_uses_every_core_by_default(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without --workers the CLI runs one local worker per available core."""
    import geograsp.pipeline.batch.execute as batch

    seen: list[int] = []
    real = batch._execute

    def spy(spec, chunks, workers, *rest):  # type: ignore[no-untyped-def]
        seen.append(workers)
        return real(spec, chunks, workers, *rest)

    monkeypatch.setattr(batch, "_execute", spy)
    out = tmp_path / "r.parquet"
    assert main(["batch", str(ALLEGRO), "--out", str(out), "--limit", "3"]) == 0
    assert "3 grasps: 3 ok" in capsys.readouterr().out
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert seen == [max(1, cores or 1)]
    assert (
        main(
            [
                "batch",
                str(ALLEGRO),
                "--out",
                str(tmp_path / "s.parquet"),
                "--limit",
                "1",
                "--workers",
                "1",
                "--record",
                str(tmp_path / "rec"),
            ]
        )
        == 0
    )
    assert seen[-1] == 1
    # the recordings are named, as every command that writes them names them
    assert f"recordings: {tmp_path / 'rec'} (grasp_NNNNNN.rrd" in capsys.readouterr().out
    assert (tmp_path / "rec" / "grasp_000000.rrd").exists()


def test_a_full_disk_is_one_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A part that cannot be written (disk full) stops the batch with one line naming --out;
    the parts committed before it stay, and the re-run resumes from them."""
    import errno

    import geograsp.pipeline.batch.execute as batch  # where the parts are written

    real = batch._atomic_write_bytes
    calls = []

    def full_after_one(data: bytes, path: Path) -> None:
        calls.append(path)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(data, path)

    monkeypatch.setattr(batch, "_atomic_write_bytes", full_after_one)
    out = tmp_path / "r.parquet"
    with pytest.raises(InputError, match=r"^out: .*room to write its parts \(No space left"):
        run_batch(load_spec(ALLEGRO), out, limit=4, chunk_size=2, quiet=True)
    assert finished_ids(out) == {0, 1}
    monkeypatch.setattr(batch, "_atomic_write_bytes", real)
    rows, _ = run_batch(load_spec(ALLEGRO), out, limit=4, chunk_size=2, quiet=True)
    assert [r["grasp_id"] for r in rows] == [0, 1, 2, 3]


def test_spec_mistakes_every_grasp_shares_fail_before_the_batch(tmp_path: Path) -> None:
    """A closing joint the robot does not have, or a contact rule no scene accepts, is one
    error up front (it was a failed row for every grasp, all with the same cause)."""
    import yaml

    data = yaml.safe_load(ALLEGRO.read_text())
    data["closing"]["joints"]["joint_99"] = 0.0
    spec = _allegro_spec(tmp_path, closing=data["closing"])
    out = tmp_path / "r.parquet"
    with pytest.raises(InputError, match=r"^closing.joints: got 'joint_99', expected a joint"):
        run_batch(load_spec(spec), out, limit=3, quiet=True)
    assert not out.exists() and not parts_dir(out).exists()
    # a spec-level value the generator reads is checked with the spec
    bad_pen = _allegro_spec(tmp_path, closing=dict(data["closing"], penetration=[1]))
    with pytest.raises(InputError, match=r"^closing.penetration: got .*expected a number"):
        load_spec(bad_pen)
    # the same for the scene structure every grasp shares
    power = data["contact_sets"][0]
    contacts = dict(power, auto=dict(power["auto"], threshold=-1))
    bad = _allegro_spec(tmp_path, contacts=contacts, contact_sets=None)
    with pytest.raises(InputError, match=r"^contacts.auto.threshold: got -1"):
        run_batch(load_spec(bad), out, limit=3, quiet=True)
    # each alternative contact set is checked, named by its place in the list
    bad = _allegro_spec(tmp_path, contact_sets=[power, contacts])
    with pytest.raises(InputError, match=r"^contact_sets\[1\].auto.threshold: got -1"):
        run_batch(load_spec(bad), out, limit=3, quiet=True)
    both = _allegro_spec(tmp_path, contacts=power)
    with pytest.raises(InputError, match=r"^contact_sets: .*expected one of them"):
        load_spec(both)


def test_approach_rests_the_object_on_its_link(tmp_path: Path) -> None:
    """`closing.approach`: with every closing joint open, the object moved along the direction
    by the offset the row reports leaves the approach link exactly `penetration` inside it,
    measured with coal's full query (witness points), independent of the approach's own
    distance-only queries; its mistakes are one line naming the key."""
    import pinocchio as pin
    import yaml

    from geograsp.model.coal_distance import _distance
    from geograsp.model.geometry import _geom_placement, _set_q0, object_geometry
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene
    from geograsp.pipeline.batch import generate
    from geograsp.pipeline.batch.evaluate import evaluate
    from geograsp.pipeline.batch.generate import _close_joints

    spec = load_spec(ALLEGRO)
    assert spec.closing is not None
    ap, pen = spec.closing["approach"], spec.closing["penetration"]
    u = np.asarray(ap["direction"])
    moved = 0
    for gid in range(5):
        data, _ = generate(spec, gid)
        drawn = np.array(data["object"]["pose"]["position"])
        closed = _close_joints(data, spec, spec.base)
        assert closed.approach is not None
        at = np.array(data["object"]["pose"]["position"])
        np.testing.assert_allclose(at, drawn + closed.approach * u, rtol=0, atol=1e-12)
        data["robot"]["q0"].update(spec.closing["joints"])  # the fingers open again
        scene = parse_scene(data, spec.base)
        robot = load_robot(scene.robot.urdf, scene.robot.name, collision=True)
        m, cm = robot._model, robot._collision
        d = m.createData()
        pin.forwardKinematics(m, d, _set_q0(robot, scene))
        oMo = pin.SE3(scene.object.rotation, scene.object.position)
        dist = min(
            _distance(g.geometry, _geom_placement(robot, d, i), object_geometry(scene), oMo)[0]
            for i, g in enumerate(cm.geometryObjects)
            if m.frames[g.parentFrame].name == ap["link"]
        )
        assert abs(dist + pen) < 2e-6, (gid, dist)  # Brent's xtol is 1 µm
        moved += abs(closed.approach) > 1e-4
    assert moved >= 3  # the drawn poses did not already touch
    assert evaluate(spec, 0)["approach_offset"] == pytest.approx(
        _close_joints(generate(spec, 0)[0], spec, spec.base).approach, abs=0
    )
    base = yaml.safe_load(ALLEGRO.read_text())["closing"]
    for change, msg in (
        ({"direction": [0, 0, 0]}, r"^closing.approach.direction: got \[0, 0, 0\], expected a non"),
        ({"travel": -1}, r"^closing.approach.travel: got -1"),
        ({"side": 1}, r"^closing.approach.side: got an unknown key,"),
    ):
        bad = _allegro_spec(tmp_path, closing=dict(base, approach=dict(base["approach"], **change)))
        with pytest.raises(InputError, match=msg):
            load_spec(bad)
    bad = _allegro_spec(tmp_path, closing=dict(base, approach=dict(base["approach"], link="x")))
    with pytest.raises(
        InputError, match=r"^closing.approach.link: got 'x', expected a link .*palm"
    ):
        run_batch(load_spec(bad), tmp_path / "r.parquet", limit=2, quiet=True)
    # a pose the link cannot reach within the travel is that grasp's failed row
    far = _allegro_spec(tmp_path, closing=dict(base, approach=dict(base["approach"], travel=0.001)))
    row = evaluate(load_spec(far), 0)
    assert row["status"] == "failed" and row["error"].startswith("model: closing.approach: ")
    # a reversed direction never pushes the object through the link to its far side: grasp 0
    # is drawn with the palm inside (its offset above is negative), grasp 4 clear of it
    rev = dict(base["approach"], direction=[1.0, 0.0, 0.0], travel=0.3)
    rows = [evaluate(load_spec(_allegro_spec(tmp_path, closing=dict(base, approach=rev))), g)
            for g in (0, 4)]  # fmt: skip
    assert rows[0]["error"].startswith("model: closing.approach.direction: ")
    assert rows[1]["error"].startswith("model: closing.approach: got link palm_link 0.")
    # approach: null is no approach (as the JSON Schema allows)
    none = load_spec(_allegro_spec(tmp_path, closing=dict(base, approach=None)))
    assert none.closing is not None and "approach" not in none.closing
    # a scene list runs its files as they are: generator keys beside it are refused
    listed = tmp_path / "list.yaml"
    listed.write_text(yaml.safe_dump({"scenes": [str(ROOT / "urdf/scenes/planar_squeeze.yaml")],
                                      "closing": base}))  # fmt: skip
    with pytest.raises(InputError, match=r"^closing: got a generator key beside scenes: \[...\],"):
        load_spec(listed)


def test_a_joint_whose_own_links_never_touch_closes_until_what_it_moves_does() -> None:
    """The arm family's elbow (panda_joint4): its own body never reaches the cylinder, so it
    closes until anything it moves (forearm, wrist, hand) is `penetration` inside; it used to
    close to its limit, -3.07 rad, with the wrist 40-180 mm inside the object."""
    from geograsp.model.robot import load_robot
    from geograsp.model.scene import parse_scene
    from geograsp.pipeline.batch import generate
    from geograsp.pipeline.batch.generate import _close_joints

    spec = load_spec(ARM)
    assert spec.closing is not None
    pen = spec.closing["penetration"]
    for gid in range(4):
        data, _ = generate(spec, gid)
        theta = _close_joints(data, spec, spec.base).angles["panda_joint4"]
        scene = parse_scene(data, spec.base)
        m = load_robot(scene.robot.urdf, scene.robot.name, collision=True)._model
        j = m.joints[m.getJointId("panda_joint4")]
        assert m.lowerPositionLimit[j.idx_q] + 0.1 < theta < spec.closing["joints"]["panda_joint4"]
        subtree = {m.names[k] for k in m.subtrees[m.getJointId("panda_joint4")]}
        assert abs(_closed_distance(data, spec.base, subtree) + pen) < 2e-6, gid


def test_closing_a_mimic_leader_moves_its_followers(tmp_path: Path) -> None:
    """On the adaptive gripper (right_proximal mimics left_proximal, k = 1, c = 0) closing the
    leader sets the follower to the same angle, the generated scene parses and builds (its q0
    is consistent with the mimic), and the closed angle is where the first of *both* fingers'
    proximal links touches; closing the follower is one line naming its leader."""
    from geograsp.model import build_model, parse_scene
    from geograsp.pipeline.batch import generate
    from geograsp.pipeline.batch.generate import _close_joints

    spec_text = textwrap.dedent(
        f"""
        base: {ROOT / "urdf/scenes/adaptive_gripper_cylinder.yaml"}
        count: 3
        seed: 2
        object:
          shape: cylinder
          radius: [0.025, 0.028]
          length: [0.04, 0.04]
          mass: [0.1, 0.1]
        closing:
          joints: {{left_proximal: -0.3}}
          penetration: 0.001
        """
    )
    f = tmp_path / "g.yaml"
    f.write_text(spec_text)
    spec = load_spec(f)
    touched = 0
    for gid in range(3):
        data, _ = generate(spec, gid)
        angles = _close_joints(data, spec, spec.base).angles
        assert set(angles) == {"left_proximal", "right_proximal"}
        assert angles["right_proximal"] == angles["left_proximal"]
        if min(abs(angles["left_proximal"] - e) for e in (-0.3, -0.5, 1.8)) < 1e-9:
            continue  # at its open value or a limit (URDF: -0.5..1.8): no touch to check
        gm = build_model(parse_scene(data, spec.base))  # q0 agrees with the mimic
        assert len(gm.contacts) == 5
        # the first of both fingers to touch stops the leader
        dist = _closed_distance(data, spec.base, set(angles))
        assert abs(dist + 0.001) < 2e-6, (gid, dist)
        touched += 1
    assert touched >= 2
    f.write_text(spec_text.replace("left_proximal: -0.3", "right_proximal: -0.3"))
    with pytest.raises(
        InputError, match=r"closing.joints: got 'right_proximal'.*follows left_proximal"
    ):
        run_batch(load_spec(f), tmp_path / "o.parquet", quiet=True)


def test_a_mistake_in_a_contact_set_is_named_as_the_spec_names_it(tmp_path: Path) -> None:
    """A misspelt contact model in either of the Allegro family's contact sets is one line
    naming `contact_sets[k]…` (the first grasp carries one of the sets, whose mistake was
    named `contacts.auto.model`, a key the spec does not have), before any grasp runs."""
    import yaml

    for k in (0, 1):
        sets = yaml.safe_load(ALLEGRO.read_text())["contact_sets"]
        sets[k]["auto"]["model"] = "hard_fingr"
        bad = load_spec(_allegro_spec(tmp_path, contact_sets=sets))
        with pytest.raises(InputError, match=rf"^contact_sets\[{k}\]\.auto\.model: got 'hard_fin"):
            run_batch(bad, tmp_path / f"o{k}.parquet", quiet=True)


def test_stage_means_are_those_of_the_grasps_this_run_evaluated(tmp_path: Path) -> None:
    """A resumed run's per-stage means count only the grasps it evaluated: earlier rows kept
    their own times (a simulated resume of a 42-row table read 'simulation 24 ms' for two
    grasps of about 500 ms each)."""
    rows = [{"grasp_id": i, "status": "ok", "t_simulation": 0.0} for i in range(40)]
    rows += [{"grasp_id": i, "status": "ok", "t_simulation": 0.5} for i in (40, 41)]
    assert summarize(rows, 1.0).stage_means["simulation"] == pytest.approx(1.0 / 42)
    s = summarize(rows, 1.0, evaluated=2, this_run={40, 41})
    assert s.stage_means["simulation"] == pytest.approx(0.5)
    assert summarize(rows, 1.0, evaluated=0, this_run=set()).stage_means["simulation"] == (
        pytest.approx(1.0 / 42)
    )


def test_failure_causes_group_by_measured_numbers_and_keep_names() -> None:
    """Failures group by their cause with the measured numbers blanked out, but the digits that
    name something stay: the summary of the arm family had read 'H# and H# fail (Theorem #)
    … eigenvalu', cut inside a word."""
    text = (
        "synthesis: decoupled internal-force control is not possible: H1 and H2 fail "
        "(Theorem 1) and the fixed internal eigenvalues of V* are unstable (V* test)"
    )
    assert failure_cause(text) == text
    a = failure_cause("lqr: margin 9.74 at -1.2e-3 on link2 of 12 contacts [1, 2]: got 5")
    b = failure_cause("lqr: margin 0.5 at 3e+2 on link2 of 7 contacts [3]: got 'x'")
    assert a == b == "lqr: margin # at # on link2 of # contacts [#]"
    long = failure_cause("model: " + "word " * 60)
    assert len(long) <= 162 and long.endswith("word …")
    # complex eigenvalues are numbers too, and a list of them one (the summary had printed
    # 'the eigenvalue(s) #, #-#.351e-07j, #+#.351e-07j, …')
    c = failure_cause("the eigenvalue(s) 1.2e-07, -3.4-5.351e-07j, -3.4+5.351e-07j cannot move")
    d = failure_cause("the eigenvalue(s) -2-1j, 0.5+2.5j cannot move")
    assert c == d == "the eigenvalue(s) #, … cannot move"
    # a number before a full stop is masked whole, the stop kept
    assert failure_cause("margin 1e-07. then 0.5. more") == "margin #. then #. more"


def test_the_summary_shows_a_failure_group_with_its_numbers() -> None:
    """A group of failures is printed with the numbers its failures share written out and a
    varying one as its range (the summary had printed 'moves freely in # direction(s)'); a
    list of eigenvalues stays '#, …'."""
    rows = [
        {"status": "failed", "error": f"synthesis: moves freely in {n} direction(s) on link2"}
        for n in (2, 3, 1)
    ]
    rows += [{"status": "failed", "error": "lqr: margin 0.5 at 12 contacts: got 'x'"}] * 2
    ev = ("1e-7, -3.4-5.3e-7j", "-2-1j, 0.5+2.5j")
    rows += [{"status": "failed", "error": f"the eigenvalue(s) {e} cannot move"} for e in ev]
    # the arm family's own message, longer than the 160 characters a cause is cut to (the cut
    # had blanked its numbers again)
    long = (
        "synthesis: decoupled internal-force control is not possible: H1 fails (Theorem 1) and "
        "the object moves freely in {} direction(s) no contact resists (ker Gᵀ): eigenvalues 0 "
        "that no input moves, so no feedback stabilizes the grasp"
    )
    rows += [{"status": "failed", "error": long.format(n)} for n in (3, 3, 1)]
    s = summarize(rows, 1.0)
    cut = long.format("1–3")[:160].rsplit(" ", 1)[0] + " …"
    assert s.failures_by_cause == {
        "synthesis: moves freely in 1–3 direction(s) on link2": 3,
        "lqr: margin 0.5 at 12 contacts": 2,
        "the eigenvalue(s) #, … cannot move": 2,
        cut: 3,
    }
    assert "  failed (3): synthesis: moves freely in 1–3 direction(s) on link2" in s.format()
    assert "moves freely in 1–3 direction(s) no contact resists" in cut


def test_object_dimensions_belong_to_the_shape_and_default_only_from_the_same_shape(
    tmp_path: Path,
) -> None:
    """A dimension key of another shape is a mistake naming it (``radius`` beside ``shape:
    box`` was ignored and every box drawn 0.1 m on a side); a missing dimension is the base
    scene's when its object has the same shape, and an error naming it otherwise; a negative
    pose half-width is refused."""
    from geograsp.pipeline.batch import generate

    obj = {"shape": "box", "radius": [0.03, 0.04], "mass": 0.2}
    with pytest.raises(InputError, match=r"^object\.radius: got a dimension of another shape"):
        load_spec(_allegro_spec(tmp_path, object=obj))
    obj = {"shape": "cylinder", "size_x": 0.1}
    with pytest.raises(InputError, match=r"^object\.size_x: .*expected the dimensions of a cyl"):
        load_spec(_allegro_spec(tmp_path, object=obj))
    with pytest.raises(InputError, match=r"^object\.size_x: got nothing, .*object is a cylinder"):
        load_spec(_allegro_spec(tmp_path, object={"shape": "box"}))
    spec = load_spec(_allegro_spec(tmp_path, object={"shape": "cylinder", "length": 0.2}))
    base_radius = spec.base_data["object"]["shape"]["radius"]
    assert generate(spec, 0)[1]["radius"] == base_radius
    pose = {"position": {"center": [0.05, 0.0, 0.0], "half_width": [-0.002, 0.0, 0.0]}}
    with pytest.raises(InputError, match=r"^pose\.position\.half_width: got .*3 numbers ≥ 0"):
        load_spec(_allegro_spec(tmp_path, pose=pose))


def test_a_base_pose_given_by_quaternion_is_kept(tmp_path: Path) -> None:
    """A base scene whose object pose is a quaternion (the Allegro cylinder turned 90° about x):
    a spec that spreads only the position keeps that orientation (it was replaced by rpy
    [0, 0, 0]: the object turned silently), the drawn rpy columns read its roll π/2, and an rpy
    rule without a centre spreads around it."""
    import yaml

    from geograsp.pipeline.batch.generate import generate

    base = yaml.safe_load((ROOT / "urdf/scenes/allegro_cylinder.yaml").read_text())
    q = [float(np.sin(np.pi / 4)), 0.0, 0.0, float(np.cos(np.pi / 4))]
    base["object"]["pose"] = {"position": base["object"]["pose"]["position"], "quaternion": q}
    base["robot"]["name"] = base["robot"].get("name", "allegro_right_hand")
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    spec_text = (
        "base: base.yaml\ncount: 2\nseed: 7\npose:\n  position: {half_width: [0.001, 0, 0]}\n"
    )
    (tmp_path / "spec.yaml").write_text(spec_text)
    data, params = generate(load_spec(tmp_path / "spec.yaml"), 0)
    assert data["object"]["pose"]["quaternion"] == q and "rpy" not in data["object"]["pose"]
    assert params["rpy_x"] == pytest.approx(np.pi / 2) and params["rpy_z"] == pytest.approx(0.0)
    (tmp_path / "spec.yaml").write_text(spec_text + "  rpy: {half_width: [0, 0, 0.1]}\n")
    data, params = generate(load_spec(tmp_path / "spec.yaml"), 0)
    assert "quaternion" not in data["object"]["pose"]
    roll, pitch, yaw = data["object"]["pose"]["rpy"]
    assert roll == pytest.approx(np.pi / 2) and pitch == pytest.approx(0.0, abs=1e-12)
    assert 0 < abs(yaw) <= 0.1


def test_a_closing_open_value_outside_the_joints_limits_is_refused() -> None:
    """An open value the joint cannot take (the Allegro thumb at −0.2 rad, limit −0.162: the
    shipped family had it, and 208 of its 400 grasps left the thumb beyond its limit) is one
    error naming the joint before any grasp runs."""
    import dataclasses

    from geograsp.pipeline.batch.generate import _check_generator

    spec = load_spec(ALLEGRO)
    closing = {**spec.closing, "joints": {**spec.closing["joints"], "joint_15.0": -0.2}}
    with pytest.raises(InputError, match=r"closing\.joints\.joint_15\.0: got -0.2, .*limits"):
        _check_generator(dataclasses.replace(spec, closing=closing))
    _check_generator(spec)


def test_an_infeasible_repair_is_called_infeasible_as_the_reference_says() -> None:
    """Arm-family grasps 1 and 17 (three hard fingers, three coordinated rigid-body motions):
    no SPD stiffness makes H2 hold. The direct Clarabel program had run to its iteration limit
    ("solver failed: MaxIterations", on the redundant rows of H2's equality) where the cvxpy
    statement, the reference, says infeasible; now both say infeasible."""
    from geograsp.analysis.analyze import analyze
    from geograsp.analysis.repair import repair_stiffness
    from geograsp.model import build_model, parse_scene
    from geograsp.pipeline.batch.generate import _close_joints, generate

    spec = load_spec(ROOT / "urdf/batches/arm_cylinders.yaml")
    for i in (1, 17):
        data, _ = generate(spec, i)
        _close_joints(data, spec, spec.base)
        gm = build_model(parse_scene(data, spec.base))
        lin = gm.linearize()
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes, repair=False)
        for solver in ("clarabel", "cvxpy"):
            r = repair_stiffness(lin, a.rigid.Gamma_uc, sizes, solver=solver)
            assert r.K is None and r.status.startswith("infeasible"), (i, solver, r.status)
