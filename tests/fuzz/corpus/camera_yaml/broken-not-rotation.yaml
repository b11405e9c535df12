width: 64
height: 48
fx: 60
fy: 60
cx: 32
cy: 24
depth_scale: 1
T_base_camera: [2, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
