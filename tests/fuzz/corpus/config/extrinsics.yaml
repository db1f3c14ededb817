camera:
  fx: 525
  extrinsics:
    translation: [0.1, 0.2, 0.9]
    rotation: [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
capacities:
  max_objects: 8
