# Default reach scene: a jug among a milk carton, a trigger sprayer and a small box.
# `drake-grasp pipeline --object milk` grasps a second carton at the target's place (the
# command says so on stderr).
# Positions: bottom-face centres on the table (m, world frame, arm base at the origin).
# The hand comes in from the robot's side, wrist to the left (+y) of the jug, fingers to
# the right: the free space for the arm is x < 0.55 m, 0 < y < 0.3 m near the table.
target: {name: jug, position: [0.62, 0.0, 0.0]}
obstacles:
  - {name: milk, position: [0.72, 0.22, 0.0]}
  - {name: spray, position: [0.76, -0.20, 0.0]}
  - {name: box, position: [0.45, -0.30, 0.0]}
# Palm point 36 cm above the table, hand yawed 0.4 rad from the pre-grasp orientation.
iiwa_q0: [0.485, 0.747, -0.04, -1.702, -0.847, 2.055, -2.089]
standoff: 0.12
max_palm_speed: 0.25
duration: 5.0
view_period: 0.5
