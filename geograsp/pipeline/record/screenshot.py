"""Headless screenshots of recordings: the Rerun viewer run without a window on the CPU (Mesa's
lavapipe Vulkan driver), driven through ``rerun.experimental.ViewerClient``: it waits for the
load, seeks, pauses and saves a PNG. Also what the viewer said while loading (mesh-import
warnings) and which views reported a problem, for tests and for ``geograsp view --screenshot``."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import tempfile
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from geograsp.errors import InputError, described
from geograsp.pipeline.record.view import view_command

NO_RENDERER = (
    "a Vulkan renderer for the headless viewer: on Debian/Ubuntu `apt-get install "
    "mesa-vulkan-drivers` (Mesa's lavapipe, CPU)"
)


@dataclass(frozen=True)
class Screenshot:
    """A saved screenshot and what the viewer reported.

    Attributes:
        path: the PNG. time: the ``sim_time`` shown [s] (None: the recording has no
            timeline). warnings: the viewer's WARN and ERROR log lines while it loaded and
            drew. views: (name, view class, reports) of each view of the layout; reports are
            the view's own warnings ("nothing to show" and the like). time_range: the
            recording's ``sim_time`` range [s] (None: no such timeline).
    """

    path: Path
    time: float | None
    warnings: tuple[str, ...]
    views: tuple[tuple[str, str, tuple[str, ...]], ...]
    time_range: tuple[float, float] | None = None


def renderer_available() -> bool:
    """A Vulkan driver the headless viewer can use is installed (an ICD manifest in the
    standard places; Mesa's lavapipe is ``lvp_icd``)."""
    import os

    dirs = ["/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d"]
    extra = os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES")
    if extra:
        return any(Path(p).is_file() for p in extra.split(os.pathsep))
    return any(Path(d).is_dir() and any(Path(d).glob("*.json")) for d in dirs)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _connect(proc: subprocess.Popen[bytes], port: int, log: Path, timeout: float) -> Any:
    """A client of the viewer on ``port`` once it answers; InputError if it died first (no
    usable graphics adapter)."""
    from rerun.experimental import ViewerClient

    deadline = _time.monotonic() + timeout
    while _time.monotonic() < deadline:
        if proc.poll() is not None:
            text = log.read_text(errors="replace")
            first = next(
                (ln.strip() for ln in text.splitlines() if "panicked" in ln or "rror" in ln),
                f"exit {proc.returncode}",
            )
            raise InputError(
                "view --screenshot", described(f"no renderer ({first[:100]})"), NO_RENDERER
            )
        try:
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            return client
        except Exception:
            _time.sleep(0.3)
    raise InputError(
        "view --screenshot", described(f"no viewer answer in {timeout:g} s"), NO_RENDERER
    )


def _loaded(client: Any, timeout: float) -> Any:
    deadline = _time.monotonic() + timeout
    st = client.get_state()
    while _time.monotonic() < deadline:
        st = client.get_state()
        if not st.loading and st.recordings and st.recordings[0].timelines:
            return st
        _time.sleep(0.3)
    return st


def _sim_time_range(state: Any) -> tuple[float, float] | None:
    """The ``sim_time`` range [s] over every open recording (the first one's alone had clamped
    a simulation's time to an analysis file's single instant: "outside 0 to 0 s")."""
    spans = [
        (tl.start / 1e9, tl.end / 1e9)
        for rec in state.recordings
        for tl in rec.timelines
        if tl.name == "sim_time" and tl.start is not None and tl.end is not None
    ]
    return (min(a for a, _ in spans), max(b for _, b in spans)) if spans else None


def screenshot(
    paths: Sequence[str | Path],
    out: str | Path,
    time: float | None = None,
    size: tuple[int, int] = (1600, 900),
    settle: float = 3.0,
    timeout: float = 90.0,
) -> Screenshot:
    """Render recordings headless to the PNG ``out`` at ``sim_time`` ``time`` [s] (default:
    the end of the recording; clamped to its range). Batch grasp files get the batch's
    ``robot.rrd`` as an asset, as :func:`view_command` does. ``settle`` [s]: the wait after the
    seek, for meshes to upload before the shot.

    Raises:
        InputError: the viewer cannot render here (no Vulkan adapter).
    """
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    port = _free_port()
    cmd = view_command([str(Path(p).resolve()) for p in paths])
    cmd[1:1] = ["--headless", "--renderer", "vulkan", "--port", str(port)]
    cmd[1:1] = ["--window-size", f"{size[0]}x{size[1]}", "--hide-welcome-screen"]
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "viewer.log"
        with log.open("wb") as fh:
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT)
        try:
            client = _connect(proc, port, log, timeout=min(timeout, 60.0))
            state = _loaded(client, timeout)
            rng = _sim_time_range(state)
            shown = None
            if rng is not None:
                shown = rng[1] if time is None else min(max(time, rng[0]), rng[1])
                client.set_time("sim_time", duration=shown, play_state="paused")
            _time.sleep(settle)
            client.save_screenshot(str(out))
            logs = client.get_logs()
            state = client.get_state()
        finally:
            proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=20)
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=20)
        text = log.read_text(errors="replace")
    warnings = [f"{e.level} {e.target}: {e.message}" for e in logs if e.level in ("WARN", "ERROR")]
    warnings += [ln for ln in text.splitlines() if "panicked" in ln]
    views = tuple(
        (v.name, v.view_class, tuple(f"{r.severity}: {r.summary}" for r in v.reports))
        for v in state.views
    )
    if not out.is_file():
        raise InputError("view --screenshot", str(out), "a PNG the viewer wrote (none was)")
    return Screenshot(out, shown, tuple(warnings), views, rng)
