# A five-finger, 20-joint hand (hand20.urdf, made by ../make_hand20.py) in a power grasp of a
# cylinder (r = 40 mm, 140 mm long, 0.25 kg) lying across the palm: the palm, the proximal and
# middle phalanges of all five fingers and the middle finger's distal phalanx touch it
# (12 contacts, 1 mm interpenetration). Contact points are the nearest points of each link's
# collision box to the cylinder (coal), normals from the link into the object. Joint angles
# were found by closing each finger joint in turn until its link touches the cylinder.
description: 20-joint hand power grasp of a cylinder (12 contacts)
robot:
  urdf: ../hand20.urdf
  q0: {index_abd: 0.0, index_mcp: 1.1622, index_pip: 0.537, index_dip: 0.3, middle_abd: 0.0,
       middle_mcp: 1.1622, middle_pip: 0.6204, middle_dip: 0.683, ring_abd: 0.0,
       ring_mcp: 1.1622, ring_pip: 0.537, ring_dip: 0.3, little_abd: 0.0, little_mcp: 1.1622,
       little_pip: 0.293, little_dip: 0.3, thumb_rot: 0.0, thumb_abd: 0.0, thumb_mcp: 1.6205,
       thumb_ip: 0.2914}
object:
  pose: {position: [0.0, 0.02, 0.049], rpy: [0.0, 1.5707963267948966, 0.0]}
  shape: {type: cylinder, radius: 0.04, length: 0.14}
  mass: 0.25
  gravity: true
squeeze: 1.0
contacts:
  - {link: palm, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: index_proximal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: index_middle, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: middle_proximal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: middle_middle, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: middle_distal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: ring_proximal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: ring_middle, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: little_proximal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: little_middle, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: thumb_proximal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
  - {link: thumb_distal, point: nearest, model: hard_finger, stiffness: [300.0, 300.0, 1000.0], damping: 0.02, friction: 0.8}
