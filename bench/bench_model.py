"""Model-building and analysis times of the shipped scenes (warm robot cache), per step, and
what the friction-margin analysis costs: the preload's grasp force optimization (inside
build_model) and the squeeze (beside the analysis), each beside the Clarabel solves it makes,
their interior-point iterations and the time inside them (one call, not the best of ten);
on the scenes whose H2 fails, the stiffness repair (best of ten, compiled once before).

python bench/bench_model.py
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import clarabel
import numpy as np
import pinocchio as pin
from _timing import best

from geograsp.analysis.analyze import analyze
from geograsp.analysis.squeeze import grasp_squeeze
from geograsp.model import build_model, load_scene
from geograsp.model.preload import grasp_forces

ROOT = Path(__file__).resolve().parents[1]


class ClarabelClock:
    """Counts the Clarabel solves of a call, their interior-point iterations and the wall time
    inside them (by wrapping ``clarabel.DefaultSolver``): the floor of the friction margins."""

    def __init__(self) -> None:
        self.solves = self.iterations = 0
        self.seconds = 0.0
        self.real = clarabel.DefaultSolver

    def __enter__(self) -> ClarabelClock:
        clock, real = self, self.real

        class Timed:
            def __init__(self, *args: Any) -> None:
                t0 = time.perf_counter()
                self.s = real(*args)
                clock.seconds += time.perf_counter() - t0

            def update(self, **kw: Any) -> None:
                self.s.update(**kw)

            def solve(self) -> Any:
                t0 = time.perf_counter()
                sol = self.s.solve()
                clock.seconds += time.perf_counter() - t0
                clock.solves += 1
                clock.iterations += int(sol.iterations)
                return sol

        clarabel.DefaultSolver = Timed
        return self

    def __exit__(self, *exc: object) -> None:
        clarabel.DefaultSolver = self.real

    def __str__(self) -> str:
        return (
            f"{self.solves} Clarabel solves, {self.iterations} iterations, "
            f"{self.seconds * 1e3:.2f} ms in Clarabel"
        )


def main() -> None:
    for p in sorted((ROOT / "urdf" / "scenes").glob("*.yaml")):
        sc = load_scene(p)
        gm = build_model(sc)  # warms the robot cache
        t_build = best(lambda sc=sc: build_model(sc))
        m = gm.robot.model
        d = m.createData()

        def jac(gm=gm, m=m, d=d) -> None:  # type: ignore[no-untyped-def]
            pin.computeJointJacobians(m, d, gm.q0)
            np.vstack(
                [
                    c.directions
                    @ pin.getFrameJacobian(
                        m, d, c.joint, pin.SE3(np.eye(3), c.point_in_joint), pin.LOCAL_WORLD_ALIGNED
                    )
                    for c in gm.contacts
                ]
            )
            pin.crba(m, d, gm.q0)

        t_jac = best(jac, 200)
        lin = gm.linearize()
        sizes = [c.rows for c in gm.contacts]
        a = analyze(lin, sizes, repair=False)
        reps = [analyze(lin, sizes, repair=False).timings for _ in range(10)]
        tm = {k: min(r[k] for r in reps) for k in reps[0]}
        steps = ", ".join(f"{k} {v * 1e3:.2f}" for k, v in tm.items() if k != "total")
        s = gm.scene
        t_gfo = best(
            lambda gm=gm, s=s: grasp_forces(
                gm.G,
                gm.w_ext,
                gm.contacts,
                s.squeeze,
                gm.planar,
                s.max_normal_force,
                gm.object_position,
            ),
            10,
        )
        t_sq = best(lambda gm=gm, lin=lin, a=a: grasp_squeeze(gm, lin, a), 10)
        with ClarabelClock() as c_gfo:
            grasp_forces(
                gm.G, gm.w_ext, gm.contacts, s.squeeze, gm.planar, s.max_normal_force,
                gm.object_position,
            )  # fmt: skip
        with ClarabelClock() as c_sq:
            grasp_squeeze(gm, lin, a)
        repair = ""
        if not a.H2.holds:  # the stiffness repair, on the grasps whose H2 fails (best of 10)
            analyze(lin, sizes, repair=True)  # compiles its program once
            t_rep = min(analyze(lin, sizes, repair=True).timings["repair"] for _ in range(10))
            repair = f", stiffness repair (H2 fails) {t_rep * 1e3:.2f} ms"
        print(
            f"{p.stem:<20} contacts {len(gm.contacts):>2}  nv {gm.nv:>2}  build_model "
            f"{t_build * 1e3:7.2f} ms  (J, G-free kinematics + Mh: {t_jac * 1e6:6.1f} µs)  "
            f"analysis {tm['total'] * 1e3:6.2f} ms [{steps}] ms  solvable={a.solvable}\n"
            f"{'':<20} friction margins: preload (grasp force optimization, in build_model) "
            f"{t_gfo * 1e3:6.2f} ms ({c_gfo}), squeeze {t_sq * 1e3:6.2f} ms ({c_sq}){repair}"
        )


if __name__ == "__main__":
    main()
