# The arm world with the five-fingered hand (urdf/hand.urdf) on the Panda's flange
# instead of its gripper: seed 002's dexterous-hand end effector, whose rotation the
# FSM binds to the tool frame {T}. Same table and camera as table.yaml; on the table the
# box of table.yaml and seed 002's bottle, which the hand takes from the side (docs/robots.md).
# Frame: origin at the arm's base, x forward over the table, z up, metres; table top z = 0.
kind: arm
ground: false  # the arm stands on its pedestal; the table is the only surface
robot:
  urdf: franka_panda/panda.urdf
  end_effector: dexterous_hand   # gripper (default) or dexterous_hand
  base: [0.0, 0.0, 0.0]
  # joints 1-7 (rad): the hand's fingers pointing down above the table's near edge
  home: [0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785]
table:
  id: table
  center: [0.55, 0.0, -0.025]
  size: [0.6, 1.0, 0.05]
# Targets outside this box are rejected (guard "workspace").
workspace:
  min: [0.2, -0.5, 0.0]
  max: [0.85, 0.5, 0.7]
# One look down at the table for `scan` (a segmented depth image).
camera:
  eye: [0.55, 0.0, 1.0]
  target: [0.55, 0.0, 0.0]
  up: [1.0, 0.0, 0.0]
  fov_deg: 60
  width: 160
  height: 160
  depth_noise_m: 0.002
  seed: 0
objects:
  - {id: cube, cls: cube, shape: box, size: [0.04, 0.04, 0.04], position: [0.5, -0.22, 0.02], mass: 0.1, color: [0.8, 0.2, 0.2, 1]}
  - {id: bottle, cls: bottle, shape: cylinder, size: [0.05, 0.05, 0.12], position: [0.55, 0.2, 0.06], mass: 0.15, color: [0.3, 0.7, 0.3, 1]}
