"""Batch throughput: grasps per second for the shipped families at 1 and 2 workers (no
simulation, no recording), the speed-up, and the per-stage breakdown.

    python bench/bench_batch.py [N]

Two rates are printed for each run:

* ``batch``: grasps / (time from the first task to the last Parquet part committed), the rate
  the progress bar shows and ``Summary.rate`` reports;
* ``end-to-end``: grasps / the whole ``run_batch`` call, which adds the worker start-up, the
  final table assembly and the histogram PNG (a fixed cost of a few tenths of a second).

One short warm-up batch runs first so that imports and the robot parse are not charged to the
first family. A probe (small LAPACK calls and Python loops) run in one process and in two at
once prints the machine's own ceiling for the speed-up: 2.0 on two idle cores, less on a VM
whose vCPUs slow each other down. Each configuration runs ``REPEATS`` times and the best run
is printed, with the median of the runs beside it: on a shared 2-core VM the same run varies
by ±30 % with what the neighbours do.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from geograsp.pipeline.batch import load_spec, run_batch

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("allegro_cylinders", "arm_cylinders")
REPEATS = 5


def _probe(_: int = 0) -> float:
    """Seconds for a fixed mix of small LAPACK calls and Python loops (like a grasp's)."""
    from threadpoolctl import threadpool_limits

    a = np.random.default_rng(0).standard_normal((44, 44))
    with threadpool_limits(1):
        t0 = time.perf_counter()
        for _ in range(2500):
            np.linalg.svd(a[:, :16], full_matrices=False)
            sum(i * i for i in range(2000))
        return time.perf_counter() - t0


def machine_ceiling() -> float:
    """The speed-up two processes of the probe reach on this machine (2.0 on two idle cores):
    the ceiling the batch's 1 -> 2 worker speed-up is measured against (best of 3)."""
    import multiprocessing as mp

    alone = min(_probe() for _ in range(3))
    with mp.get_context("fork").Pool(2) as pool:
        both = min(max(pool.map(_probe, range(2))) for _ in range(3))
    return 2.0 * alone / both


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    print(f"machine: two processes of a grasp-like probe run {machine_ceiling():.2f}x one")
    for fam in FAMILIES:  # warm-up: imports, robot parse, matplotlib
        with tempfile.TemporaryDirectory() as d:
            spec = load_spec(ROOT / "urdf" / "batches" / f"{fam}.yaml")
            run_batch(spec, Path(d) / "w.parquet", limit=2, quiet=True)
    for fam in FAMILIES:
        spec = load_spec(ROOT / "urdf" / "batches" / f"{fam}.yaml")
        n_fam = min(n, len(spec))
        rates: dict[int, float] = {}
        medians: dict[int, float] = {}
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
            medians[workers] = float(np.median([r[0] for r in runs]))
            stages = ", ".join(
                f"{k} {v * 1e3:.1f}" for k, v in summary.stage_means.items() if v > 0
            )
            print(
                f"{fam:<18} workers {workers}: batch {summary.rate:6.1f} grasps/s "
                f"(median {medians[workers]:.1f}), end-to-end {n_fam / wall:6.1f} grasps/s "
                f"({summary.ok}/{summary.total} ok; per grasp [ms]: {stages})"
            )
        print(
            f"{fam:<18} speed-up 1 -> 2 workers: {rates[2] / rates[1]:.2f}x "
            f"(of the medians: {medians[2] / medians[1]:.2f}x)"
        )


if __name__ == "__main__":
    main()
