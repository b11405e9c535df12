name: tiny
base_frame: base
joints:
  - {name: j0, origin: {xyz: [0, 0, 0.1]}, axis: [0, 0, 1], lower: -1, upper: 1, velocity: 1}
  - {name: j1, type: revolute, origin: {xyz: [0.1, 0, 0], rpy: [0, 1.57, 0]}, axis: [0, 1, 0], lower: -2, upper: 2, velocity: 2, effort: 3}
tip_frames:
  - {name: tool, xyz: [0, 0, 0.05]}
tool_frame: tool
neutral: [0, 0.5]
gripper: {closing_axis: [0, 1, 0], approach_axis: [0, 0, 1], min_opening_m: 0, max_opening_m: 0.1}
