# The hand (seed 000 §V) with an object held on its palm, so that closing
# the fingers meets it: each finger stops at its force limit.
# Frame: origin at the palm's centre, palm up (z), fingers along +x, metres.
kind: hand
ground: false
hand:
  base: [0.0, 0.0, 0.0]
  force_limit_n: 4.0
objects:
  - {id: block, cls: block, shape: box, size: [0.078, 0.064, 0.04], position: [0.004, 0.0, 0.0301], mass: 0.05, color: [0.3, 0.5, 0.8, 1]}
