# A Panda embracing cylinders at varied poses and sizes: the cylinder is placed around the
# embrace of panda_embrace.yaml, the elbow starts open and closes until the arm it moves (the
# forearm, wrist or hand) touches it;
# contacts are found automatically from the arm's capsules (5 mm). Grasps the decoupled
# controller cannot serve are rows with status 'failed': 40 of the 200 (2026-12-25), each with
# one or two contacts that cannot hold the cylinder (no forces balance its weight, H1 fails, and
# its free motions are modes no input moves).
description: Panda whole-arm embraces of cylinders
base: ../scenes/panda_embrace.yaml
count: 200
seed: 11
object:
  shape: cylinder
  radius: [0.05, 0.07]
  length: [0.25, 0.35]
  mass: [0.3, 0.8]
pose:
  position: {center: [0.1455, 0.0, 0.3008], half_width: [0.01, 0.04, 0.02]}
  rpy: {center: [1.5707963267948966, 0.0, 0.0], half_width: [0.0, 0.0, 0.15]}
closing:
  joints: {panda_joint4: -2.2}
  penetration: 0.001
contacts:
  auto: {threshold: 0.005, model: hard_finger, stiffness: [2000.0, 2000.0, 5000.0], damping: 0.01, friction: 0.6}
