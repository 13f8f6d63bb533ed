# Allegro right hand power grasp of a cylinder (r = 4 cm, 20 cm long, 0.3 kg) lying across the
# palm: the palm, the proximal, medial and distal phalanges of the index, middle and ring fingers
# and the thumb's medial and distal links touch it (12 contacts, 1 mm interpenetration).
# Contact points are the nearest points of each link's collision box to the cylinder (coal),
# normals from the link into the object. Joint angles were found by closing each finger until
# its link touches the cylinder.
description: Allegro power grasp of a cylinder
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
# the preload maximizes the smallest friction margin with every normal force in [1, 3] N (a
# stronger preload raises the margin, 84 % at 11.8 N, but stiffens the geometric terms and
# shrinks the squeeze the nonlinear plant takes)
max_normal_force: 3.0
contacts:
  - {link: palm_link, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_1.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_2.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_3.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_5.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_6.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_7.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_9.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_10.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_11.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_14.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: link_15.0, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
