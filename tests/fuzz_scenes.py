"""Fuzz targets, run as a script (in a subprocess, so that a crash of the interpreter is caught by
the test that runs it): ``python tests/fuzz_scenes.py N [hostile]``.

* ``fuzz``: mutated shipped scenes give a valid model or a typed GeograspError, never another
  exception, a hang or a crash.
* ``hostile`` (:mod:`fuzz_hostile`): shipped scenes and batch specs carrying the hostile inputs
  of issue #20 (paths, YAML bombs, huge numbers, secret files, oversized robots, bad seeds) are
  each refused with one line that quotes no secret, within 5 s."""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geograsp.errors import GeograspError
from geograsp.model import build_model, parse_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "urdf" / "scenes").glob("*.yaml"))
BASE = {p: yaml.safe_load(p.read_text()) for p in SCENES}
OUTCOMES = {"model": 0, "typed error": 0}
WEIRD = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def _paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append((*prefix, k))
            out += _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append((*prefix, i))
            out += _paths(v, (*prefix, i))
    return out


def _mutate(d: Any, path: tuple[Any, ...], op: str, value: Any, links: list[str]) -> Any:
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    last = path[-1]
    if op == "drop":
        if isinstance(node, dict):
            node.pop(last, None)
        elif isinstance(node, list) and len(node) > 1:
            node.pop(last)
    elif op == "swap_link" and isinstance(node, dict) and "link" in node:
        node["link"] = links[hash(str(value)) % len(links)]
    elif (
        op == "scale" and isinstance(node[last], (int, float)) and not isinstance(node[last], bool)
    ):
        node[last] = node[last] * (10.0 ** (hash(str(value)) % 40 - 20))
    else:
        node[last] = value
    return d


@settings(
    max_examples=int(sys.argv[1]) if len(sys.argv) > 1 else 30,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    database=None,
    derandomize=True,
)
@given(st.sampled_from(SCENES), st.data())
def fuzz(scene: Path, data: st.DataObject) -> None:
    base = BASE[scene]
    paths = _paths(base)
    mutated = base
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        op = data.draw(st.sampled_from(["drop", "set", "scale", "swap_link"]))
        value = data.draw(WEIRD)
        try:
            mutated = _mutate(mutated, path, op, value, ["link1", "link2", "palm_link", "base"])
        except (KeyError, IndexError, TypeError):
            continue
    try:
        gm = build_model(parse_scene(mutated, scene))
        gm.linearize()
        OUTCOMES["model"] += 1
    except GeograspError as e:
        assert "\n" not in str(e), str(e)
        OUTCOMES["typed error"] += 1


if __name__ == "__main__":
    if sys.argv[2:] == ["hostile"]:
        sys.path.insert(0, str(ROOT / "tests"))
        from fuzz_hostile import run_hostile

        print(f"FUZZ OK {run_hostile(int(sys.argv[1]))}")
    else:
        fuzz()
        print(f"FUZZ OK {OUTCOMES}")
