# Franka Panda cradling a soft roll (r = 5 cm, 15 cm long, 0.2 kg: a rolled towel or a latex-foam
# cylinder, about 170 kg/m³) in the crook of its arm: the shoulder column (link 2) and the wrist
# (link 6) press on the rims of the roll's two ends, the hand on the middle of its curved side.
# Three contacts on an arm leave the object coordinated rigid-body motions (dim Γ_uc = 4, three
# of them mostly turns), and the object is soft: its contacts give 120 N/m sideways and 300 N/m
# inwards, and the squeeze is kept gentle (normal preloads within [1, 4] N). A naive squeeze
# (the baseline) rolls the object along Γ_uc until it slips out of the arm; the decoupling
# controller squeezes it in place. The configuration and object pose were found by minimizing
# the link-object distances (1 mm interpenetration on the three links, every other collision
# geometry of the arm at least 8 mm away, the roll and links 2 to the hand at least 8 cm above
# the base's mounting plane) on panda_collision's capsules; contact points are the nearest
# points of each link's capsules to the cylinder (coal).
description: Panda cradling a soft roll with shoulder, wrist and hand
robot:
  name: panda_collision
  q0: {panda_joint1: 0.0, panda_joint2: 0.3183, panda_joint3: 0.1454, panda_joint4: -2.6105,
       panda_joint5: -0.1293, panda_joint6: 1.4422, panda_joint7: 0.534,
       panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
object:
  pose: {position: [0.157, 0.0769, 0.2633], rpy: [0.6509, 1.7372, -3.0523]}
  shape: {type: cylinder, radius: 0.05, length: 0.15}
  mass: 0.2
  gravity: true
squeeze: 1.0
# a soft object is not squeezed hard: the preload maximizes the smallest friction margin with
# every normal force in [1, 4] N (the default bound, 4 × the weight, is about 8 N)
max_normal_force: 4.0
contacts:
  - {link: panda_link2, point: nearest, model: hard_finger, stiffness: [120.0, 120.0, 300.0], damping: 0.01, friction: 0.8}
  - {link: panda_link6, point: nearest, model: hard_finger, stiffness: [120.0, 120.0, 300.0], damping: 0.01, friction: 0.8}
  - {link: panda_hand, point: nearest, model: hard_finger, stiffness: [120.0, 120.0, 300.0], damping: 0.01, friction: 0.8}
