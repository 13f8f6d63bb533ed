"""Output locations: checked before the work that fills them, so a path that cannot be written
is one clear error up front instead of an internal error after the run."""

from __future__ import annotations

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
