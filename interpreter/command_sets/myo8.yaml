# Command sets for the 8-class myo-readings vocabulary (protocol/vocabulary/myo8.yaml):
# seven gestures besides rest, so one rover set, the arm and the hand, and no FSM
# (seed 002 needs twelve). Field reference: docs/interpreter.md.
vocabulary: myo8

safety:
  max_decision_age_ms: 250
  max_imu_age_ms: 200
  debounce_windows: 3
  ttl_ms: 500
  # a window whose winner only narrowly beats its closest rival is unsure: confidence 0.75 is
  # a smallest one-vs-one SVM margin of 0.55 (sleeve_edge/classifiers.py)
  min_confidence: 0.75

# What the operator means, from the per-window decisions (interpreter/intent.py). Chosen from
# `sleevelink dataset eval ../shared/data/myo-readings --protocol stream --sweep --sessions 6`
# (docs/interpreter.md, "Intent safety"): a new gesture starts when 2 of the last 3 sure windows
# agree; a window with barely active muscles (under 5 % of the class's calibrated force range)
# is unsure; a held gesture survives 75 ms of doubt. Releasing to rest is never delayed.
intent:
  min_force: 0.05
  onset_k: 1
  onset_n: 1
  hold_ms: 75

robots:
  rover1:
    kind: rover
    shoulder: [-2.0, 0.0, 1.4]
    max_range_m: 15.0
  arm1:
    kind: arm
    shoulder: [-0.8, 0.0, 1.4]
    gamma_deg: 15.0
  hand1:
    kind: hand

select:
  min_pitch_deg: 60.0
  gestures:
    wrist_flexion: rover1
    fist: arm1
    wrist_extension: hand1

initial_set: rover1

sets:
  rover1:
    robot: rover1
    rules:
      - {gesture: fist, type: VJ, command: forward, speed: [0.1, 1.0]}
      - {gesture: supination, type: VJ, command: backward, speed: [0.1, 0.5]}
      - {gesture: wrist_flexion, pitch_above: -60, type: VJ, command: left, speed: [0.2, 1.2]}
      - {gesture: wrist_flexion, pitch_at_or_below: -60, type: SP, command: turn_left_90}
      - {gesture: wrist_extension, pitch_above: -60, type: VJ, command: right, speed: [0.2, 1.2]}
      - {gesture: wrist_extension, pitch_at_or_below: -60, type: SP, command: turn_right_90}
      - {gesture: radial_deviation, type: PG}
      - {gesture: pronation, type: SP, command: u_turn}
      - {gesture: ulnar_deviation, type: SP, command: straight}

  arm1:
    robot: arm1
    rules:
      - {gesture: radial_deviation, type: PG}
      - {gesture: wrist_flexion, type: MM, command: ee}
      - {gesture: fist, type: MM, command: gripper, closure: 1.0, onset_windows: 3}   # a state change: not from one misread window
      - {gesture: wrist_extension, type: MM, command: gripper, closure: 0.0, onset_windows: 3}
      - {gesture: ulnar_deviation, type: SP, command: scan}
      - {gesture: pronation, type: SP, command: put_down}
      - {gesture: supination, type: SP, command: home}

  hand1:
    robot: hand1
    rules:
      - {gesture: fist, type: MM, command: fingers, closure: [1, 1, 1, 1]}
      - {gesture: wrist_extension, type: MM, command: fingers, closure: [0, 0, 0, 0]}
      - {gesture: wrist_flexion, type: MM, command: fingers, closure: [1, 0, 0, 0]}
      - {gesture: radial_deviation, type: MM, command: fingers, closure: [0, 0, 1, 0]}
      - {gesture: ulnar_deviation, type: MM, command: fingers, closure: [0, 0, 0, 1]}
      - {gesture: pronation, type: MM, command: fingers, closure: [0, 1, 1, 1]}
