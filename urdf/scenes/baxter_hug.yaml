# Baxter hugging a box (25 × 40 × 30 cm, 2 kg) in front of its torso with both arms: the upper
# forearms and the wrists press on the box's two sides (normals ±y), so the weight is carried by
# friction on inner links only, no gripper touches it (14 force rows against 19 joints: not
# defective, unlike the embrace; every internal force is reachable). The shoulder, elbow and
# wrist angles and the box position were found by minimizing the link-box distances (2 mm interpenetration) with
# side-facing normals; contact points are the nearest points of each link's collision geometry
# to the box (coal), normals from the link into the box.
description: Baxter two-arm hug of a box
robot:
  name: baxter
  q0: {left_s0: -0.7879, left_s1: 0.0007, left_e1: 1.6322, left_w1: 0.4673,
       right_s0: 0.7879, right_s1: 0.0007, right_e1: 1.6322, right_w1: 0.4673}
object:
  pose: {position: [0.5508, 0.0, 0.0788]}
  shape: {type: box, size: [0.25, 0.40, 0.30]}
  mass: 2.0
  gravity: true
squeeze: 5.0
contacts:
  - {link: left_upper_forearm, point: nearest, model: soft_finger, stiffness: [3000.0, 3000.0, 8000.0, 5.0], damping: 0.01, friction: 0.8}
  - {link: left_wrist, point: nearest, model: hard_finger, stiffness: [3000.0, 3000.0, 8000.0], damping: 0.01, friction: 0.8}
  - {link: right_upper_forearm, point: nearest, model: soft_finger, stiffness: [3000.0, 3000.0, 8000.0, 5.0], damping: 0.01, friction: 0.8}
  - {link: right_wrist, point: nearest, model: hard_finger, stiffness: [3000.0, 3000.0, 8000.0], damping: 0.01, friction: 0.8}
