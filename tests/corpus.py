"""Builders shared by tests and benches: bad inputs (the untrusted-input tests and
bench/bench_untrusted.py) and closed-form grasps."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from geograsp.model.grasp import GraspModel


def chain_urdf(n: int, joint: str = "revolute") -> str:
    """A URDF of ``n`` box links in a chain joined by ``joint`` joints (a robot too large to be
    real when ``n`` is in the hundreds)."""
    links = "".join(
        f'<link name="l{i}"><collision><geometry><box size="0.1 0.1 0.1"/></geometry>'
        "</collision></link>"
        for i in range(n)
    )
    joints = "".join(
        f'<joint name="j{i}" type="{joint}"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(n - 1)
    )
    return f'<robot name="c">{links}{joints}</robot>'


def pinch_model(W: float, mu: float, cap: float | None = None) -> GraspModel:
    """The paper's planar robot as a two-finger pinch: normals ±x, friction μ, a weight W along
    −y, squeeze 0.5 N and, unless None, ``max_normal_force: cap`` (a closed-form case)."""
    import yaml

    from geograsp.model import build_model, parse_scene

    path = Path(__file__).resolve().parents[1] / "urdf/scenes/planar_squeeze.yaml"
    data = yaml.safe_load(path.read_text())
    data["object"]["wrench"] = [0.0, -W, 0.0, 0.0, 0.0, 0.0]
    data["squeeze"] = 0.5
    if cap is not None:
        data["max_normal_force"] = cap
    for c, n in zip(data["contacts"], ([1.0, 0, 0], [-1.0, 0, 0]), strict=True):
        del c["axes"]
        c["normal"] = n
        c["friction"] = mu
    return build_model(parse_scene(data, path))


# ------------------------------------------------------------------------------------------
# hostile inputs of issue #20 (bench/probe_untrusted.py and the seeded fuzz in fuzz_scenes.py)

MARKER = "geograsp-marker-5b1e0d"
"""Planted in every secret file: it must never appear in any output, message or table."""


def secret_files(d: Path) -> dict[str, Path]:
    """Files a careless path may point at, each holding :data:`MARKER` in another form: plain
    text, a passwd line, ``KEY=value``, YAML mappings (the marker as value and as key), JSON,
    XML (the marker as root tag) and an STL mesh."""
    d.mkdir(parents=True, exist_ok=True)
    forms = {
        "plain": f"{MARKER}\n",
        "passwd": f"{MARKER}:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/bin/sh\n",
        "env": f"API_TOKEN={MARKER}\n",
        "yaml_value": f"password: {MARKER}\nuser: admin\n",
        "yaml_key": f"{MARKER}: 1\n",
        "json": f'{{"token": "{MARKER}", "n": [1, 2]}}\n',
        "xml": f"<{MARKER}><a>{MARKER}</a></{MARKER}>\n",
        "stl": f"solid {MARKER}\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
        f"vertex 0 1 0\nendloop\nendfacet\nendsolid {MARKER}\n",
    }
    out = {}
    for name, text in forms.items():
        out[name] = d / f"secret_{name}.txt"
        out[name].write_text(text)
    return out


def fifo(d: Path, name: str = "fifo.yaml") -> Path:
    """A named pipe nobody writes to (reading it blocks forever)."""
    import os

    p = d / name
    if not p.exists():
        os.mkfifo(p)
    return p


def symlink_loop(d: Path, name: str = "loop.yaml") -> Path:
    """A symbolic link to itself."""
    import os

    p = d / name
    if not p.is_symlink():
        os.symlink(p, p)
    return p


def anchor_bomb(levels: int = 9, width: int = 9) -> tuple[str, str]:
    """YAML lines defining ``levels`` nested anchors of ``width`` aliases each, and the alias
    to use as a value (``width ** levels`` leaves when expanded: 700 bytes at 9 × 9)."""
    lines = ["b0: &b0 [" + ", ".join(["1"] * width) + "]"]
    lines += [f"b{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n", f"*b{levels - 1}"


def deep(n: int) -> str:
    """A YAML flow value nested ``n`` levels deep."""
    return "[" * n + "]" * n


def with_top_keys(text: str, prefix: str) -> str:
    """``text`` (a YAML mapping) with ``prefix`` lines put first (anchors must precede their
    aliases), keys of ``prefix`` that the text defines again being dropped from the text."""
    keys = {ln.split(":", 1)[0] for ln in prefix.splitlines() if ":" in ln}
    kept = [ln for ln in text.splitlines() if ln.split(":", 1)[0] not in keys]
    return prefix + "\n".join(kept) + "\n"
