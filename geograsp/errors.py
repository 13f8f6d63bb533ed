"""The one exception root of geograsp.

Every user mistake raises a subclass of :class:`GeograspError` whose message is one line naming
the field, the offending value and what was expected. The CLI prints that line and exits with
code 2. Subclasses that describe bad values also derive from :class:`ValueError`, so
``except ValueError`` keeps working for callers that do not know geograsp.
"""

from __future__ import annotations


class Described(str):
    """A description of what was given (``"an unknown key"``, ``"3 eigenvalues"``), shown in an
    error's "got …" as it reads; a value itself is shown quoted (``got 'naive'``)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return str(self)


def described(text: str) -> Described:
    """``text`` as a description of the value, for :class:`InputError`'s ``value``."""
    return Described(text)


class GeograspError(Exception):
    """Root of every error geograsp raises on purpose."""


class InputError(GeograspError, ValueError):
    """A value given by the user (scene file, CLI flag, API argument) is not acceptable."""

    def __init__(self, field: str, value: object, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        shown = repr(value)
        if len(shown) > 120:
            shown = shown[:117] + "..."
        super().__init__(f"{field}: got {shown}, expected {expected}")


def kind_of(value: object) -> Described:
    """``a list``, ``an int``: what a value is, for an error's "got …"."""
    name = type(value).__name__
    return described(f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}")


def expect(value: object, kind: type | tuple[type, ...], field: str, expected: str) -> None:
    """Raise :class:`InputError` naming ``field`` unless ``value`` is a ``kind``: an entry
    point's check of what it was handed (an argument in the wrong place otherwise fails deep
    inside as an AttributeError)."""
    if not isinstance(value, kind):
        raise InputError(field, kind_of(value), expected)


def positive_number(value: object, field: str, expected: str = "a positive finite number") -> float:
    """``value`` as a float when it is a real number (numpy's too), finite and > 0, else
    :class:`InputError` naming ``field``."""
    import math
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(field, kind_of(value), expected)
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise InputError(field, v, expected)
    return v


class SceneError(InputError):
    """The scene file is malformed or inconsistent with the robot."""


class RobotError(InputError):
    """The robot description cannot be found or loaded."""


class SolverError(GeograspError):
    """A numerical problem (convex program, eigenvalue assignment) could not be solved."""


class NumericalError(SolverError):
    """The data is too ill-conditioned for a trustworthy answer, or a result failed its own
    check: an *ambiguous rank* (a singular value inside the tolerance band, so the rank cannot be
    decided), or a self-check residual above its tolerance. The message names the check and the
    numbers; nothing is reported instead of a silently wrong answer."""


class GeograspWarning(UserWarning):
    """A result that is returned but deserves attention (e.g. nearly dependent inputs)."""


def warn(message: str) -> None:
    """Issue a :class:`GeograspWarning` attributed to the first caller outside the geograsp
    package (a fixed ``stacklevel`` named the library's own thread-policy wrapper)."""
    import os
    import sys
    import types
    import warnings

    here = os.path.dirname(os.path.abspath(__file__))
    level = 2  # 1 is this function, 2 its caller
    frame: types.FrameType | None = sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(here):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, GeograspWarning, stacklevel=level)


__all__ = [
    "Described",
    "GeograspError",
    "GeograspWarning",
    "InputError",
    "NumericalError",
    "RobotError",
    "SceneError",
    "SolverError",
    "described",
    "warn",
]
