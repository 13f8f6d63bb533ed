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
