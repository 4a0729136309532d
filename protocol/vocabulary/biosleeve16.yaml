# The default 16-gesture vocabulary (seed 000 Fig. 3: c1 = rest, c7 = point,
# c15 = wrist flexion). Shared by the sleeve (class names it decides) and the
# interpreter (names its command sets map). Hand fingers: 1 index, 2 middle,
# 3 thumb, 4-5 ring + little (grouped, as in seed 000 §V).
name: biosleeve16
rest: rest
gestures:
  - {code: c1,  name: rest,             description: "relaxed hand, no command"}
  - {code: c2,  name: fist,             description: all fingers closed}
  - {code: c3,  name: open_hand,        description: fingers extended and spread}
  - {code: c4,  name: pinch,            description: thumb and index tips together}
  - {code: c5,  name: index_flex,       description: "index finger flexed, others relaxed"}
  - {code: c6,  name: middle_flex,      description: middle finger flexed}
  - {code: c7,  name: point,            description: "index extended, other fingers closed"}
  - {code: c8,  name: thumb_flex,       description: thumb flexed across the palm}
  - {code: c9,  name: ring_little_flex, description: ring and little fingers flexed}
  - {code: c10, name: wrist_extension,  description: wrist bent back}
  - {code: c11, name: radial_deviation, description: wrist bent toward the thumb}
  - {code: c12, name: ulnar_deviation,  description: wrist bent toward the little finger}
  - {code: c13, name: pronation,        description: forearm rotated palm down}
  - {code: c14, name: supination,       description: forearm rotated palm up}
  - {code: c15, name: wrist_flexion,    description: wrist bent toward the palm}
  - {code: c16, name: tripod,           description: "thumb, index and middle tips together"}
