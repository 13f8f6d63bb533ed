"""Untrusted input, measured: each case of a corpus of bad files and addresses runs the CLI in a
fresh process; it must exit 2 with one line on stderr. Prints each case's wall time and peak
memory and the largest of both (the claim in docs/security.md: within 5 s and 500 MB).

    python bench/bench_untrusted.py
"""

from __future__ import annotations

import http.server
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from corpus import chain_urdf  # noqa: E402  (the tests' own builders of bad inputs)

PLANAR = (ROOT / "urdf/scenes/planar_squeeze.yaml").read_text()


def _scene_with_urdf(d: Path, name: str, urdf_text: str | bytes) -> list[str]:
    u = d / f"{name}.urdf"
    if isinstance(urdf_text, bytes):
        u.write_bytes(urdf_text)
    else:
        u.write_text(urdf_text)
    s = d / f"{name}.yaml"
    s.write_text(PLANAR.replace("../planar_squeeze.urdf", str(u)))
    return ["analyze", str(s), "--record", str(d / f"{name}.rrd")]


def _cases(d: Path, http_port: int) -> dict[str, Callable[[], list[str]]]:
    big = (ROOT / "urdf/planar_squeeze.urdf").read_text()
    return {
        "URDF of 49 MB": lambda: _scene_with_urdf(
            d, "big", "<!-- " + "x" * (48 << 20) + " -->\n" + big
        ),
        "URDF chain of 4,000 links": lambda: _scene_with_urdf(d, "long", chain_urdf(4000, "fixed")),
        "URDF of 500 revolute joints": lambda: _scene_with_urdf(
            d, "dofs", chain_urdf(500, "revolute")
        ),
        "URDF in UTF-16 with a DTD": lambda: _scene_with_urdf(
            d,
            "u16",
            ('<?xml version="1.0" encoding="UTF-16"?><!DOCTYPE r [<!ENTITY a "a">]>' + big).encode(
                "utf-16"
            ),
        ),
        "YAML anchor bomb": lambda: _write(
            d / "bomb.yaml",
            "a: &a [1,1,1,1,1,1,1,1,1]\n"
            + "".join(
                f"{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n"
                for p, c in zip("abcdefgh", "bcdefghi", strict=True)
            )
            + "squeeze: *i\n",
            ["model"],
        ),
        "YAML nested 100,000 deep": lambda: _write(
            d / "deep.yaml", "a: " + "[" * 100_000 + "]" * 100_000 + "\n", ["model"]
        ),
        "scene list entry /dev/zero": lambda: _write(
            d / "zero.yaml", "scenes: [/dev/zero]\n", ["batch"], ["--out", str(d / "z.parquet")]
        ),
        "scheduler answering HTTP": lambda: [
            "batch",
            str(ROOT / "urdf/batches/allegro_cylinders.yaml"),
            "--out",
            str(d / "h.parquet"),
            "--scheduler",
            f"tcp://127.0.0.1:{http_port}",
        ],
        "unreachable scheduler": lambda: [
            "batch",
            str(ROOT / "urdf/batches/allegro_cylinders.yaml"),
            "--out",
            str(d / "u.parquet"),
            "--scheduler",
            "tcp://192.0.2.1:8786",
        ],
    }


def _write(p: Path, text: str, cmd: list[str], extra: list[str] | None = None) -> list[str]:
    p.write_text(text)
    return [*cmd, str(p), *(extra or [])]


def _run(args: list[str]) -> tuple[int, int, float, float]:
    """``(exit code, stderr lines, wall [s], peak memory [MB])`` of the CLI in a fresh process."""
    code = (
        "import resource, sys, time\n"
        "from geograsp.pipeline.cli import main\n"
        "t = time.perf_counter()\n"
        "try:\n    rc = main(sys.argv[1:])\nexcept SystemExit as e:\n    rc = e.code\n"
        "sys.stderr.flush()\n"
        "print(f'{rc} {time.perf_counter() - t} '\n"
        "      f'{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}', file=sys.__stdout__)\n"
    )
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120
    )
    wall = time.perf_counter() - t0
    last = r.stdout.strip().splitlines()[-1].split() if r.stdout.strip() else ["?", "0", "0"]
    rc = int(last[0]) if last[0].lstrip("-").isdigit() else r.returncode
    return rc, r.stderr.strip().count("\n") + 1, wall, int(last[2]) / 1024


def main() -> None:
    srv = http.server.HTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    worst_t, worst_m = 0.0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in _cases(Path(tmp), srv.server_address[1]).items():
            rc, lines, wall, mem = _run(make())
            ok = "ok" if rc == 2 and lines == 1 else f"UNEXPECTED (exit {rc}, {lines} lines)"
            worst_t, worst_m = max(worst_t, wall), max(worst_m, mem)
            print(f"{name:<30} {wall:6.2f} s {mem:7.1f} MB  {ok}")
    srv.shutdown()
    print(f"largest: {worst_t:.2f} s (wall, with the interpreter's start), {worst_m:.0f} MB")


if __name__ == "__main__":
    main()
