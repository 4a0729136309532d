# A shortened field day for CI (tests/test_demo.py): one demonstration of each
# command type on each robot. Same world, command sets and checks as field-day.yaml.
name: field-day-short
settle_s: 1.0
agents:
  rover1: [--world, field_day.yaml]
  rover2: [--world, field_day.yaml]
  s1: [--pitch-edges, "-60"]   # the pitch bins the command sets name (seed 000 §III)
operator:
  vocabulary: biosleeve16
  calibration:
    seconds_per_gesture: 4
    gestures: [rest, fist, open_hand, pinch, point, pronation, supination, index_flex,
               tripod, thumb_flex, middle_flex]
    force: [0.3, 1.0]
  timeline:
    - {gesture: rest, duration_s: 1.5, force: 0.5, forearm: [0, 0, 0], upper_arm: [0, 0, 0]}
    - {step: select the arm, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: fist, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {step: scan the table, gesture: supination, duration_s: 1.0}
    - {gesture: rest, duration_s: 3.5}
    # seed 002 FSM (Hybrid_All, gripper): fine translation is Idle's default; fist = G5
    # (+z_C = forward, +x_B), thumb_flex = G9 back to Idle, middle_flex = G10 rotation,
    # pronation = G7 (roll about z_C = +x_B)
    - {step: move and turn the gripper by the FSM, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: tripod, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {gesture: fist, duration_s: 2.5}
    - {gesture: thumb_flex, duration_s: 0.6}
    - {gesture: middle_flex, duration_s: 0.6}
    - {gesture: pronation, duration_s: 3.0}
    - {gesture: rest, duration_s: 1.0}
    - {step: select rover 2, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: pinch, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {step: rover B drives into the gap, gesture: pronation, duration_s: 1.0}
    - {gesture: rest, duration_s: 8.0}
    - {step: select rover 1, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: point, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    # heading re-zero: point at rover A where it stands, (2.0, 1.95, 0.16), from the shoulder
    # (-2, 0, 1.4): bearing 26.0°, pitch -15.6°; hold index_flex. The simulated IMU's yaw has
    # drifted 0.05°/s since the sleeve started (calibration included): that is the correction.
    - {step: re-zero the heading on rover A, gesture: rest, duration_s: 0.5, forearm: [0, -15.6, 26.0]}
    - {gesture: index_flex, duration_s: 1.0}
    - {gesture: rest, duration_s: 0.5, forearm: [0, 0, 0]}
    - {step: rover A crosses the bridge by VJ, gesture: fist, duration_s: 6.0, force: 0.5}
    - {step: VJ speed rises with force, gesture: fist, duration_s: 2.0, force: [0.4, 0.9]}
    - {step: the guard stops it before the obstacle, gesture: fist, duration_s: 4.5, force: 0.9}
    - {gesture: rest, duration_s: 0.5}
    - {step: U-turn by SP, gesture: supination, duration_s: 1.0}
    - {gesture: rest, duration_s: 3.5}
    - {step: select the hand, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: open_hand, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {step: close the index, gesture: index_flex, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.4}
    - {step: open all fingers, gesture: open_hand, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.8}
steps:
  - {name: select the arm, check: selected, robot: arm1}
  - {name: scan the table, check: scan, robot: arm1, objects: 3}
  - {name: move and turn the gripper by the FSM, check: fsm_pose, robot: arm1, position: [0.421, 0.0, 0.421], rpy_deg: [-166.3, 0.0, 0.0], tolerance_m: 0.015, tolerance_deg: 4.0}
  - {name: select rover 2, check: selected, robot: rover2}
  - {name: rover B drives into the gap, check: position, robot: rover2, x: [3.05, 3.37], y: [1.7, 2.3]}
  - {name: select rover 1, check: selected, robot: rover1}
  - {name: re-zero the heading on rover A, check: heading_rezero, robot: rover1, bearing_deg: 26.0, correction_deg: [2.5, 6.0]}
  - {name: rover A crosses the bridge by VJ, check: position, robot: rover1, x: [3.5, 10.0], z_min: 0.2}
  - {name: VJ speed rises with force, check: vj_drive, robot: rover1, min_distance_m: 0.5, force_scaled: true}
  - {name: the guard stops it before the obstacle, check: guard_stop, robot: rover1, reason: obstacle_front}
  - {name: U-turn by SP, check: turn, robot: rover1, degrees: 180, tolerance_deg: 5, procedure: u_turn}
  - {name: select the hand, check: selected, robot: hand1}
  - {name: close the index, check: fingers, robot: hand1, closure: [1, 0, 0, 0]}
  - {name: open all fingers, check: fingers, robot: hand1, closure: [0, 0, 0, 0]}
