"""Simulation speed: 10 s at 1 kHz on the linear model, and the nonlinear plant, per scene.

python bench/bench_simulate.py
"""

from __future__ import annotations

import time
from pathlib import Path

from geograsp.analysis.analyze import analyze
from geograsp.analysis.synthesis import synthesize
from geograsp.model import build_model, load_scene
from geograsp.pipeline.run import run_scene
from geograsp.pipeline.simulate import simulate_linear, simulate_nonlinear

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    # the default 1 N squeeze, which every shipped scene holds on the nonlinear plant
    for name, ref in (
        ("allegro_cylinder", 1.0),
        ("allegro_fingertips", 1.0),
        ("hand20_cylinder", 1.0),
        ("panda_embrace", 1.0),
        ("panda_embrace_auto", 1.0),
        ("panda_soft_roll", 1.0),
        ("baxter_hug", 1.0),
        ("planar_squeeze", 1.0),
        ("adaptive_gripper_cylinder", 1.0),
    ):
        gm = build_model(load_scene(ROOT / "urdf" / "scenes" / f"{name}.yaml"))
        run_scene(gm, "decoupled", "linear", duration=0.1)  # warm caches
        run_scene(gm, "decoupled", "nonlinear", duration=0.01)  # and the compiled kernels
        lin = gm.linearize(geometric=True)
        a = analyze(lin, [c.rows for c in gm.contacts], repair=False)
        t0 = time.perf_counter()
        ctrl = synthesize(lin, a)
        t_syn = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_linear(ctrl, gm, 1.0, 10.0, 1e-3)
        t_lin = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_nonlinear(ctrl, gm, ref, 2.0, 1e-3)
        t_nl = (time.perf_counter() - t0) / 2.0
        print(
            f"{name:<18} n = {lin.n + ctrl.T.shape[0]:>3} (with integrators)  synthesis "
            f"{t_syn * 1e3:7.1f} ms  linear 10 s @ 1 kHz {t_lin * 1e3:7.1f} ms  nonlinear "
            f"{1 / t_nl:5.1f}× real time ({t_nl * 1e3:.0f} ms per simulated s, 1 kHz)"
        )


if __name__ == "__main__":
    main()
