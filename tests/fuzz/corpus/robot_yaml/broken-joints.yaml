name: bad
joints:
  - {name: j0, type: prismatic, origin: {xyz: [0, 0]}, axis: [0, 0, 0], lower: 1, upper: -1, velocity: 0}
  - {name: j0}
tip_frames: []
tool_frame: nope
