kinds:
- kind: rover
  commands:
  - type: STOP
    name: stop
    continuous: false
    args: {}
    doc: 'stop now: halt every motion, drop procedures and goals'
  - type: VJ
    name: drive
    continuous: true
    args:
      linear:
        type: number
        min: -5.0
        max: 5.0
        doc: m/s, clamped to --max-linear
      angular:
        type: number
        min: -10.0
        max: 10.0
        doc: rad/s, clamped to --max-angular
      guard:
        type: bool
        required: false
        doc: guarded teleoperation (default true)
    doc: guarded teleoperation (seed 000 §IV-C)
  - type: VJ
    name: stop
    continuous: false
    args:
      guard:
        type: bool
        required: false
        doc: guarded teleoperation (default true)
    doc: 'end of a VJ stream: stop'
  - type: SP
    name: stop
    continuous: false
    args: {}
    doc: stop the running procedure or goal
  - type: SP
    name: turn_left_90
    continuous: false
    args: {}
    doc: turn 90 degrees left on the spot, closed loop on heading
  - type: SP
    name: turn_right_90
    continuous: false
    args: {}
    doc: turn 90 degrees right on the spot
  - type: SP
    name: u_turn
    continuous: false
    args:
      direction:
        type: string
        max_len: 64
        choices:
        - left
        - right
        required: false
        doc: default left
  - type: SP
    name: straight
    continuous: false
    args:
      distance:
        type: number
        min: 0.05
        max: 100.0
        required: false
        doc: m, default 2
      speed:
        type: number
        min: 0.05
        max: 5.0
        required: false
        doc: m/s, default 0.3, at most --max-linear
    doc: drive straight holding the heading, around obstacles
  - type: SP
    name: dance
    continuous: false
    args: {}
  - type: PG
    name: goal
    continuous: false
    args:
      position:
        type: vector
        min: -1000.0
        max: 1000.0
        size: 3
        doc: goal in the world frame, m (z ignored)
      tolerance:
        type: number
        min: 0.02
        max: 5.0
        required: false
        doc: m, default 0.15
      timeout_s:
        type: number
        min: 1.0
        max: 3600.0
        required: false
        doc: default 90
      speed:
        type: number
        min: 0.05
        max: 5.0
        required: false
        doc: m/s, default 0.4
    doc: 'navigate there: A* on the rover''s own occupancy grid (seed 000 §IV-D)'
  - type: CTL
    name: acquire
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: renew
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: release
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: take_over
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: confirm
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: cancel
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
- kind: arm
  commands:
  - type: STOP
    name: stop
    continuous: false
    args: {}
    doc: 'stop now: halt every motion, drop procedures and goals'
  - type: MM
    name: ee
    continuous: true
    args:
      position:
        type: vector
        min: -10.0
        max: 10.0
        size: 3
        doc: grasp point in the world frame, m
    doc: 'end-effector mimicry: grasp point target through IK, gripper down (seed 000 §IV-A)'
  - type: MM
    name: gripper
    continuous: true
    args:
      closure:
        type: number
        min: 0.0
        max: 1.0
        doc: 0 open .. 1 closed
  - type: FSM
    name: gripper
    continuous: true
    args:
      closure:
        type: number
        min: 0.0
        max: 1.0
        doc: 0 open .. 1 closed
    doc: seed 002 G12
  - type: FSM
    name: delta
    continuous: true
    args:
      dp:
        type: vector
        min: -1.0
        max: 1.0
        size: 3
        doc: m, base frame
      drot:
        type: vector
        min: -3.2
        max: 3.2
        size: 3
        doc: rad
    doc: 'seed 002 §2.3: move the target by dp and turn the tool by the rotation vector drot'
  - type: MM
    name: joints
    continuous: true
    args:
      servo_deg:
        type: vector
        min: 0.0
        max: 180.0
        size: 6
        doc: 'seed 004: servos 0-4 of the 5R arm + the gripper'
    doc: 'seed 004 §2.4.3: servo angles mapped onto the Panda''s joints'
  - type: MM
    name: human_arm
    continuous: true
    args:
      angles:
        type: vector
        min: 0.0
        max: 3.141592653589793
        size: 4
        doc: 'seed 001 eqs. 6-9: Tn, j1, j2, j3, rad'
      rates:
        type: vector
        size: 4
        required: false
        doc: their desired speeds, rad/s (default 0)
      accelerations:
        type: vector
        size: 4
        required: false
        doc: their desired accelerations, rad/s^2 (default 0)
    doc: 'seed 001 §II joint mimicry: a person''s arm angles onto joints 1, 2, 4, 6; speeds and accelerations
      feed the joint controller''s desired trajectory'
  - type: PG
    name: pick
    continuous: false
    args:
      object_id:
        type: string
        max_len: 64
        doc: an object of the last scan
    doc: approach, grasp, lift, hold 2 s, one retry (seed 000 §IV-D)
  - type: PG
    name: goal
    continuous: false
    args:
      position:
        type: vector
        min: -10.0
        max: 10.0
        size: 3
        doc: grasp point in the world frame, m
    doc: a guarded Cartesian move of the grasp point
  - type: SP
    name: stop
    continuous: false
    args: {}
  - type: SP
    name: scan
    continuous: false
    args: {}
    doc: a segmented depth image of the table -> a Perception message
  - type: SP
    name: grasp_a
    continuous: false
    args: {}
    doc: 'finger configuration A: closing across y'
  - type: SP
    name: grasp_b
    continuous: false
    args: {}
    doc: 'finger configuration B: closing across x, wrist turned'
  - type: SP
    name: open
    continuous: false
    args: {}
  - type: SP
    name: close
    continuous: false
    args: {}
  - type: SP
    name: home
    continuous: false
    args: {}
  - type: SP
    name: put_down
    continuous: false
    args:
      position:
        type: vector
        min: -10.0
        max: 10.0
        size: 3
        required: false
        doc: where (z ignored); default the pick spot
  - type: CTL
    name: acquire
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: renew
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: release
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: take_over
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: confirm
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: cancel
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
- kind: hand
  commands:
  - type: STOP
    name: stop
    continuous: false
    args: {}
    doc: 'stop now: halt every motion, drop procedures and goals'
  - type: MM
    name: fingers
    continuous: true
    args:
      closure:
        type: vector
        min: 0.0
        max: 1.0
        size: 4
        doc: f1, f2, f3, f45 (ring + little), 0 open .. 1 closed
    doc: proportional closure per finger group (seed 000 §V)
  - type: MM
    name: gripper
    continuous: true
    args:
      closure:
        type: number
        min: 0.0
        max: 1.0
    doc: every finger alike
  - type: SP
    name: open
    continuous: false
    args: {}
  - type: SP
    name: close
    continuous: false
    args: {}
    doc: close until each finger meets its force limit
  - type: SP
    name: stop
    continuous: false
    args: {}
    doc: hold the fingers where they are
  - type: CTL
    name: acquire
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: renew
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: release
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: take_over
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: confirm
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
  - type: CTL
    name: cancel
    continuous: false
    args: {}
    doc: 'lease and confirmation: handled by the command gate'
