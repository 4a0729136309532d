# The field-day world of `sleevelink demo` (seed 000 §V). Rover B (rover2) drives
# into the bridge gap from the ground; rover A (rover1) crosses over it from the
# west deck onto a raised plateau, where the obstacle course is.
# Field frame: x forward from the operator, y to the left, z up, metres.
#
#   y
#   3 +- deck_west -+gap+------------------- plateau (z 0.16) ------------------+
#     | A (2, 1.95) |   |                          [obst 1]                      |
#   1 +-------------+   |                                                        |
#                    B  |                          [obst 2]                      |
#  -2.5              (3.21, 0) facing +y  +----------------------------------------+
#     1            3.0 3.42                    7.5 7.6                      10.42   x
#
# The gap (x 3.00..3.42, y 1..3) is one rover wide (+ 3 cm each side) and one
# rover deep: B's SP straight (2 m) ends with its deck (y 1.70..2.20) flush with
# the decks, on A's line y = 1.95.
kind: rover
ground: {friction: 1.0}
boxes:
  - {id: course_obstacle_1, center: [7.5, 1.95, 0.41], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
  - {id: course_obstacle_2, center: [7.6, -0.6, 0.41], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
platforms:
  - {id: deck_west, center: [2.0, 2.0, 0.08], size: [2.0, 2.0, 0.16]}
  - {id: plateau, center: [6.92, 0.25, 0.08], size: [7.0, 5.5, 0.16]}
gaps:
  - {id: bridge_gap, center: [3.21, 2.0, 0.08], size: [0.42, 2.0, 0.16]}
start:
  default: {position: [2.0, 1.95, 0.16], yaw_deg: 0}
  rover1: {position: [2.0, 1.95, 0.16], yaw_deg: 0}
  rover2: {position: [3.21, 0.0, 0.0], yaw_deg: 90}
