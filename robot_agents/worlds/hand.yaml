# The hand alone (seed 000 §V): palm up (z), fingers along +x, origin at the palm's centre.
kind: hand
ground: false
hand:
  base: [0.0, 0.0, 0.0]
  force_limit_n: 4.0
