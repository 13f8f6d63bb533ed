"""Output locations: checked before the work that fills them, so a path that cannot be written
is one clear error up front instead of an internal error after the run."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from geograsp.errors import InputError


def writable_dir(folder: Path, field: str, value: object) -> Path:
    """Create ``folder`` (and its parents) if needed and check that files can be made in it.

    Raises:
        InputError: naming ``field`` and ``value`` (the user's own spelling of the path), with
            the system's reason (read-only, no such parent, permission, disk full).
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".geograsp-probe-"):
            pass
    except OSError as e:
        reason = e.strerror or type(e).__name__
        raise InputError(
            field, str(value), f"a location geograsp can write to ({reason})"
        ) from None
    return folder


def temporary_path(path: Path) -> Path:
    """Where a crash-safe write of ``path`` goes first: ``.NAME.tmp-PID`` beside it, renamed
    onto ``path`` once complete."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def remove_stale_temporaries(folder: Path, name: str = "*") -> None:
    """Remove the :func:`temporary_path` files of ``name`` (any name by default) in ``folder``
    that a killed writer left: those whose process no longer runs."""
    if not folder.is_dir():
        return
    for tmp in folder.glob(f".{name}.tmp-*"):
        pid = tmp.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _alive(int(pid)):
            with contextlib.suppress(OSError):
                tmp.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True
