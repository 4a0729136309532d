# The 8-class vocabulary of the myo-readings recordings (labels 0..7 in their
# files, see the dataset's SOURCE.md).
name: myo8
rest: rest
gestures:
  - {code: "0", name: rest,             description: hibernation / relaxed}
  - {code: "1", name: wrist_flexion,    description: wrist bent toward the palm}
  - {code: "2", name: wrist_extension,  description: wrist bent back}
  - {code: "3", name: radial_deviation, description: wrist bent toward the thumb}
  - {code: "4", name: ulnar_deviation,  description: wrist bent toward the little finger}
  - {code: "5", name: pronation,        description: forearm rotated palm down}
  - {code: "6", name: supination,       description: forearm rotated palm up}
  - {code: "7", name: fist,             description: all fingers closed}
