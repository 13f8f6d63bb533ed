"""Model-building and analysis times of the shipped scenes (warm robot cache), per step, and
what the friction-margin analysis costs: the preload's grasp force optimization (inside
build_model) and the squeeze (beside the analysis).

python bench/bench_model.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from _timing import best

from geograsp.analysis.analyze import analyze
from geograsp.analysis.squeeze import grasp_squeeze
from geograsp.model import build_model, load_scene
from geograsp.model.preload import grasp_forces

ROOT = Path(__file__).resolve().parents[1]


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
        print(
            f"{p.stem:<20} contacts {len(gm.contacts):>2}  nv {gm.nv:>2}  build_model "
            f"{t_build * 1e3:7.2f} ms  (J, G-free kinematics + Mh: {t_jac * 1e6:6.1f} µs)  "
            f"analysis {tm['total'] * 1e3:6.2f} ms [{steps}] ms  solvable={a.solvable}\n"
            f"{'':<20} friction margins: preload (grasp force optimization, in build_model) "
            f"{t_gfo * 1e3:6.2f} ms, squeeze {t_sq * 1e3:6.2f} ms"
        )


if __name__ == "__main__":
    main()
