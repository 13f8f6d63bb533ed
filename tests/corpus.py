"""Builders of bad inputs shared by the untrusted-input tests and bench/bench_untrusted.py."""

from __future__ import annotations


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
