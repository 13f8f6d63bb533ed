# The Allegro right hand's grasp of allegro_cylinder.yaml (same pose, same cylinder) held by
# the palm and the four distal phalanges only (5 contacts): with fewer contacts than the power
# grasp the object keeps coordinated rigid-body motions (dim Γ_uc = 3), motions the joints can
# give it without deforming any contact. A naive squeeze (the baseline) moves the object along
# them; the decoupling controller leaves that component at zero. H2 fails here, the V* test
# passes: the decoupled controller takes route vstar.
description: Allegro fingertips and palm on a cylinder
robot:
  name: allegro_right_hand
  q0: {joint_0.0: 0.0, joint_1.0: 0.612, joint_2.0: 1.2782, joint_3.0: 0.0908,
       joint_4.0: 0.0, joint_5.0: 0.7269, joint_6.0: 1.2027, joint_7.0: 0.2009,
       joint_8.0: 0.0, joint_9.0: 0.612, joint_10.0: 1.2782, joint_11.0: 0.0908,
       joint_12.0: 1.3, joint_13.0: 0.3, joint_14.0: 0.6735, joint_15.0: -0.1106}
object:
  pose: {position: [0.0501, 0.0, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
  shape: {type: cylinder, radius: 0.04, length: 0.20}
  mass: 0.3
  gravity: true
squeeze: 1.0
# the preload maximizes the smallest friction margin with every normal force in [1, 3] N
max_normal_force: 3.0
contacts:
  - {link: palm_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_3.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_7.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_11.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_15.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
