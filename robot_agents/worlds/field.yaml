# The rovers' default world (seed 000 §V): an obstacle course, a raised deck with
# edges, and a gap in the deck for the two-robot bridge task.
# Field frame: x forward from the operator, y to the left, z up, metres.
#
#   y
#   3 |      +-------- deck_west --------+gap+-------- deck_east --------+
#     |      |  rover1 (A) at (2.0, 2.0)  |   |                           |   height 0.16 m
#   1 |      +---------------------------+   +---------------------------+
#     |                                  rover2 (B) at (3.21, 0.3) facing +y
#   0 +------------------------------------------------------------------------ x
#     |   start (1.0, -1.5)  [obst 1]        [obst 2]   goal (6.0, -1.5)  |wall
#  -3 |  ============================ south wall ===========================
#          1     2     3     4     5     6     7
#
# The gap (x 3.00..3.42, y 1..3) is exactly one rover wide (deck 0.36 m across
# + 3 cm each side) and one rover deep (deck top 0.16 m = deck height): rover B
# drives north into it along x = 3.21 (SP straight {distance: 1.75}: its deck
# then spans y 1.75..2.25) and rover A then drives east along y = 2.0 across
# B's deck from deck_west to deck_east.
kind: rover
ground: {friction: 1.0}
boxes:
  - {id: course_obstacle_1, center: [2.8, -1.5, 0.25], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
  - {id: course_obstacle_2, center: [4.5, -1.5, 0.25], size: [0.4, 1.0, 0.5], color: [0.7, 0.2, 0.2, 1]}
  - {id: course_wall_end, center: [7.7, -1.5, 0.25], size: [0.2, 3.2, 0.5]}
  - {id: course_wall_south, center: [4.3, -3.2, 0.25], size: [7.0, 0.2, 0.5]}
platforms:
  - {id: deck_west, center: [2.0, 2.0, 0.08], size: [2.0, 2.0, 0.16]}
  - {id: deck_east, center: [4.42, 2.0, 0.08], size: [2.0, 2.0, 0.16]}
gaps:
  - {id: bridge_gap, center: [3.21, 2.0, 0.08], size: [0.42, 2.0, 0.16]}
start:
  default: {position: [1.0, -1.5, 0.0], yaw_deg: 0}
  rover1: {position: [2.0, 2.0, 0.16], yaw_deg: 0}
  rover2: {position: [3.21, 0.3, 0.0], yaw_deg: 90}
