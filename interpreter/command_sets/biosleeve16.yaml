# Default command sets for the 16-gesture BioSleeve vocabulary (seed 000 Table I),
# seed 002's FSM teleoperation of the arm, and seed 001's fuzzy grasp.
# Field reference: docs/interpreter.md. Angles in degrees, distances in metres.
vocabulary: biosleeve16

safety:
  max_decision_age_ms: 250
  max_imu_age_ms: 200
  debounce_windows: 3        # CS, SP, PG and FSM steps fire after 3 consecutive windows
  ttl_ms: 500
  min_confidence: 0.0

feedback:
  switch_cue_s: 0.2
  force_full_scale_n: 20.0

# The operator's shoulder in each robot's world frame; yaw_offset_deg is the forearm yaw
# that points along that world's +x. Rovers: the field frame (x forward, z up, ground z = 0;
# robot_agents/worlds/field*.yaml), the operator 2 m behind its origin. Arm: base at the
# origin, table top at z = 0 (worlds/table.yaml), the operator 0.8 m behind the base with
# the shoulder 1.4 m above the table top. deploy/scenarios/field-day.yaml aims with these.
robots:
  rover1:
    kind: rover
    shoulder: [-2.0, 0.0, 1.4]
    yaw_offset_deg: 0.0
    ground_z: 0.0
    max_range_m: 15.0
  rover2:
    kind: rover
    shoulder: [-2.0, 0.0, 1.4]
    yaw_offset_deg: 0.0
    ground_z: 0.0
    max_range_m: 15.0
  arm1:
    kind: arm
    shoulder: [-0.8, 0.0, 1.4]
    yaw_offset_deg: 0.0
    gamma_deg: 15.0
    mimic:
      link_length_m: 0.3
      alpha: 1.0
      ee_home: [0.4, 0.0, 0.3]
      workspace_min: [0.2, -0.5, 0.02]     # inside the arm's own workspace guard
      workspace_max: [0.85, 0.5, 0.7]
      average_samples: 3
      min_interval_s: 0.03
      deadband_m: 0.005
  hand1:
    kind: hand

# seed 000 eq. 6: forearm vertical (pitch > 60 deg) + gesture s_i selects command set i
select:
  min_pitch_deg: 60.0
  gestures:
    point: rover1
    pinch: rover2
    fist: arm1
    open_hand: hand1
    tripod: arm1_fsm
    thumb_flex: arm1_grasp
    ring_little_flex: hand1_grasp

initial_set: rover1

# Heading re-zero: the IMU's yaw drifts. Point the forearm at the selected rover (or at the
# arm's gripper) and hold index_flex for 6 windows: the bearing from the shoulder to the robot's
# reported position becomes the yaw the forearm reads, for every robot. Not in sets that map
# index_flex (the hand's), nor in the hand's sets.
heading:
  gesture: index_flex
  hold_windows: 6

# seed 000 §III: forearm pitch bins computed on the sleeve (run it with --pitch-edges -60);
# a rule naming a bin matches only decisions in it, so one gesture gives one command per bin.
# Bin k holds edges[k-1] < pitch <= edges[k]: "down" is pitch <= -60 deg, "level" above.
pitch_bins:
  edges: [-60]
  names: [down, level]

sets:
  rover1:
    robot: rover1
    rules:
      - {gesture: fist, type: VJ, command: forward, speed: [0.1, 1.0]}
      - {gesture: open_hand, type: VJ, command: backward, speed: [0.1, 0.5]}
      # seed 000 §IV-C, c15: {wrist flexion, pitch > -60} -> VJ left, {pitch <= -60} -> 90 deg SP
      - {gesture: wrist_flexion, pitch_bin: level, type: VJ, command: left, speed: [0.2, 1.2]}
      - {gesture: wrist_flexion, pitch_bin: down, type: SP, command: turn_left_90}
      - {gesture: wrist_extension, pitch_bin: level, type: VJ, command: right, speed: [0.2, 1.2]}
      - {gesture: wrist_extension, pitch_bin: down, type: SP, command: turn_right_90}
      - {gesture: point, type: PG}
      - {gesture: supination, type: SP, command: u_turn}
      - {gesture: pronation, type: SP, command: straight}
      - {gesture: tripod, type: SP, command: dance}
      - {gesture: thumb_flex, type: SP, command: stop}

  rover2:
    robot: rover2
    like: rover1

  arm1:
    robot: arm1
    rules:
      - {gesture: point, type: PG}                                   # pick up the object pointed at
      - {gesture: pinch, type: MM, command: ee}                      # hold to move the end effector
      - {gesture: open_hand, type: MM, command: gripper, closure: 0.0}
      - {gesture: fist, type: MM, command: gripper, closure: 1.0}
      - {gesture: supination, type: SP, command: scan}
      - {gesture: pronation, type: SP, command: put_down}
      - {gesture: wrist_extension, type: SP, command: home}
      - {gesture: tripod, type: SP, command: grasp_a}
      - {gesture: ring_little_flex, type: SP, command: grasp_b}

  hand1:
    robot: hand1
    rules:
      - {gesture: index_flex, type: MM, command: fingers, closure: [1, 0, 0, 0]}
      - {gesture: middle_flex, type: MM, command: fingers, closure: [0, 1, 0, 0]}
      - {gesture: thumb_flex, type: MM, command: fingers, closure: [0, 0, 1, 0]}
      - {gesture: ring_little_flex, type: MM, command: fingers, closure: [0, 0, 0, 1]}
      - {gesture: fist, type: MM, command: fingers, closure: [1, 1, 1, 1]}
      - {gesture: open_hand, type: MM, command: fingers, closure: [0, 0, 0, 0]}
      - {gesture: point, type: MM, command: fingers, closure: [0, 1, 1, 1]}
      - {gesture: pinch, type: MM, command: fingers, closure: [1, 0, 1, 0]}
      - {gesture: tripod, type: MM, command: fingers, closure: [1, 1, 1, 0]}

  # seed 002: G1/G2 left-right, G3/G4 up-down, G5/G6 forward-backward (translation, {C});
  # G1/G2 yaw, G3/G4 pitch, G7/G8 roll (rotation); G9 pause, G10 translation <-> rotation,
  # G11 coarse <-> fine, G12 gripper.
  arm1_fsm:
    robot: arm1
    fsm:
      gestures:
        G1: radial_deviation
        G2: ulnar_deviation
        G3: wrist_extension
        G4: wrist_flexion
        G5: fist
        G6: open_hand
        G7: pronation
        G8: supination
        G9: thumb_flex
        G10: middle_flex
        G11: ring_little_flex
        G12: pinch
      # camera in front of the arm looking back along -x of the base: screen right = +y_B,
      # screen up = +z_B, depth toward the camera = +x_B (rows: x_C, y_C, z_C in {B})
      R_BC: [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
      end_effector: gripper
      dp0_m: 0.0004
      theta0_rad: 0.0016
      rate_hz: 50
      max_steps: 10
      cue_s: 0.5

  # seed 001: the arm follows the operator's arm, EMG grips; the flexor and extensor channels
  # and their ranges come from the sleeve's calibration (its fist and wrist_extension)
  arm1_grasp:
    robot: arm1
    grasp:
      window_ms: 200
      step_ms: 50
      onset: 3.0
      release: 3.0
      follow_arm: true

  hand1_grasp:
    robot: hand1
    grasp:
      window_ms: 200
      step_ms: 50
      onset: 3.0
      release: 3.0
