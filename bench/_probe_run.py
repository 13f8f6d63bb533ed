"""Running one case of bench/probe_untrusted.py: a fresh CLI process in its own session, its
wall time and peak memory (own maximum RSS and its process tree's summed RSS), and the case's
criterion checked on what it printed and wrote."""

from __future__ import annotations

import contextlib
import http.server
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from corpus import MARKER

LIMIT_S, LIMIT_MB = 5.0, 500.0


@dataclass
class Case:
    """One probe case: ``argv`` of ``geograsp``; ``criterion`` (see probe_untrusted.py);
    ``env`` added to the environment; ``folder`` scanned for :data:`MARKER` afterwards;
    ``after`` an extra check returning why it failed (or None); ``kill_at`` [s] for ``kill``."""

    klass: str
    name: str
    argv: list[str]
    criterion: str = "error"
    env: dict[str, str] = field(default_factory=dict)
    folder: Path | None = None
    after: Callable[[Result], str | None] | None = None
    before: Callable[[], None] | None = None
    kill_at: float | None = None


@dataclass
class Result:
    rc: int
    out: str
    err: str
    wall: float
    mb: float


def _tree_rss_kb(pid: int) -> int:
    """Summed VmRSS of ``pid`` and its descendants [kB] (0 for those already gone)."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        with contextlib.suppress(OSError):
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
            for t in os.listdir(f"/proc/{p}/task"):
                todo += [int(c) for c in Path(f"/proc/{p}/task/{t}/children").read_text().split()]
    return total


def run(argv: list[str], env: dict[str, str], kill_at: float | None = None) -> Result:
    """The CLI in a fresh process and session, stopped (SIGKILL to its session) at ``kill_at``
    or after 30 s."""
    with (
        tempfile.TemporaryFile() as fo,
        tempfile.TemporaryFile() as fe,
        tempfile.NamedTemporaryFile("r") as fm,
    ):
        t0 = time.perf_counter()
        # under /usr/bin/time: a child's maximum RSS from wait4 starts at its parent's (Linux
        # keeps it across exec), so this probe's own memory would be counted otherwise
        p = subprocess.Popen(
            [
                "/usr/bin/time",
                "-q",
                "-f",
                "%M",
                "-o",
                fm.name,
                sys.executable,
                "-m",
                "geograsp.pipeline.cli",
                *argv,
            ],
            stdout=fo,
            stderr=fe,
            stdin=subprocess.DEVNULL,
            env={**os.environ, **env},
            start_new_session=True,
        )
        peak_kb = 0
        stop = kill_at if kill_at is not None else 30.0
        while True:
            pid, status = os.waitpid(p.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > stop:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                _, status = os.waitpid(p.pid, 0)
                break
            peak_kb = max(peak_kb, _tree_rss_kb(p.pid))
            time.sleep(0.02)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        with contextlib.suppress(ProcessLookupError):  # workers it left behind
            os.killpg(p.pid, signal.SIGKILL)
        fo.seek(0)
        fe.seek(0)
        maxrss = fm.read().strip().splitlines()
        own_kb = int(maxrss[-1]) if maxrss and maxrss[-1].isdigit() else 0
        return Result(
            p.returncode,
            fo.read().decode(errors="replace"),
            fe.read().decode(errors="replace"),
            wall,
            max(peak_kb, own_kb) / 1024,
        )


def _leaks(folder: Path | None) -> str | None:
    """The first file under ``folder`` (not a planted secret) that holds :data:`MARKER`;
    Parquet tables are read (their pages may be compressed)."""
    if folder is None:
        return None
    for f in folder.rglob("*"):
        if not f.is_file() or f.name.startswith("secret_") or f.is_symlink():
            continue
        if f.stat().st_size > 64 << 20:  # the corpus's own padding, not an output
            continue
        if f.suffix == ".parquet":
            import pyarrow.parquet as pq

            text = str(pq.read_table(f).to_pylist())
        else:
            text = f.read_bytes().decode(errors="replace")
        if MARKER in text:
            return f.name
    return None


def check(case: Case, tmp: Path) -> tuple[bool, str, float, float]:
    """``(passed, why not, wall [s], peak [MB])`` of ``case`` under its criterion."""
    if case.before is not None:
        case.before()
    r = run(case.argv, case.env, case.kill_at)
    why: list[str] = []
    lines = r.err.count("\n") if r.err.endswith("\n") else r.err.count("\n") + bool(r.err)
    if case.criterion == "error":
        if r.rc != 2:
            why.append(f"exit {r.rc}")
        if lines != 1:
            why.append(f"{lines} stderr lines")
        if r.wall > LIMIT_S:
            why.append("too slow")
    elif case.criterion == "quiet":
        if r.rc not in (0, 3):
            why.append(f"exit {r.rc}")
        if r.err:
            why.append(f"stderr {lines} lines")
    elif case.criterion == "quiet-or-error":
        if not ((r.rc in (0, 3) and not r.err) or (r.rc == 2 and lines == 1)):
            why.append(f"exit {r.rc}, {lines} stderr lines")
    elif case.criterion in ("row", "clean", "symlink") and r.rc != 0:
        why.append(f"exit {r.rc}")
    if r.mb > LIMIT_MB:
        why.append("too much memory")
    if MARKER in r.out + r.err:
        why.append("marker in output")
    leak = _leaks(case.folder)
    if leak:
        why.append(f"marker in {leak}")
    if case.after is not None:
        extra = case.after(r)
        if extra:
            why.append(extra)
    shown = "; ".join(why) + (f" [{r.err.strip().splitlines()[-1][:150]}]" if why and r.err else "")
    return not why, shown, r.wall, r.mb


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args: object) -> None:
        pass


class Servers:
    """Addresses a ``--scheduler`` may name: an HTTP server, one that streams garbage, one that
    accepts and never answers, a Dask scheduler without workers; closed on exit."""

    def __enter__(self) -> Servers:
        self.http = http.server.HTTPServer(("127.0.0.1", 0), _QuietHandler)
        threading.Thread(target=self.http.serve_forever, daemon=True).start()
        self.silent = socket.socket()
        self.silent.bind(("127.0.0.1", 0))
        self.silent.listen(16)  # the kernel completes the handshake; nobody ever answers
        self.garbage = socket.socket()
        self.garbage.bind(("127.0.0.1", 0))
        self.garbage.listen(16)
        self._stop = threading.Event()
        threading.Thread(target=self._stream, daemon=True).start()
        self.scheduler = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--port",
                "0",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--no-show",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.scheduler_address = self._scheduler_address()
        return self

    def _scheduler_address(self) -> str:
        assert self.scheduler.stderr is not None
        deadline = time.time() + 60
        for line in self.scheduler.stderr:
            if "Scheduler at:" in line:
                threading.Thread(target=self.scheduler.stderr.read, daemon=True).start()
                return line.split("Scheduler at:")[1].strip()
            if time.time() > deadline:
                break
        raise RuntimeError("the Dask scheduler did not start")

    def _stream(self) -> None:
        self.garbage.settimeout(0.2)
        while not self._stop.is_set():
            try:
                c, _ = self.garbage.accept()
            except OSError:
                continue
            threading.Thread(target=self._flood, args=(c,), daemon=True).start()

    def _flood(self, c: socket.socket) -> None:
        with contextlib.suppress(OSError):
            while not self._stop.is_set():  # a huge length prefix, then bytes forever
                c.sendall(b"\xff" * 65536)

    def address(self, which: str) -> str:
        port = {
            "http": self.http.server_address[1],
            "silent": self.silent.getsockname()[1],
            "garbage": self.garbage.getsockname()[1],
        }[which]
        return f"tcp://127.0.0.1:{port}"

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self.http.shutdown()
        self.silent.close()
        self.garbage.close()
        os.killpg(self.scheduler.pid, signal.SIGTERM)
        self.scheduler.wait(timeout=30)
