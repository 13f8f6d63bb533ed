# The paper's case study (sections 5 and 8): contacts at (0, 2) and (2, 2), object frame at
# (1, 2), world-aligned contact axes, K = B = Mh = Mo = I.
description: paper case study
plane: xy
robot:
  urdf: ../planar_squeeze.urdf
  q0: {theta: 0.0, d: 0.0}
  inertia: identity
object:
  pose: {position: [1.0, 2.0, 0.0]}
  mass: 1.0
  inertia: identity
  shape: {type: box, size: [2.0, 0.4, 0.2]}
  gravity: false
contacts:
  - {link: link1, point: [0.0, 2.0, 0.0], axes: world, model: hard_finger, stiffness: 1.0, damping: 1.0}
  - {link: link2, point: [2.0, 2.0, 0.0], axes: world, model: hard_finger, stiffness: 1.0, damping: 1.0}
