"""Recording overhead: writing the .rrd of a 10 s, 1 kHz simulation of the Allegro grasp
(16 DoF) next to the time of simulating it. Warm: rerun is imported and one short recording
written (meshes converted, caches filled) before anything is timed; the budget is 0.3 s
without the robot's meshes.

    python bench/bench_record.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from geograsp.model import build_model, load_scene
from geograsp.pipeline.record import write_recording
from geograsp.pipeline.run import run_scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    gm = build_model(load_scene(ROOT / "urdf/scenes/allegro_cylinder.yaml"))
    warm = run_scene(gm, "decoupled", "linear", duration=0.1)  # warm caches
    import rerun  # noqa: F401  (0.7 s of import, not recording cost)

    with tempfile.TemporaryDirectory() as d:
        write_recording(Path(d) / "warm.rrd", gm, warm.analysis, {"decoupled": warm})
    for plant, ref in (("linear", 1.0), ("nonlinear", 1e-3)):
        t0 = time.perf_counter()
        run = run_scene(gm, "decoupled", plant, reference=ref, duration=10.0)
        t_sim = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as d:
            for robot in (True, False):
                t0 = time.perf_counter()
                p = write_recording(
                    Path(d) / f"r{robot}.rrd", gm, run.analysis, {"decoupled": run}, robot=robot
                )
                t_rec = time.perf_counter() - t0
                print(
                    f"{plant:<9} 10 s @ 1 kHz: simulate {t_sim:6.2f} s, record "
                    f"{'with' if robot else 'without'} robot {t_rec:5.2f} s "
                    f"({p.stat().st_size / 1e6:5.1f} MB)"
                )


if __name__ == "__main__":
    main()
