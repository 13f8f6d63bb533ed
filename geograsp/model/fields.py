"""Validating readers for untrusted YAML: bounded file reads, keys checked with a did-you-mean,
finite numbers, vectors and SPD matrices; each mistake one line naming the field path, the value
and what was expected."""

from __future__ import annotations

import difflib
import math
import re
import reprlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from geograsp._arrays import semidefinite, symmetric
from geograsp.errors import InputError, SceneError, described

Array = np.ndarray


CONTACT_MODELS: tuple[str, ...] = ("frictionless", "hard_finger", "soft_finger", "complete")


SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere", "capsule")


MAX_SCENE_BYTES = 1 << 20

MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-30, 1e30
"""Every number a scene or spec gives is 0 or of a magnitude in this range (SI units: no mass,
length, stiffness or force of a grasp is near either end)."""

MAGNITUDES = f"0 or of magnitude {MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}"
"""The range in words, for messages."""


def in_magnitude(x: complex) -> bool:
    """``x`` is 0 or has ``|x|`` in ``[MIN_MAGNITUDE, MAX_MAGNITUDE]`` (so NaN and infinities
    are not): the numbers a scene, a spec or a command-line value may hold (no product of a few
    of them leaves the floats)."""
    m = abs(x)
    return m == 0.0 or MIN_MAGNITUDE <= m <= MAX_MAGNITUDE


def check_keys(
    data: Any,
    path: str,
    allowed: tuple[str, ...],
    error: type[InputError] = SceneError,
    root: str = "scene",
    source: str = "",
) -> dict[str, Any]:
    """``data`` as a mapping whose keys are all ``allowed``, else one ``error`` naming the
    dotted field (``root`` for the top level) and the nearest allowed key. At the top level
    (``path`` empty) of the file named ``source``, a value that is not a mapping, or a mapping
    none of whose keys is allowed or near one (a typo), is not this kind of file at all: it is
    named by its type, its keys and values never quoted (it may be any file, a secret)."""
    where = f"{source}: " if source else ""
    if not isinstance(data, dict):
        got = _short(data) if path else described(f"{where}a {type(data).__name__}, not a mapping")
        raise error(path or root, got, "a mapping")
    if not path and data and not any(_near(k, allowed) for k in data):
        raise error(
            root,
            described(f"{where}a mapping without any {root} key"),
            f"a {root} file (keys from {sorted(allowed)})",
        )
    for k in data:
        if not isinstance(k, str) or k not in allowed:
            near = difflib.get_close_matches(str(k), allowed, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise error(
                _join(path, str(k)), described("an unknown key"), f"one of {sorted(allowed)}{hint}"
            )
    return data


def _near(key: object, allowed: tuple[str, ...]) -> bool:
    """Whether ``key`` is an allowed key or a typo of one (what did-you-mean would name)."""
    return isinstance(key, str) and (
        key in allowed or bool(difflib.get_close_matches(key, allowed, n=1))
    )


class _Node:
    """A mapping read from YAML, with its dotted path for error messages."""

    def __init__(self, data: Any, path: str, allowed: tuple[str, ...], source: str = "") -> None:
        self.data = check_keys(data, path, allowed, source=source)
        self.path = path

    def has(self, key: str) -> bool:
        return key in self.data and self.data[key] is not None

    def get(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def field(self, key: str) -> str:
        return _join(self.path, key)

    def node(self, key: str, allowed: tuple[str, ...]) -> _Node:
        return _Node(self.data.get(key), self.field(key), allowed)

    def number(
        self, key: str, default: float | None = None, positive: bool = False, nonneg: bool = False
    ) -> float:
        if key not in self.data:
            if default is None:
                raise SceneError(self.field(key), described("nothing"), "a number (required)")
            return default
        return _number(self.data[key], self.field(key), positive, nonneg)

    def string(
        self, key: str, choices: tuple[str, ...] | None = None, default: str | None = None
    ) -> str:
        if key not in self.data:
            if default is None:
                raise SceneError(self.field(key), described("nothing"), "a string (required)")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise SceneError(self.field(key), _short(v), "a string")
        if choices is not None and v not in choices:
            near = difflib.get_close_matches(v, choices, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SceneError(self.field(key), v, f"one of {list(choices)}{hint}")
        return v

    def vector(self, key: str, length: int) -> np.ndarray:
        return _vector(self.data.get(key), self.field(key), length)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 6, 6, 50, 50


class _Shown(str):
    """A value's text for a message: shown as it is (an error message quotes ``repr`` of its
    value, which would quote this text a second time)."""

    def __repr__(self) -> str:
        return str(self)


def _short(v: Any) -> Any:
    """A value for a message, at most 60 characters, built without expanding it (a nested
    alias structure is never walked whole: reprlib stops at depth 3 and 6 items a level)."""
    s = _REPR.repr(v)
    return _Shown(s if len(s) <= 60 else s[:57] + "...")


def _number(v: Any, fld: str, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(fld, _short(v), "a number")
    try:
        x = float(v)
    except OverflowError:
        raise SceneError(
            fld, described(f"a number of {len(str(abs(v)))} digits"), "a finite number"
        ) from None
    if not math.isfinite(x):
        raise SceneError(fld, v, "a finite number")
    if not in_magnitude(x):
        # a subnormal (5e-324 N/m) built a model whose analysis was meaningless, and 1e-300
        # next to 1 underflowed a norm to 0 (ZeroDivisionError) or overflowed one (numpy's
        # RuntimeWarning on stderr): no product of a few such numbers leaves the floats
        raise SceneError(
            fld, v, f"0 or a number of magnitude from {MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}"
        )
    if positive and x <= 0:
        raise SceneError(fld, v, "a positive number")
    if nonneg and x < 0:
        raise SceneError(fld, v, "a non-negative number")
    return x


def _vector(v: Any, fld: str, length: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)):
        raise SceneError(fld, _short(v), f"a list of {length} numbers")
    if len(v) != length:
        raise SceneError(fld, _short(v), f"a list of {length} numbers (got {len(v)})")
    return np.array([_number(x, f"{fld}[{i}]") for i, x in enumerate(v)])


def _matrix(v: Any, fld: str, n: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise SceneError(fld, _short(v), f"a {n}×{n} matrix (list of {n} rows)")
    return np.array([_vector(r, f"{fld}[{i}]", n) for i, r in enumerate(v)])


def _spd(M: np.ndarray, fld: str, semi: bool = False) -> np.ndarray:
    """``M`` when it is symmetric (to 1e-9 of its norm) and positive definite, or with
    ``semi`` positive semidefinite: eigenvalues down to −1e-12 of the largest, rounding."""
    if not symmetric(M):
        raise SceneError(fld, M.tolist(), "a symmetric matrix")
    ev = np.linalg.eigvalsh(M)
    if not (semidefinite(ev) if semi else ev.min() > 0):
        what = "semidefinite" if semi else "definite"
        raise SceneError(
            fld, M.tolist(), f"a positive {what} matrix (min eigenvalue {ev.min():.3g})"
        )
    return M


MAX_YAML_ALIASES = 8
"""More YAML aliases than this in one file are refused: a few hundred bytes of nested anchors
expand to gigabytes when a value is formatted or fingerprinted. With at most 8 aliases the
expanded document is at most about 20 times the file's own items however they are nested (the
largest product of alias counts summing to 8 is 3·3·2 = 18), and the file is at most 1 MB."""

_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader where PyYAML has it: 8 times faster than the Python one (an accepted
1 MB file took 4.5 s to scan and load, 0.7 s with libyaml), constructing the same objects."""

MAX_YAML_DEPTH = 50
"""Deeper nesting than this in one file is refused (a scene is four levels deep)."""


def resolved_path(path: Path, fld: str, what: str, error: type[InputError] = SceneError) -> Path:
    """``path`` made absolute with its symbolic links followed, or one ``error`` naming ``fld``:
    a NUL byte in it (``embedded null byte``) or a symlink loop (``Symlink loop from``), which
    were internal errors wherever a path was resolved."""
    if "\x00" in str(path):
        shown = str(path).replace("\x00", "\\0")[:80]
        raise error(fld, described(f"'{shown}'"), "a path without a NUL byte")
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError):
        raise error(
            fld, str(path), f"an existing {what} (a regular file, not a symlink loop)"
        ) from None


def read_text_file(
    path: Path, fld: str, what: str, max_bytes: int, error: type[InputError] = SceneError
) -> str:
    """The text of a user's file, or one clear ``error`` naming ``fld``: a path with a NUL byte
    or a symlink loop, not a regular file (a FIFO or a device is never read), missing, larger
    than ``max_bytes`` (checked, then read at most that much), or not UTF-8. No message quotes
    the file's content."""
    resolved_path(path, fld, what, error)
    try:
        regular = path.is_file()
        size = path.stat().st_size if regular else 0
    except (OSError, ValueError, RuntimeError):
        regular, size = False, 0
    if not regular:
        raise error(fld, str(path), f"an existing {what} (a regular file)")
    if size > max_bytes:
        raise error(fld, described(f"'{path}' ({size} bytes)"), f"at most {max_bytes} bytes")
    try:
        with path.open("rb") as fh:
            raw = fh.read(max_bytes + 1)
        if len(raw) > max_bytes:
            raise error(
                fld,
                described(f"'{path}' (grew past {max_bytes} bytes)"),
                f"at most {max_bytes} bytes",
            )
        return raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise error(fld, str(path), f"a readable UTF-8 file ({type(e).__name__})") from None


def read_yaml_file(
    path: Path, fld: str, what: str, max_bytes: int, error: type[InputError] = SceneError
) -> tuple[str, Any]:
    """The text and the parsed YAML of a user's file (:func:`read_text_file`'s checks), or one
    clear ``error`` naming ``fld``: nested deeper than :data:`MAX_YAML_DEPTH`, with more than
    :data:`MAX_YAML_ALIASES` aliases, or invalid YAML (with its line). Safe loading only (no
    Python objects). No message quotes the file's content."""
    text = read_text_file(path, fld, what, max_bytes, error)
    try:
        depth = aliases = 0
        for token in yaml.scan(text, Loader=_LOADER):
            if isinstance(
                token,
                (
                    yaml.BlockMappingStartToken,
                    yaml.BlockSequenceStartToken,
                    yaml.FlowMappingStartToken,
                    yaml.FlowSequenceStartToken,
                ),
            ):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    raise error(
                        fld,
                        described(f"{path.name}: nested deeper than {MAX_YAML_DEPTH}"),
                        f"at most {MAX_YAML_DEPTH} levels",
                    )
            elif isinstance(
                token, (yaml.BlockEndToken, yaml.FlowMappingEndToken, yaml.FlowSequenceEndToken)
            ):
                depth -= 1
            elif isinstance(token, yaml.AliasToken):
                aliases += 1
                if aliases > MAX_YAML_ALIASES:
                    raise error(
                        fld,
                        described(f"{path.name}: more than {MAX_YAML_ALIASES} YAML aliases"),
                        f"at most {MAX_YAML_ALIASES} (anchors are not a way to repeat data)",
                    )
        loader = _LOADER(text)  # a safe loader: no Python objects
        try:
            node = loader.get_single_node()
            if node is not None:
                _check_unique_keys(node, path, fld, error)
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.YAMLError as e:
        if "nesting depth" in str(getattr(e, "problem", "")):
            # libyaml's scanner looks ahead over a run of openers and stops at its own limit
            # (1000) before this loop sees the first token
            raise error(
                fld,
                described(f"{path.name}: nested deeper than {MAX_YAML_DEPTH}"),
                f"at most {MAX_YAML_DEPTH} levels",
            ) from None
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(fld, described(f"{path.name}: invalid YAML{where}"), "a YAML mapping") from None
    except RecursionError:
        raise error(
            fld, described(f"{path.name}: nested too deep"), f"at most {MAX_YAML_DEPTH} levels"
        ) from None
    if _has_cycle(data):
        raise error(
            fld,
            described(f"{path.name}: a self-referencing YAML alias"),
            "data without alias cycles",
        )
    return text, data


def _check_unique_keys(root: Any, path: Path, fld: str, error: type[InputError]) -> None:
    """Refuse a mapping that gives a key twice (YAML keeps the last one silently: a contact
    with two ``stiffness`` entries took the second). Each node is visited once, aliases and
    cycles included."""
    seen: set[int] = set()
    todo = [root]
    while todo:
        node = todo.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            lines: dict[Any, int] = {}
            for k, v in node.value:
                todo.append(v)
                if not isinstance(k, yaml.ScalarNode):
                    continue
                if k.value in lines:
                    key = k.value if re.fullmatch(r"[A-Za-z_][\w.\-]{0,39}", k.value) else "a key"
                    raise error(
                        fld,
                        described(
                            f"{path.name}: the key {key} twice in one mapping (lines "
                            f"{lines[k.value]} and {k.start_mark.line + 1})"
                        ),
                        "each key once",
                    )
                lines[k.value] = k.start_mark.line + 1
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(node.value)


def _has_cycle(data: Any) -> bool:
    """Whether a loaded YAML value contains itself (``a: &a [*a]``: json and every walk of it
    recursed forever). Each distinct list or mapping is walked once, so the time is linear in
    the file's own items, not in what its aliases expand to."""
    on_path: set[int] = set()
    done: set[int] = set()
    stack: list[tuple[Any, bool]] = [(data, False)]
    while stack:
        node, leaving = stack.pop()
        if leaving:
            on_path.discard(id(node))
            done.add(id(node))
            continue
        if not isinstance(node, (list, dict)) or id(node) in done:
            continue
        if id(node) in on_path:
            return True
        on_path.add(id(node))
        stack.append((node, True))
        stack.extend((v, False) for v in (node.values() if isinstance(node, dict) else node))
    return False
