"""Untrusted input: a corpus of bad URDF, scene and batch files (built here). Each gives its
exact error class, exit code 2 and one line naming the problem, within seconds, and nothing from
files outside the allowed folders appears in any output."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from corpus import chain_urdf

from geograsp.errors import InputError, RobotError, SceneError
from geograsp.model import build_model, load_scene, parse_scene
from geograsp.model.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
SECRET = "geograsp-secret-7f3a9c"

GOOD_ROBOT = """<?xml version="1.0"?>
<robot name="r">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.5"/><geometry><box size="0.1 0.1 1.0"/></geometry></collision>
    {visual}</link>
  <joint name="j" type="revolute"><parent link="base"/><child link="l1"/>{origin}
    <axis xyz="{axis}"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {extra}
</robot>
"""


def robot_text(visual: str = "", origin: str = "", axis: str = "0 0 1", extra: str = "") -> str:
    return GOOD_ROBOT.format(visual=visual, origin=origin, axis=axis, extra=extra)


def scene_for(urdf: Path, folder: Path) -> Path:
    s = folder / "scene.yaml"
    s.write_text(
        f"robot: {{urdf: {urdf.name}}}\n"
        "object: {mass: 1.0, shape: {type: sphere, radius: 0.05},"
        " pose: {position: [0.1, 0, 0.5]}, gravity: false}\n"
        "contacts: [{link: l1, point: [0.05, 0, 0.5], normal: [1, 0, 0]}]\n"
    )
    return s


def cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "geograsp.pipeline.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture()
def secret(tmp_path: Path) -> Path:
    outside = tmp_path / "outside"
    outside.mkdir()
    f = outside / "secret.txt"
    f.write_text(SECRET + "\n")
    return f


BAD_URDFS = {
    "billion_laughs": (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [\n'
        + "".join(
            f' <!ENTITY l{i} "{"&l" + str(i - 1) + ";" if i else "lol"}'
            f'{("&l" + str(i - 1) + ";") * 9 if i else ""}">\n'
            for i in range(10)
        )
        + ']>\n<robot name="&l9;"><link name="base"/></robot>\n',
        "without DTD or entity declarations",
    ),
    "xxe": (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret}">]>\n'
        '<robot name="r"><link name="&x;"/></robot>\n',
        "without DTD or entity declarations",
    ),
    "truncated": (
        '<?xml version="1.0"?>\n<robot name="r"><link name="base"><collis',
        "well-formed XML",
    ),
    "not_robot": ('<?xml version="1.0"?>\n<model name="r"/>\n', "a <robot> root element"),
    "nan_origin": (robot_text(origin='<origin xyz="nan 0 0"/>'), "finite numbers"),
    "inf_mass": (robot_text().replace('<mass value="1"/>', '<mass value="inf"/>'), "finite"),
    "zero_axis": (robot_text(axis="0 0 0"), "a non-zero axis"),
    "duplicate_link": (robot_text(extra='<link name="l1"/>'), "unique link names"),
    "cycle": (
        robot_text(
            extra='<link name="l2"/><joint name="k" type="fixed"><parent link="l1"/>'
            '<child link="l2"/></joint><joint name="m" type="fixed">'
            '<parent link="l2"/><child link="base"/></joint>'
        ),
        "one parent joint per link|a tree of links|exactly one root",
    ),
    "dangling_joint": (
        robot_text(
            extra='<joint name="k" type="fixed"><parent link="l1"/><child link="ghost"/></joint>'
        ),
        "existing parent and child links",
    ),
    "mesh_escape": (
        robot_text(
            visual='<visual><geometry><mesh filename="../../../../etc/hostname"/>'
            "</geometry></visual>"
        ),
        "a path inside the URDF's folder",
    ),
    "mesh_absolute": (
        robot_text(visual='<visual><geometry><mesh filename="{secret}"/></geometry></visual>'),
        "a path inside the URDF's folder",
    ),
    "mesh_file_uri": (
        robot_text(
            visual='<visual><geometry><mesh filename="file://{secret}"/></geometry></visual>'
        ),
        "a path inside the URDF's folder",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_bad_urdf(case: str, tmp_path: Path, secret: Path) -> None:
    text, expected = BAD_URDFS[case]
    folder = tmp_path / "robot"
    folder.mkdir()
    urdf = folder / "r.urdf"
    urdf.write_text(text.replace("{secret}", str(secret)))
    with pytest.raises(RobotError) as ei:
        load_robot(urdf=urdf, collision=True)
    import re

    assert re.search(expected, str(ei.value)), str(ei.value)
    scene = scene_for(urdf, folder)
    r = cli("model", str(scene))
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("geograsp: error: ")
    assert "r.urdf" in r.stderr  # the message names the file
    assert SECRET not in r.stdout + r.stderr


def test_random_bytes_and_pinocchio_noise(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    for k, blob in enumerate(
        [
            rng.bytes(4096),
            b"<robot name='r'><link name='a'/><joint name='j' "
            b"type='revolute'><parent link='a'/><child link='b'/></joint>"
            b"</robot>",
        ]
    ):
        folder = tmp_path / f"r{k}"
        folder.mkdir()
        urdf = folder / "r.urdf"
        urdf.write_bytes(blob)
        r = cli("model", str(scene_for(urdf, folder)))
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr


def test_enormous_files_fail_fast(tmp_path: Path) -> None:
    import time

    folder = tmp_path / "big"
    folder.mkdir()
    urdf = folder / "r.urdf"
    with open(urdf, "wb") as fh:
        fh.truncate(60 * 1024 * 1024)  # sparse: 60 MB of zeros
    t0 = time.perf_counter()
    with pytest.raises(RobotError, match="at most"):
        load_robot(urdf=urdf)
    scene = folder / "huge.yaml"
    scene.write_text("# " + "x" * (2 * 1024 * 1024) + "\n")
    with pytest.raises(SceneError, match="at most"):
        load_scene(scene)
    assert time.perf_counter() - t0 < 5.0


@pytest.mark.parametrize(
    "text,field",
    [
        ("- 1\n- 2\n", r"scene: got s.yaml: a list, not a mapping, expected a mapping"),
        ("robot: !!python/object/apply:os.system ['echo hi']\n", "invalid YAML"),
        ("robot: {name: panda}\nobject: {mass: .nan}\ncontacts: []\n", "object.mass: got nan"),
        ("robt: {name: panda}\n", "robt: got an unknown key,.*did you mean 'robot'"),
        ("\x00\x01\x02", "invalid YAML|a mapping|readable UTF-8"),
        # a key given twice: YAML would keep the last silently (the contact's second stiffness)
        (
            "robot: {name: panda}\ncontacts:\n  - {link: a, stiffness: 1, stiffness: 5}\n",
            r"s.yaml: the key stiffness twice in one mapping \(lines 3 and 3\), expected each key",
        ),
        ("robot: {name: panda}\nrobot: {name: baxter}\n", r"key robot twice.*\(lines 1 and 2\)"),
        # aliases of one mapping are not duplicates (the same keys reached twice)
        ("a: &x {b: 1}\nc: *x\nd: [*x, *x]\n", "a mapping without any scene key"),
    ],
)
def test_bad_scene_files(tmp_path: Path, text: str, field: str) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(SceneError, match=field):
        build_model(load_scene(f))
    r = cli("model", str(f))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr


def test_scene_stiffness_inf(tmp_path: Path) -> None:
    import yaml

    data = yaml.safe_load((ROOT / "urdf/scenes/planar_squeeze.yaml").read_text())
    data["contacts"][0]["stiffness"] = float("inf")
    with pytest.raises(SceneError, match=r"contacts\[0\].stiffness: got inf"):
        parse_scene(data, ROOT / "urdf/scenes/planar_squeeze.yaml")


def test_bad_batch_file(tmp_path: Path) -> None:
    f = tmp_path / "b.yaml"
    f.write_text("scenes: [a.yaml]\nbase: x.yaml\n")
    r = cli("batch", str(f), "--out", str(tmp_path / "o.parquet"))
    assert r.returncode == 2 and "either a list of scenes or a generator" in r.stderr
    assert r.stderr.count("\n") == 1


def test_bad_scheduler_address(tmp_path: Path) -> None:
    """A malformed address, or one where no scheduler answers, is one line and exit 2 (it was
    an internal error after distributed's 30 s connect timeout)."""
    pytest.importorskip("distributed")
    import dask

    from geograsp.pipeline.batch import load_spec, run_batch

    spec = ROOT / "urdf/batches/allegro_cylinders.yaml"
    r = cli("batch", str(spec), "--out", str(tmp_path / "o.parquet"), "--scheduler", "nonsense")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "--scheduler: got 'nonsense', expected the address of a running Dask" in r.stderr
    with (
        dask.config.set({"distributed.comm.timeouts.connect": "0.5s"}),
        pytest.raises(InputError, match=r"scheduler: got 'tcp://127.0.0.1:1'"),
    ):
        run_batch(load_spec(spec), tmp_path / "p.parquet", scheduler="tcp://127.0.0.1:1", limit=2)


def test_unwritable_outputs_fail_before_the_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An output under a regular file cannot be created: one line naming the flag, exit 2,
    before any work (they were internal errors, after the run)."""
    from geograsp.pipeline.cli import main

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    bad = blocker / "sub"
    scene = str(ROOT / "urdf/scenes/planar_squeeze.yaml")
    spec = str(ROOT / "urdf/batches/allegro_cylinders.yaml")
    cases = [
        (["analyze", scene, "--record", str(bad / "x.rrd")], "--record"),
        (
            ["simulate", scene, "--controller", "decoupled", "--record", str(bad / "x.rrd")],
            "--record",
        ),
        (["demo", "--out", str(bad)], "--out"),
        (["batch", spec, "--out", str(bad / "r.parquet"), "--limit", "1"], "--out"),
        (
            [
                "batch",
                spec,
                "--out",
                str(tmp_path / "r.parquet"),
                "--limit",
                "1",
                "--record",
                str(bad),
            ],
            "--record",
        ),
    ]
    for argv, flag in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith(f"geograsp: error: {flag}: got ") and err.count("\n") == 1, err
        assert "expected a location geograsp can write to" in err
    assert not (tmp_path / "r.parquet").exists()


def test_output_into_a_closed_pipe_is_quiet() -> None:
    """`geograsp ... | head` closing the pipe early is the reader's choice, not an internal
    error: no message, exit 141 (128 + SIGPIPE)."""
    p = subprocess.Popen(
        [sys.executable, "-m", "geograsp.pipeline.cli", "paper"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before anything is printed
    err = p.stderr.read()
    assert p.wait(timeout=60) == 141
    assert err == ""


def _mutations(d: object, prefix: tuple[object, ...] = ()) -> list[tuple[object, ...]]:
    """Every key path of a YAML document."""
    out: list[tuple[object, ...]] = []
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else []
    for k, v in items:
        out.append((*prefix, k))
        out.extend(_mutations(v, (*prefix, k)))
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_fuzzed_batch_specs_fail_typed_or_in_their_rows(tmp_path: Path, seed: int) -> None:
    """Shipped batch specs with one or two values replaced by odd ones (seeded): each either
    runs, is refused with a typed error, or fails grasp by grasp with typed causes; never an
    untyped exception or an "internal error" row (this found an unchecked closing.penetration
    and a stiffness that overflowed eq. (1))."""
    import copy
    import random

    import yaml

    from geograsp.errors import GeograspError
    from geograsp.pipeline.batch import load_spec, run_batch

    odd = [None, True, 0, -1, 1e308, float("nan"), "x", [], [1, 2, 3], {"a": 1}, -0.5]
    rng = random.Random(seed)
    bases = []
    for fam in ("allegro_cylinders", "arm_cylinders"):
        d = yaml.safe_load((ROOT / f"urdf/batches/{fam}.yaml").read_text())
        d["base"] = str((ROOT / "urdf/batches" / d["base"]).resolve())
        bases.append(d)
    for i in range(12):
        d = copy.deepcopy(rng.choice(bases))
        paths = [p for p in _mutations(d) if p[0] != "base"]
        for _ in range(rng.randint(1, 2)):
            *head, last = rng.choice(paths)
            node = d
            try:
                for k in head:
                    node = node[k]
                node[last] = rng.choice(odd)
            except (KeyError, IndexError, TypeError):
                pass  # an earlier mutation replaced this path's parent
        f = tmp_path / f"s{i}.yaml"
        f.write_text(yaml.safe_dump(d, sort_keys=False))
        try:
            rows, _ = run_batch(load_spec(f), tmp_path / f"r{i}.parquet", limit=1, quiet=True)
        except GeograspError:
            continue
        assert all("internal error" not in (r["error"] or "") for r in rows), rows[0]["error"]


def test_pinocchio_trap_unreachable() -> None:
    """Adding a frame to the model a user gets does not touch the cached model or its Data."""
    import pinocchio as pin

    gm = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    m = gm.robot.model
    n0 = len(gm.robot.model.frames)
    for k in range(50):
        m.addFrame(pin.Frame(f"user{k}", 1, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert len(gm.robot.model.frames) == n0  # a copy was edited
    again = build_model(load_scene(ROOT / "urdf/scenes/planar_squeeze.yaml"))
    np.testing.assert_allclose(again.J, gm.J)
    from geograsp.model.plant import build_plant

    pl = build_plant(gm)
    pm = pl.model
    pm.addFrame(pin.Frame("user", 1, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert np.isfinite(pl.acceleration(pl.x0, np.zeros(pl.nv), pl.tau_o)).all()


def test_fuzz_mutated_scenes_in_a_subprocess() -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "fuzz_scenes.py"), "150"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "FUZZ OK" in r.stdout


def test_input_error_is_value_error() -> None:
    assert issubclass(SceneError, ValueError) and issubclass(RobotError, InputError)


# ------------------------------------------------------------------------------------------
# second round (#20): one reader for every file, bounded work, no echoed content


def test_a_file_that_is_not_a_scene_is_not_quoted(tmp_path: Path) -> None:
    """A scene path pointing at a secret file printed its first characters; now the error
    names the file's type, never its content."""
    p = tmp_path / "secret.yaml"
    p.write_text(f"{SECRET}:x:0:0:root:/root:/bin/bash\n")
    with pytest.raises(SceneError) as e:
        load_scene(p)
    assert SECRET not in str(e.value) and "not a mapping" in str(e.value)
    p.write_text(f"{SECRET}\n")
    with pytest.raises(SceneError) as e:
        load_scene(p)
    assert SECRET not in str(e.value) and "a str, not a mapping" in str(e.value)


def _nul(d: Path) -> Path:
    return Path(str(d / "a") + "\x00b.yaml")


def _fifo(d: Path) -> Path:
    os.mkfifo(d / "fifo.yaml")
    return d / "fifo.yaml"


def _loop(d: Path) -> Path:
    os.symlink(d / "loop.yaml", d / "loop.yaml")
    return d / "loop.yaml"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (_nul, "without a NUL byte"),
        (lambda d: Path("/dev/zero"), "a regular file"),
        (_fifo, "a regular file"),
        (_loop, "a regular file"),
    ],
    ids=["nul", "device", "fifo", "symlink-loop"],
)
def test_paths_that_are_not_regular_files(tmp_path: Path, make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SceneError, match=message):
        load_scene(make(tmp_path))


def test_yaml_bombs_are_refused_before_they_expand(tmp_path: Path) -> None:
    import time

    levels = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    levels += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(levels) + "\nrobot: {name: panda}\nsqueeze: *a8\n")
    deep = tmp_path / "deep.yaml"
    deep.write_text("squeeze: " + "[" * 10_000 + "]" * 10_000 + "\n")
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match="aliases"):
        load_scene(bomb)
    with pytest.raises(SceneError, match="nested deeper"):
        load_scene(deep)
    assert time.perf_counter() - t0 < 5.0


def test_a_400_digit_number_is_one_line(tmp_path: Path) -> None:
    import shutil

    shutil.copy(ROOT / "urdf" / "planar_squeeze.urdf", tmp_path / "planar_squeeze.urdf")
    base = (ROOT / "urdf" / "scenes" / "planar_squeeze.yaml").read_text()
    text = base.replace("../planar_squeeze.urdf", "planar_squeeze.urdf")
    p = tmp_path / "big.yaml"
    p.write_text(text + "squeeze: " + "9" * 400 + "\n")
    with pytest.raises(SceneError, match="squeeze: got a number of 400 digits,"):
        load_scene(p)


@pytest.mark.parametrize("seed", ["2**64", "'x'", "[1]", "-1", "true"])
def test_bad_seeds_are_one_line(tmp_path: Path, seed: str) -> None:
    from geograsp.pipeline.batch import load_spec

    value = str(2**64) if seed == "2**64" else seed
    scene = ROOT / "urdf" / "scenes" / "planar_squeeze.yaml"
    bodies = (f"scenes: [{scene}]\nseed: {value}\n", f"base: {scene}\ncount: 2\nseed: {value}\n")
    for body in bodies:
        spec = tmp_path / "s.yaml"
        spec.write_text(body)
        with pytest.raises(InputError, match=r"^seed: .*a whole number from 0 to 2\^63"):
            load_spec(spec)


def test_workers_are_bounded(tmp_path: Path) -> None:
    """48 workers for 8 grasps forked 48 processes (4.3 GB); now the count is checked against
    the cores, and never more processes than grasps are started."""
    from geograsp.pipeline.batch import execute, load_spec, run_batch

    spec = load_spec(ROOT / "urdf" / "batches" / "allegro_cylinders.yaml")
    with pytest.raises(InputError, match=r"^workers: got 4096, expected at most"):
        run_batch(spec, tmp_path / "a.parquet", workers=4096, limit=2, quiet=True)
    seen: list[int] = []
    real = execute._execute

    def spy(spec, chunks, workers, *rest):  # type: ignore[no-untyped-def]
        seen.append(workers)
        return real(spec, chunks, workers, *rest)

    execute._execute = spy  # type: ignore[assignment]
    try:
        workers = min(8, 4 * execute.available_cores())
        run_batch(spec, tmp_path / "b.parquet", workers=workers, limit=2, quiet=True)
    finally:
        execute._execute = real  # type: ignore[assignment]
    assert seen == [2]


def test_out_naming_a_directory_fails_before_the_work(tmp_path: Path) -> None:
    from geograsp.pipeline.batch import load_spec, run_batch

    d = tmp_path / "table.parquet"
    d.mkdir()
    spec = load_spec(ROOT / "urdf" / "batches" / "allegro_cylinders.yaml")
    with pytest.raises(InputError, match=r"^out: .*a table file path, not a directory"):
        run_batch(spec, d, limit=2, quiet=True)


def test_stale_temporaries_of_a_killed_write_are_removed(tmp_path: Path) -> None:
    """An interrupted final table write left '.NAME.tmp-PID' forever; the next run removes it
    (and leaves another table's, and a live process's, alone)."""
    from geograsp.pipeline.batch import load_spec, run_batch

    out = tmp_path / "t.parquet"
    dead = 2**22 + 12345  # above the default pid_max: no such process
    stale = tmp_path / f".t.parquet.tmp-{dead}"
    other = tmp_path / f".u.parquet.tmp-{dead}"
    live = tmp_path / f".t.parquet.tmp-{os.getppid()}"  # a running process (our parent)
    for f in (stale, other, live):
        f.write_bytes(b"partial")
    run_batch(
        load_spec(ROOT / "urdf" / "batches" / "allegro_cylinders.yaml"), out, limit=2, quiet=True
    )
    assert not stale.exists() and other.exists() and live.exists()


def test_a_subnormal_number_is_refused_where_the_scene_is_read(tmp_path: Path) -> None:
    """A denormal stiffness (5e-324) passed the scene reader and built a model whose analysis
    was meaningless; every number the reader takes is now 0 or a normal float."""
    import shutil

    shutil.copy(ROOT / "urdf" / "planar_squeeze.urdf", tmp_path / "planar_squeeze.urdf")
    base = (ROOT / "urdf" / "scenes" / "planar_squeeze.yaml").read_text()
    text = base.replace("../planar_squeeze.urdf", "planar_squeeze.urdf")
    p = tmp_path / "denormal.yaml"
    p.write_text(text.replace("stiffness: 1.0,", "stiffness: 5.0e-324,", 1))
    with pytest.raises(SceneError, match=r"^contacts\[0\]\.stiffness: got 5e-324, expected 0 or"):
        load_scene(p)


@pytest.mark.parametrize(
    ("n", "joint", "message"),
    [
        (102, "revolute", "101 degrees of freedom, expected at most 100 degrees of freedom"),
        (501, "fixed", "501 links, expected at most 500 links"),
    ],
)
def test_robot_size_is_bounded_before_pinocchio(
    tmp_path: Path, n: int, joint: str, message: str
) -> None:
    """Robots larger than any real one are refused by the check, before Pinocchio (whose Data
    took 8 GB for a 500-joint chain and whose parser crashed at 4,000 links): one line."""
    import time

    u = tmp_path / "big.urdf"
    u.write_text(chain_urdf(n, joint))
    t0 = time.perf_counter()
    with pytest.raises(RobotError, match=message):
        load_robot(u, None, collision=True)
    assert time.perf_counter() - t0 < 5.0


def test_cycle_check_is_linear(tmp_path: Path) -> None:
    """The cycle check walks each link once: 500 links and a cycle among the last ones."""
    import time

    text = chain_urdf(400, "fixed").replace("</robot>", "")
    text += '<joint name="back" type="fixed"><parent link="l399"/><child link="l0"/></joint>'
    u = tmp_path / "cycle.urdf"
    u.write_text(text + "</robot>")
    t0 = time.perf_counter()
    with pytest.raises(RobotError, match=r"cycle|root link"):
        load_robot(u, None, collision=True)
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("bom", [True, False])
def test_a_utf16_urdf_is_refused_unparsed(tmp_path: Path, bom: bool) -> None:
    """A UTF-16 file would hide a DTD from the byte scan: it is refused as not UTF-8, with or
    without a byte-order mark, before any XML parser reads it."""
    dtd = '<!DOCTYPE r [<!ENTITY a "aaaaaaaa">]>'
    text = f'<?xml version="1.0" encoding="UTF-16"?>{dtd}{robot_text()}'
    u = tmp_path / "u16.urdf"
    u.write_bytes(text.encode("utf-16" if bom else "utf-16-le"))
    with pytest.raises(RobotError, match="expected a UTF-8 XML file"):
        load_robot(u, None, collision=True)


def test_ros_package_path_adds_no_mesh_folders(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """``ROS_PACKAGE_PATH`` names a folder outside the allowed ones that holds the mesh a
    ``package://`` reference asks for: the robot does not load it (Pinocchio sees only the
    allowed package folders), so it fails as a missing mesh instead of reading the outside
    file."""
    outside = tmp_path / "outside" / "pkg"
    outside.mkdir(parents=True)
    (outside / "m.stl").write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )
    here = tmp_path / "robot"
    here.mkdir()
    mesh = '<collision><geometry><mesh filename="package://pkg/m.stl"/></geometry></collision>'
    u = here / "r.urdf"
    u.write_text(
        robot_text(
            extra=f'<link name="extra">{mesh}</link>'
            '<joint name="je" type="fixed"><parent link="l1"/>'
            '<child link="extra"/></joint>'
        )
    )
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "outside"))
    try:
        r = load_robot(u, None, collision=True)
    except RobotError:
        return  # refused: the outside mesh was not read
    names = [g.name for g in r.geometries]
    assert not any(n.startswith("extra") for n in names), names


def test_a_scheduler_address_that_is_not_dask_or_has_no_workers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scheduler without workers (the batch waited silently) and an HTTP server at the
    scheduler address (its reply made distributed allocate 3 EiB, then the handshake hung) are
    each one line naming --scheduler, within seconds, before any grasp runs. The HTTP case runs
    the CLI in its own process: the abandoned handshake keeps distributed's event loop busy."""
    pytest.importorskip("distributed")
    import http.server
    import threading
    import time

    from distributed import LocalCluster

    from geograsp.pipeline.batch import execute, load_spec, run_batch

    monkeypatch.setattr(execute, "WORKERS_TIMEOUT", 1.0)  # the default waits 3 s
    spec_path = ROOT / "urdf/batches/allegro_cylinders.yaml"
    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        with pytest.raises(InputError, match=r"expected a Dask scheduler with workers"):
            run_batch(
                load_spec(spec_path),
                tmp_path / "w.parquet",
                scheduler=cluster.scheduler_address,
                limit=2,
                quiet=True,
            )
        assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "w.parquet").exists()
    srv = http.server.HTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        addr = f"tcp://127.0.0.1:{srv.server_address[1]}"
        t0 = time.perf_counter()
        r = cli("batch", str(spec_path), "--out", str(tmp_path / "h.parquet"), "--scheduler", addr)
        assert time.perf_counter() - t0 < 10  # 4 s of deadline, and the CLI's start
    finally:
        srv.shutdown()
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"--scheduler: got '{addr}', expected the address of a running Dask" in r.stderr


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"object": 3}, "base: object"),
        ({"object": {"shape": 5, "mass": 1}}, "base: object.shape"),
        ({"object": {"pose": [1, 2], "mass": 1}}, "base: object.pose"),
    ],
)
def test_a_base_scene_of_the_wrong_shape_is_one_line(
    tmp_path: Path, change: dict[str, object], field: str
) -> None:
    """The generator reads the base's object, shape and pose before the scene is checked: a
    wrong type there was an internal error (AttributeError); now it names the field."""
    import yaml

    data = yaml.safe_load((ROOT / "urdf/scenes/allegro_cylinder.yaml").read_text())
    data["robot"].pop("urdf", None)
    data.update(change)
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(data))
    spec = tmp_path / "s.yaml"
    spec.write_text("base: base.yaml\ncount: 2\nobject: {shape: cylinder, radius: [0.03, 0.04]}\n")
    r = cli("batch", str(spec), "--out", str(tmp_path / "o.parquet"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"{field}: got a " in r.stderr and " in base.yaml, expected a mapping" in r.stderr


def test_a_scene_list_entry_that_is_a_device_is_refused_unread(tmp_path: Path) -> None:
    """``scenes: [/dev/zero]`` was read whole for the spec's fingerprint (3 GB in 3 s): a scene
    entry that exists but is not a regular file is one line naming it, before any grasp."""
    spec = tmp_path / "s.yaml"
    spec.write_text("scenes: [/dev/zero]\n")
    r = cli("batch", str(spec), "--out", str(tmp_path / "o.parquet"), timeout=20)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "scenes[0]: got '/dev/zero', expected a scene file (a regular file)" in r.stderr


# ------------------------------------------------------------------------------------------
# the probe re-run (bench/probe_untrusted.py): what it found, one class a test


def test_fuzz_hostile_inputs_in_a_subprocess() -> None:
    """Seeded fuzz of every class of issue #20 on the shipped scenes and specs (tests/
    fuzz_hostile.py): each refused with one line for its own reason, no secret quoted, < 5 s."""
    r = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "fuzz_scenes.py"), "200", "hostile"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "FUZZ OK" in r.stdout and "self-alias" in r.stdout and "robot chain" in r.stdout


@pytest.mark.slow
def test_fuzz_hostile_inputs_long() -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "fuzz_scenes.py"), "3000", "hostile"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


@pytest.mark.parametrize("make", [_nul, _loop], ids=["nul", "symlink-loop"])
def test_paths_resolved_anywhere_are_one_line(tmp_path: Path, make) -> None:  # type: ignore[no-untyped-def]
    """A symlink loop or a NUL byte as robot.urdf, base scene or scene-list entry was an
    internal error where the path was resolved (RuntimeError, ValueError)."""
    from geograsp.pipeline.batch import load_spec

    bad = str(make(tmp_path)).replace("\x00", "\\0")
    scene = tmp_path / "s.yaml"
    scene.write_text(f'robot: {{urdf: "{bad}"}}\nobject: {{mass: 1}}\ncontacts: []\n')
    with pytest.raises(SceneError, match=r"^robot\.urdf: .*(NUL byte|symlink loop)"):
        load_scene(scene)
    for body, field in ((f'base: "{bad}"\ncount: 2\n', "base"), (f'scenes: ["{bad}"]\n', "scenes")):
        spec = tmp_path / "spec.yaml"
        spec.write_text(body)
        with pytest.raises(InputError, match=rf"^{field}(\[0\])?: .*(NUL byte|symlink loop)"):
            load_spec(spec)


def test_a_self_referencing_alias_is_refused_by_the_reader(tmp_path: Path) -> None:
    """``description: &d [*d]`` built a model (the description was not checked) and made the
    batch's fingerprint recurse ("Circular reference detected")."""
    from geograsp.model.fields import read_yaml_file

    for text in ("description: &d [*d]\n", "a: &m {b: [1, *m]}\n", "a: &x\n  b: *x\n"):
        f = tmp_path / "a.yaml"
        f.write_text(text)
        with pytest.raises(SceneError, match="a self-referencing YAML alias"):
            read_yaml_file(f, "scene", "scene file", 1 << 20)
    f.write_text("a: &v [1, 2]\nb: *v\nc: *v\n")  # shared, not circular: fine
    assert read_yaml_file(f, "scene", "scene file", 1 << 20)[1]["c"] == [1, 2]
    f.write_text(PLANAR_TEXT() + "description: [a, list]\n")
    with pytest.raises(SceneError, match=r"^description: .*expected a string"):
        load_scene(f)


def PLANAR_TEXT() -> str:
    return (
        (ROOT / "urdf/scenes/planar_squeeze.yaml")
        .read_text()
        .replace("../planar_squeeze.urdf", str(ROOT / "urdf/planar_squeeze.urdf"))
        .replace("description: paper case study\n", "")
    )


def test_numbers_outside_the_float_safe_range_are_refused(tmp_path: Path) -> None:
    """A stiffness of 1e-300 beside 1 underflowed a norm to 0 (ZeroDivisionError in the
    repair) and 1e300 overflowed one (numpy's RuntimeWarning on stderr)."""
    for v in ("1.0e-300", "1.0e+300", "-1.0e+31", "5.0e-324"):
        f = tmp_path / "s.yaml"
        f.write_text(PLANAR_TEXT().replace("stiffness: 1.0,", f"stiffness: {v},", 1))
        with pytest.raises(SceneError, match=r"^contacts\[0\]\.stiffness: .*magnitude from 1e-30"):
            load_scene(f)
    f.write_text(PLANAR_TEXT().replace("stiffness: 1.0,", "stiffness: 1.0e-30,", 1))
    load_scene(f)  # the edge itself is taken


def test_a_file_that_is_not_a_scene_names_no_key(tmp_path: Path) -> None:
    """A mapping none of whose keys is a scene key (or a typo of one) is not a scene: its
    keys, which may be a secret's content, are not quoted; a typo still gets did-you-mean."""
    f = tmp_path / "s.yaml"
    f.write_text(f"{SECRET}: 1\npassword: hunter2\n")
    with pytest.raises(SceneError, match=r"s\.yaml: a mapping without any scene key") as e:
        load_scene(f)
    assert SECRET not in str(e.value) and "hunter2" not in str(e.value)
    f.write_text("robt: {name: panda}\n")
    with pytest.raises(SceneError, match="did you mean 'robot'"):
        load_scene(f)


def test_urdf_root_tag_and_meshes_are_not_trusted(tmp_path: Path) -> None:
    """Any XML's root tag was quoted (a secret file as URDF); a FIFO or a 2 GB sparse file as
    mesh reached the mesh loader (15 s, 2.1 GB)."""
    u = tmp_path / "x.urdf"
    u.write_text(f"<{SECRET}/>")
    with pytest.raises(RobotError) as e:
        load_robot(u, None, collision=True)
    assert SECRET not in str(e.value) and "another root element" in str(e.value)
    for name, make in (
        ("fifo.stl", lambda p: os.mkfifo(p)),
        ("big.stl", lambda p: os.truncate(p.touch() or p, 2 << 30)),
    ):
        make(tmp_path / name)
        u.write_text(
            robot_text(visual=f'<visual><geometry><mesh filename="{name}"/></geometry></visual>')
        )
        with pytest.raises(RobotError, match=r"mesh: got ('fifo\.stl'.*regular file|big\.stl)"):
            load_robot(u, None, collision=True)


def test_record_naming_a_directory_and_bad_ports_fail_first(tmp_path: Path) -> None:
    """``--record`` naming a directory ran the whole analysis, then IsADirectoryError; a
    scheduler port above 65535 waited for the whole connect timeout."""
    from geograsp.pipeline.cli import main

    (tmp_path / "x.rrd").mkdir()
    scene = str(ROOT / "urdf/scenes/planar_squeeze.yaml")
    assert main(["analyze", scene, "--record", str(tmp_path / "x.rrd")]) == 2
    spec = str(ROOT / "urdf/batches/allegro_cylinders.yaml")
    r = cli(
        "batch",
        spec,
        "--out",
        str(tmp_path / "o.parquet"),
        "--scheduler",
        "tcp://127.0.0.1:99999",
        timeout=20,
    )
    assert r.returncode == 2 and "a port from 1 to 65535" in r.stderr, r.stderr


def test_a_nearest_contact_whose_link_does_not_touch_is_refused() -> None:
    """``point: nearest`` on a link 5 cm from the object (the object moved away): one line
    naming the contact, the gap and the tolerance. It was taken as touching and preloaded (a
    fuzz run found it held); automatic contacts report such gaps and carry nothing."""
    import yaml

    path = ROOT / "urdf/scenes/panda_soft_roll.yaml"
    data = yaml.safe_load(path.read_text())
    data["object"]["pose"]["position"][2] += 0.05
    with pytest.raises(
        SceneError,
        match=r"contacts\[\d\]\.point: got nearest, with link .* m "
        r"from the object, expected a link within point_tolerance = 0.005 m",
    ):
        build_model(parse_scene(data, path))
    data = yaml.safe_load(path.read_text())
    data["object"]["pose"]["position"][2] += 0.003  # within the tolerance: still a contact
    build_model(parse_scene(data, path))
