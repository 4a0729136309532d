# The field-day world of `sleevelink demo` (seed 000 §V): rover A (rover1) works on
# a raised plateau with an obstacle course, then crosses the bridge gap over rover B
# (rover2), which drives into the gap from the ground.
# Field frame: x forward from the operator, y to the left, z up, metres.
#
#   y
#   3 +---------------- plateau (z 0.16) ----------------+gap+--- deck_east ---+
#     |                                                    |   |                |
#   1 |                                                    |   +----------------+
#     |  rover1 (A) at (-3.3, 0.0) facing +x    [obst 1]   | rover2 (B) at (3.21, 0.0)
#  -2.5 +--------------------------------------------------+    on the ground, facing +y
#    -4                  -1.5                             3.0 3.42            5.42   x
#
# The gap (x 3.00..3.42, y 1..3) is one rover wide (+ 3 cm each side) and one
# rover deep: B's SP straight (2 m) ends at (3.21, 2.0) with its deck flush with
# the plateau; A then crosses at y = 2.0 onto deck_east.
kind: rover
ground: {friction: 1.0}
boxes:
  - {id: course_obstacle_1, center: [-1.5, 0.0, 0.41], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
  - {id: course_obstacle_2, center: [0.6, -1.6, 0.41], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
platforms:
  - {id: plateau, center: [-0.5, 0.25, 0.08], size: [7.0, 5.5, 0.16]}
  - {id: deck_east, center: [4.42, 2.0, 0.08], size: [2.0, 2.0, 0.16]}
gaps:
  - {id: bridge_gap, center: [3.21, 2.0, 0.08], size: [0.42, 2.0, 0.16]}
start:
  default: {position: [-3.3, 0.0, 0.16], yaw_deg: 0}
  rover1: {position: [-3.3, 0.0, 0.16], yaw_deg: 0}
  rover2: {position: [3.21, 0.0, 0.0], yaw_deg: 90}
