# Which keys each service may PUT into the router (access control, ingress): one role
# per service of sleevelink/manifest.py's SERVICE_KINDS, plus `operator` for people.
# `{ns}` is the deployment's key prefix, `{id}` the agent's id, which is also
# the common name of its TLS certificate. Every identity may also subscribe,
# query, answer queries and declare liveliness under {ns}/** (rule "common"
# in deploy/render.py); anything not listed is denied (default_permission deny),
# so a put from an unknown identity, or a wildcard put, reaches nobody.
sleeve:
  - "{ns}/sleeve/{id}/emg"
  - "{ns}/sleeve/{id}/imu"
  - "{ns}/sleeve/{id}/gesture"
# Only interpreters command robots; they also cue the operator and may e-stop.
# `{lease}` is each robot the manifest's `leases: {INTERPRETER: [ROBOT, ...]}` lets this
# certificate lease (every robot when the interpreter is not listed): the router drops the
# commands (lease requests included) of a certificate not allowed to lease that robot, and the
# robot gives its lease to one allowed interpreter at a time (robot_agents/lease.py).
interpreter:
  - "{ns}/robot/{lease}/cmd"
  - "{ns}/sleeve/*/feedback"
  - "{ns}/interpreter/{id}/state"
  - "{ns}/estop"
# The camera trackers command the arm they drive, as an interpreter does: hand landmarks
# (seed 004, agent kind camera) and a person's arm joints (seed 001, agent kind skeleton).
hand-tracking:
  - "{ns}/robot/*/cmd"
skeleton:
  - "{ns}/robot/*/cmd"
robot:
  - "{ns}/robot/{id}/state"
  - "{ns}/robot/{id}/event"
  - "{ns}/robot/{id}/perception"
# The recorder only listens, and so does the live visualiser (`viz --live`).
record: []
viz: []
# Replay republishes recorded sensor streams (never commands).
replay:
  - "{ns}/sleeve/*/emg"
  - "{ns}/sleeve/*/imu"
  - "{ns}/sleeve/*/gesture"
# People at the operator station: status, and the e-stop.
operator:
  - "{ns}/estop"
router: []
