# An underactuated two-finger gripper (urdf/adaptive_gripper.urdf, written by
# urdf/make_adaptive_gripper.py) wrapping a cylinder (r = 25 mm, 0.1 kg) lying on its palm: the
# palm and both fingers' proximal and distal phalanges touch it (5 contacts, 1 mm
# interpenetration). One motor closes both proximal joints (the right one mimics the left in
# the URDF); the distal joints are passive, with a torsion spring, so each finger adapts to the
# object. Joint angles from make_adaptive_gripper.py (phalanges tangent to the cylinder).
description: adaptive gripper wrapping a cylinder (1 actuator, 2 passive joints)
robot:
  urdf: ../adaptive_gripper.urdf
  q0: {left_proximal: 0.2174, right_proximal: 0.2174, left_distal: 0.6029, right_distal: 0.6029}
  actuation:
    passive:
      left_distal: {stiffness: 0.5, damping: 0.002}
      right_distal: {stiffness: 0.5, damping: 0.002}
object:
  pose: {position: [0.0, 0.0, 0.024], rpy: [1.5707963267948966, 0.0, 0.0]}
  shape: {type: cylinder, radius: 0.025, length: 0.04}
  mass: 0.1
  gravity: true
squeeze: 0.5
max_normal_force: 3.0
contacts:
  - {link: palm, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: left_proximal_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: left_distal_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: right_proximal_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: right_distal_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
