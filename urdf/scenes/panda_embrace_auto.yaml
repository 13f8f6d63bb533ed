# The panda_embrace grasp (Franka Panda embracing a horizontal cylinder (r = 6 cm, 30 cm long, 0.5 kg) between its
# shoulder column (links 1, 2) and its forearm and hand (links 5, 7, hand): a whole-arm grasp
# in which most contacts are on inner links. The configuration and object position were found by
# minimizing the link-object distances (1 mm interpenetration) on panda_collision's capsules.
# Contacts are found automatically: every capsule or sphere of the arm within 5 mm of the
# cylinder gets a contact at its coal witness point, normal from the link into the object, and
# a link lying along the cylinder gets one at each end of the line it touches (link 2: two).
description: Panda whole-arm embrace of a cylinder, contacts found automatically
robot:
  name: panda_collision
  q0: {panda_joint1: 0.0, panda_joint2: 0.449, panda_joint3: 0.0, panda_joint4: -2.8139,
       panda_joint5: 0.0, panda_joint6: 1.0098, panda_joint7: 0.8,
       panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
object:
  pose: {position: [0.1455, 0.0, 0.3008], rpy: [1.5707963267948966, 0.0, 0.0]}
  shape: {type: cylinder, radius: 0.06, length: 0.30}
  mass: 0.5
  gravity: true
squeeze: 2.0
contacts:
  auto: {threshold: 0.005, model: hard_finger, stiffness: [2000.0, 2000.0, 5000.0], damping: 0.01, friction: 0.6}
