"""What an observer costs: its design beside the synthesis, and the simulations with it beside
the full-state ones (issue targets: design ≤ 2 ms on the Allegro grasp, simulation ≤ 2×).

python bench/bench_observer.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _timing import best

from geograsp.analysis.analyze import analyze
from geograsp.analysis.observer import design_observer, with_controller
from geograsp.analysis.sensors import detectability
from geograsp.analysis.synthesis import synthesize
from geograsp.model import build_model, load_scene
from geograsp.pipeline.estimation import Estimation
from geograsp.pipeline.run import scene_sensors
from geograsp.pipeline.simulate import simulate_linear, simulate_nonlinear

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 5


def main() -> None:
    for name in ("allegro_cylinder", "allegro_fingertips", "hand20_cylinder", "panda_embrace"):
        gm = build_model(load_scene(ROOT / "urdf" / "scenes" / f"{name}.yaml"))
        lin = gm.linearize(geometric=True)
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes, repair=True)
        t_syn = best(lambda: synthesize(lin, a, sizes=sizes), 10)  # noqa: B023
        ctrl = synthesize(lin, a, sizes=sizes)
        print(f"{name}: n = {lin.n}, synthesis {t_syn * 1e3:.2f} ms")
        for s in ("joints", "joints+forces", "joints+object_pose"):
            se = scene_sensors(gm, lin, s)
            t_det = best(lambda: detectability(lin, se), 50)  # noqa: B023
            # five rounds of 40 calls, 0.2 s apart: the machine's slow phases last seconds, so
            # the spread of the rounds' bests shows them beside the undisturbed figure
            rounds = []
            for _ in range(ROUNDS):
                rounds.append(best(lambda: design_observer(lin, se), 40))  # noqa: B023
                time.sleep(0.2)
            print(
                f"  {s:<19} p = {se.outputs:>3}: detectability {t_det * 1e3:5.2f} ms, "
                f"observer design (with it) {min(rounds) * 1e3:5.2f} ms "
                f"(rounds' bests {min(rounds) * 1e3:.2f}–{max(rounds) * 1e3:.2f})"
            )
        se = scene_sensors(gm, lin, "joints+forces")
        obs = with_controller(ctrl, design_observer(lin, se))
        est = Estimation(obs, np.zeros(lin.n))
        simulate_linear(ctrl, gm, 1.0, 0.1, estimation=est)  # warm
        # and the nonlinear plant's compiled kernels loaded (0.9 s a process, not a run's cost)
        simulate_nonlinear(ctrl, gm, 1.0, 0.01)
        t0 = time.perf_counter()
        simulate_linear(ctrl, gm, 1.0, 10.0)
        t_lf = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_linear(ctrl, gm, 1.0, 10.0, estimation=est)
        t_lo = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_nonlinear(ctrl, gm, 1.0, 1.0)
        t_nf = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_nonlinear(ctrl, gm, 1.0, 1.0, estimation=est)
        t_no = time.perf_counter() - t0
        print(
            f"  linear 10 s @ 1 kHz: full state {t_lf * 1e3:.0f} ms, joints+forces observer "
            f"{t_lo * 1e3:.0f} ms ({t_lo / t_lf:.2f}×); nonlinear 1 s: {t_nf * 1e3:.0f} ms vs "
            f"{t_no * 1e3:.0f} ms ({t_no / t_nf:.2f}×)"
        )


if __name__ == "__main__":
    main()
