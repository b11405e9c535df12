# Intel RealSense D435 colour stream at 640x480 (depth aligned to colour), z16 depth in millimetres.
# Intrinsics: the typical factory values (fx ≈ fy ≈ 605–617, cx ≈ 314–324, cy ≈ 237–248 px); read your
# unit's own with `rs-enumerate-devices -c` and use the depth K instead when depth is not aligned.
name: realsense_d435_640x480
width: 640
height: 480
fx: 615.0
fy: 615.0
cx: 320.0
cy: 240.0
depth_scale: 0.001   # metres per z16 unit (D400 series except D405: 0.0001)
# Camera (x right, y down, z forward) → Baxter base, row-major 4x4. A NOMINAL placeholder until the
# eye-to-hand calibration is run: looking straight down from 0.95 m above the base origin's height,
# above (0.65, 0.35), image right = −Y_base, image down = −X_base.
T_base_camera: [ 0.0, -1.0,  0.0, 0.65,
                -1.0,  0.0,  0.0, 0.35,
                 0.0,  0.0, -1.0, 0.95,
                 0.0,  0.0,  0.0, 1.0]
