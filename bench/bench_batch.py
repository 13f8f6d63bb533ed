"""Batch throughput: grasps per second for the shipped families at 1 and 2 workers (no
simulation, no recording), the speed-up, and the per-stage breakdown.

    python bench/bench_batch.py [N]

Two rates are printed for each run:

* ``batch``: grasps / (time from the first task to the last Parquet part committed), the rate
  the progress bar shows and ``Summary.rate`` reports;
* ``end-to-end``: grasps / the whole ``run_batch`` call, which adds the worker start-up, the
  final table assembly and the histogram PNG (a fixed cost of a few tenths of a second).

One short warm-up batch runs first so that imports and the robot parse are not charged to the
first family. Each configuration runs ``REPEATS`` times and the best run is printed: on a shared
2-core VM the same run varies by ±30 % with what the neighbours do.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from geograsp.pipeline.batch import load_spec, run_batch

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("allegro_cylinders", "arm_cylinders")
REPEATS = 5


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    for fam in FAMILIES:  # warm-up: imports, robot parse, matplotlib
        with tempfile.TemporaryDirectory() as d:
            spec = load_spec(ROOT / "urdf" / "batches" / f"{fam}.yaml")
            run_batch(spec, Path(d) / "w.parquet", limit=2, quiet=True)
    for fam in FAMILIES:
        spec = load_spec(ROOT / "urdf" / "batches" / f"{fam}.yaml")
        n_fam = min(n, len(spec))
        rates: dict[int, float] = {}
        for workers in (1, 2):
            runs = []
            for _ in range(REPEATS):
                with tempfile.TemporaryDirectory() as d:
                    t0 = time.perf_counter()
                    _, summ = run_batch(
                        spec, Path(d) / "r.parquet", workers=workers, limit=n_fam, quiet=True
                    )
                    runs.append((summ.rate, time.perf_counter() - t0, summ))
            _, wall, summary = max(runs, key=lambda r: r[0])
            rates[workers] = summary.rate
            stages = ", ".join(
                f"{k} {v * 1e3:.1f}" for k, v in summary.stage_means.items() if v > 0
            )
            print(
                f"{fam:<18} workers {workers}: batch {summary.rate:6.1f} grasps/s, "
                f"end-to-end {n_fam / wall:6.1f} grasps/s ({summary.ok}/{summary.total} ok; "
                f"per grasp [ms]: {stages})"
            )
        print(f"{fam:<18} speed-up 1 -> 2 workers: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
