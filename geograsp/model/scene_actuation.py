"""The ``robot.actuation`` key of a scene (see :mod:`geograsp.model.actuation`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from geograsp.errors import SceneError, described
from geograsp.model.actuation import ActuationSpec
from geograsp.model.fields import _Node, _number, _short, check_keys, read_text_file
from geograsp.model.keys import SCENE_KEYS

MAX_CSV_BYTES = 1 << 20
"""Largest synergy CSV file read [bytes]."""

MAX_ACTUATORS = 100
"""At most this many synergy columns (a robot has at most 100 degrees of freedom)."""


def parse_actuation(rn: _Node, base: Path) -> ActuationSpec:
    """``robot.actuation``: ``mimic`` (bool, default true), ``passive`` (joint → {stiffness,
    damping}) and ``synergies`` ({joints, matrix | csv}: joints × actuators)."""
    an = rn.node("actuation", SCENE_KEYS["robot.actuation"])
    mimic = an.get("mimic", True)
    if not isinstance(mimic, bool):
        raise SceneError("robot.actuation.mimic", _short(mimic), "true or false")
    passive: list[tuple[str, float, float]] = []
    pv = an.get("passive")
    if pv is not None:
        if not isinstance(pv, dict) or not pv:
            raise SceneError("robot.actuation.passive", _short(pv), "a mapping joint → {...}")
        for j, spec in pv.items():
            fld = f"robot.actuation.passive.{j}"
            d = check_keys(spec, fld, SCENE_KEYS["robot.actuation.passive{}"])
            k = _number(d.get("stiffness"), f"{fld}.stiffness", positive=True)
            c = _number(d.get("damping", 0.0), f"{fld}.damping", nonneg=True)
            passive.append((str(j), k, c))
    joints: tuple[str, ...] = ()
    S = None
    if an.has("synergies"):
        sn = an.node("synergies", SCENE_KEYS["robot.actuation.synergies"])
        jl = sn.get("joints")
        if not (isinstance(jl, list) and jl and all(isinstance(x, str) for x in jl)):
            raise SceneError("robot.actuation.synergies.joints", _short(jl), "a list of joints")
        if len(set(jl)) != len(jl):
            raise SceneError("robot.actuation.synergies.joints", _short(jl), "distinct joints")
        joints = tuple(jl)
        if sn.has("matrix") == sn.has("csv"):
            raise SceneError(
                "robot.actuation.synergies",
                described("both or neither of matrix and csv"),
                "exactly one",
            )
        if sn.has("matrix"):
            S = _synergy_matrix(sn.get("matrix"), "robot.actuation.synergies.matrix", len(jl))
        else:
            S = _read_csv(base / str(sn.get("csv")), len(jl))
    return ActuationSpec(mimic=mimic, passive=tuple(passive), synergy_joints=joints, synergies=S)


def _synergy_matrix(v: Any, fld: str, rows: int) -> np.ndarray:
    """A rows × m matrix of finite numbers with no zero column."""
    if not isinstance(v, list) or len(v) != rows:
        got = (
            described(f"{len(v)} row{'' if len(v) == 1 else 's'}")
            if isinstance(v, list)
            else _short(v)
        )
        raise SceneError(f"{fld}.shape", got, f"{rows} rows, one per synergy joint")
    if not all(isinstance(r, list) and r for r in v):
        raise SceneError(fld, _short(v), "a list of rows of numbers")
    m = len(v[0])
    if m > MAX_ACTUATORS or any(len(r) != m for r in v):
        raise SceneError(
            f"{fld}.shape", [len(r) for r in v][:8], f"rows of one length ≤ {MAX_ACTUATORS}"
        )
    S = np.array(
        [[_number(x, f"{fld}[{i}][{a}]") for a, x in enumerate(r)] for i, r in enumerate(v)]
    )
    zero = np.flatnonzero(np.abs(S).sum(axis=0) == 0)
    if zero.size:
        raise SceneError(
            f"{fld}[:, {int(zero[0])}]", described("a zero column"), "every actuator moving a joint"
        )
    return S


def _read_csv(path: Path, rows: int) -> np.ndarray:
    """A synergy matrix from a CSV file (numbers separated by commas or spaces, one row a line,
    ``#`` comments), read by :func:`~geograsp.model.fields.read_text_file` (at most
    :data:`MAX_CSV_BYTES`); no message quotes it."""
    fld = "robot.actuation.synergies.csv"
    text = read_text_file(path, fld, "CSV file", MAX_CSV_BYTES)
    table: list[list[float]] = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            table.append([float(x) for x in line.replace(",", " ").split()])
        except ValueError:
            raise SceneError(fld, described(f"'{path.name}' line {n}"), "numbers only") from None
    return _synergy_matrix(table, fld, rows)


__all__ = ["parse_actuation"]
