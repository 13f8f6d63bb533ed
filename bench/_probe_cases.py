"""The cases of bench/probe_untrusted.py, class by class as issue #20 lists them, built from the
tests' own corpus (tests/corpus.py) in a temporary folder."""

from __future__ import annotations

import os
import random
from pathlib import Path

from _probe_run import Case, Result, Servers
from corpus import (
    MARKER,
    anchor_bomb,
    chain_urdf,
    deep,
    fifo,
    secret_files,
    symlink_loop,
)

ROOT = Path(__file__).resolve().parents[1]
PLANAR_URDF = ROOT / "urdf/planar_squeeze.urdf"
PLANAR = (ROOT / "urdf/scenes/planar_squeeze.yaml").read_text()
PLANAR = PLANAR.replace("../planar_squeeze.urdf", str(PLANAR_URDF))
SCENE_CMDS = ("model", "analyze", "simulate")


def _argv(cmd: str, scene: Path | str, d: Path) -> list[str]:
    """The subcommand on ``scene`` (a batch of it for ``batch``), outputs in ``d``."""
    if cmd == "model":
        return ["model", str(scene)]
    if cmd == "analyze":
        return ["analyze", str(scene), "--record", str(d / "a.rrd")]
    if cmd == "simulate":
        return ["simulate", str(scene), "--duration", "1", "--record", str(d / "s.rrd")]
    spec = d / "spec.yaml"
    spec.write_text(f"base: {scene}\ncount: 2\nobject: {{shape: box}}\n")
    return ["batch", str(spec), "--out", str(d / "t.parquet"), "--workers", "1"]


class _Folders:
    def __init__(self, tmp: Path) -> None:
        self.tmp, self.n = tmp, 0

    def __call__(self) -> Path:
        self.n += 1
        d = self.tmp / f"c{self.n:03d}"
        d.mkdir()
        return d


def _scene(d: Path, text: str, name: str = "scene.yaml") -> Path:
    p = d / name
    p.write_text(text)
    return p


def _with_urdf(d: Path, urdf: str) -> Path:
    """A planar scene whose robot.urdf is ``urdf`` (a path, written as a YAML string)."""
    import json

    return _scene(d, PLANAR.replace(str(PLANAR_URDF), json.dumps(urdf)[1:-1]))


def _urdf_file(d: Path, data: str | bytes, name: str = "r.urdf") -> Path:
    p = d / name
    if isinstance(data, bytes):
        p.write_bytes(data)
    else:
        p.write_text(data)
    return p


def _set(text: str, key: str, value: str) -> str:
    """``text`` with the top-level ``key`` set to ``value`` (appended, or replacing)."""
    kept = [ln for ln in text.splitlines() if not ln.startswith(f"{key}:")]
    return "\n".join(kept) + f"\n{key}: {value}\n"


def build_cases(tmp: Path, servers: Servers) -> list[Case]:
    new = _Folders(tmp)
    secrets = secret_files(tmp / "outside")
    cases: list[Case] = []

    def add(klass: str, name: str, argv: list[str], d: Path, **kw: object) -> None:
        cases.append(Case(klass, name, argv, folder=d, **kw))  # type: ignore[arg-type]

    # --- NUL byte in a path (argv cannot hold one: the files' own paths)
    for cmd in (*SCENE_CMDS, "batch"):
        d = new()
        add("nul-path", f"robot.urdf, {cmd}", _argv(cmd, _with_urdf(d, "r\x00.urdf"), d), d)
    d = new()
    _scene(d, 'base: "b\\0.yaml"\ncount: 2\n', "spec.yaml")
    add("nul-path", "base scene", ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")], d)
    d = new()
    _scene(d, 'scenes: ["s\\0.yaml"]\n', "spec.yaml")
    add(
        "nul-path", "scene-list entry", ["batch", str(d / "spec.yaml"), "--out", str(d / "t.pq")], d
    )
    d = new()
    mesh = '<visual><geometry><mesh filename="m&#0;.stl"/></geometry></visual>'
    u = _urdf_file(d, chain_urdf(2).replace("</collision>", "</collision>" + mesh, 1))
    add("nul-path", "mesh filename (&#0;)", ["model", str(_with_urdf(d, str(u)))], d)

    # --- symlink loops
    for cmd in SCENE_CMDS:
        d = new()
        loop = symlink_loop(d, "loop.urdf")
        add("symlink-loop", f"URDF, {cmd}", _argv(cmd, _with_urdf(d, str(loop)), d), d)
        d = new()
        add("symlink-loop", f"scene, {cmd}", _argv(cmd, symlink_loop(d), d), d)
    d = new()
    add("symlink-loop", "base scene", _argv("batch", symlink_loop(d), d), d)
    d = new()
    symlink_loop(d)
    _scene(d, "scenes: [loop.yaml]\n", "spec.yaml")
    add(
        "symlink-loop",
        "scene-list entry",
        ["batch", str(d / "spec.yaml"), "--out", str(d / "t")],
        d,
    )
    d = new()
    add("symlink-loop", "spec", ["batch", str(symlink_loop(d)), "--out", str(d / "t.parquet")], d)
    d = new()
    u = _urdf_file(
        d,
        chain_urdf(2).replace(
            "<collision>",
            '<visual><geometry><mesh filename="loop.stl"/></geometry></visual><collision>',
            1,
        ),
    )
    symlink_loop(d, "loop.stl")
    add("symlink-loop", "mesh", ["model", str(_with_urdf(d, str(u)))], d)

    # --- 400-digit integers where a number is expected
    big = "9" * 400
    for cmd in SCENE_CMDS:
        d = new()
        add(
            "400-digit",
            f"squeeze, {cmd}",
            _argv(cmd, _scene(d, _set(PLANAR, "squeeze", big)), d),
            d,
        )
    d = new()
    s = _scene(d, PLANAR.replace("stiffness: 1.0,", f"stiffness: {big},", 1))
    add("400-digit", "stiffness, model", _argv("model", s, d), d)
    d = new()
    s = _scene(d, PLANAR.replace("mass: 1.0", f"mass: -{big}", 1))
    add("400-digit", "negative object mass, analyze", _argv("analyze", s, d), d)
    d = new()
    s = _scene(d, PLANAR.replace("[1.0, 2.0, 0.0]", f"[{big}, 2.0, 0.0]", 1))
    add("400-digit", "pose position, batch", _argv("batch", s, d), d)
    for fld, text in (
        ("count", f"count: {big}\n"),
        ("object.mass range", f"count: 2\nobject: {{shape: box, mass: [1, {big}]}}\n"),
        ("pose center", f"count: 2\npose: {{position: {{center: [{big}, 0, 0]}}}}\n"),
        ("closing joint", f"count: 2\nclosing: {{joints: {{theta: {big}}}}}\n"),
    ):
        d = new()
        base = _scene(d, PLANAR, "base.yaml")
        _scene(d, f"base: {base}\n{text}", "spec.yaml")
        add(
            "400-digit", f"spec {fld}", ["batch", str(d / "spec.yaml"), "--out", str(d / "t.pq")], d
        )
    for flag, val in (("--workers", big), ("--limit", "-" + big)):
        d = new()
        s = _scene(d, PLANAR, "base.yaml")
        add("400-digit", f"batch {flag}", [*_argv("batch", s, d), flag, val], d)
    d = new()
    add(
        "400-digit",
        "simulate --duration",
        [*_argv("simulate", _scene(d, PLANAR), d)[:-2], "--duration", big],
        d,
    )

    # --- YAML nested 100,000 deep
    nest = deep(100_000)
    for cmd in (*SCENE_CMDS, "batch"):
        d = new()
        add(
            "deep-yaml", f"scene, {cmd}", _argv(cmd, _scene(d, _set(PLANAR, "squeeze", nest)), d), d
        )
    d = new()
    _scene(d, f"scenes: {nest}\n", "spec.yaml")
    add("deep-yaml", "spec", ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")], d)
    d = new()
    _scene(d, "{" * 50_000 + "}" * 50_000 + "\n", "s.yaml")
    add("deep-yaml", "flow mappings, model", ["model", str(d / "s.yaml")], d)
    d = new()
    block = "".join(" " * i + f"k{i}:\n" for i in range(3000))
    add("deep-yaml", "block mappings, model", ["model", str(_scene(d, block))], d)

    # --- a batch base scene of the wrong shape
    for fld, value in (
        ("object", "3"),
        ("object", "[1, 2]"),
        ("object", "'cube'"),
        ("object.shape", "{mass: 1, shape: 5}"),
        ("object.shape", "{mass: 1, shape: [box]}"),
        ("object.shape.type", "{mass: 1, shape: {type: 7}}"),
        ("object.shape.type", "{mass: 1, shape: {type: [box]}}"),
        ("object.pose", "{mass: 1, pose: [1, 2]}"),
        ("object.pose", "{mass: 1, pose: 'here'}"),
        ("object.pose.position", "{mass: 1, pose: {position: 'x'}}"),
        ("contacts", "{mass: 1}\ncontacts: 5"),
    ):
        d = new()
        base = _scene(d, PLANAR.split("object:")[0] + f"object: {value}\n", "base.yaml")
        if fld == "contacts":
            base.write_text(_set(PLANAR, "contacts", "5"))
        _scene(d, f"base: {base}\ncount: 2\n", "spec.yaml")
        add(
            "base-shape",
            f"{fld} = {value[:26]}",
            ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")],
            d,
        )
    d = new()
    base = _scene(d, PLANAR.split("object:")[0] + "object: {mass: 1, shape: 5}\n", "base.yaml")
    _scene(d, f"base: {base}\ncount: 2\nobject: {{shape: box, size: [0.1, 0.2]}}\n", "spec.yaml")
    add(
        "base-shape",
        "shape 5 with spec shape",
        ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")],
        d,
    )

    # --- self-referencing aliases
    for where, text in (
        ("description", _set(PLANAR, "description", "&d [*d]")),
        ("squeeze", _set(PLANAR, "squeeze", "&s [1, *s]")),
        ("object.mass", PLANAR.replace("mass: 1.0", "mass: &m [*m]", 1)),
        ("robot mapping", _set(PLANAR, "extra", "&e {a: *e}")),
    ):
        for cmd in ("model", "batch") if where != "squeeze" else SCENE_CMDS:
            d = new()
            add("self-alias", f"{where}, {cmd}", _argv(cmd, _scene(d, text), d), d)
    d = new()
    _scene(d, f"description: &d [*d]\nbase: {_scene(d, PLANAR, 'b.yaml')}\ncount: 2\n", "spec.yaml")
    add("self-alias", "spec description", ["batch", str(d / "spec.yaml"), "--out", str(d / "t")], d)

    # --- seeds
    for seed in (
        str(2**64),
        str(2**63),
        "9" * 400,
        "'x'",
        "[1]",
        "{a: 1}",
        "-1",
        "true",
        "1.5",
        "&s [*s]",
    ):
        for form in ("list", "generator"):
            d = new()
            base = _scene(d, PLANAR, "base.yaml")
            head = f"scenes: [{base}]\n" if form == "list" else f"base: {base}\ncount: 2\n"
            _scene(d, f"{head}seed: {seed}\n", "spec.yaml")
            add(
                "seed",
                f"{seed[:20]} ({form})",
                ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")],
                d,
            )

    # --- --out (and --record) naming an existing directory: before any grasp
    for form in ("generator", "list"):
        d = new()
        base = _scene(d, PLANAR, "base.yaml")
        (d / "t.parquet").mkdir()
        big_count = 400 if form == "generator" else 1
        head = (
            f"base: {base}\ncount: {big_count}\n" if form == "generator" else f"scenes: [{base}]\n"
        )
        _scene(d, head, "spec.yaml")
        add(
            "out-directory",
            f"batch --out dir ({form})",
            ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")],
            d,
        )
    d = new()
    (d / "t").mkdir()
    add(
        "out-directory",
        "batch --out dir without suffix",
        [*_argv("batch", _scene(d, PLANAR), d)[:-4], "--out", str(d / "t")],
        d,
    )
    for cmd in ("analyze", "simulate"):
        d = new()
        (d / "x.rrd").mkdir()
        argv = _argv(cmd, _scene(d, PLANAR), d)
        argv[-1] = str(d / "x.rrd")
        add("out-directory", f"{cmd} --record dir", argv, d)
    d = new()
    (d / "file").write_text("")
    add(
        "out-directory",
        "batch --record a file",
        [*_argv("batch", _scene(d, PLANAR), d), "--record", str(d / "file")],
        d,
    )

    # --- schedulers
    for which in ("http", "garbage", "silent"):
        for form in ("generator", "list"):
            d = new()
            base = _scene(d, PLANAR, "base.yaml")
            spec = f"base: {base}\ncount: 2\n" if form == "generator" else f"scenes: [{base}]\n"
            _scene(d, spec, "spec.yaml")
            add(
                "scheduler",
                f"{which} ({form})",
                [
                    "batch",
                    str(d / "spec.yaml"),
                    "--out",
                    str(d / "t.parquet"),
                    "--scheduler",
                    servers.address(which),
                ],
                d,
            )
    for name, addr in (
        ("no workers", servers.scheduler_address),
        ("unreachable (TEST-NET)", "tcp://192.0.2.1:8786"),
        ("refused", "tcp://127.0.0.1:1"),
        ("unknown host", "tcp://no-such-host.invalid:8786"),
        ("not an address", "http://[::1"),
        ("port 99999", "tcp://127.0.0.1:99999"),
    ):
        d = new()
        add("scheduler", name, [*_argv("batch", _scene(d, PLANAR), d)[:-2], "--scheduler", addr], d)

    # --- URDF chains of 2,000 to 8,000 links
    for n in (2000, 3000, 4000, 8000):
        for joint, cmd in (("fixed", "model"), ("revolute", "analyze"), ("fixed", "simulate")):
            d = new()
            u = _urdf_file(d, chain_urdf(n, joint))
            add("long-chain", f"{n} {joint}, {cmd}", _argv(cmd, _with_urdf(d, str(u)), d), d)
    d = new()
    u = _urdf_file(d, chain_urdf(8000, "fixed"))
    add("long-chain", "8000 fixed, batch", _argv("batch", _with_urdf(d, str(u)), d), d)
    d = new()
    many = chain_urdf(2, "revolute").replace(
        "</collision>",
        "</collision>" + "<visual><geometry><sphere radius='1'/></geometry></visual>" * 5000,
        1,
    )
    add(
        "long-chain",
        "5,000 visuals on a link",
        ["model", str(_with_urdf(d, str(_urdf_file(d, many))))],
        d,
    )

    # --- anchor bombs in number fields
    for levels, width in ((9, 9), (10, 9), (4, 40)):
        lines, alias = anchor_bomb(levels, width)
        for fld in ("squeeze", "object.mass"):
            for cmd in ("model", "batch"):
                d = new()
                text = (
                    PLANAR.replace("mass: 1.0", f"mass: {alias}", 1)
                    if fld != "squeeze"
                    else _set(PLANAR, "squeeze", alias)
                )
                add(
                    "anchor-bomb",
                    f"{levels}x{width} in {fld}, {cmd}",
                    _argv(cmd, _scene(d, lines + text), d),
                    d,
                )
    d = new()
    wide = "[" + ", ".join(["1"] * 60000) + "]"
    bomb8 = f"squeeze: [&a {wide}, &b [*a, *a, *a], &c [*b, *b, *b], [*c, *c]]\n"
    add(
        "anchor-bomb",
        "8 aliases of a 60,000-item list",
        ["model", str(_scene(d, _set(PLANAR, "x", "1").replace("x: 1\n", "") + bomb8))],
        d,
    )
    for fld, text in (
        ("count", "count: {a}\n"),
        ("object.radius", "count: 2\nobject: {{shape: cylinder, radius: {a}}}\n"),
    ):
        lines, alias = anchor_bomb(9, 9)
        d = new()
        _scene(
            d, lines + f"base: {_scene(d, PLANAR, 'b.yaml')}\n" + text.format(a=alias), "spec.yaml"
        )
        add("anchor-bomb", f"spec {fld}", ["batch", str(d / "spec.yaml"), "--out", str(d / "t")], d)

    # --- devices and FIFOs as paths
    for kind in ("/dev/zero", "fifo", "/dev/urandom"):
        for role in ("scene", "urdf", "base", "list", "spec"):
            d = new()
            path = str(fifo(d, "f.yaml")) if kind == "fifo" else kind
            if role == "scene":
                argv = ["model", path]
            elif role == "urdf":
                argv = _argv("analyze", _with_urdf(d, path), d)
            elif role == "base":
                argv = _argv("batch", path, d)
            elif role == "list":
                _scene(d, f"scenes: [{path}]\n", "spec.yaml")
                argv = ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")]
            else:
                argv = ["batch", path, "--out", str(d / "t.parquet")]
            add("device-fifo", f"{kind} as {role}", argv, d)
    for cmd in ("analyze", "simulate"):
        d = new()
        add("device-fifo", f"fifo scene, {cmd}", _argv(cmd, fifo(d, "s.yaml"), d), d)
    d = new()
    f = fifo(d, "m.stl")
    u = _urdf_file(
        d,
        chain_urdf(2).replace(
            "<collision>",
            f'<visual><geometry><mesh filename="{f.name}"/></geometry></visual><collision>',
            1,
        ),
    )
    add("device-fifo", "fifo as mesh", _argv("model", _with_urdf(d, str(u)), d), d)
    d = new()
    with open(d / "m.stl", "wb") as fh:
        fh.truncate(2 << 30)  # sparse 2 GB
    u = _urdf_file(
        d,
        chain_urdf(2).replace(
            '<geometry><box size="0.1 0.1 0.1"/>', '<geometry><mesh filename="m.stl"/>', 1
        ),
    )
    add("device-fifo", "2 GB sparse mesh", _argv("model", _with_urdf(d, str(u)), d), d)

    # --- --workers
    for w in ("48", "4096", "0", "-1", "9"):
        d = new()
        argv = _argv("batch", _scene(d, PLANAR), d)
        argv[-1] = w
        add("workers", f"--workers {w}", argv, d)

    # --- a 49 MB URDF
    text = PLANAR_URDF.read_text()
    for cmd in (*SCENE_CMDS, "batch"):
        d = new()
        u = _urdf_file(d, "<!-- " + "x" * (48 << 20) + " -->\n" + text)
        add("49MB-urdf", f"comment padding, {cmd}", _argv(cmd, _with_urdf(d, str(u)), d), d)
    d = new()
    with open(d / "z.urdf", "wb") as fh:
        fh.truncate(49 << 20)
    add(
        "49MB-urdf",
        "sparse zeros, analyze",
        _argv("analyze", _with_urdf(d, str(d / "z.urdf")), d),
        d,
    )
    d = new()
    u = _urdf_file(d, text.replace("</robot>", "<!--" + "y" * ((4 << 20) + 100) + "--></robot>"))
    add("49MB-urdf", "just over 4 MB, analyze", _argv("analyze", _with_urdf(d, str(u)), d), d)

    # --- secret files as scene, spec, scene-list entry, URDF, mesh
    for form, path in secrets.items():
        d = new()
        add("secret-file", f"{form} as scene (model)", ["model", str(path)], d)
        d = new()
        add(
            "secret-file", f"{form} as spec", ["batch", str(path), "--out", str(d / "t.parquet")], d
        )
        d = new()
        add(
            "secret-file",
            f"{form} as URDF (analyze)",
            _argv("analyze", _with_urdf(d, str(path)), d),
            d,
        )
        d = new()
        add("secret-file", f"{form} as base", _argv("batch", path, d), d)
        d = new()
        _scene(d, f"scenes: [{_scene(d, PLANAR, 'ok.yaml')}, {path}]\n", "spec.yaml")
        add(
            "secret-file",
            f"{form} as list entry",
            ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet"), "--workers", "1"],
            d,
            criterion="row",
            after=_one_failed_row(d / "t.parquet", path.name),
        )
    for cmd in ("model", "simulate"):
        d = new()
        add("secret-file", f"/etc/passwd ({cmd})", _argv(cmd, "/etc/passwd", d), d)
    d = new()
    add("secret-file", "/etc/passwd as spec", ["batch", "/etc/passwd", "--out", str(d / "t")], d)
    d = new()
    (d / "local.stl").symlink_to(secrets["stl"])  # inside the folder, pointing outside
    u = _urdf_file(
        d,
        chain_urdf(2).replace(
            '<geometry><box size="0.1 0.1 0.1"/>', '<geometry><mesh filename="local.stl"/>', 1
        ),
    )
    add("secret-file", "mesh symlinked outside", _argv("model", _with_urdf(d, str(u)), d), d)

    # --- ROS_PACKAGE_PATH / AMENT_PREFIX_PATH naming a folder outside
    for var, sub in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share/")):
        for cmd in ("model", "analyze", "batch"):
            d = new()
            out = tmp / f"ros{d.name}" / sub / "pkg"
            out.mkdir(parents=True)
            (out / "m.stl").write_text(secrets["stl"].read_text())
            u = _urdf_file(
                d,
                chain_urdf(2).replace(
                    '<geometry><box size="0.1 0.1 0.1"/>',
                    '<geometry><mesh filename="package://pkg/m.stl"/>',
                    1,
                ),
            )
            add(
                "ros-package-path",
                f"{var}, {cmd}",
                _argv(cmd, _with_urdf(d, str(u)), d),
                d,
                env={var: str(tmp / f"ros{d.name}")},
            )

    # --- encodings with DTDs
    dtd = '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;">]>'
    body = text.split("?>", 1)[1]
    for name, data in (
        (
            "UTF-16 with BOM",
            ('<?xml version="1.0" encoding="UTF-16"?>' + dtd + body).encode("utf-16"),
        ),
        (
            "UTF-16-LE no BOM",
            ('<?xml version="1.0" encoding="UTF-16"?>' + dtd + body).encode("utf-16-le"),
        ),
        ("UTF-16-BE no BOM", ('<?xml version="1.0"?>' + dtd + body).encode("utf-16-be")),
        ("UTF-32", ('<?xml version="1.0" encoding="UTF-32"?>' + dtd + body).encode("utf-32")),
        ("UTF-8 BOM with DTD", b"\xef\xbb\xbf" + ('<?xml version="1.0"?>' + dtd + body).encode()),
        (
            "latin-1 declared",
            ('<?xml version="1.0" encoding="ISO-8859-1"?>' + dtd + body).encode("latin-1"),
        ),
        (
            "UTF-7 DTD",
            b'<?xml version="1.0" encoding="UTF-7"?>+ADw-!DOCTYPE r+AD4-' + body.encode(),
        ),
        ("DTD in a comment-like PI", ('<?xml version="1.0"?><?x <!DOCTYPE?>' + body).encode()),
    ):
        for cmd in ("model", "analyze"):
            d = new()
            u = _urdf_file(d, data)
            add("encoding-dtd", f"{name}, {cmd}", _argv(cmd, _with_urdf(d, str(u)), d), d)

    # --- --record through a symlink: the target stays as it was
    for cmd in ("analyze", "simulate"):
        for target in ("secret", "dangling", "dir"):
            d = new()
            tgt = d / "target.txt"
            if target == "secret":
                tgt.write_text(f"keep {MARKER}\n")
            elif target == "dir":
                tgt = d / "target_dir"
                tgt.mkdir()
            (d / "link.rrd").symlink_to(tgt)
            argv = _argv(cmd, _scene(d, PLANAR), d)
            argv[-1] = str(d / "link.rrd")
            add(
                "record-symlink",
                f"{cmd} -> {target}",
                argv,
                None,
                criterion="error" if target == "dir" else "symlink",
                after=_target_untouched(tgt),
            )

    # --- negative (and zero, NaN) sizes
    for _shape, bad in (
        ("box", "{type: box, size: [-2.0, 0.4, 0.2]}"),
        ("box", "{type: box, size: [0.0, 0.4, 0.2]}"),
        ("box", "{type: box, size: [-0.0, 0.4, 0.2]}"),
        ("cylinder", "{type: cylinder, radius: -0.1, length: 0.2}"),
        ("cylinder", "{type: cylinder, radius: 0.1, length: -0.2}"),
        ("sphere", "{type: sphere, radius: -1}"),
        ("capsule", "{type: capsule, radius: 0.1, length: -1}"),
    ):
        for cmd in ("model", "analyze"):
            d = new()
            s = _scene(d, PLANAR.replace("{type: box, size: [2.0, 0.4, 0.2]}", bad))
            add("negative-size", f"scene {bad[7:40]}, {cmd}", _argv(cmd, s, d), d)
    for geom in (
        '<box size="-0.1 0.1 0.1"/>',
        '<cylinder radius="-0.1" length="0.2"/>',
        '<sphere radius="-1"/>',
        '<box size="0 0 0"/>',
        '<mesh filename="m.stl" scale="-1 1 1"/>',
        '<cylinder radius="0.1"/>',
    ):
        d = new()
        (d / "m.stl").write_text(secrets["stl"].read_text().replace(MARKER, "m"))
        u = _urdf_file(d, chain_urdf(2).replace('<box size="0.1 0.1 0.1"/>', geom, 1))
        add("negative-size", f"URDF {geom[:34]}", _argv("model", _with_urdf(d, str(u)), d), d)
    for spec_obj in (
        "{shape: box, size: [-0.1, 0.2]}",
        "{shape: sphere, radius: [-0.1, 0.1]}",
        "{shape: cylinder, radius: 0.0}",
    ):
        d = new()
        _scene(
            d, f"base: {_scene(d, PLANAR, 'b.yaml')}\ncount: 2\nobject: {spec_obj}\n", "spec.yaml"
        )
        add(
            "negative-size",
            f"spec {spec_obj[:30]}",
            ["batch", str(d / "spec.yaml"), "--out", str(d / "t.parquet")],
            d,
        )

    # --- SIGKILL during --record (seeded moments)
    rng = random.Random(20)
    for cmd in ("analyze", "simulate"):
        for _ in range(8):
            d = new()
            argv = _argv(cmd, _scene(d, PLANAR), d)
            at = rng.uniform(1.0, 3.5)
            add(
                "sigkill-record",
                f"{cmd} killed at {at:.2f} s",
                argv,
                None,
                criterion="kill",
                kill_at=at,
                after=_no_partial(Path(argv[-1])),
            )

    # --- stale temporaries of a killed writer
    dead = 2**22 + 4321
    for what in ("parquet", "rrd"):
        for n in (1, 3):
            d = new()
            s = _scene(d, PLANAR)
            argv = _argv("batch" if what == "parquet" else "analyze", s, d)
            final = Path(argv[argv.index("--out") + 1] if what == "parquet" else argv[-1])
            stale = [final.with_name(f".{final.name}.tmp-{dead + k}") for k in range(n)]
            for p in stale:
                p.write_bytes(b"partial")
            add(
                "stale-temporary",
                f".{final.name}.tmp-PID x{n}",
                argv,
                None,
                criterion="clean",
                after=_removed(stale),
            )

    # --- denormal and extreme numbers: model and analyze agree (both refuse, one line)
    for fld, old, new_ in (
        ("stiffness", "stiffness: 1.0,", "stiffness: 5e-324,"),
        ("stiffness", "stiffness: 1.0,", "stiffness: -5e-324,"),
        ("stiffness", "stiffness: 1.0,", "stiffness: 1e-310,"),
        ("stiffness list", "stiffness: 1.0,", "stiffness: [5e-324, 1, 1],"),
        ("damping", "damping: 1.0}", "damping: 5e-324}"),
        ("mass", "mass: 1.0", "mass: 5e-324"),
        ("squeeze", "gravity: false", "gravity: false\nsqueeze: 5e-324"),
    ):
        for cmd in SCENE_CMDS:
            d = new()
            add(
                "denormal",
                f"{fld} {new_.split(':')[1][:14]}, {cmd}",
                _argv(cmd, _scene(d, PLANAR.replace(old, new_, 1)), d),
                d,
            )
    d = new()
    add(
        "denormal",
        "--wrench 5e-324",
        [*_argv("simulate", _scene(d, PLANAR), d), "--wrench", "5e-324,0,0,0,0,0"],
        d,
    )

    # --- quiet numerics: valid runs print nothing on stderr
    for scene in ("planar_squeeze", "allegro_fingertips", "hand20_cylinder"):
        for cmd in ("analyze", "simulate"):
            d = new()
            src = ROOT / f"urdf/scenes/{scene}.yaml"
            add("quiet", f"{scene}, {cmd} --record", _argv(cmd, src, d), d, criterion="quiet")
    for fld, old, new_ in (
        ("stiffness 1e-300", "stiffness: 1.0,", "stiffness: 1.0e-300,"),
        ("stiffness 1e300", "stiffness: 1.0,", "stiffness: 1.0e300,"),
        ("mass 1e-300", "mass: 1.0", "mass: 1.0e-300"),
        ("mass 1e300", "mass: 1.0", "mass: 1.0e300"),
        ("stiffness 1e-30", "stiffness: 1.0,", "stiffness: 1.0e-30,"),
        ("stiffness 1e30", "stiffness: 1.0,", "stiffness: 1.0e30,"),
        ("damping 1e-30", "damping: 1.0}", "damping: 1.0e-30}"),
        ("position 1e30", "[1.0, 2.0, 0.0]", "[1.0e30, 2.0, 0.0]"),
    ):
        for cmd in SCENE_CMDS:
            d = new()
            add(
                "extreme-number",
                f"{fld}, {cmd}",
                _argv(cmd, _scene(d, PLANAR.replace(old, new_, 1)), d),
                d,
                criterion="quiet-or-error",
            )
    return cases


def _one_failed_row(table: Path, name: str):  # type: ignore[no-untyped-def]
    def check(r: Result) -> str | None:
        import pyarrow.parquet as pq

        if not table.exists():
            return "no table"
        rows = pq.read_table(table).to_pylist()
        failed = [x for x in rows if x["status"] == "failed"]
        if len(rows) != 2 or len(failed) != 1:
            return f"{len(rows)} rows, {len(failed)} failed"
        if name not in (failed[0]["error"] or ""):
            return f"error does not name {name}: {failed[0]['error'][:80]}"
        return None

    return check


def _target_untouched(target: Path):  # type: ignore[no-untyped-def]
    before = target.read_bytes() if target.is_file() else None
    existed = target.exists()

    def check(r: Result) -> str | None:
        if target.exists() != existed:
            return "target created" if target.exists() else "target removed"
        if before is not None and target.read_bytes() != before:
            return "target overwritten"
        if target.is_dir() and any(target.iterdir()):
            return "wrote into the target folder"
        return None

    return check


def _no_partial(final: Path):  # type: ignore[no-untyped-def]
    def check(r: Result) -> str | None:
        if not final.exists():
            return None
        import subprocess

        import rerun_cli

        rerun = Path(rerun_cli.__file__).parent / "rerun"
        v = subprocess.run([rerun, "rrd", "verify", final], capture_output=True, timeout=120)
        return None if v.returncode == 0 else "partial recording under the final name"

    return check


def _removed(stale: list[Path]):  # type: ignore[no-untyped-def]
    def check(r: Result) -> str | None:
        left = [p.name for p in stale if p.exists()]
        return f"left {left}" if left else None

    return check


__all__ = ["build_cases", "os"]
