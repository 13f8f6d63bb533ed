"""Batch throughput: grasps per second for the shipped families at 1 and 2 workers (no
simulation, no recording), the speed-up, and the per-stage breakdown.

    python bench/bench_batch.py [N]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from geograsp.pipeline.batch import load_spec, run_batch

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 120
    for fam in ("allegro_cylinders", "arm_cylinders"):
        spec = load_spec(ROOT / "urdf" / "batches" / f"{fam}.yaml")
        rates = {}
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                _, summary = run_batch(
                    spec, Path(d) / "r.parquet", workers=workers, limit=n, quiet=True
                )
                wall = time.perf_counter() - t0
            rates[workers] = n / wall
            stages = ", ".join(
                f"{k} {v * 1e3:.1f}" for k, v in summary.stage_means.items() if v > 0
            )
            print(
                f"{fam:<18} workers {workers}: {rates[workers]:6.1f} grasps/s "
                f"({summary.ok}/{summary.total} ok; per grasp [ms]: {stages})"
            )
        print(f"{fam:<18} speed-up 1 -> 2 workers: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
