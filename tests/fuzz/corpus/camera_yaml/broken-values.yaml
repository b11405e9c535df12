width: -1
height: 1e9
fx: abc
fy: .inf
cx: [1]
cy: 0
depth_scale: 0
T_base_camera: [1, 0, 0, 0]
