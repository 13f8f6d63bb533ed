# An Allegro grasp family: cylinders of varied radius, length and mass laid across the palm
# (each slides along -x from its drawn position until it rests on the palm, 1 mm inside);
# every finger starts open and closes, phalanx after phalanx, until it touches the cylinder;
# contacts are found automatically from the collision boxes. Each grasp draws one of two
# contact sets: the whole power grasp (every phalanx and the palm that touches: no rigid-body
# motion is left, Γ_uc = 0) or the fingertips with the palm (fewer contacts: the object keeps
# coordinated rigid-body motions, Γ_uc ≠ 0, where the decoupling has something to keep still).
description: Allegro power and fingertip-and-palm grasps of cylinders
base: ../scenes/allegro_cylinder.yaml
count: 400
seed: 7
object:
  shape: cylinder
  radius: [0.036, 0.044]
  length: [0.15, 0.25]
  mass: [0.15, 0.45]
pose:
  position: {center: [0.0501, 0.0, 0.0], half_width: [0.002, 0.01, 0.01]}
  rpy: {center: [1.5707963267948966, 0.0, 0.0], half_width: [0.0, 0.0, 0.1]}
closing:
  joints: {joint_1.0: 0.0, joint_2.0: 0.0, joint_3.0: 0.0, joint_5.0: 0.0, joint_6.0: 0.0,
           joint_7.0: 0.0, joint_9.0: 0.0, joint_10.0: 0.0, joint_11.0: 0.0,
           joint_14.0: 0.0, joint_15.0: -0.16}
  penetration: 0.001
  approach: {link: palm_link, direction: [-1.0, 0.0, 0.0]}
contact_sets:
  - auto: {threshold: 0.002, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - auto: {threshold: 0.002, links: [palm_link, link_3.0, link_7.0, link_11.0, link_15.0],
           model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
