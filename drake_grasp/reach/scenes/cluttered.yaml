# Cluttered reach scene: a box (6 x 6 x 12 cm) stands between the palm's start and the jug's
# pre-grasp point, so the straight line from start to pre-grasp runs through it (the
# robot would penetrate it by up to 4.6 cm along that line) and the field must bend the
# palm's path over it. A bottle stands where the wrist (iiwa links 5-6) comes down at
# the end, 3 cm from it at the pre-grasp pose: the diff IK's collision dampers keep the
# arm off it.
# Positions: bottom-face centres on the table (m, world frame, arm base at the origin).
# The reach's labels (BOX, CYL, HNDL, ...) are what its classifier recognises in simulated
# views, so they can differ from the object's own class (`drake-grasp reach --json`).
target: {name: jug, position: [0.78, 0.0, 0.0]}
obstacles:
  - {name: box, position: [0.47, 0.0, 0.0]}
  - {name: bottle1, position: [0.72, 0.22, 0.0]}
  - {name: spray, position: [0.76, -0.20, 0.0]}
# Palm point at (0.38, 0.0, 0.19) m, hand in the pre-grasp orientation (palm_ik).
iiwa_q0: [0.579, 1.01, 0.038, -1.945, -0.978, 1.706, -1.714]
standoff: 0.12
max_palm_speed: 0.25
duration: 5.0
view_period: 0.5
