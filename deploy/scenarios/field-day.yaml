# The three-robot field day (seed 000 §V and its video), performed by a simulated
# operator. Format: docs/demo.md. Every robot command comes from a gesture decision
# on simulated EMG; the steps below are judged on what the fleet published.
#
# Command sets: interpreter/command_sets/biosleeve16.yaml (forearm vertical, pitch
# > 60°, + point / pinch / fist / open_hand selects rover1 / rover2 / arm1 / hand1).
# World: robot_agents/worlds/field_day.yaml for the rovers, table.yaml for the arm.
# Pointing angles are the operator's true arm angles: shoulder at (-0.8, 0, 1.4)
# in the arm's frame and (-2, 0, 1.4) in the field (see the command-set file).
name: field-day
settle_s: 1.0
agents:
  rover1: [--world, field_day.yaml]
  rover2: [--world, field_day.yaml]
  s1: [--pitch-edges, "-60"]   # the pitch bins the command sets name (seed 000 §III)
operator:
  vocabulary: biosleeve16
  calibration:
    seconds_per_gesture: 6
    gestures: [rest, fist, open_hand, pinch, index_flex, middle_flex, point,
               wrist_extension, pronation, supination, wrist_flexion, tripod, thumb_flex]
    force: [0.3, 1.0]
  timeline:
    - {gesture: rest, duration_s: 1.5, force: 0.5, forearm: [0, 0, 0], upper_arm: [0, 0, 0]}

    # --- the arm: scan, point, pick, put down, gripper by MM, end effector by MM
    - {step: select the arm, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: fist, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {step: scan the table, gesture: supination, duration_s: 1.0}
    - {gesture: rest, duration_s: 3.5}
    - {step: point at the cube, gesture: rest, duration_s: 0.6, forearm: [0, -46.3, -9.6]}
    - {gesture: point, duration_s: 1.0}
    - {step: pick it up, gesture: rest, duration_s: 9.0}
    - {step: put it down, gesture: pronation, duration_s: 1.0, forearm: [0, 0, 0]}
    - {gesture: rest, duration_s: 6.0}
    - {step: close the gripper by MM, gesture: fist, duration_s: 1.5}
    - {gesture: rest, duration_s: 0.5}
    - {step: open the gripper by MM, gesture: open_hand, duration_s: 1.5}
    - {gesture: rest, duration_s: 0.5}
    - {step: move the end effector by MM, gesture: pinch, duration_s: 1.0, forearm: [0, -20, 0]}
    - {gesture: pinch, duration_s: 2.5, forearm: [0, 10, 15]}
    - {gesture: rest, duration_s: 0.5}
    # seed 002 FSM (Hybrid_All, gripper): fine translation is Idle's default; fist = G5
    # (+z_C = forward, +x_B), thumb_flex = G9 back to Idle, middle_flex = G10 rotation,
    # pronation = G7 (roll about z_C = +x_B)
    # the FSM's target pose is reached from home: SP home first (wrist extension, arm1's set)
    - {step: move and turn the gripper by the FSM, gesture: wrist_extension, duration_s: 1.0, forearm: [0, 0, 0]}
    - {gesture: rest, duration_s: 3.0}
    - {gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: tripod, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {gesture: fist, duration_s: 2.5}
    - {gesture: thumb_flex, duration_s: 0.6}
    - {gesture: middle_flex, duration_s: 0.6}
    - {gesture: pronation, duration_s: 3.0}
    - {gesture: rest, duration_s: 1.0}

    # --- the rovers: bridge, guarded VJ through the course, PG, stored procedures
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
    - {step: VJ back and left, gesture: open_hand, duration_s: 0.8, force: 0.5}
    - {gesture: rest, duration_s: 0.3}
    - {gesture: wrist_flexion, duration_s: 1.5, forearm: [0, -20, 0]}
    - {gesture: rest, duration_s: 0.5, forearm: [0, 0, 0]}
    - {step: point to a navigation goal, gesture: rest, duration_s: 0.5, forearm: [0, -7.4, 2.65]}
    - {gesture: point, duration_s: 1.0}
    - {gesture: rest, duration_s: 14.0}
    - {step: U-turn by SP, gesture: supination, duration_s: 1.0, forearm: [0, 0, 0]}
    - {gesture: rest, duration_s: 3.5}
    - {step: wrist flexion above -60 deg turns left by VJ, gesture: wrist_flexion, duration_s: 1.0, forearm: [0, -30, 0]}
    - {gesture: rest, duration_s: 0.6, forearm: [0, -75, 0]}
    - {step: wrist flexion below -60 deg turns 90 deg left by SP, gesture: wrist_flexion, duration_s: 1.0}
    - {gesture: rest, duration_s: 3.0}
    - {step: wrist extension below -60 deg turns 90 deg right by SP, gesture: wrist_extension, duration_s: 1.0}
    - {gesture: rest, duration_s: 3.0}

    # --- the hand: index, middle, all, open
    - {step: select the hand, gesture: rest, duration_s: 0.5, forearm: [0, 75, 0]}
    - {gesture: open_hand, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.5}
    - {gesture: rest, duration_s: 0.6, forearm: [0, 0, 0]}
    - {step: close the index, gesture: index_flex, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.4}
    - {step: close the middle finger, gesture: middle_flex, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.4}
    - {step: close all fingers, gesture: fist, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.4}
    - {step: open all fingers, gesture: open_hand, duration_s: 1.2}
    - {gesture: rest, duration_s: 0.8}

# After the scripted run, one closed-loop trial (sleevelink/experiment.py, docs/experiments.md):
# a simulated operator watches the arm and the cube and reacts, presses again when nothing
# happened, and corrects what it sees go wrong. "Pick that up", then carry by mimicry.
closed_loop: {experiment: pick-place, method: PG, emg: sim, seed: 0}

steps:
  - {name: select the arm, check: selected, robot: arm1}
  - {name: scan the table, check: scan, robot: arm1, objects: 3}
  - {name: point at the cube, check: pointed, robot: arm1, object_id: cube}
  - {name: pick it up, check: pick, robot: arm1, min_lift_m: 0.05}
  - {name: put it down, check: put_down, robot: arm1, tolerance_m: 0.03}
  - {name: close the gripper by MM, check: gripper, robot: arm1, closure: 1.0}
  - {name: open the gripper by MM, check: gripper, robot: arm1, closure: 0.0}
  - {name: move the end effector by MM, check: mm_move, robot: arm1, min_distance_m: 0.05}
  - {name: move and turn the gripper by the FSM, check: fsm_pose, robot: arm1, position: [0.421, 0.0, 0.421], rpy_deg: [-166.3, 0.0, 0.0], tolerance_m: 0.015, tolerance_deg: 4.0}
  - {name: select rover 2, check: selected, robot: rover2}
  - {name: rover B drives into the gap, check: position, robot: rover2, x: [3.05, 3.37], y: [1.7, 2.3]}
  - {name: select rover 1, check: selected, robot: rover1}
  - {name: re-zero the heading on rover A, check: heading_rezero, robot: rover1, bearing_deg: 26.0, correction_deg: [4.5, 10.5]}
  - {name: rover A crosses the bridge by VJ, check: position, robot: rover1, x: [3.5, 10.0], z_min: 0.2}
  - {name: VJ speed rises with force, check: vj_drive, robot: rover1, min_distance_m: 0.5, force_scaled: true}
  - {name: the guard stops it before the obstacle, check: guard_stop, robot: rover1, reason: obstacle_front}
  - {name: VJ back and left, check: vj_turn, robot: rover1, min_deg: 15}
  - {name: point to a navigation goal, check: goal, robot: rover1, tolerance_m: 0.3}
  - {name: U-turn by SP, check: turn, robot: rover1, degrees: 180, tolerance_deg: 5, procedure: u_turn}
  - {name: wrist flexion above -60 deg turns left by VJ, check: vj_turn, robot: rover1, min_deg: 10}
  - {name: wrist flexion below -60 deg turns 90 deg left by SP, check: turn, robot: rover1, degrees: 90, tolerance_deg: 3, procedure: turn_left_90}
  - {name: wrist extension below -60 deg turns 90 deg right by SP, check: turn, robot: rover1, degrees: -90, tolerance_deg: 3, procedure: turn_right_90}
  - {name: select the hand, check: selected, robot: hand1}
  - {name: close the index, check: fingers, robot: hand1, closure: [1, 0, 0, 0]}
  - {name: close the middle finger, check: fingers, robot: hand1, closure: [0, 1, 0, 0]}
  - {name: close all fingers, check: fingers, robot: hand1, closure: [1, 1, 1, 1]}
  - {name: open all fingers, check: fingers, robot: hand1, closure: [0, 0, 0, 0]}
